# Averaging windows of the fourth test3_mirror_sps5 run's analysis to t = 28 s (README 3D section; twenty-eighth
# session): surfsph extract/average/findings with --config config/config.yaml --config
# config/options_3d.yaml --config docs/test3_mirror_sps5_windows_t28.yaml --case test3_mirror_sps5 --dx 0.04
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
  primary_window: e28
