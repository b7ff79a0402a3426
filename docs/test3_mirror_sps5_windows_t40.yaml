# Averaging windows of the 40 s analysis of test3_mirror_sps5 (README, 3D section; twenty-eighth
# session).  An overlay: surfsph extract/average/findings/plot --config config/config.yaml
# --config config/options_3d.yaml --config docs/test3_mirror_sps5_windows_t40.yaml
# --case test3_mirror_sps5 --dx 0.04.  The study's own windows (t20, t40, last10: config.yaml) plus
# two periods every 3 s for the evolution figure; spinup_periods 1 so that the early windows are allowed.
averaging:
  spinup_periods: 1
  windows:
    - {name: e4, end_s: 4.0, periods: 1}
    - {name: e7, end_s: 7.0, periods: 2}
    - {name: e10, end_s: 10.0, periods: 2}
    - {name: e13, end_s: 13.0, periods: 2}
    - {name: e16, end_s: 16.0, periods: 2}
    - {name: e19, end_s: 19.0, periods: 2}
    - {name: t20, end_s: 20.0, periods: 1}
    - {name: e22, end_s: 22.0, periods: 2}
    - {name: e25, end_s: 25.0, periods: 2}
    - {name: e28, end_s: 28.0, periods: 2}
    - {name: e31, end_s: 31.0, periods: 2}
    - {name: e34, end_s: 34.0, periods: 2}
    - {name: e37, end_s: 37.0, periods: 2}
    - {name: t40, end_s: 40.0, periods: 1}
    - {name: e40, end_s: 40.0, periods: 2}
    - {name: last10, end_s: 40.0, periods: 10}
  primary_window: last10
