# CI overlay: snakemake --cores 2 --configfile config/ci.yaml
# Merged over config/config.yaml (mappings key by key, lists replaced): adds the coarse case `ci`
# (test 1A geometry, dx = 0.1 m, 2 wave periods) and runs only that case.
run_cases: [ci]

cases:
  ci:
    description: "CI smoke case: test 1A geometry at a coarse 0.1 m spacing, 2 wave periods"
    crest_depth_m: 0.15
    particle_spacings_m: [0.1]
    dimensions: 3
    overrides:
      run:
        duration_s: 3.0            # 2 periods of 1.5 s (after 0.5 s of settling): a smoke test of the chain
      averaging:
        spinup_periods: 1
        windows:
          - {name: last1, end_s: 3.0, periods: 1}
        primary_window: last1
      probes:
        vertical_spacing_m: 0.05
        grid:
          spacing_x_m: 0.5
          spacing_y_m: 0.5
        transect:
          spacing_y_m: 0.1
        gauges:
          spacing_x_m: 1.0
