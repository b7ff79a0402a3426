# CI overlay: snakemake --cores 2 --configfile config/ci.yaml
# Merged over config/config.yaml (mappings key by key, lists replaced): adds the coarse case `ci`
# (test 1A geometry, dx = 0.1 m, 2 wave periods), its speed-option variant `ci_fast` and
# `ci_full_lists` (pair symmetry off: the reference form of the default), and runs only those three
# (the speed-accuracy chart then shows what the options cost and change).
run_cases: [ci, ci_fast, ci_full_lists]

cases:
  ci:
    description: "CI smoke case: test 1A geometry at a coarse 0.1 m spacing, 2 wave periods"
    crest_depth_m: 0.15
    particle_spacings_m: [0.1]
    dimensions: 3
    overrides:
      run: &ci_run
        duration_s: 3.0            # 2 periods of 1.5 s (after 0.5 s of settling): a smoke test of the chain
      averaging: &ci_averaging
        spinup_periods: 1
        windows:
          - {name: last1, end_s: 3.0, periods: 1}
        primary_window: last1
      probes: &ci_probes
        vertical_spacing_m: 0.05
        grid:
          spacing_x_m: 0.5
          spacing_y_m: 0.5
        transect:
          spacing_y_m: 0.1
        gauges:
          spacing_x_m: 1.0
  ci_fast:                         # same scene and sampling (YAML aliases of ci's sections)
    description: "ci with the speed options of issue 7: analytic walls, lagged SPS, Verlet"
    crest_depth_m: 0.15
    particle_spacings_m: [0.1]
    dimensions: 3
    variant: fast
    variant_of: ci
    overrides:
      physics:
        boundary_model: analytic
        sps: {coupling: lagged}
        integrator: verlet
      run: *ci_run
      averaging: *ci_averaging
      probes: *ci_probes
  ci_full_lists:
    description: "ci with full neighbour lists (physics.pair_symmetry false), the reference of the default half lists"
    crest_depth_m: 0.15
    particle_spacings_m: [0.1]
    dimensions: 3
    variant: full_lists
    variant_of: ci
    overrides:
      physics:
        pair_symmetry: false
      run: *ci_run
      averaging: *ci_averaging
      probes: *ci_probes
