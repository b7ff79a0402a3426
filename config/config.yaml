# surfsph: the full study (Jalali Farahani et al., GPUSPH rip-current study of Drønen et al. 2002).
# Every key is described, with units, default and allowed range, in workflow/schemas/config.schema.yaml
# and config/README.md.  Tags: [seed] stated in the seed paper; [methods] default of
# ../shared/reference/methods.md; [assumed] our reading where the paper is silent (listed in README.md).
#
# A case may override any global section through `overrides:` (deep-merged over the sections below).

# Which cases `snakemake` runs by default (rule all).
run_cases: [test1a, test3, test3_bar2d, test3_channel2d]

cases:
  test1a:
    description: "Drønen test 1A: 0.15 m still-water depth over the bar crest [seed]"
    crest_depth_m: 0.15          # [seed]
    particle_spacings_m: [0.02]  # [seed] resolution of the seed's main run
    dimensions: 3
  test3:
    description: "Drønen test 3*: 0.10 m over the crest, the seed's resolution study [seed]"
    crest_depth_m: 0.10                      # [seed]
    particle_spacings_m: [0.02, 0.03, 0.04]  # [seed]
    dimensions: 3
  test3_bar2d:
    description: "2D (x-z) check of test 3* along the bar centreline y = 1.5 m (wave height, breaking)"
    crest_depth_m: 0.10
    particle_spacings_m: [0.02]
    dimensions: 2
    line_y_m: 1.5               # [assumed] bar centreline
  test3_channel2d:
    description: "2D (x-z) check of test 3* along the rip-channel centreline y = 3.5 m"
    crest_depth_m: 0.10
    particle_spacings_m: [0.02]
    dimensions: 2
    line_y_m: 3.5               # [assumed] channel centreline
  test3_fast:
    description: "test 3* with the speed options of issue 7: analytic walls, lagged SPS stress, Verlet (not in run_cases)"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 3
    variant: fast
    variant_of: test3
    overrides:
      physics:
        boundary_model: analytic
        sps: {coupling: lagged}
        integrator: verlet
  test3_mirror:
    description: "test3_fast with mirror walls (images across walls, bed and piston; MK force only as a guard within 0.25 dx) (not in run_cases)"
    crest_depth_m: 0.10
    particle_spacings_m: [0.04]
    dimensions: 3
    variant: mirror
    variant_of: test3
    overrides:
      physics:
        boundary_model: analytic
        sps: {coupling: lagged}
        integrator: verlet
        wall_images: mirror
        boundary_force_coefficient_3d: 1.0
        wall_guard_ratio: 0.25

geometry:
  tank_width_m: 4.0               # [seed] side walls are symmetry lines of a full rip system
  bar_seaward_edge_x_m: 8.0       # [seed] "about 8 m" piston-to-bar distance; [assumed] exactly 8.0
  bar_length_m: 4.8               # [seed] cross-shore length of bar and channel section
  bar_width_m: 3.0                # [seed] longshore width of the bar (0 <= y <= 3)
  bar_height_m: 0.13              # [seed]
  base_slope: 0.037037037037      # [seed] 1/27 under bar and channel; [assumed] both share one base ramp
  trough_length_m: 1.9            # [seed]; [assumed] flat trough at the channel's shoreward elevation
  beach_slope: 0.0588235294118    # [seed] 1/17
  beach_top_above_swl_m: 0.3      # [assumed] beach modelled up to 0.3 m above still water
  bar_face_slope: 0.5             # [assumed] 1:2 (rise/run) ramps on the bar's faces, centred on the nominal edges
  bathymetry_output_spacing_m: 0.02  # spacing of the bathymetry.nc grid (output only)

waves:
  height_m: 0.19                  # [seed]
  period_s: 1.5                   # [seed]
  piston_x_m: 0.0                 # frame origin at the piston's mean position
  ramp_periods: 3.0               # [methods] smooth start over 3 periods
  second_order: false             # [methods] Madsen (1971) correction off by default

physics:
  gravity_m_s2: 9.81
  reference_density_kg_m3: 1000.0
  tait_exponent: 7.0              # [methods]
  sound_speed_factor: 10.0        # [methods] c0 = factor * max(sqrt(2 g H_fall), U_max)
  sound_speed_rule: fall_height   # [methods] H_fall = depth + H/2; "velocity": c0 = factor * sound_speed_velocity_m_s (issue 7 option)
  sound_speed_velocity_m_s: 1.7   # [assumed] expected U_max: crest speed sqrt(g (h + H)) over the test-3 bar crest
  smoothing_length_ratio: 1.3     # [seed] h = 1.3 dx, Wendland C2 (1.5-1.7 cut the numerical wave damping, at a cost: docs/validation.md 3c')
  laminar_viscosity_m2_s: 1.0e-6  # [methods]
  sps:
    enabled: true                 # [seed] Smagorinsky SPS
    smagorinsky_constant: 0.12    # [methods]
    isotropic_constant: 0.0066    # [methods]
    coupling: prepass             # [methods] SPS stress from the current state; "lagged": summed in the previous force pass (issue 7 speed option)
    refresh_interval_steps: 1     # [methods] every step; N > 1 (with "lagged"): the stress summed every N-th step and held in between (issue 7 speed option)
  artificial_viscosity_alpha: 0.0 # [methods] off by default
  delta_sph_coefficient: 0.0      # [methods] off by default (0.1 when used)
  boundary_spacing_ratio: 3.0     # [seed] beta = dx / d_b
  boundary_force_coefficient_2d: 1.0   # [seed] K = g D; the t = 0 balance value 0.62 lets the paddle overrun the fluid (README)
  boundary_force_coefficient_3d: 0.4   # k_MK for 3D: twice the t = 0 balance value 0.19 (0.19 leaks at coarse corners; README)
  boundary_force_depth: local     # [assumed] D = still-water depth of the fluid particle (not a potential force; "uniform": scene depth, the seed's k = gD; "wall": the boundary particle's depth)
  wall_images: none              # [methods] analytic walls: "mirror" adds the fluid's mirror images across planes and bed (issue 3 option)
  wall_image_slip: free          # [methods] free-slip walls; "no_slip": the mirror images' reversed velocity in the laminar term (issue 3 option)
  boundary_depth_floor_ratio: 0.4 # [assumed] with "local" or "wall", D is at least this fraction of the scene depth (about H)
  boundary_model: particles       # [seed] MK boundary particles; "analytic": the same force pre-integrated along walls and bed (issue 7 speed option, docs/validation.md)
  wall_stiffening_ratio: 0.3333   # [assumed] analytic walls: below d_s = this x dx the profile grows as 1/d (3D's plain profile peaks at 0.33 dx)
  wall_min_distance_ratio: 0.05   # [assumed] analytic walls: the 1/d growth is capped at d = this x dx
  wall_guard_ratio: 0.0           # [assumed] analytic walls: >0 = MK force only within this x dx of the wall (guard for mirror walls in 3D)
  shepard_interval_steps: 20      # [seed]; 0 switches the filter off
  integrator: predictor_corrector # [methods]; or "verlet" (one force evaluation per step)
  cfl_factor: 0.3                 # [methods]
  neighbour_rebuild_interval_steps: 10  # [seed]
  neighbour_skin_ratio: 0.1       # [assumed] Verlet skin as a fraction of the support radius 2h
  pair_symmetry: true             # half neighbour lists, each pair evaluated once for both particles (issue 7; same results to round-off); false = full lists
  record_precision: float64       # storage of the record the pair pass gathers (issue 7); float32 = cell-relative single precision, arithmetic stays float64
  boundary_position_precision: float32  # storage of the fixed wall particles' positions (issue 3 memory; docs/validation.md §8.19): rounded by <= 2^-24 |x| (1.4e-6 m in test 3), arithmetic stays float64; "float64" = the reference
  gradient_correction:            # kernel gradient correction (issue 3 option, off = methods.md; docs/validation.md 3c'')
    mode: none                    # "kgc": corrected pressure gradient and continuity (one more neighbour pass with SPS on, 1.19x)
    support: [0.5, 0.8]           # [assumed] blend-in between these values of the measure (top layer 0.49, bulk 0.974); [0.75, 0.95] fails the slow Biesel flume (H -9.8 %)
    wall_treatment: complement    # [assumed] walls count as fluid continuum in M ("none": fluid neighbours only)
    measure: eigenvalue           # [assumed] smallest eigenvalue of M ("shepard": the Shepard sum; unstable at a wall's contact line)
    wall_clearance_ratio: 0.0     # [assumed] 0 = corrected up to the walls; r > 0: standard gradient within r x 2h of any wall or the bed
  shifting:                       # particle shifting (issue 3 option, off = methods.md; src/surfsph/sph/shifting.py)
    mode: none                    # [methods] off; "fickian": dr = -A h |v| dt grad C (Lind et al. 2012; Skillen et al. 2013)
    coefficient: 2.0              # [assumed] A (DualSPHysics' value)
    free_surface_divergence_2d: 1.5   # [assumed] div r below which a particle counts as free surface, not shifted (DualSPHysics)
    free_surface_divergence_3d: 2.75  # [assumed] the same in 3D (DualSPHysics)
    max_shift_ratio: 0.05         # [assumed] cap on |dr| per step, x dx (within the neighbour skin guard)
  limits:
    density_ratio_min: 0.7        # [methods]
    density_ratio_max: 1.3        # [methods]
    dt_floor_ratio: 1.0e-3        # [methods] stop when dt < ratio * initial dt
    mach_warning: 0.1             # [methods] warn when max|v|/c0 exceeds this
    mach_limit: 0.5               # [assumed] stop when max|v|/c0 exceeds this
    wall_tolerance_ratio: 0.5     # [assumed] a particle beyond a wall or the bed by this many dx has crossed it

run:
  duration_s: 40.0                # [seed] snapshots to 40 s (about 27 waves)
  settling_duration_s: 0.5        # [assumed] damped settling of the particles (t < 0) before the piston starts
  settling_damping_time_s: 0.05   # [assumed] velocity relaxation time during settling
  probe_samples_per_period: 20    # [methods] probe interval T/20
  segment_samples: 20             # probe samples per raw segment file (bounded memory)
  checkpoint_interval_wall_s: 900 # checkpoint at least this often (wall clock) and at the end
  diagnostics_interval_steps: 200
  progress_interval_wall_s: 30

probes:
  vertical_spacing_m: 0.02        # [assumed] spacing of nodes along each column
  first_node_height_ratio: 1.0    # [assumed] lowest node this many particle spacings above the bed
  top_above_swl_m: 0.2            # [assumed] nodes up to 0.2 m above still water (above the highest crest)
  grid:                           # (a) columns for depth averaging over the surf zone
    x_min_m: 7.0
    x_max_m: 18.5               # [assumed] to near the test-3 shoreline (x = 18.6 m)
    y_min_m: 0.1
    y_max_m: 3.9
    spacing_x_m: 0.2
    spacing_y_m: 0.2
  transect:                       # (b) [seed] x = 11.4 m across the channel
    x_m: 11.4
    y_min_m: 3.0
    y_max_m: 3.95                 # [assumed] last column 0.05 m from the side wall
    spacing_y_m: 0.05
  profiles:                       # (c) [assumed] stations of seed Fig. 10 (bar, channel, near shore)
    - {name: bar_seaward, x_m: 10.0, y_m: 1.5}
    - {name: bar_crest, x_m: 12.4, y_m: 1.5}
    - {name: channel_seaward, x_m: 10.0, y_m: 3.5}
    - {name: channel_mid, x_m: 11.4, y_m: 3.5}
    - {name: trough_bar, x_m: 13.7, y_m: 1.5}
    - {name: trough_channel, x_m: 13.7, y_m: 3.5}
    - {name: near_shore, x_m: 15.5, y_m: 2.0}
  gauges:                         # (d) water-level gauges along the bar and channel centrelines
    x_min_m: 0.5
    x_max_m: 17.0
    spacing_x_m: 0.25
    lines_y_m: [1.5, 3.5]

averaging:
  spinup_periods: 10              # [seed] at least 10 waves discarded
  wet_threshold: 0.5              # [methods] kernel completeness above which a node is wet
  setup_reference: settled        # [assumed] set-up = <eta> - eta(t = 0, settled still water); "still_water": - SWL
  one_third_depth_fraction: 0.3333333333  # [seed] Drønen's measurement height (fraction of local depth)
  windows:                        # whole wave periods ending at end_s
    - {name: t20, end_s: 20.0, periods: 1}   # [seed] Fig. 8 top
    - {name: t40, end_s: 40.0, periods: 1}   # [seed] Fig. 8 bottom
    - {name: last10, end_s: 40.0, periods: 10}
  primary_window: last10          # window used for findings, comparisons and study charts

# The stability study (issue 6): `snakemake --cores 2 stability` (its own target, not in rule all).
# Cheap 2D scenes, the physics defaults above as the centre of every sweep; results/stability/.
stability:
  workers: 2                      # parallel runs (processes with 1 Numba thread each)
  run_wall_limit_s: 900           # a run still going after this much wall time is "budget_exceeded"
  baseline_scenes: [tank, dambreak, flume]
  scenes:
    tank:                         # methods.md §13 hydrostatic tank
      particle_spacing_m: 0.02
      width_m: 1.0
      depth_m: 0.4
      settling_duration_s: 0.2
      duration_s: 1.0
    dambreak:                     # Martin & Moyce (1952), n^2 = 2
      column_width_m: 0.05715     # a = 2.25 in, as in the experiment
      width_over_dx: 10           # a/dx (20: front error 0.26, 3 s wall; the sweep's cost grows as (a/dx)^3)
      tank_length_widths: 5.0
      initial_velocity_m_s: 0.0
      duration_dimensionless: 3.0 # T = t sqrt(2 g / a); the front reaches the far wall at T ~ 2.6
    flume:                        # piston flume, flat bed then a 1:5 beach
      depth_m: 0.15
      wave_height_m: 0.04
      period_s: 1.0
      height_over_dx: 2.0         # H/dx of the flume's other sweeps (dx = H / this)
      flat_length_m: 2.5
      beach_slope: 0.2
      ramp_periods: 1.0
      settling_duration_s: 0.2
      duration_s: 4.5
      window_start_s: 2.5
      gauges_x_min_m: 0.45        # 3 h from the paddle
      gauges_x_max_m: 1.45
      gauge_spacing_m: 0.1
  sweeps:                         # one at a time around the physics defaults, on the listed scenes
    cfl_factor: {values: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0], scenes: [dambreak, tank]}
    boundary_spacing_ratio: {values: [1.0, 1.5, 2.0, 3.0], scenes: [dambreak, tank, flume]}
    height_over_dx: {values: [2.0, 3.0, 4.0], scenes: [flume]}
    shepard_interval_steps: {values: [0, 1, 20, 100], scenes: [tank, flume]}
    artificial_viscosity_alpha: {values: [0.0, 0.01, 0.1, 0.5], scenes: [tank, dambreak, flume]}
    sound_speed_factor: {values: [3.0, 5.0, 10.0, 20.0], scenes: [dambreak, tank]}
    integrator: {values: [predictor_corrector, verlet], scenes: [tank, dambreak, flume]}
  pairs:                          # full products of two sweeps' values on one scene (heat maps)
    - {x: cfl_factor, y: sound_speed_factor, scene: dambreak}
    - {x: cfl_factor, y: boundary_spacing_ratio, scene: dambreak}
    - {x: shepard_interval_steps, y: integrator, scene: tank}
  tolerances:                     # sources: methods.md §4, §12, §13 and issue 6
    hydrostatic_pressure_rel: 0.02  # [methods] §4: interior pressure within 2 %
    penetration_dx: 0.0           # [methods] §4/§13: no penetration
    surface_drop_dx: 0.5          # [methods] §13: surface drop < 0.5 dx
    volume_drift_rel: 0.005       # issue 6: volume drift within 0.5 %
    density_variation_rel: 0.01   # [methods] §12: c0 too low when delta rho / rho > 1 %
    front_position: 0.15          # [methods] §13: dam-break front within 0.15 in Z
    wave_height_rel: 0.05         # [methods] §13: mean H within 5 % of target
    celerity_rel: 0.02            # [methods] §13: celerity within 2 % of omega / k
