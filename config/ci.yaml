# CI overlay: snakemake --cores 2 --configfile config/ci.yaml
# Merged over config/config.yaml (mappings key by key, lists replaced): adds the coarse case `ci`
# (test 1A geometry, dx = 0.1 m, 4 wave periods) and runs only that case.
run_cases: [ci]

cases:
  ci:
    description: "CI smoke case: test 1A geometry at a coarse 0.1 m spacing, 4 wave periods"
    crest_depth_m: 0.15
    particle_spacings_m: [0.1]
    dimensions: 3
    overrides:
      run:
        duration_s: 6.0            # 4 periods of 1.5 s
      averaging:
        spinup_periods: 2
        windows:
          - {name: last2, end_s: 6.0, periods: 2}
        primary_window: last2
      probes:
        vertical_spacing_m: 0.05
        grid:
          spacing_x_m: 0.5
          spacing_y_m: 0.5
        transect:
          spacing_y_m: 0.1
        gauges:
          spacing_x_m: 1.0
