# First-look overlay: snakemake --cores 2 --configfile config/quick.yaml
# A 2D (x-z) test 3* run along the bar centreline at dx = 0.03 m for 24 s (16 waves), averaged
# over the last 6 periods after a 10-period spin-up.  Target: roughly 10-20 min on 2 cores
# (numbers to be retuned once the solver is measured).
run_cases: [quick]

cases:
  quick:
    description: "First look: 2D test 3* along the bar centreline y = 1.5 m, dx = 0.03 m, 24 s"
    crest_depth_m: 0.10
    particle_spacings_m: [0.03]
    dimensions: 2
    line_y_m: 1.5
    overrides:
      run:
        duration_s: 24.0
      averaging:
        spinup_periods: 10
        windows:
          - {name: last6, end_s: 24.0, periods: 6}
        primary_window: last6
