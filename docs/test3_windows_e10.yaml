# The first three windows of docs/test3_mirror_sps5_windows_t40.yaml (e4, e7, e10), for the
# defaults' 3D run to t = 10.56 s (thirty-first session).  An overlay: surfsph average --config
# config/config.yaml --config docs/test3_windows_e10.yaml --case test3 --dx 0.04 ...
averaging:
  spinup_periods: 1
  windows:
    - {name: e4, end_s: 4.0, periods: 1}
    - {name: e7, end_s: 7.0, periods: 2}
    - {name: e10, end_s: 10.0, periods: 2}
  primary_window: e10
