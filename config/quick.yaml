# First-look overlay: snakemake --cores 2 --configfile config/quick.yaml
# A 2D (x-z) test 3* run along the bar centreline at dx = 0.04 m for 15 s (10 waves), averaged
# over the last 4 periods after a 6-period spin-up.  Measured: the whole chain took 3 min 36 s with
# --cores 1 from a fresh clone (2026-12-12), about 33 000 steps at dt 4.7e-4 s.
run_cases: [quick]

cases:
  quick:
    description: "First look: 2D test 3* along the bar centreline y = 1.5 m, dx = 0.04 m, 15 s"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    overrides:
      run:
        duration_s: 15.0
      averaging:
        spinup_periods: 6
        windows:
          - {name: last4, end_s: 15.0, periods: 4}
        primary_window: last4
