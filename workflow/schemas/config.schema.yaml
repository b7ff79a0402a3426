# JSON Schema (draft 2020-12) of the surfsph study configuration (config/config.yaml and overlays).
# One schema serves Snakemake's validate() (which fills in the `default:` values) and the surfsph CLI
# (surfsph.config.load_config; src/surfsph/data/config.schema.yaml is a symlink to this file).
# Every mapping has additionalProperties: false, so a misspelt key is an error, not a silent default.
# Tags in descriptions: [seed] stated in the seed paper; [methods] default of methods.md;
# [assumed] our reading where the paper is silent (listed in README.md).
$schema: "https://json-schema.org/draft/2020-12/schema"
title: surfsph study configuration
description: Cases, geometry, waves, numerics, run control, probes and averaging of the surfsph study.
type: object
additionalProperties: false
required: [run_cases, cases]
properties:

  run_cases:
    description: Names of the cases (keys of `cases`) that `snakemake` builds by default (rule all).
    type: array
    minItems: 1
    uniqueItems: true
    items: {type: string, pattern: "^[A-Za-z0-9_]+$"}

  cases:
    description: >-
      Map of case name to case settings.  A case inherits every global section and may override
      any of them through `overrides` (deep-merged over the global section, key by key).
    type: object
    minProperties: 1
    propertyNames: {pattern: "^[A-Za-z0-9_]+$"}
    additionalProperties:
      type: object
      additionalProperties: false
      required: [crest_depth_m, particle_spacings_m]
      properties:
        description:
          description: One-line human description of the case (free text).
          type: string
          default: ""
        crest_depth_m:
          description: >-
            Still-water depth over the bar crest [m]; sets the still-water level
            SWL = crest elevation + crest_depth_m.  0.15 test 1A, 0.10 test 3* [seed].
          type: number
          minimum: 0.01
          maximum: 1.0
        particle_spacings_m:
          description: >-
            Initial particle spacings dx [m] to run this case at (the {dx} wildcard); the seed uses
            0.02, 0.03 and 0.04 m [seed].
          type: array
          minItems: 1
          uniqueItems: true
          items: {type: number, minimum: 0.005, maximum: 0.5}
        dimensions:
          description: Number of space dimensions, 3 (x, y, z) or 2 (an x-z section at y = line_y_m).
          enum: [2, 3]
          default: 3
        line_y_m:
          description: >-
            Longshore position y [m] of the x-z section of a 2D case (required when dimensions = 2;
            0 to tank_width_m).
          type: number
          minimum: 0.0
          maximum: 20.0
        variant:
          description: >-
            Label of a method variant in the speed-accuracy study (free text; "baseline" when absent).
          type: string
        variant_of:
          description: >-
            The case this one is a method variant of (same scene, other numerics): the study measures
            the variant's errors against that case's run at the same particle spacing.
          type: string
        overrides:
          description: >-
            Per-case overrides of the global sections, deep-merged over them.  The merged sections
            are validated key by key against the section schemas below (surfsph.config).
          type: object
          additionalProperties: false
          properties:
            geometry: {type: object, description: "Overrides of the geometry section (same keys)."}
            waves: {type: object, description: "Overrides of the waves section (same keys)."}
            physics: {type: object, description: "Overrides of the physics section (same keys)."}
            run: {type: object, description: "Overrides of the run section (same keys)."}
            probes: {type: object, description: "Overrides of the probes section (same keys)."}
            averaging: {type: object, description: "Overrides of the averaging section (same keys)."}

  geometry:
    description: The Droenen (2002) bar / rip-channel bathymetry (see scene-dronen2002.md, Reconstruction).
    type: object
    additionalProperties: false
    default: {}
    properties:
      tank_width_m:
        description: Tank width between the side walls (longshore extent, y) [m] [seed].
        type: number
        default: 4.0
        minimum: 0.2
        maximum: 20.0
      bar_seaward_edge_x_m:
        description: >-
          Cross-shore position x_bar of the bar's seaward edge, measured from the piston's mean
          position [m] ([seed] "about 8 m"; [assumed] exactly 8.0).  Offshore of it the floor is flat.
        type: number
        default: 8.0
        minimum: 0.5
        maximum: 100.0
      bar_length_m:
        description: Cross-shore length of the bar and rip-channel section [m] [seed].
        type: number
        default: 4.8
        minimum: 0.1
        maximum: 50.0
      bar_width_m:
        description: >-
          Longshore width of the bar, on 0 <= y <= bar_width_m [m] [seed]; the rip channel fills
          bar_width_m <= y <= tank_width_m (must be smaller than tank_width_m).
        type: number
        default: 3.0
        minimum: 0.1
        maximum: 20.0
      bar_height_m:
        description: Height of the bar above the base slope [m] [seed].
        type: number
        default: 0.13
        minimum: 0.0
        maximum: 2.0
      base_slope:
        description: >-
          Cross-shore slope (rise/run, dimensionless) of the base ramp under bar and channel [seed]
          1/27; [assumed] bar and channel share one base ramp starting at x_bar.
        type: number
        default: 0.037037037037
        minimum: 0.0
        maximum: 0.5
      trough_length_m:
        description: >-
          Cross-shore length of the trough between the bar crest and the beach [m] [seed];
          [assumed] flat at the channel's shoreward elevation.
        type: number
        default: 1.9
        minimum: 0.0
        maximum: 50.0
      beach_slope:
        description: Slope (rise/run, dimensionless) of the beach [seed] 1/17.
        type: number
        default: 0.0588235294118
        minimum: 0.001
        maximum: 1.0
      beach_top_above_swl_m:
        description: >-
          Height above still-water level [m] up to which the beach is modelled; the domain ends
          where the beach reaches it [assumed].
        type: number
        default: 0.3
        minimum: 0.0
        maximum: 2.0
      bar_face_slope:
        description: >-
          Slope (rise/run, dimensionless) of the bar's seaward, shoreward and lateral faces, ramps
          centred on the nominal edges, each bar_height_m / bar_face_slope wide [assumed] 1:2.
        type: number
        default: 0.5
        minimum: 0.05
        maximum: 100.0
      bathymetry_output_spacing_m:
        description: Grid spacing of results/{case}/bathymetry.nc [m] (output only, not the model).
        type: number
        default: 0.02
        minimum: 0.001
        maximum: 1.0

  waves:
    description: Regular waves from a piston wavemaker.
    type: object
    additionalProperties: false
    default: {}
    properties:
      height_m:
        description: Target wave height H near the paddle [m] [seed].
        type: number
        default: 0.19
        minimum: 0.001
        maximum: 2.0
      period_s:
        description: Wave period T [s] [seed].
        type: number
        default: 1.5
        minimum: 0.1
        maximum: 30.0
      piston_x_m:
        description: Cross-shore mean position of the piston face [m]; 0 is the frame origin.
        type: number
        default: 0.0
        minimum: -10.0
        maximum: 10.0
      ramp_periods:
        description: Number of wave periods over which the paddle motion ramps up smoothly [methods].
        type: number
        default: 3.0
        minimum: 0.0
        maximum: 100.0
      second_order:
        description: Add the Madsen (1971) second-order paddle correction [methods] (off by default).
        type: boolean
        default: false

  physics:
    description: Weakly compressible SPH numerics (methods.md sections 1-8, 12).
    type: object
    additionalProperties: false
    default: {}
    properties:
      gravity_m_s2:
        description: Gravitational acceleration g [m s-2].
        type: number
        default: 9.81
        minimum: 0.1
        maximum: 100.0
      reference_density_kg_m3:
        description: Reference density rho0 of the Tait equation of state [kg m-3] [methods].
        type: number
        default: 1000.0
        minimum: 1.0
        maximum: 20000.0
      tait_exponent:
        description: Tait exponent gamma (dimensionless) [methods].
        type: number
        default: 7.0
        minimum: 1.0
        maximum: 15.0
      sound_speed_factor:
        description: >-
          Numerical sound speed factor (dimensionless): c0 = factor * max(sqrt(2 g H_fall), U_max)
          [methods].
        type: number
        default: 10.0
        minimum: 1.0
        maximum: 100.0
      sound_speed_rule:
        description: >-
          Which velocity scale sets c0: "fall_height" = sqrt(2 g H_fall) with H_fall the still-water
          depth plus half the wave height (the depth-based rule, GPUSPH's default); "velocity" =
          sound_speed_velocity_m_s, the expected maximum flow speed (issue 7 speed option: dt grows
          as 1/c0) [assumed].
        type: string
        enum: [fall_height, velocity]
        default: fall_height
      sound_speed_velocity_m_s:
        description: >-
          Expected maximum flow speed U_max in m/s for sound_speed_rule = velocity; c0 = factor x
          U_max.  Default 1.7 m/s = the shallow-water crest speed sqrt(g (h + H)) over the test-3 bar
          crest (h = 0.10 m, H = 0.19 m) [assumed].
        type: number
        default: 1.7
        exclusiveMinimum: 0.0
        maximum: 100.0
      smoothing_length_ratio:
        description: Smoothing length over particle spacing, h / dx (dimensionless) [seed] 1.3, Wendland C2.
        type: number
        default: 1.3
        minimum: 0.5
        maximum: 4.0
      laminar_viscosity_m2_s:
        description: Laminar kinematic viscosity nu0 [m2 s-1] [methods].
        type: number
        default: 1.0e-6
        minimum: 0.0
        maximum: 1.0
      sps:
        description: Smagorinsky sub-particle-scale turbulence (Dalrymple & Rogers 2006) [seed].
        type: object
        additionalProperties: false
        default: {}
        properties:
          enabled:
            description: Switch the SPS model on [seed].
            type: boolean
            default: true
          smagorinsky_constant:
            description: Smagorinsky constant Cs (dimensionless) [methods].
            type: number
            default: 0.12
            minimum: 0.0
            maximum: 1.0
          isotropic_constant:
            description: Isotropic constant C_I (dimensionless) [methods].
            type: number
            default: 0.0066
            minimum: 0.0
            maximum: 1.0
          coupling:
            description: >-
              When the SPS stress is computed: "prepass" = from the current state in its own
              neighbour pass before the forces (the reference); "lagged" = summed during the
              previous force evaluation's pass and used in the next (one neighbour pass fewer,
              the stress lags half a time step with the predictor-corrector) [assumed].
            type: string
            enum: [prepass, lagged]
            default: prepass
          refresh_interval_steps:
            description: >-
              With coupling "lagged": the stress is summed in the force pass of every N-th time step
              only (steps whose number is a multiple of N) and held in between, so N - 1 of every N
              passes skip the strain-rate sums (issue 7 speed option; 1 = every pass, the lagged
              scheme itself) [assumed].
            type: integer
            default: 1
            minimum: 1
            maximum: 100
      artificial_viscosity_alpha:
        description: Monaghan artificial viscosity alpha (dimensionless); 0 switches it off [methods].
        type: number
        default: 0.0
        minimum: 0.0
        maximum: 1.0
      delta_sph_coefficient:
        description: delta-SPH density diffusion coefficient (dimensionless); 0 off, 0.1 when used [methods].
        type: number
        default: 0.0
        minimum: 0.0
        maximum: 1.0
      boundary_spacing_ratio:
        description: beta = dx / d_b, fluid over boundary-particle spacing (dimensionless) [seed] 3.
        type: number
        default: 3.0
        minimum: 1.0
        maximum: 10.0
      boundary_force_coefficient_2d:
        description: >-
          k_MK in the Monaghan-Kajtar force scale K = k_MK g D (dimensionless) for 2D scenes: the
          seed's K = g D; the hydrostatic tank's t = 0 force balance is 0.62, which leaves no margin for
          the piston's dynamic load (a particle crosses the paddle at t = 4.55 s in the 2D bar-line run
          at dx = 0.04 m; README).
        type: number
        default: 1.0
        exclusiveMinimum: 0.0
        maximum: 100.0
      boundary_force_coefficient_3d:
        description: >-
          k_MK for 3D scenes (dimensionless); in 3D the particle sum over a wall grows with beta,
          so it is calibrated separately on the 3D hydrostatic tank at the configured beta (README).
        type: number
        default: 0.4
        exclusiveMinimum: 0.0
        maximum: 100.0
      boundary_force_depth:
        description: >-
          Depth D in K = k_MK g D: "uniform" = the scene's still-water depth for every boundary
          particle (the seed's k = gD); "local" = still-water depth of the fluid particle,
          SWL - z_a, floored by boundary_depth_floor_ratio (normal to every wall, but not a
          potential force: it can feed energy into motion along side walls) [assumed];
          "wall" = still-water depth of the boundary particle, SWL - z_k, floored the same way
          (a potential force, with a tangential push up vertical walls).
        type: string
        enum: [local, uniform, wall]
        default: local
      wall_images:
        description: >-
          Analytic walls only (boundary_model = analytic): "mirror" adds, for every wall plane (the
          piston at its velocity) and the bed, the pair terms of the fluid particles' mirror images
          (free slip, image pressure p + 2 rho0 g d n_z), so the wall supplies the kernel's missing pressure,
          density rate and viscous terms itself; the Monaghan-Kajtar force stays as the guard
          against penetration (measured with k_MK = 0.1 in 2D, where 0 lets a fast particle through
          the floor; in the 3D still tank k_MK = 0, since any MK force on top lifts the column).
          "none" = the Monaghan-Kajtar force alone (methods.md). An issue-3 option
          (docs/validation.md 3e'').
        type: string
        enum: [none, mirror]
        default: none
      wall_image_slip:
        description: >-
          With wall_images = mirror: "free" = the images' velocity is the mirror image of the
          fluid's (free slip, methods.md's wall); "no_slip" = the laminar viscous term takes the
          reversed velocity 2U - v instead (a wall at rest, or moving at U), so the wall exerts
          laminar friction; pressure, continuity and artificial viscosity keep the free-slip image
          and the images carry no SPS stress. An issue-3 option (docs/validation.md 3c'''').
        type: string
        enum: [free, no_slip]
        default: free
      boundary_depth_floor_ratio:
        description: >-
          With boundary_force_depth = local or wall, D is at least this fraction of the scene's
          still-water depth (dimensionless) [assumed].
        type: number
        default: 0.4
        minimum: 0.0
        maximum: 1.0
      boundary_model:
        description: >-
          How walls push: "particles" = Monaghan-Kajtar boundary particles at dx/beta (the seed;
          the reference); "analytic" = the same force pre-integrated along each wall plane and the
          bed height field, as a function of the distance to the surface (no boundary particles).
        type: string
        enum: [particles, analytic]
        default: particles
      wall_stiffening_ratio:
        description: >-
          Analytic walls only: below this distance from the wall (in particle spacings) the
          pre-integrated profile G(d) is continued as G(d_s) d_s / d, so that the force keeps
          growing towards the wall; 0 keeps the plain pre-integrated profile (dimensionless) [assumed].
        type: number
        default: 0.3333
        minimum: 0.0
        maximum: 1.0
      wall_min_distance_ratio:
        description: >-
          Analytic walls only: the stiffened profile is capped at its value at this distance
          (in particle spacings) (dimensionless) [assumed].
        type: number
        default: 0.05
        exclusiveMinimum: 0.0
        maximum: 1.0
      wall_guard_ratio:
        description: >-
          Analytic walls only: 0 = the Monaghan-Kajtar force acts over the whole kernel support
          (the reference); d_g > 0 (in particle spacings, below the rest distance 0.5) = it acts only
          closer to the wall than d_g, as G(d) - G(d_g), so that still water feels no wall force
          and a particle driven at the wall still meets the stiffened profile: a guard against
          penetration for walls whose pressure comes from wall_images mirror (3D; docs/validation.md
          section 3e'') (dimensionless) [assumed].
        type: number
        default: 0.0
        minimum: 0.0
        maximum: 0.99
      shepard_interval_steps:
        description: Shepard density filter every this many steps; 0 switches it off [seed] 20.
        type: integer
        default: 20
        minimum: 0
        maximum: 1000000
      integrator:
        description: Time integrator [methods] predictor_corrector; verlet uses one force evaluation per step.
        enum: [predictor_corrector, verlet]
        default: predictor_corrector
      cfl_factor:
        description: Courant factor C of the time-step criteria (dimensionless) [methods].
        type: number
        default: 0.3
        minimum: 0.01
        maximum: 1.0
      neighbour_rebuild_interval_steps:
        description: Rebuild the neighbour list every this many steps (or earlier if needed) [seed] 10.
        type: integer
        default: 10
        minimum: 1
        maximum: 10000
      neighbour_skin_ratio:
        description: Verlet-list skin as a fraction of the support radius 2h (dimensionless) [assumed].
        type: number
        default: 0.1
        minimum: 0.0
        maximum: 1.0
      pair_symmetry:
        description: >-
          true = half neighbour lists (each fluid pair listed once) and pair-symmetric kernels that
          add every pair to both particles (Newton's third law), in block colours so that results
          do not depend on the thread count; false = full lists, each particle gathers its own sums
          (the reference; same results to round-off, about twice the list memory and pair work).
        type: boolean
        default: true
      record_precision:
        description: >-
          Storage precision of the packed per-particle record the fluid-fluid pair pass gathers
          (positions, velocities, mass, density, P/rho^2, sound speed, SPS tau/rho^2).  float64 = the
          reference; float32 = GPUSPH-style single-precision storage with positions relative to their
          cell's corner (rounding <= cell side x 2^-24, 4e-9 m at 0.04 m spacing); the arithmetic
          and the state stay float64.
        type: string
        enum: [float64, float32]
        default: float64
      boundary_position_precision:
        description: >-
          Storage precision of the fixed Monaghan-Kajtar boundary particles' positions (bed, side
          and back walls; the piston's stay float64).  float64 = the reference; float32 rounds each
          coordinate by at most 2^-24 |x| (1.4e-6 m in test 3's 23.8 m flume), 12 of the 24 bytes a
          wall particle holds; every use reads the rounded values in float64 arithmetic.
        type: string
        enum: [float64, float32]
        default: float32
      shifting:
        description: >-
          Particle shifting (surfsph.sph.shifting; Lind et al. 2012, J. Comput. Phys. 231, 1499, with
          the coefficient of Skillen et al. 2013): each step every fluid particle moves by
          dr = -A h |v| dt grad C down the gradient of the particle concentration, keeping the
          arrangement regular; free-surface particles are not shifted and the wall-normal part is
          removed within 2h of walls and bed.  Off by default (methods.md has no shifting).
        type: object
        additionalProperties: false
        default: {}
        properties:
          mode:
            description: >-
              none = no shifting (methods.md); fickian = the shift above (positions only, as
              DualSPHysics); fickian_corrected = the same, with velocity and density moved to the
              shifted position to first order (dv = (dr . grad) v, drho = dr . grad rho).
            type: string
            enum: [none, fickian, fickian_corrected]
            default: none
          coefficient:
            description: A in dr = -A h |v| dt grad C [assumed 2, DualSPHysics' value].
            type: number
            exclusiveMinimum: 0.0
            maximum: 10.0
            default: 2.0
          free_surface_divergence_2d:
            description: >-
              2D: a particle whose divergence of position (2 in the bulk, about 1 at the surface;
              walls counted as fluid beyond them) is below this is a free-surface particle and is
              not shifted [assumed 1.5, DualSPHysics].
            type: number
            minimum: 0.0
            maximum: 2.0
            default: 1.5
          free_surface_divergence_3d:
            description: The same threshold in 3D (3 in the bulk) [assumed 2.75, DualSPHysics].
            type: number
            minimum: 0.0
            maximum: 3.0
            default: 2.75
          max_shift_ratio:
            description: >-
              Cap on a particle's shift per step, in particle spacings; at most a quarter of the
              neighbour skin (checked when the run starts) [assumed 0.05].
            type: number
            exclusiveMinimum: 0.0
            maximum: 0.25
            default: 0.05
      gradient_correction:
        description: >-
          Kernel gradient correction of the pressure gradient and the continuity equation
          (surfsph.sph.correction; Bonet & Lok 1999, symmetric pair form, weighted by the kernel
          support; docs/validation.md 3c'').  Off by default: it cuts the standing wave's numerical
          damping but costs two more neighbour passes and drives faster flows in the bottom corners.
        type: object
        additionalProperties: false
        default: {}
        properties:
          mode:
            description: >-
              none = the standard symmetric SPH gradient (methods.md section 3); kgc = corrected
              (not conservative: over the 40 s 2D bar line the particles pack and the water level
              falls 4-12 cm, docs/validation.md 8.6).
            type: string
            enum: [none, kgc]
            default: none
          support:
            description: >-
              [low, high] values of the measure (below) between which the correction is blended in
              (0 below low, full above high); on the lattice the top layer has 0.49 (smallest
              eigenvalue of M) and 0.79 (Shepard sum), the bulk 0.974 and 1.010 [assumed].
            type: array
            items: {type: number, minimum: 0.0, maximum: 1.5}
            minItems: 2
            maxItems: 2
            default: [0.5, 0.8]
          wall_treatment:
            description: >-
              complement = walls and bed count as a continuum of fluid in the correction matrix and
              the Shepard sum (their Monaghan-Kajtar force balances the truncated kernel, so the
              truncation is not corrected); none = fluid neighbours only (the truncation next to
              walls is corrected too: less damping, faster corner flows; docs/validation.md 3c'').
            type: string
            enum: [complement, none]
            default: complement
          measure:
            description: >-
              What the support thresholds apply to: shepard = the Shepard sum gamma_a; eigenvalue =
              the smallest eigenvalue of M_a (walls included as for gamma), which also falls where a
              free surface meets a wall.
            type: string
            enum: [eigenvalue, shepard]
            default: eigenvalue
          wall_clearance_ratio:
            description: >-
              0 = the correction acts up to the walls and the bed; r > 0 = the standard gradient
              (no correction) for particles within r x 2h of any wall plane or the bed, so that
              the correction acts on the free surface and the interior only [assumed 0].
            type: number
            minimum: 0.0
            maximum: 2.0
            default: 0.0
      limits:
        description: Failure detectors (methods.md section 12).
        type: object
        additionalProperties: false
        default: {}
        properties:
          density_ratio_min:
            description: Stop when a density falls below this fraction of rho0 (dimensionless) [methods].
            type: number
            default: 0.7
            minimum: 0.0
            maximum: 1.0
          density_ratio_max:
            description: Stop when a density exceeds this multiple of rho0 (dimensionless) [methods].
            type: number
            default: 1.3
            minimum: 1.0
            maximum: 10.0
          dt_floor_ratio:
            description: Stop when dt falls below this fraction of the initial dt (dimensionless) [methods].
            type: number
            default: 1.0e-3
            minimum: 0.0
            maximum: 1.0
          mach_warning:
            description: Warn when max|v| / c0 exceeds this (dimensionless) [methods].
            type: number
            default: 0.1
            minimum: 0.0
            maximum: 10.0
          mach_limit:
            description: Stop when max|v| / c0 exceeds this (dimensionless) [assumed].
            type: number
            default: 0.5
            minimum: 0.0
            maximum: 10.0
          wall_tolerance_ratio:
            description: >-
              A fluid particle beyond a wall plane or the bed by more than this many particle
              spacings has crossed it and stops the run (dimensionless) [assumed].
            type: number
            default: 0.5
            exclusiveMinimum: 0.0
            maximum: 10.0

  run:
    description: Run control of the simulation.
    type: object
    additionalProperties: false
    default: {}
    properties:
      duration_s:
        description: Simulated time [s] ([seed] snapshots up to 40 s, about 27 waves).
        type: number
        default: 40.0
        minimum: 0.01
        maximum: 100000.0
      settling_duration_s:
        description: >-
          Damped settling before the piston starts, s: the run begins at t = -settling_duration_s
          with velocities relaxed as exp(-t/settling_damping_time_s); probes start at t = 0 [assumed].
        type: number
        default: 0.5
        minimum: 0.0
        maximum: 60.0
      settling_damping_time_s:
        description: Velocity relaxation time during settling, s [assumed].
        type: number
        default: 0.05
        exclusiveMinimum: 0.0
        maximum: 10.0
      probe_samples_per_period:
        description: Probe samples per wave period (sampling interval T / n) [methods] 20.
        type: integer
        default: 20
        minimum: 1
        maximum: 10000
      segment_samples:
        description: Probe samples per raw segment file (bounds memory) [count].
        type: integer
        default: 20
        minimum: 1
        maximum: 1000000
      checkpoint_interval_wall_s:
        description: Write a checkpoint at least this often, in wall-clock seconds, and at the end [s].
        type: number
        default: 900.0
        minimum: 1.0
        maximum: 1000000.0
      diagnostics_interval_steps:
        description: Append a row to diagnostics.csv every this many time steps [count].
        type: integer
        default: 200
        minimum: 1
        maximum: 100000000
      progress_interval_wall_s:
        description: Log a progress line at most this often, in wall-clock seconds [s].
        type: number
        default: 30.0
        minimum: 0.1
        maximum: 100000.0

  probes:
    description: Fixed Eulerian probe nodes (methods.md section 10); positions in the tank frame [m].
    type: object
    additionalProperties: false
    default: {}
    properties:
      vertical_spacing_m:
        description: Spacing of the nodes along each vertical probe column [m] [assumed].
        type: number
        default: 0.02
        minimum: 0.001
        maximum: 1.0
      first_node_height_ratio:
        description: Lowest node this many particle spacings above the bed (dimensionless) [assumed].
        type: number
        default: 1.0
        minimum: 0.0
        maximum: 20.0
      top_above_swl_m:
        description: Columns extend up to this height above still-water level [m] [assumed].
        type: number
        default: 0.2
        minimum: 0.0
        maximum: 2.0
      grid:
        description: (a) Plan-view grid of columns for the depth-averaged mean flow over the surf zone.
        type: object
        additionalProperties: false
        default: {}
        properties:
          x_min_m: {description: "First cross-shore column position [m].", type: number, default: 7.0, minimum: 0.0, maximum: 200.0}
          x_max_m: {description: "Last cross-shore column position [m] [assumed] near the test-3 shoreline.", type: number, default: 18.5, minimum: 0.0, maximum: 200.0}
          y_min_m: {description: "First longshore column position [m].", type: number, default: 0.1, minimum: 0.0, maximum: 20.0}
          y_max_m: {description: "Last longshore column position [m].", type: number, default: 3.9, minimum: 0.0, maximum: 20.0}
          spacing_x_m: {description: "Cross-shore column spacing [m].", type: number, default: 0.2, minimum: 0.005, maximum: 20.0}
          spacing_y_m: {description: "Longshore column spacing [m].", type: number, default: 0.2, minimum: 0.005, maximum: 20.0}
      transect:
        description: (b) Longshore transect of columns across the rip channel [seed] at x = 11.4 m.
        type: object
        additionalProperties: false
        default: {}
        properties:
          x_m: {description: "Cross-shore position of the transect [m] [seed].", type: number, default: 11.4, minimum: 0.0, maximum: 200.0}
          y_min_m: {description: "First longshore column position [m].", type: number, default: 3.0, minimum: 0.0, maximum: 20.0}
          y_max_m: {description: "Last longshore column position [m] [assumed] 0.05 m from the side wall.", type: number, default: 3.95, minimum: 0.0, maximum: 20.0}
          spacing_y_m: {description: "Longshore column spacing [m].", type: number, default: 0.05, minimum: 0.005, maximum: 20.0}
      profiles:
        description: (c) Named stations for vertical profiles of the mean velocity [assumed] seed Fig. 10.
        type: array
        default:
          - {name: bar_seaward, x_m: 10.0, y_m: 1.5}
          - {name: bar_crest, x_m: 12.4, y_m: 1.5}
          - {name: channel_seaward, x_m: 10.0, y_m: 3.5}
          - {name: channel_mid, x_m: 11.4, y_m: 3.5}
          - {name: trough_bar, x_m: 13.7, y_m: 1.5}
          - {name: trough_channel, x_m: 13.7, y_m: 3.5}
          - {name: near_shore, x_m: 15.5, y_m: 2.0}
        items:
          type: object
          additionalProperties: false
          required: [name, x_m, y_m]
          properties:
            name: {description: "Station name (letters, digits, underscores).", type: string, pattern: "^[A-Za-z0-9_]+$"}
            x_m: {description: "Cross-shore position [m].", type: number, minimum: 0.0, maximum: 200.0}
            y_m: {description: "Longshore position [m].", type: number, minimum: 0.0, maximum: 20.0}
      gauges:
        description: (d) Water-level gauges along cross-shore lines.
        type: object
        additionalProperties: false
        default: {}
        properties:
          x_min_m: {description: "First gauge position [m].", type: number, default: 0.5, minimum: 0.0, maximum: 200.0}
          x_max_m: {description: "Last gauge position [m].", type: number, default: 17.0, minimum: 0.0, maximum: 200.0}
          spacing_x_m: {description: "Gauge spacing along each line [m].", type: number, default: 0.25, minimum: 0.005, maximum: 20.0}
          lines_y_m:
            description: Longshore positions of the gauge lines [m] (bar and channel centrelines).
            type: array
            minItems: 1
            default: [1.5, 3.5]
            items: {type: number, minimum: 0.0, maximum: 20.0}

  averaging:
    description: Wave averaging of the probe records (methods.md section 11).
    type: object
    additionalProperties: false
    default: {}
    properties:
      spinup_periods:
        description: Wave periods discarded as spin-up before any average [seed] at least 10.
        type: number
        default: 10
        minimum: 0
        maximum: 10000
      setup_reference:
        description: >-
          Reference of the set-up: "settled" = the water level each probe column measures at t = 0
          (after settling, before the piston moves; removes the boundary-gap lift of the surface);
          "still_water" = the nominal still-water level [assumed].
        type: string
        enum: [settled, still_water]
        default: settled
      wet_threshold:
        description: Kernel completeness alpha above which a probe node is wet (dimensionless) [methods].
        type: number
        default: 0.5
        minimum: 0.01
        maximum: 0.99
      one_third_depth_fraction:
        description: Drönen's measurement height as a fraction of the local depth above the bed (dimensionless) [seed].
        type: number
        default: 0.3333333333
        minimum: 0.0
        maximum: 1.0
      windows:
        description: Averaging windows, each a whole number of wave periods ending at end_s.
        type: array
        minItems: 1
        default:
          - {name: t20, end_s: 20.0, periods: 1}
          - {name: t40, end_s: 40.0, periods: 1}
          - {name: last10, end_s: 40.0, periods: 10}
        items:
          type: object
          additionalProperties: false
          required: [name, end_s, periods]
          properties:
            name: {description: "Window name (used in file and variable names).", type: string, pattern: "^[A-Za-z0-9_]+$"}
            end_s: {description: "End of the window [s].", type: number, minimum: 0.0, maximum: 100000.0}
            periods: {description: "Length of the window in wave periods [count].", type: integer, minimum: 1, maximum: 100000}
      primary_window:
        description: Name of the window used for findings, comparisons and study charts.
        type: string
        default: last10

  stability:
    description: >-
      The stability study of issue 6 (surfsph stability, rule stability; not part of rule all):
      cheap 2D scenes swept around the physics defaults, each run classified stable_accurate,
      stable_inaccurate or unstable (README "Stability envelope (measured)").
    type: object
    additionalProperties: false
    default: {}
    properties:
      workers:
        description: Runs in parallel, each a process with one Numba thread [count].
        type: integer
        default: 2
        minimum: 1
        maximum: 256
      run_wall_limit_s:
        description: >-
          Wall time after which a run that has not finished is stopped and reported as
          budget_exceeded [s].
        type: number
        default: 900
        minimum: 1
        maximum: 1000000
      baseline_scenes:
        description: Scenes run once with all defaults (the centre of every sweep).
        type: array
        default: [tank, dambreak, flume]
        uniqueItems: true
        maxItems: 3
        items: {enum: [tank, dambreak, flume]}
      scenes:
        description: Geometry and run length of the three cheap 2D scenes.
        type: object
        additionalProperties: false
        default: {}
        properties:
          tank:
            description: Hydrostatic tank (methods.md section 13).
            type: object
            additionalProperties: false
            default: {}
            properties:
              particle_spacing_m:
                description: >-
                  Particle spacing dx of the tank [m].
                type: number
                default: 0.02
                minimum: 0.002
                maximum: 0.2
              width_m:
                description: >-
                  Tank width [m].
                type: number
                default: 1.0
                minimum: 0.1
                maximum: 10.0
              depth_m:
                description: >-
                  Still-water depth of the tank [m].
                type: number
                default: 0.4
                minimum: 0.05
                maximum: 5.0
              settling_duration_s:
                description: >-
                  Damped settling before t = 0 [s] (as run.settling_duration_s).
                type: number
                default: 0.2
                minimum: 0.0
                maximum: 10.0
              duration_s:
                description: >-
                  Simulated time after settling [s]; the pressure profile is averaged over its last 20 %.
                type: number
                default: 1.0
                minimum: 0.01
                maximum: 1000.0
          dambreak:
            description: Martin & Moyce (1952) dam break, n^2 = 2 (methods.md section 13).
            type: object
            additionalProperties: false
            default: {}
            properties:
              column_width_m:
                description: >-
                  Column width a [m]; the column is a wide and 2a high (Martin & Moyce n^2 = 2).
                type: number
                default: 0.05715
                minimum: 0.005
                maximum: 5.0
              width_over_dx:
                description: >-
                  Particles across the column, a / dx (dimensionless).
                type: number
                default: 10
                minimum: 4
                maximum: 200
              tank_length_widths:
                description: >-
                  Tank length in column widths, L / a (dimensionless).
                type: number
                default: 5.0
                minimum: 2.0
                maximum: 50.0
              initial_velocity_m_s:
                description: >-
                  Initial x velocity of the whole column [m/s] (negative: thrown at the back wall).
                type: number
                default: 0.0
                minimum: -20.0
                maximum: 20.0
              duration_dimensionless:
                description: >-
                  Run length in T = t sqrt(2 g / a) (dimensionless); the front error uses T = 0.25 to 2.5.
                type: number
                default: 3.0
                minimum: 0.1
                maximum: 20.0
          flume:
            description: Piston flume over a flat bed ending in a plane beach (methods.md sections 9, 13).
            type: object
            additionalProperties: false
            default: {}
            properties:
              depth_m:
                description: >-
                  Still-water depth h over the flat bed [m].
                type: number
                default: 0.15
                minimum: 0.02
                maximum: 5.0
              wave_height_m:
                description: >-
                  Target wave height H (Biesel stroke) [m].
                type: number
                default: 0.04
                minimum: 0.001
                maximum: 2.0
              period_s:
                description: >-
                  Wave period T [s].
                type: number
                default: 1.0
                minimum: 0.1
                maximum: 30.0
              height_over_dx:
                description: >-
                  Particles per wave height H / dx of the flume runs (dimensionless); dx = H / this.
                type: number
                default: 2.0
                minimum: 0.5
                maximum: 100.0
              flat_length_m:
                description: >-
                  Length of the flat bed from the paddle to the beach toe [m].
                type: number
                default: 2.5
                minimum: 0.2
                maximum: 100.0
              beach_slope:
                description: >-
                  Beach slope (rise / run, dimensionless) from the toe to beach_top above still water.
                type: number
                default: 0.2
                minimum: 0.01
                maximum: 1.0
              ramp_periods:
                description: >-
                  Ramp of the paddle motion in wave periods (dimensionless).
                type: number
                default: 1.0
                minimum: 0.0
                maximum: 20.0
              settling_duration_s:
                description: >-
                  Damped settling before the paddle starts [s].
                type: number
                default: 0.2
                minimum: 0.0
                maximum: 10.0
              duration_s:
                description: >-
                  Simulated time after settling [s].
                type: number
                default: 4.5
                minimum: 0.1
                maximum: 10000.0
              window_start_s:
                description: >-
                  Start of the wave-measuring window [s] (the window ends at duration_s).
                type: number
                default: 2.5
                minimum: 0.0
                maximum: 10000.0
              gauges_x_min_m:
                description: >-
                  First water-level gauge [m from the paddle's mean position].
                type: number
                default: 0.45
                minimum: 0.0
                maximum: 100.0
              gauges_x_max_m:
                description: >-
                  Last water-level gauge [m].
                type: number
                default: 1.45
                minimum: 0.0
                maximum: 100.0
              gauge_spacing_m:
                description: >-
                  Gauge spacing [m].
                type: number
                default: 0.1
                minimum: 0.005
                maximum: 10.0
      sweeps:
        description: >-
          One-at-a-time sweeps: for each parameter, the values to run on the listed scenes with
          every other setting at its default.
        type: object
        additionalProperties: false
        default: {}
        properties:
          cfl_factor:
            description: >-
              Time-step factor C (physics.cfl_factor) [methods] default 0.3.
            type: object
            additionalProperties: false
            default: {}
            properties:
              values:
                description: Values to run, one run each (dimensionless).
                type: array
                default: [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.8, 1.0]
                minItems: 0
                maxItems: 50
                items: {type: number, minimum: 0.01, maximum: 1.0}
              scenes:
                description: Scenes the values run on (tank, dambreak, flume; empty = none).
                type: array
                default: [dambreak, tank]
                uniqueItems: true
                maxItems: 3
                items: {enum: [tank, dambreak, flume]}
          boundary_spacing_ratio:
            description: >-
              Boundary spacing ratio beta = dx / d_b (physics.boundary_spacing_ratio) [seed] default 3.
            type: object
            additionalProperties: false
            default: {}
            properties:
              values:
                description: Values to run, one run each (dimensionless).
                type: array
                default: [1.0, 1.5, 2.0, 3.0]
                minItems: 0
                maxItems: 50
                items: {type: number, minimum: 1.0, maximum: 10.0}
              scenes:
                description: Scenes the values run on (tank, dambreak, flume; empty = none).
                type: array
                default: [dambreak, tank, flume]
                uniqueItems: true
                maxItems: 3
                items: {enum: [tank, dambreak, flume]}
          height_over_dx:
            description: >-
              Particles per wave height H / dx of the flume (flume only; cost grows as (H/dx)^3).
            type: object
            additionalProperties: false
            default: {}
            properties:
              values:
                description: Values to run, one run each (dimensionless).
                type: array
                default: [2.0, 3.0, 4.0]
                minItems: 0
                maxItems: 50
                items: {type: number, minimum: 0.5, maximum: 100.0}
              scenes:
                description: Scenes the values run on (tank, dambreak, flume; empty = none).
                type: array
                default: [flume]
                uniqueItems: true
                maxItems: 3
                items: {enum: [tank, dambreak, flume]}
          shepard_interval_steps:
            description: >-
              Shepard filter interval in steps, 0 = off (physics.shepard_interval_steps) [seed] default 20.
            type: object
            additionalProperties: false
            default: {}
            properties:
              values:
                description: Values to run, one run each (steps).
                type: array
                default: [0, 1, 20, 100]
                minItems: 0
                maxItems: 50
                items: {type: integer, minimum: 0, maximum: 1000000}
              scenes:
                description: Scenes the values run on (tank, dambreak, flume; empty = none).
                type: array
                default: [tank, flume]
                uniqueItems: true
                maxItems: 3
                items: {enum: [tank, dambreak, flume]}
          artificial_viscosity_alpha:
            description: >-
              Monaghan artificial viscosity alpha (physics.artificial_viscosity_alpha) [methods] default 0.
            type: object
            additionalProperties: false
            default: {}
            properties:
              values:
                description: Values to run, one run each (dimensionless).
                type: array
                default: [0.0, 0.01, 0.1, 0.5]
                minItems: 0
                maxItems: 50
                items: {type: number, minimum: 0.0, maximum: 1.0}
              scenes:
                description: Scenes the values run on (tank, dambreak, flume; empty = none).
                type: array
                default: [tank, dambreak, flume]
                uniqueItems: true
                maxItems: 3
                items: {enum: [tank, dambreak, flume]}
          sound_speed_factor:
            description: >-
              Sound-speed factor of c0 (physics.sound_speed_factor) [methods] default 10.
            type: object
            additionalProperties: false
            default: {}
            properties:
              values:
                description: Values to run, one run each (dimensionless).
                type: array
                default: [3.0, 5.0, 10.0, 20.0]
                minItems: 0
                maxItems: 50
                items: {type: number, minimum: 1.0, maximum: 100.0}
              scenes:
                description: Scenes the values run on (tank, dambreak, flume; empty = none).
                type: array
                default: [dambreak, tank]
                uniqueItems: true
                maxItems: 3
                items: {enum: [tank, dambreak, flume]}
          integrator:
            description: >-
              Time integrator (physics.integrator) [methods] default predictor_corrector.
            type: object
            additionalProperties: false
            default: {}
            properties:
              values:
                description: Values to run, one run each (names).
                type: array
                default: [predictor_corrector, verlet]
                minItems: 0
                maxItems: 50
                items: {enum: [predictor_corrector, verlet]}
              scenes:
                description: Scenes the values run on (tank, dambreak, flume; empty = none).
                type: array
                default: [tank, dambreak, flume]
                uniqueItems: true
                maxItems: 3
                items: {enum: [tank, dambreak, flume]}
      pairs:
        description: >-
          Parameter pairs run as the full product of their sweeps' values on one scene, one heat
          map each (x and y name sweeps keys).
        type: array
        default:
          - {x: cfl_factor, y: sound_speed_factor, scene: dambreak}
          - {x: cfl_factor, y: boundary_spacing_ratio, scene: dambreak}
          - {x: shepard_interval_steps, y: integrator, scene: tank}
        maxItems: 20
        items:
          type: object
          additionalProperties: false
          required: [x, y, scene]
          properties:
            x: {description: "Sweep on the heat map's x axis.", enum: [cfl_factor, boundary_spacing_ratio, height_over_dx, shepard_interval_steps, artificial_viscosity_alpha, sound_speed_factor, integrator]}
            y: {description: "Sweep on the heat map's y axis.", enum: [cfl_factor, boundary_spacing_ratio, height_over_dx, shepard_interval_steps, artificial_viscosity_alpha, sound_speed_factor, integrator]}
            scene: {description: "Scene the pair runs on.", enum: [tank, dambreak, flume]}
      tolerances:
        description: Accuracy tolerances of the classification, each with its source.
        type: object
        additionalProperties: false
        default: {}
        properties:
          hydrostatic_pressure_rel:
            description: >-
              Tank: largest relative error of the depth-binned interior pressure vs rho0 g (SWL - z) (dimensionless) [methods] section 4: 2 %.
            type: number
            default: 0.02
            minimum: 0.0
            maximum: 10.0
          penetration_dx:
            description: >-
              Largest distance of a fluid particle beyond a wall or below the bed, in dx (dimensionless) [methods] sections 4, 13: no penetration.
            type: number
            default: 0.0
            minimum: 0.0
            maximum: 10.0
          surface_drop_dx:
            description: >-
              Tank: mean drop of the free surface, in dx (dimensionless) [methods] section 13: below 0.5 dx.
            type: number
            default: 0.5
            minimum: 0.0
            maximum: 100.0
          volume_drift_rel:
            description: >-
              Relative drift of the fluid volume sum(m / rho) from t = 0 to the end (dimensionless); issue 6: 0.5 %.
            type: number
            default: 0.005
            minimum: 0.0
            maximum: 10.0
          density_variation_rel:
            description: >-
              99th percentile over particles of abs(rho / rho0 - 1), largest in time (dimensionless) [methods] section 12: 1 %.
            type: number
            default: 0.01
            minimum: 0.0
            maximum: 10.0
          front_position:
            description: >-
              Dam break: largest abs(Z - Z_Martin-Moyce(T + 0.175)) for T = 0.25 to 2.5 (dimensionless) [methods] section 13: 0.15.
            type: number
            default: 0.15
            minimum: 0.0
            maximum: 100.0
          wave_height_rel:
            description: >-
              Flume: relative error of the mean wave height at the gauges vs the target H (dimensionless) [methods] section 13: 5 %.
            type: number
            default: 0.05
            minimum: 0.0
            maximum: 10.0
          celerity_rel:
            description: >-
              Flume: relative error of the celerity from the first-harmonic phase gradient vs omega / k (dimensionless) [methods] section 13: 2 %.
            type: number
            default: 0.02
            minimum: 0.0
            maximum: 10.0
