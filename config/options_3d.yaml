# Issue 7 overlay: the 0.04 m 3D scene with the mirror set and the SPS-refresh speed option, for a
# study-length run (40 s) that fits in fewer wall hours than test3_mirror (a step x1.23-1.25 faster,
# docs/validation.md 8.9).  On the 2D bar line the option changes set-up and heights by no more than
# round-off does (bar2d_mirror_guard_sps5 against bar2d_mirror_guard_full_lists, docs/validation.md 8.8);
# in 3D its probe heights are compared with test3_mirror's recorded windows (README).
#   surfsph simulate --config config/config.yaml --config config/options_3d.yaml \
#       --case test3_mirror_sps5 --dx 0.04 --run-dir results/test3_mirror_sps5/dx0.04/run --threads 2
run_cases: [test3_mirror_sps5]

cases:
  test3_mirror_sps5:
    description: "test3_mirror with the SPS stress summed every 5th step and held in between (issue 7 speed option)"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 3
    variant: mirror+sps5
    variant_of: test3_mirror
    overrides:
      physics:
        boundary_model: analytic
        sps: {coupling: lagged, refresh_interval_steps: 5}
        integrator: verlet
        wall_images: mirror
        boundary_force_coefficient_3d: 1.0
        wall_guard_ratio: 0.25
