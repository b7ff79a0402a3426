# Issue 7 overlay: what each speed (and accuracy) option changes on the 0.04 m scene, measured on the
# 2D bar-centreline section of test 3* (y = 1.5 m) over the full 40 s with the study's averaging
# windows.  Each variant is the same scene with one set of numerics changed; the study's
# speed-accuracy table (results/study/speed_accuracy.csv) gives its cost and its set-up RMSE and
# offshore wave height against `bar2d`.  A 2D section has no longshore transect: the 3D transect per
# option is not measured here (README, "What the scene models").
#   snakemake --cores 2 --set-threads simulate=1 --configfile config/options_bar2d.yaml
run_cases: [bar2d, bar2d_fast, bar2d_fast_verlet, bar2d_c0, bar2d_float32, bar2d_full_lists, bar2d_kgc,
            bar2d_wall_depth, bar2d_mirror, bar2d_mirror_fast, bar2d_mirror_guard,
            bar2d_mirror_guard_full_lists, bar2d_mirror_guard_sps5, bar2d_mirror_guard_sps10]

cases:
  bar2d:
    description: "test 3* along the bar centreline y = 1.5 m, 2D, dx = 0.04 m, defaults (reference of the variants)"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
  bar2d_fast:
    description: "bar2d with analytic walls and the lagged SPS stress"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: analytic+lagged
    variant_of: bar2d
    overrides:
      physics: {boundary_model: analytic, sps: {coupling: lagged}}
  bar2d_fast_verlet:
    description: "bar2d with test3_fast's options: analytic walls, lagged SPS, Verlet"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: analytic+lagged+verlet
    variant_of: bar2d
    overrides:
      physics: {boundary_model: analytic, sps: {coupling: lagged}, integrator: verlet}
  bar2d_c0:
    description: "bar2d with c0 from the expected maximum velocity (sound_speed_rule velocity)"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: c0_velocity
    variant_of: bar2d
    overrides:
      physics: {sound_speed_rule: velocity}
  bar2d_float32:
    description: "bar2d with the single-precision pair record"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: float32_record
    variant_of: bar2d
    overrides:
      physics: {record_precision: float32}
  bar2d_full_lists:
    description: "bar2d with full neighbour lists (pair symmetry off)"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: full_lists
    variant_of: bar2d
    overrides:
      physics: {pair_symmetry: false}
  bar2d_kgc:
    description: "bar2d with the kernel gradient correction (issue 3's accuracy option)"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: kgc
    variant_of: bar2d
    overrides:
      physics: {gradient_correction: {mode: kgc}}
  bar2d_wall_depth:
    description: "bar2d with the wall force's K from the boundary particle's depth (a potential force)"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: wall_depth
    variant_of: bar2d
    overrides:
      physics: {boundary_force_depth: wall}
  bar2d_mirror:
    description: "bar2d with analytic walls, the fluid's mirror images across walls, bed and piston, k_MK 0.1"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: mirror_walls
    variant_of: bar2d
    overrides:
      physics: {boundary_model: analytic, wall_images: mirror, boundary_force_coefficient_2d: 0.1}
  bar2d_mirror_fast:
    description: "bar2d_mirror with test3_fast's speed options: lagged SPS, Verlet"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: mirror_walls+lagged+verlet
    variant_of: bar2d
    overrides:
      physics: {boundary_model: analytic, wall_images: mirror, boundary_force_coefficient_2d: 0.1,
                sps: {coupling: lagged}, integrator: verlet}
  bar2d_mirror_guard:
    description: "the 3D mirror set (test3_mirror) on the 2D line: mirror walls, k_MK 1.0 only within 0.25 dx, lagged SPS, Verlet"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: mirror_walls_guard+lagged+verlet
    variant_of: bar2d
    overrides:
      physics: {boundary_model: analytic, wall_images: mirror, boundary_force_coefficient_2d: 1.0,
                wall_guard_ratio: 0.25, sps: {coupling: lagged}, integrator: verlet}
  # the SPS stress refreshed every N-th step (issue 7 speed option), against bar2d_mirror_guard; the
  # full-list run is the round-off floor of that comparison (the same sums in another order)
  bar2d_mirror_guard_full_lists:
    description: "bar2d_mirror_guard with full neighbour lists (pair symmetry off): round-off only"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: mirror_guard+full_lists
    variant_of: bar2d_mirror_guard
    overrides:
      physics: {boundary_model: analytic, wall_images: mirror, boundary_force_coefficient_2d: 1.0,
                wall_guard_ratio: 0.25, sps: {coupling: lagged}, integrator: verlet, pair_symmetry: false}
  bar2d_mirror_guard_sps5:
    description: "bar2d_mirror_guard with the lagged SPS stress refreshed every 5th step"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: mirror_guard+sps_refresh5
    variant_of: bar2d_mirror_guard
    overrides:
      physics: {boundary_model: analytic, wall_images: mirror, boundary_force_coefficient_2d: 1.0,
                wall_guard_ratio: 0.25, sps: {coupling: lagged, refresh_interval_steps: 5}, integrator: verlet}
  bar2d_mirror_guard_sps10:
    description: "bar2d_mirror_guard with the lagged SPS stress refreshed every 10th step"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 2
    line_y_m: 1.5
    variant: mirror_guard+sps_refresh10
    variant_of: bar2d_mirror_guard
    overrides:
      physics: {boundary_model: analytic, wall_images: mirror, boundary_force_coefficient_2d: 1.0,
                wall_guard_ratio: 0.25, sps: {coupling: lagged, refresh_interval_steps: 10}, integrator: verlet}
