# The first five windows of docs/test3_mirror_sps5_windows_t40.yaml (e4 ... e16), for the
# defaults' 3D run to t = 17.11 s (thirty-second session; the run continues on 9aea083, see
# README).  An overlay: surfsph average --config config/config.yaml --config
# docs/test3_windows_e16.yaml --case test3 --dx 0.04 ...
averaging:
  spinup_periods: 1
  windows:
    - {name: e4, end_s: 4.0, periods: 1}
    - {name: e7, end_s: 7.0, periods: 2}
    - {name: e10, end_s: 10.0, periods: 2}
    - {name: e13, end_s: 13.0, periods: 2}
    - {name: e16, end_s: 16.0, periods: 2}
  primary_window: e16
