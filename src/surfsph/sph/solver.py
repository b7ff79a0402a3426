"""The WCSPH simulation object: state, neighbour rebuilds, time stepping, diagnostics, checks.

Scene-agnostic: a scene supplies fluid particles, fixed boundary particles, optional moving
(prescribed-motion) boundary particles with a displacement function of time, the domain box, the
walls used by the crossing check, and samplers.  See methods.md §1-9, §12.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import functools
import logging
import math
import time as _time
from dataclasses import dataclass, field
from typing import Callable

import numba
import numpy as np

from ..errors import ConfigError, SimulationUnstable
from ..provenance import cpu_shares, cpu_times
from . import correction, forces, integrate, kernels, mirror, neighbours, shifting
from .cells import CellGrid, sort_points

log = logging.getLogger("surfsph.solver")

_M_MMAP_THRESHOLD = -3  # glibc mallopt parameter


@functools.lru_cache(maxsize=1)
def _return_large_frees_to_the_os() -> bool:
    """Fix glibc's mmap threshold at 128 KiB (mallopt), once per process.

    glibc raises the threshold to the size of every freed mmap'd block, after which temporaries of
    that size (per-particle work arrays, the list-build buffer) come from the heap and stay
    resident when freed: measured +70 bytes per fluid particle of RSS at 200k particles.  With a
    fixed threshold every large block is mmap'd and unmapped on free.  No-op off glibc."""
    try:
        libc = ctypes.CDLL(ctypes.util.find_library("c") or "libc.so.6")
        return bool(libc.mallopt(_M_MMAP_THRESHOLD, 128 * 1024))
    except (OSError, AttributeError):
        return False

#: smallest particle block of the pair loops (neighbours.symmetric_blocks); blocks depend on the
#: neighbour list only, so results do not depend on the thread count
PAIR_BLOCK_SIZE = 512
# physics.boundary_force_depth: D in K = k_MK g D (forces.interactions)
BOUNDARY_FORCE_DEPTHS = ("local", "uniform", "wall")


@dataclass
class SolverSettings:
    """Numerical settings (methods.md defaults come from config physics:)."""

    dim: int
    particle_spacing_m: float
    smoothing_length_m: float
    reference_density_kg_m3: float
    tait_exponent: float
    reference_sound_speed_m_s: float
    gravity_m_s2: float
    laminar_viscosity_m2_s: float
    sps_enabled: bool
    smagorinsky_constant: float
    isotropic_constant: float
    artificial_viscosity_alpha: float
    delta_sph_coefficient: float
    boundary_spacing_ratio: float
    boundary_force_coefficient: float
    boundary_depth_m: float
    still_water_level_m: float
    shepard_interval_steps: int
    integrator: str
    cfl_factor: float
    neighbour_rebuild_interval_steps: int
    neighbour_skin_m: float
    density_ratio_min: float = 0.7
    density_ratio_max: float = 1.3
    dt_floor_ratio: float = 1e-3
    mach_warning: float = 0.1
    mach_limit: float = 0.5
    wall_tolerance_m: float = 0.0
    verlet_correction_interval_steps: int = 40
    boundary_force_depth: str = "local"
    boundary_depth_floor_m: float = 0.0
    boundary_model: str = "particles"
    wall_stiffening_ratio: float = 0.3333
    wall_min_distance_ratio: float = 0.05
    wall_guard_ratio: float = 0.0
    sps_coupling: str = "prepass"
    sps_refresh_interval_steps: int = 1
    pair_symmetry: bool = True
    record_precision: str = "float64"
    boundary_position_precision: str = "float32"
    gradient_correction: str = "none"
    gradient_correction_support: tuple = (0.5, 0.8)
    gradient_correction_walls: str = "complement"
    gradient_correction_measure: str = "eigenvalue"
    gradient_correction_wall_clearance_m: float = 0.0
    wall_images: str = "none"
    wall_image_slip: str = "free"
    shifting_mode: str = "none"
    shifting_coefficient: float = 2.0
    shifting_free_surface_divergence: float = 1.5
    shifting_max_shift_m: float = 0.0

    @classmethod
    def from_config(cls, physics: dict, dim: int, particle_spacing_m: float, depth_m: float,
                    fall_height_m: float, still_water_level_m: float,
                    max_velocity_m_s: float = 0.0) -> "SolverSettings":
        """Settings from the config's ``physics`` section for a scene of still-water depth ``depth_m``.

        c0 = factor · max(√(2 g H_fall), U_max) (methods.md §2); K = k_MK g D (seed eq. 3).
        """
        g = physics["gravity_m_s2"]
        h = physics["smoothing_length_ratio"] * particle_spacing_m
        if physics.get("sound_speed_rule", "fall_height") == "velocity":
            # c0 = factor · U_max with the configured expected maximum speed (issue 7 option)
            c0 = physics["sound_speed_factor"] * max(physics.get("sound_speed_velocity_m_s", 1.7), max_velocity_m_s)
        else:
            c0 = kernels.reference_sound_speed(g, fall_height_m, max_velocity_m_s, physics["sound_speed_factor"])
        lim = physics["limits"]
        kgc = physics.get("gradient_correction") or {}
        shift = physics.get("shifting") or {}
        return cls(
            dim=dim, particle_spacing_m=particle_spacing_m, smoothing_length_m=h,
            reference_density_kg_m3=physics["reference_density_kg_m3"],
            tait_exponent=physics["tait_exponent"], reference_sound_speed_m_s=c0, gravity_m_s2=g,
            laminar_viscosity_m2_s=physics["laminar_viscosity_m2_s"],
            sps_enabled=bool(physics["sps"]["enabled"]),
            smagorinsky_constant=physics["sps"]["smagorinsky_constant"],
            isotropic_constant=physics["sps"]["isotropic_constant"],
            artificial_viscosity_alpha=physics["artificial_viscosity_alpha"],
            delta_sph_coefficient=physics["delta_sph_coefficient"],
            boundary_spacing_ratio=physics["boundary_spacing_ratio"],
            boundary_force_coefficient=physics[f"boundary_force_coefficient_{dim}d"],
            boundary_depth_m=depth_m, still_water_level_m=still_water_level_m,
            boundary_force_depth=physics.get("boundary_force_depth", "local"),
            boundary_depth_floor_m=physics.get("boundary_depth_floor_ratio", 0.2) * depth_m,
            boundary_model=physics.get("boundary_model", "particles"),
            wall_stiffening_ratio=physics.get("wall_stiffening_ratio", 0.3333),
            wall_min_distance_ratio=physics.get("wall_min_distance_ratio", 0.05),
            wall_guard_ratio=float(physics.get("wall_guard_ratio", 0.0)),
            sps_coupling=physics.get("sps", {}).get("coupling", "prepass"),
            sps_refresh_interval_steps=int(physics.get("sps", {}).get("refresh_interval_steps", 1)),
            pair_symmetry=bool(physics.get("pair_symmetry", True)),
            record_precision=str(physics.get("record_precision", "float64")),
            boundary_position_precision=str(physics.get("boundary_position_precision", "float32")),
            gradient_correction=str(kgc.get("mode", "none")),
            gradient_correction_support=tuple(float(v) for v in kgc.get("support", (0.5, 0.8))),
            gradient_correction_walls=str(kgc.get("wall_treatment", "complement")),
            gradient_correction_measure=str(kgc.get("measure", "eigenvalue")),
            gradient_correction_wall_clearance_m=float(kgc.get("wall_clearance_ratio", 0.0)) * 2.0 * h,
            wall_images=str(physics.get("wall_images", "none")),
            wall_image_slip=str(physics.get("wall_image_slip", "free")),
            shifting_mode=str(shift.get("mode", "none")),
            shifting_coefficient=float(shift.get("coefficient", 2.0)),
            shifting_free_surface_divergence=float(shift.get(f"free_surface_divergence_{dim}d",
                                                             1.5 if dim == 2 else 2.75)),
            shifting_max_shift_m=float(shift.get("max_shift_ratio", 0.05)) * particle_spacing_m,
            shepard_interval_steps=int(physics["shepard_interval_steps"]),
            integrator=physics["integrator"], cfl_factor=physics["cfl_factor"],
            neighbour_rebuild_interval_steps=int(physics["neighbour_rebuild_interval_steps"]),
            neighbour_skin_m=physics["neighbour_skin_ratio"] * 2.0 * h,
            density_ratio_min=lim["density_ratio_min"], density_ratio_max=lim["density_ratio_max"],
            dt_floor_ratio=lim["dt_floor_ratio"], mach_warning=lim["mach_warning"],
            mach_limit=lim["mach_limit"],
            wall_tolerance_m=lim.get("wall_tolerance_ratio", 0.5) * particle_spacing_m,
        )

    @property
    def boundary_position_dtype(self) -> type:
        """Storage type of the fixed boundary particles' positions (``boundary_position_precision``):
        np.float32 rounds each coordinate by at most 2^-24 |x| (1 µm at |x| < 16 m); the arithmetic
        that reads them stays float64."""
        return np.float32 if self.boundary_position_precision == "float32" else np.float64

    @property
    def support_radius_m(self) -> float:
        return 2.0 * self.smoothing_length_m

    @property
    def tait_stiffness_pa(self) -> float:
        return kernels.tait_stiffness(self.reference_density_kg_m3, self.reference_sound_speed_m_s,
                                      self.tait_exponent)

    @property
    def boundary_scale(self) -> float:
        """k_MK g / β: the Monaghan-Kajtar K/β per metre of depth (K = k_MK g D; seed eq. 3)."""
        return self.boundary_force_coefficient * self.gravity_m_s2 / self.boundary_spacing_ratio

    @property
    def boundary_uniform_depth_m(self) -> float:
        """D for ``boundary_force_depth = "uniform"`` (the scene's still-water depth, the seed's
        k = gD); 0 for ``"local"``, where each fluid particle uses its own still-water depth
        max(SWL − z_a, boundary_depth_floor_m): every wall then pushes normal to itself and balances
        the truncated kernel's hydrostatic deficit at every depth (docs/validation.md), but the
        force is not a potential force; 0 also for ``"wall"``, where each boundary particle (or
        point of an analytic wall) uses its own depth (a potential force, with a tangential part)."""
        return self.boundary_depth_m if self.boundary_force_depth == "uniform" else 0.0


@dataclass
class Walls:
    """Surfaces the crossing check knows: planes (point, unit normal into the fluid) and an optional
    bed height field z_b(x, y) sampled on a regular grid (3D: (nx, ny); 2D: (nx, 1))."""

    planes: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))
    bed_heights: np.ndarray = field(default_factory=lambda: np.zeros((1, 1)))
    bed_origin_x: float = 0.0
    bed_origin_y: float = 0.0
    bed_spacing: float = 1.0
    moving_plane_rows: tuple = ()   # rows of ``planes`` that move with the moving boundary (piston)


def hydrostatic_density(elevation_m, still_water_level_m, settings: SolverSettings):
    """ρ = ρ0 (1 + ρ0 g (SWL − z)/B)^(1/γ) (methods.md §2), so the initial column does not settle."""
    rho0 = settings.reference_density_kg_m3
    b = settings.tait_stiffness_pa
    return rho0 * (1.0 + rho0 * settings.gravity_m_s2 * (still_water_level_m - np.asarray(elevation_m)) / b) \
        ** (1.0 / settings.tait_exponent)


#: Phases of a run whose wall time :class:`Simulation` accumulates in ``wall_by_phase_s`` (seconds of
#: this process, not checkpointed), with the number of calls in ``calls_by_phase``.  The first ten are
#: timed by the simulation itself, the last two by the run loop (runner.py); a run's remaining wall
#: time (Python between the calls, the moving boundary, the skin guard) is its "other".
RUN_PHASES = ("neighbour_build", "sps_prepass", "forces", "gradient_correction", "shifting", "time_step",
              "integration", "checks", "shepard", "probes", "checkpoints", "diagnostics")


def _own_array(values, shape, copy: bool) -> np.ndarray:
    """``values`` as a C-contiguous float64 array of ``shape`` that the caller's array does not
    share, or with ``copy`` false possibly the caller's array itself (no second copy in a build)."""
    arr = np.ascontiguousarray(values, dtype=np.float64).reshape(shape)
    return arr.copy() if copy and np.may_share_memory(arr, values) else arr


class Simulation:
    """Advances a WCSPH state.  Arrays are kept sorted by cell (reordered at each rebuild).

    ``copy_inputs`` false: the fluid arrays and the fixed boundary positions, when they are
    C-contiguous, of the right shapes and float64 (the boundary positions: of
    ``settings.boundary_position_dtype``), become the simulation's own and are reordered in place
    (the caller must not use them afterwards; scene.build_scene and the benchmark's cases hand
    them over): a build then holds no second copy of them, which set its peak memory (150 B a
    fluid particle of 738 B in the 50k 3D dam break with particle walls)."""

    def __init__(self, settings: SolverSettings, fluid_positions, fluid_velocities, fluid_densities,
                 fluid_masses, fixed_boundary_positions, domain_lower, domain_upper, *,
                 moving_boundary_positions=None,
                 moving_boundary_displacement: Callable[[float], np.ndarray] | None = None,
                 walls: Walls | None = None, sample_interval_s: float | None = None,
                 settling_duration_s: float = 0.0, settling_damping_time_s: float = 0.05,
                 copy_inputs: bool = True):
        self.settings = s = settings
        self.reset_phase_timers()
        _return_large_frees_to_the_os()
        d = s.dim
        # own arrays (copies unless handed over): they are reordered in place at every rebuild
        self.pos = _own_array(fluid_positions, (-1, d), copy_inputs)
        n = self.pos.shape[0]
        self.vel = _own_array(fluid_velocities, (n, d), copy_inputs)
        self.rho = _own_array(fluid_densities, (n,), copy_inputs)
        self.mass = _own_array(fluid_masses, (n,), copy_inputs)
        self.ids = np.arange(n, dtype=np.int64)  # persistent particle numbers (arrays are re-sorted)
        self.grid = CellGrid.covering(domain_lower, domain_upper, s.support_radius_m + s.neighbour_skin_m)
        self.box_lower = np.asarray(domain_lower, dtype=np.float64)
        self.box_upper = np.asarray(domain_upper, dtype=np.float64)
        self.walls = walls or Walls(planes=np.zeros((0, 2 * d)))
        self.analytic_walls = s.boundary_model == "analytic"
        if self.analytic_walls:
            # the walls act through their pre-integrated profile (forces.wall_force_profile); boundary
            # particles, if a scene passed any, are not needed
            fixed_boundary_positions = np.zeros((0, d))
            moving_boundary_positions = None
            self.wall_table, self.wall_step = forces.wall_force_profile(
                d, s.smoothing_length_m, s.particle_spacing_m / s.boundary_spacing_ratio,
                s.wall_stiffening_ratio * s.particle_spacing_m, s.wall_min_distance_ratio * s.particle_spacing_m,
                guard_distance_m=s.wall_guard_ratio * s.particle_spacing_m)
            self.wall_potential_table = forces.wall_potential_profile(self.wall_table, self.wall_step)
        else:
            self.wall_table, self.wall_step = np.zeros(1), 1.0
            self.wall_potential_table = np.zeros(1)
        if s.boundary_force_depth not in BOUNDARY_FORCE_DEPTHS:
            raise ValueError(f"physics.boundary_force_depth is {s.boundary_force_depth!r}; allowed: "
                             + ", ".join(BOUNDARY_FORCE_DEPTHS))
        if s.wall_images not in mirror.WALL_IMAGE_MODES:
            raise ValueError(f"physics.wall_images is {s.wall_images!r}; allowed: " + ", ".join(mirror.WALL_IMAGE_MODES))
        if s.wall_images == "mirror" and not self.analytic_walls:
            raise ValueError("physics.wall_images: mirror needs physics.boundary_model: analytic "
                             f"(got {s.boundary_model!r}): the images are taken across analytic walls")
        if s.wall_image_slip not in mirror.WALL_IMAGE_SLIPS:
            raise ValueError(f"physics.wall_image_slip is {s.wall_image_slip!r}; allowed: "
                             + ", ".join(mirror.WALL_IMAGE_SLIPS))
        if s.wall_image_slip == "no_slip" and s.wall_images != "mirror":
            raise ValueError("physics.wall_image_slip: no_slip needs physics.wall_images: mirror "
                             f"(got {s.wall_images!r}): the no-slip velocity is the images'")
        self._mirror_work = None  # the mirror images' per-particle wall frames (_image_inputs)
        self._motion_cache = None  # begin_step's (max displacement, max speed), reused by advance
        if not 1 <= s.sps_refresh_interval_steps <= 100:
            raise ValueError(f"physics.sps.refresh_interval_steps is {s.sps_refresh_interval_steps!r}; allowed: "
                             "1 (every step) to 100")
        if s.sps_refresh_interval_steps > 1 and not (s.sps_enabled and s.sps_coupling == "lagged"):
            raise ValueError("physics.sps.refresh_interval_steps > 1 needs physics.sps.enabled: true and "
                             f"physics.sps.coupling: lagged (got coupling {s.sps_coupling!r}): it holds the "
                             "lagged stress between refreshes")
        if not 0.0 <= s.wall_guard_ratio <= 0.99:
            raise ValueError(f"physics.wall_guard_ratio is {s.wall_guard_ratio!r}; allowed: 0 (off) to 0.99 "
                             "(a distance in particle spacings)")
        if s.wall_guard_ratio > 0.0 and not self.analytic_walls:
            raise ValueError("physics.wall_guard_ratio > 0 needs physics.boundary_model: analytic "
                             f"(got {s.boundary_model!r}): it shapes the pre-integrated wall profile")
        # fixed boundary: sorted once, static cell structure.  Stored in float32 by default
        # (physics.boundary_position_precision): each wall particle moves by at most 2^-24 |x| when
        # rounded, and every use (cell sort, lists, forces) reads the same rounded values in float64
        # arithmetic, so the walls are simply these float32-representable points
        if s.boundary_position_precision not in ("float64", "float32"):
            raise ValueError(f"physics.boundary_position_precision is {s.boundary_position_precision!r}; "
                             "allowed: float64, float32")
        fb = np.ascontiguousarray(fixed_boundary_positions, dtype=s.boundary_position_dtype).reshape(-1, d)
        n_boundary = fb.shape[0] + (0 if moving_boundary_positions is None else
                                    np.asarray(moving_boundary_positions).reshape(-1, d).shape[0])
        if n_boundary > neighbours.MAX_RUN_ENCODED_POINTS:
            raise ConfigError(f"{n_boundary} boundary particles: the run-encoded boundary lists hold at most "
                              f"{neighbours.MAX_RUN_ENCODED_POINTS}; use physics.boundary_model: analytic "
                              "(no boundary particles) or a coarser particle spacing")
        order, self.fixed_cell_start = sort_points(fb, self.grid)
        if copy_inputs and np.may_share_memory(fb, fixed_boundary_positions):
            self.fixed_pos = np.ascontiguousarray(fb[order])
        else:  # handed over or converted (ours): sorted in place (the gather's temporary is freed
            # before the work arrays exist)
            fb[...] = fb[order]
            self.fixed_pos = fb
        del order
        mb = (np.zeros((0, d)) if moving_boundary_positions is None
              else np.ascontiguousarray(moving_boundary_positions, dtype=np.float64).reshape(-1, d))
        self.moving_base = mb.copy()
        self.moving_displacement_fn = moving_boundary_displacement or (lambda t: np.zeros(d))
        self.moving_pos = mb.copy()
        self.sample_interval_s = sample_interval_s
        self.samplers: list = []
        # time-stepping state; t < 0 is the damped settling phase (see advance)
        self.settling_damping_time_s = settling_damping_time_s
        self.time_s = -float(settling_duration_s)
        self.step = 0
        self.next_sample_index = 0
        self.dt_initial = None
        self.steps_since_rebuild = 0
        self.n_rebuilds = 0
        self.vel_prev = self.vel.copy() if s.integrator == "verlet" else None
        self.rho_prev = self.rho.copy() if s.integrator == "verlet" else None
        # work arrays
        self.acc = np.zeros((n, d))
        self.drho = np.zeros(n)
        # the largest |μ_ab| of each thread's pairs (forces.interactions): the time step needs only the maximum
        self.max_mu = np.zeros(max(int(numba.config.NUMBA_NUM_THREADS), 1))
        if s.record_precision not in ("float64", "float32"):
            raise ValueError(f"physics.record_precision is {s.record_precision!r}; allowed: float64, float32")
        width, self._cell_column, record_dtype = forces.record_layout(s.sps_enabled,
                                                                      s.record_precision == "float32")
        self.record = np.zeros((n, width), dtype=record_dtype)
        lagged = s.sps_enabled and s.sps_coupling == "lagged"
        # τ/ρ² of the pre-pass goes straight into the (float64) record's τ columns, where the force
        # pass reads it: no copy of it per particle.  The lagged coupling keeps its own (n, 6) array
        # (the pass reads last evaluation's τ from the record while it sums the next one), and so does
        # a float32 record (the pre-pass sums its strain rates in float64)
        self._tau_in_record = s.sps_enabled and not lagged and record_dtype == np.float64
        n_tau = n if s.sps_enabled and not self._tau_in_record else 0
        self.tau = np.zeros((n_tau, 6))
        # ν_t: per particle when lagged (held between refreshes, part of a checkpoint), else only the
        # slices' maxima the time step reads (forces._finish_sps_rows)
        n_nu = (n if lagged else forces.EDDY_VISCOSITY_SLICES) if s.sps_enabled else 0
        self.nu_t = np.zeros(n_nu)
        if s.gradient_correction not in correction.CORRECTION_MODES:
            raise ValueError(f"physics.gradient_correction.mode is {s.gradient_correction!r}; allowed: "
                             + ", ".join(correction.CORRECTION_MODES))
        lo, hi = s.gradient_correction_support
        if not 0.0 <= lo < hi <= 1.5:
            raise ValueError(f"physics.gradient_correction.support is {list(s.gradient_correction_support)}; "
                             "allowed: [low, high] with 0 <= low < high <= 1.5 (values of the blend-in measure)")
        if s.gradient_correction_walls not in ("complement", "none"):
            raise ValueError(f"physics.gradient_correction.wall_treatment is {s.gradient_correction_walls!r}; "
                             "allowed: complement, none")
        if s.gradient_correction_measure not in ("eigenvalue", "shepard"):
            raise ValueError(f"physics.gradient_correction.measure is {s.gradient_correction_measure!r}; "
                             "allowed: eigenvalue, shepard")
        # L̃ − I per particle (correction.finish_matrices); empty when the correction is off
        n_kgc = n if s.gradient_correction == "kgc" else 0
        self._correction = np.zeros((n_kgc, 6))
        self._moment = np.zeros((n_kgc, 6))   # fluid sums M_a, γ_a of the correction (correction.py)
        self._support = np.zeros(n_kgc)
        if s.gradient_correction == "kgc":
            self._complement_table, self._complement_step = correction.wall_complement_profile(d, s.smoothing_length_m)
        if s.shifting_mode not in shifting.SHIFTING_MODES:
            raise ValueError(f"physics.shifting.mode is {s.shifting_mode!r}; allowed: "
                             + ", ".join(shifting.SHIFTING_MODES))
        if s.shifting_mode != "none" and not 0.0 < s.shifting_max_shift_m <= 0.25 * s.neighbour_skin_m:
            raise ValueError(f"physics.shifting.max_shift_ratio gives {s.shifting_max_shift_m:.3g} m; allowed: "
                             f"above 0 and at most a quarter of the neighbour skin ({0.25 * s.neighbour_skin_m:.3g} m), "
                             "so that the skin guard covers a step's shift")
        n_shift = n if s.shifting_mode != "none" else 0
        self._shift = np.zeros((n_shift, d))
        self._shift_divergence = np.zeros(n_shift)
        n_dv = n if s.shifting_mode == "fickian_corrected" else 0
        self._shift_dv = np.zeros((n_dv, d))
        self._shift_drho = np.zeros(n_dv)
        self._shift_max_m = 0.0
        if s.shifting_mode != "none" and not hasattr(self, "_complement_table"):
            self._complement_table, self._complement_step = correction.wall_complement_profile(d, s.smoothing_length_m)
        self._no_planes = np.zeros((0, 2 * d))
        self._no_bed = np.zeros((1, 1))
        self._no_table = np.zeros(1)
        self._pos_half = np.empty((n, d))
        self._vel_half = np.empty((n, d))
        self._rho_half = np.empty(n)
        self._codes = np.zeros(n, dtype=np.int8)
        self._last_dt = None
        self._update_moving(self.time_s)
        self.rebuild()
        if s.sps_enabled and s.sps_coupling == "lagged":
            self._sps_prepass(self.pos, self.vel, self.rho)  # τ of the initial state for the first step

    # ------------------------------------------------------------------ neighbours
    @property
    def n_fluid(self) -> int:
        return self.pos.shape[0]

    def reset_phase_timers(self) -> None:
        """Zero ``wall_by_phase_s`` and ``calls_by_phase`` (RUN_PHASES); a run calls this at its start."""
        self.wall_by_phase_s = dict.fromkeys(RUN_PHASES, 0.0)
        self.calls_by_phase = dict.fromkeys(RUN_PHASES, 0)

    def spent(self, phase: str, started: float) -> float:
        """Add the wall time since ``started`` (time.perf_counter) to ``phase``; returns the time now."""
        now = _time.perf_counter()
        self.wall_by_phase_s[phase] += now - started
        self.calls_by_phase[phase] += 1
        return now

    def _update_moving(self, t: float) -> None:
        disp = np.asarray(self.moving_displacement_fn(t), dtype=np.float64)
        self._moving_disp = disp
        self._moving_time = t
        if self.moving_base.shape[0]:
            np.add(self.moving_base, disp, out=self.moving_pos)

    def rebuild(self) -> None:
        """Sort fluid by cell, reorder every per-particle array, rebuild the Verlet lists (§8)."""
        started = _time.perf_counter()
        s, g = self.settings, self.grid
        order, self.cell_start = sort_points(self.pos, g)
        if not np.array_equal(order, np.arange(order.size)):
            # gather through the packed record's memory (rewritten by every force pass) instead of a
            # new array per field: the rebuild's peak memory stays at the steady state's
            scratch = self.record.reshape(-1).view(np.uint8)
            for name in ("pos", "vel", "rho", "mass", "ids", "vel_prev", "rho_prev", "tau", "nu_t"):
                arr = getattr(self, name)
                if arr is None or arr.shape[0] != order.size:
                    continue
                if arr.dtype.itemsize == 8 and arr.nbytes <= scratch.size and arr.flags.c_contiguous:
                    gathered = scratch[:arr.nbytes].view(arr.dtype).reshape(arr.shape)
                    # mode "clip": the default "raise" buffers out (a whole copy of the array); order is a
                    # permutation, so no index is out of range
                    np.take(arr, order, axis=0, out=gathered, mode="clip")
                    arr[...] = gathered
                else:
                    setattr(self, name, np.ascontiguousarray(arr[order]))
            if self._tau_in_record:
                # no τ until the next pre-pass (the gather left other fields' bytes in its columns)
                self.record[:, forces.R_TAU:forces.R_TAU + 6] = 0.0
        del order
        radius = s.support_radius_m + s.neighbour_skin_m
        # free the old lists, starts included, before building new ones (the rebuild's peak memory);
        # their lengths are the new ones' size hints
        ff_hint, fb_hint, mb_hint = (int(getattr(getattr(self, name, None), "size", 0))
                                     for name in ("ff_index", "fb_index", "mb_index"))
        self.ff_index = self.fb_index = self.mb_index = None
        self.ff_start = self.fb_start = self.mb_start = None
        self.ff_start, self.ff_index = neighbours.build_list(
            self.pos, self.pos, self.cell_start, g.origin_m, g.cell_size_m, g.shape, radius, True,
            half=s.pair_symmetry, size_hint=ff_hint)
        self.ff_blocks = neighbours.symmetric_blocks(self.ff_start, self.ff_index, PAIR_BLOCK_SIZE,
                                                     s.pair_symmetry)
        # boundary lists: run-encoded, and 2h + skin/2 is enough (neighbours module docstring: only
        # the fluid side moves, or the piston whose displacement _needs_rebuild adds to the fluid's)
        boundary_radius = s.support_radius_m + 0.5 * s.neighbour_skin_m
        if self.fixed_pos.shape[0]:
            self.fb_start, self.fb_index = neighbours.build_list(
                self.pos, self.fixed_pos, self.fixed_cell_start, g.origin_m, g.cell_size_m, g.shape,
                boundary_radius, False, runs=True, size_hint=fb_hint)
        else:  # no boundary particles (analytic or mirror walls): the cell scan would find nothing
            self.fb_start, self.fb_index = neighbours.empty_list()
        if self.moving_base.shape[0]:
            morder, mcs = sort_points(self.moving_pos, g)
            self.moving_base = np.ascontiguousarray(self.moving_base[morder])
            self.moving_pos = np.ascontiguousarray(self.moving_pos[morder])
            self.mb_start, self.mb_index = neighbours.build_list(
                self.pos, self.moving_pos, mcs, g.origin_m, g.cell_size_m, g.shape, boundary_radius, False,
                runs=True, size_hint=mb_hint)
            self._moving_at_rebuild = self.moving_pos[0].copy()
        else:
            self.mb_start, self.mb_index = neighbours.empty_list()
        # float32 is enough for the guard: its rounding (≤ |x| · 2^-24; twice that is added in
        # _needs_rebuild) is far below skin/2
        if getattr(self, "pos_at_rebuild", None) is None or self.pos_at_rebuild.shape != self.pos.shape:
            self.pos_at_rebuild = np.empty(self.pos.shape, dtype=np.float32)
        np.copyto(self.pos_at_rebuild, self.pos, casting="same_kind")
        largest = max(float(self.pos.max()), -float(self.pos.min())) if self.n_fluid else 0.0
        self._rebuild_rounding_m = largest * 2.0**-23
        self.steps_since_rebuild = 0
        self.n_rebuilds += 1
        self._motion_cache = None
        self.spent("neighbour_build", started)

    def _needs_rebuild(self, dt_next: float) -> bool:
        s = self.settings
        if self.steps_since_rebuild >= s.neighbour_rebuild_interval_steps:
            return True
        moved, speed_max = self._motion_since_rebuild()
        ahead = dt_next * (speed_max + dt_next * getattr(self, "_acc_max", 0.0))
        ahead += self._shift_max_m  # this step's particle shift (0 without shifting)
        if self.moving_base.shape[0]:
            moved_b = float(np.linalg.norm(self.moving_pos[0] - self._moving_at_rebuild))
            moved += moved_b + dt_next * self._moving_speed_bound(dt_next)
        return moved + ahead > 0.5 * s.neighbour_skin_m

    def _motion_since_rebuild(self) -> tuple[float, float]:
        """(max |x − x_rebuild| + its float32 rounding, max |v|) of the current state [m, m/s].

        begin_step's values are kept for advance's check of the same step: pos and vel do not
        change in between (the key is the step and rebuild count; rebuild and restore drop it)."""
        key = (self.step, self.n_rebuilds)
        cached = self._motion_cache
        if cached is not None and cached[0] == key:
            return cached[1], cached[2]
        moved = neighbours.max_displacement(self.pos, self.pos_at_rebuild) + self._rebuild_rounding_m
        speed_max = integrate.max_speed(self.vel)
        self._motion_cache = (key, moved, speed_max)
        return moved, speed_max

    def _moving_speed_bound(self, dt: float) -> float:
        a = self.moving_displacement_fn(self.time_s)
        b = self.moving_displacement_fn(self.time_s + dt)
        return 2.0 * float(np.linalg.norm(np.asarray(b) - np.asarray(a))) / max(dt, 1e-300)

    # ------------------------------------------------------------------ physics
    @property
    def stress_over_rho2(self) -> np.ndarray:
        """τ/ρ² per fluid particle (n, 6: xx xy xz yy yz zz) as the next force pass reads it: with the
        SPS pre-pass and a float64 record a view of the record's τ columns (valid from the pre-pass
        to the next rebuild, which uses the record as scratch), otherwise ``self.tau``."""
        if self._tau_in_record:
            return self.record[:, forces.R_TAU:forces.R_TAU + 6]
        return self.tau

    def _sps_prepass(self, pos, vel, rho, *, with_moments: bool = False) -> None:
        """τ of (pos, vel, rho); ``with_moments``: the same pair loop sums the gradient correction's
        M_a and γ_a (self._moment, self._support)."""
        started = _time.perf_counter()
        s = self.settings
        h = s.smoothing_length_m
        norm = kernels.wendland_normalisation(h, s.dim)
        extra = {}
        if with_moments:
            correction.begin_moments(rho, self.mass, h, norm, self._moment, self._support)
            extra = {"moment": self._moment, "support": self._support}
        # the record itself with its τ columns' offset, not a strided view of them (the pre-pass's
        # scattered adds then index a C-contiguous array)
        target, column = (self.record, forces.R_TAU) if self._tau_in_record else (self.tau, 0)
        forces.sps_stress(pos, vel, rho, self.mass, self.ff_start, self.ff_index, self.ff_blocks,
                          s.pair_symmetry, h, norm, s.smagorinsky_constant,
                          s.isotropic_constant, s.particle_spacing_m, target, self.nu_t, stress_column=column,
                          **extra)
        self.spent("sps_prepass", started)

    def evaluate(self, pos, vel, rho) -> None:
        """Pressure, SPS stress and interactions for the state (pos, vel, rho) → self.acc, self.drho.

        ``sps.coupling``: "prepass" computes τ from this state in its own neighbour pass first (the
        reference); "lagged" uses τ summed during the previous evaluation's force pass.
        """
        s = self.settings
        fused = False
        if s.sps_enabled and s.sps_coupling != "lagged":
            fused = s.gradient_correction == "kgc"  # the correction's sums ride on the SPS pair loop
            self._sps_prepass(pos, vel, rho, with_moments=fused)
        self.force_pass(pos, vel, rho, moments_ready=fused)

    def force_pass(self, pos, vel, rho, *, include_boundaries: bool = True, moments_ready: bool = False,
                   include_images: bool = True) -> None:
        """pack_state + interactions (one neighbour pass, the mirror images' terms included) for
        (pos, vel, rho) with the current τ.

        ``include_boundaries=False`` leaves out every wall force (boundary particles, analytic
        walls and their images): the benchmark's fluid–fluid share; ``include_images=False`` the
        images only (the benchmark's image share)."""
        started = _time.perf_counter()
        s = self.settings
        h = s.smoothing_length_m
        forces.pack_state(pos, vel, rho, self.mass, self.tau, s.reference_density_kg_m3,
                          s.reference_sound_speed_m_s, s.tait_stiffness_pa, s.tait_exponent,
                          s.sps_enabled and not self._tau_in_record,
                          self._cell_column, self.grid.origin_m, self.grid.cell_size_m, self.record)
        if self.analytic_walls and include_boundaries:
            planes, bed, table = self._current_planes(), self.walls.bed_heights, self.wall_table
        else:
            planes, bed, table = self._no_planes, self._no_bed, self._no_table
        if include_boundaries:
            fb = (self.fb_start, self.fb_index)
            mb = (self.mb_start, self.mb_index)
        else:
            fb = mb = neighbours.empty_list()
        w = self.walls
        images = None
        if s.wall_images == "mirror" and include_boundaries and include_images:
            images = self._image_inputs(pos)
        forces.interactions(self.record, s.dim, self.ff_start, self.ff_index, self.ff_blocks, s.pair_symmetry,
                            self.fixed_pos, *fb,
                            self.moving_pos, *mb, planes, bed, w.bed_origin_x, w.bed_origin_y, w.bed_spacing,
                            table, self.wall_step, h, kernels.wendland_normalisation(h, s.dim),
                            s.reference_density_kg_m3, s.reference_sound_speed_m_s, s.tait_exponent,
                            s.tait_stiffness_pa, s.laminar_viscosity_m2_s, s.sps_enabled,
                            self._sums_sps_stress(), s.smagorinsky_constant, s.isotropic_constant,
                            s.particle_spacing_m, s.artificial_viscosity_alpha, s.delta_sph_coefficient,
                            s.gravity_m_s2, s.boundary_scale, s.boundary_uniform_depth_m, s.still_water_level_m,
                            s.boundary_depth_floor_m, self.acc, self.drho, self.max_mu, self.tau, self.nu_t,
                            self._cell_column, self.grid.origin_m, self.grid.cell_size_m,
                            s.boundary_force_depth == "wall", self.wall_potential_table, images)
        started = self.spent("forces", started)
        if s.gradient_correction == "kgc":
            self._add_gradient_correction(pos, vel, rho, moments_ready)
            self.spent("gradient_correction", started)

    def _sums_sps_stress(self) -> bool:
        """Whether this force pass sums the lagged SPS stress for the next ones.

        Every pass with ``sps.coupling: lagged`` and ``refresh_interval_steps`` N = 1; with N > 1
        only the passes of steps whose number is a multiple of N (both evaluations of such a
        predictor-corrector step), τ/ρ² and ν_t being held for the N − 1 steps in between.  The
        step number is part of a checkpoint, so a restart refreshes on the same steps."""
        s = self.settings
        if s.sps_coupling != "lagged":
            return False
        return s.sps_refresh_interval_steps <= 1 or self.step % s.sps_refresh_interval_steps == 0

    def _image_inputs(self, pos) -> tuple:
        """forces.interactions' ``images`` for the state at ``pos``: the per-particle wall frames and
        the planes with their normal speeds (mirror.py; moving planes at their velocity)."""
        s = self.settings
        w = self.walls
        planes = self._current_planes()
        normal_speed = np.zeros(planes.shape[0])
        if w.moving_plane_rows:
            # the moving planes' velocity U (central difference of the prescribed displacement)
            eps = 1e-6
            u = (np.asarray(self.moving_displacement_fn(self._moving_time + eps), dtype=np.float64)
                 - np.asarray(self.moving_displacement_fn(self._moving_time - eps), dtype=np.float64)) / (2.0 * eps)
            d = s.dim
            for r in w.moving_plane_rows:
                normal_speed[r] = float(u @ planes[r, d:2 * d])
        # the per-particle wall frames' buffer, reused every evaluation (reallocated there if the shape changes)
        self._mirror_work, plane_frames, has_bed = mirror.image_frames(
            pos, planes, normal_speed, w.bed_heights, w.bed_origin_x, w.bed_origin_y, w.bed_spacing,
            work=self._mirror_work)
        return self._mirror_work, plane_frames, has_bed, s.gravity_m_s2, s.wall_image_slip == "no_slip"

    def _add_gradient_correction(self, pos, vel, rho, moments_ready: bool = False) -> None:
        """Kernel gradient correction of the pressure and continuity terms (correction.py), added
        to self.acc and self.drho after the standard pass.  ``moments_ready``: the fluid sums of
        this state are already in self._moment / self._support (summed in the SPS pre-pass)."""
        s = self.settings
        h = s.smoothing_length_m
        norm = kernels.wendland_normalisation(h, s.dim)
        lo, hi = s.gradient_correction_support
        w = self.walls
        walls = None
        if s.gradient_correction_walls == "complement":
            walls = (self._current_planes(), w.bed_heights, w.bed_origin_x, w.bed_origin_y, w.bed_spacing,
                     self._complement_table, self._complement_step)
        if not moments_ready:
            correction.sum_moments(pos, rho, self.mass, self.ff_start, self.ff_index, self.ff_blocks,
                                   s.pair_symmetry, h, norm, self._moment, self._support)
        correction.finish_matrices(pos, self._moment, self._support, lo, hi, walls, self._correction,
                                   s.gradient_correction_measure, s.gradient_correction_wall_clearance_m,
                                   (self._current_planes(), w.bed_heights, w.bed_origin_x, w.bed_origin_y,
                                    w.bed_spacing))
        p_over_rho2 = np.asarray(self.record[:, forces.R_P], dtype=np.float64)
        correction.add_corrected_increments(pos, vel, rho, self.mass, p_over_rho2, self.ff_start, self.ff_index,
                                            self.ff_blocks, s.pair_symmetry, h, norm, self._correction,
                                            self.acc, self.drho)

    def _compute_shift(self, dt: float) -> None:
        """Particle shifts δr of this step (shifting.py) from the state at its start → self._shift."""
        started = _time.perf_counter()
        s = self.settings
        h = s.smoothing_length_m
        w = self.walls
        self._shift_max_m = shifting.shift_displacements(
            self.pos, self.vel, self.rho, self.mass, self.ff_start, self.ff_index, self.ff_blocks, s.pair_symmetry,
            h, kernels.wendland_normalisation(h, s.dim), dt, s.shifting_coefficient,
            s.shifting_free_surface_divergence, s.shifting_max_shift_m, self._current_planes(), w.bed_heights,
            w.bed_origin_x, w.bed_origin_y, w.bed_spacing, self._complement_table, self._complement_step,
            self._shift, self._shift_divergence, s.shifting_mode == "fickian_corrected", self._shift_dv,
            self._shift_drho)
        self.spent("shifting", started)

    def _cfl_dt(self, acceleration_max=None) -> float:
        s = self.settings
        return forces.time_step(self.acc, self.max_mu, self.rho, self.nu_t,
                                s.smoothing_length_m, s.reference_density_kg_m3, s.reference_sound_speed_m_s,
                                s.tait_exponent, s.laminar_viscosity_m2_s, s.cfl_factor, acceleration_max)

    def shepard(self) -> None:
        started = _time.perf_counter()
        s = self.settings
        h = s.smoothing_length_m
        out = np.empty_like(self.rho)
        forces.shepard_filter(self.pos, self.rho, self.mass, self.ff_start, self.ff_index, self.ff_blocks,
                              s.pair_symmetry, h,
                              kernels.wendland_normalisation(h, s.dim), out)
        self.rho = out
        self.spent("shepard", started)

    # ------------------------------------------------------------------ stepping
    def add_sampler(self, sampler) -> None:
        """A sampler has sample(index, t, pos, vel, rho, p, mass, cell_start) and flush()."""
        self.samplers.append(sampler)

    def next_sample_time(self) -> float:
        return self.next_sample_index * self.sample_interval_s if self.sample_interval_s else math.inf

    def sample_now(self) -> None:
        started = _time.perf_counter()
        s = self.settings
        pressure = np.empty_like(self.rho)  # only for the samplers: not kept between samples
        forces.equation_of_state(self.rho, s.reference_density_kg_m3, s.tait_stiffness_pa, s.tait_exponent,
                                 pressure)
        for sampler in self.samplers:
            sampler.sample(self.next_sample_index, self.time_s, self.pos, self.vel, self.rho, pressure,
                           self.mass, self.cell_start)
        self.next_sample_index += 1
        self.spent("probes", started)

    def begin_step(self) -> bool:
        """Rebuild the neighbour lists if due (every N steps, or early by the skin guard).

        Returns True when a rebuild happened: the only moments at which a checkpoint is taken, so
        that a restart (which rebuilds) continues bitwise identically (a rebuild right after a
        rebuild is the identity: the counting sort is stable).
        """
        dt_estimate = self._last_dt or 0.0
        if self._needs_rebuild(dt_estimate):
            self.rebuild()
            return True
        return False

    def advance(self, t_end: float) -> None:
        """Take one time step (landing exactly on the next sample time and on t_end).

        Call :meth:`begin_step` first (the run loop does, checkpointing after a rebuild).
        """
        s = self.settings
        self.evaluate(self.pos, self.vel, self.rho)
        started = _time.perf_counter()
        self._acc_max = forces.max_row_norm(self.acc)
        dt = self._cfl_dt(self._acc_max)
        self.spent("time_step", started)
        if self.dt_initial is None:
            self.dt_initial = dt
        if dt < s.dt_floor_ratio * self.dt_initial:
            self._fail(f"time step {dt:.3e} s fell below its floor {s.dt_floor_ratio:g} x initial "
                       f"{self.dt_initial:.3e} s", None)
        t_target = min(self.next_sample_time(), t_end)
        if self.time_s < 0.0:
            t_target = min(t_target, 0.0)
        dt = min(dt, t_target - self.time_s)
        shifting_on = s.shifting_mode != "none"
        if shifting_on:
            self._compute_shift(dt)
        if self._needs_rebuild(dt):
            # the lists must cover this step: rebuild, then recompute the forces on the new lists
            self.rebuild()
            self.evaluate(self.pos, self.vel, self.rho)
            if shifting_on:
                self._compute_shift(dt)
        started = _time.perf_counter()
        if s.integrator == "verlet":
            first = self.step % s.verlet_correction_interval_steps == 0
            integrate.verlet_step(self.pos, self.vel, self.rho, self.vel_prev, self.rho_prev, self.acc,
                                  self.drho, dt, first)
            self.spent("integration", started)
            self._update_moving(self.time_s + dt)
        else:
            integrate.predictor(self.pos, self.vel, self.rho, self.acc, self.drho, 0.5 * dt,
                                self._pos_half, self._vel_half, self._rho_half)
            predicted = _time.perf_counter() - started
            self._update_moving(self.time_s + 0.5 * dt)
            self.evaluate(self._pos_half, self._vel_half, self._rho_half)
            started = _time.perf_counter() - predicted  # predictor + corrector: one "integration" call
            integrate.corrector(self.pos, self.vel, self.rho, self.acc, self.drho, dt)
            self.spent("integration", started)
            self._update_moving(self.time_s + dt)
        if shifting_on:
            self.pos += self._shift
            if s.shifting_mode == "fickian_corrected":
                self.vel += self._shift_dv
                self.rho += self._shift_drho
        if self.time_s < 0.0:
            # settling (t < 0, prescribed boundaries at rest): velocities relax as exp(−t/τ) so that
            # the lattice's start-up imbalance near corners and slopes dies out before the waves start
            damp = math.exp(-dt / self.settling_damping_time_s)
            self.vel *= damp
            if self.vel_prev is not None:
                self.vel_prev *= damp
        self.time_s += dt
        if abs(self.time_s - t_target) <= 1e-9 * max(1.0, t_target):
            self.time_s = t_target
        self.step += 1
        self.steps_since_rebuild += 1
        self._last_dt = dt
        started = _time.perf_counter()
        self.check()
        self.spent("checks", started)
        if s.shepard_interval_steps > 0 and self.step % s.shepard_interval_steps == 0:
            self.shepard()

    def check(self) -> None:
        """Failure detectors of methods.md §12; raise SimulationUnstable naming step, time, particle."""
        s = self.settings
        rho0 = s.reference_density_kg_m3
        w = self.walls
        bad = integrate.check_particles(self.pos, self.vel, self.rho, s.density_ratio_min * rho0,
                                        s.density_ratio_max * rho0, self.box_lower, self.box_upper,
                                        self._current_planes(), s.wall_tolerance_m, w.bed_heights,
                                        w.bed_origin_x, w.bed_origin_y, w.bed_spacing, self._codes)
        if bad:
            i = int(np.flatnonzero(self._codes)[0])
            code = int(self._codes[i])
            what = integrate.FAILURE_NAMES[code]
            if code == integrate.NOT_FINITE:
                bad_q = [q for q, arr in (("position", self.pos[i]), ("velocity", self.vel[i]),
                                          ("density", np.atleast_1d(self.rho[i]))) if not np.all(np.isfinite(arr))]
                what = f"non-finite {', '.join(bad_q)}"
            elif code in (integrate.DENSITY_LOW, integrate.DENSITY_HIGH):
                what += (f": rho = {self.rho[i]:.1f} kg/m3, allowed {s.density_ratio_min * rho0:.0f} to "
                         f"{s.density_ratio_max * rho0:.0f}")
            elif code == integrate.OUTSIDE_DOMAIN:
                what += f" [{', '.join(f'{v:.3f}' for v in self.box_lower)}] to [{', '.join(f'{v:.3f}' for v in self.box_upper)}] m"
            elif code in (integrate.THROUGH_WALL, integrate.BELOW_BED):
                what += f" by more than {s.wall_tolerance_m:.4f} m"
            self._fail(f"{what} ({bad} particle(s) affected)", i)
        vmax = integrate.max_speed(self.vel)
        mach = vmax / s.reference_sound_speed_m_s
        if mach > s.mach_limit:
            i = int(np.argmax(np.einsum("ij,ij->i", self.vel, self.vel)))
            self._fail(f"max|v|/c0 = {mach:.3f} exceeds its limit {s.mach_limit:g} "
                       f"(|v| = {vmax:.3f} m/s, c0 = {s.reference_sound_speed_m_s:.2f} m/s)", i)
        if mach > s.mach_warning and not getattr(self, "_mach_warned", False):
            log.warning("max|v|/c0 = %.3f exceeds %.2g at t = %.4f s (compressibility errors grow)", mach,
                        s.mach_warning, self.time_s)
            self._mach_warned = True

    def _current_planes(self) -> np.ndarray:
        """Wall planes at the current time: rows in ``moving_plane_rows`` follow the moving boundary."""
        planes = self.walls.planes
        if self.walls.moving_plane_rows:
            planes = planes.copy()
            d = self.settings.dim
            for r in self.walls.moving_plane_rows:
                planes[r, :d] += self._moving_disp
        return planes

    def _fail(self, message: str, particle: int | None) -> None:
        where = ""
        if particle is not None:
            where = (f", particle {int(self.ids[particle])} at ({', '.join(f'{v:.4f}' for v in self.pos[particle])}) m "
                     f"moving at ({', '.join(f'{v:.3f}' for v in self.vel[particle])}) m/s")
        raise SimulationUnstable(f"unstable at step {self.step}, t = {self.time_s:.5f} s{where}: {message}")

    # ------------------------------------------------------------------ diagnostics
    def diagnostics(self) -> dict:
        """t, dt, counts, max|v|/c0, density range, kinetic/potential energy, mass, volume Σm/ρ."""
        s = self.settings
        vmax = integrate.max_speed(self.vel)
        ke = 0.5 * float(np.sum(self.mass * np.einsum("ij,ij->i", self.vel, self.vel)))
        pe = float(np.sum(self.mass * s.gravity_m_s2 * self.pos[:, -1]))
        return {
            "step": self.step, "time_s": self.time_s, "dt_s": self._last_dt or 0.0,
            "n_fluid": self.n_fluid, "n_fixed_boundary": int(self.fixed_pos.shape[0]),
            "n_moving_boundary": int(self.moving_base.shape[0]),
            "mach": vmax / s.reference_sound_speed_m_s,
            "density_min_kg_m3": float(self.rho.min()), "density_max_kg_m3": float(self.rho.max()),
            "kinetic_energy_j": ke, "potential_energy_j": pe,
            "total_mass_kg": float(self.mass.sum()), "total_volume_m3": float(np.sum(self.mass / self.rho)),
            "n_rebuilds": self.n_rebuilds,
        }

    # ------------------------------------------------------------------ state for checkpoints
    STATE_ARRAYS = ("pos", "vel", "rho", "mass", "ids", "moving_base", "vel_prev", "rho_prev", "tau", "nu_t")
    STATE_SCALARS = ("time_s", "step", "next_sample_index", "dt_initial")

    def _is_state(self, name: str) -> bool:
        """Whether array ``name`` is part of the state: τ and ν_t only with the lagged coupling (held
        from one evaluation to the next); the pre-pass recomputes them from every state."""
        if getattr(self, name) is None:
            return False
        if name in ("tau", "nu_t"):
            return self.settings.sps_enabled and self.settings.sps_coupling == "lagged"
        return True

    def state(self) -> dict:
        out = {k: getattr(self, k) for k in self.STATE_ARRAYS if self._is_state(k)}
        for k in self.STATE_SCALARS:
            v = getattr(self, k)
            out[k] = np.asarray(np.nan if v is None else v)
        return out

    def restore(self, state: dict) -> None:
        """Load a state saved by :meth:`state` (taken right after a rebuild) and rebuild identically."""
        for k in self.STATE_ARRAYS:
            # (a checkpoint of an earlier version holds the pre-pass's τ and ν_t too: not read)
            if not self._is_state(k) or (k in ("tau", "nu_t") and k not in state):
                continue
            arr = np.ascontiguousarray(state[k])
            if arr.shape != getattr(self, k).shape:
                raise ValueError(f"{k}: shape {arr.shape} != {getattr(self, k).shape}")
            setattr(self, k, arr.copy())
        self.time_s = float(state["time_s"])
        self.step = int(state["step"])
        self.next_sample_index = int(state["next_sample_index"])
        dti = float(state["dt_initial"])
        self.dt_initial = None if math.isnan(dti) else dti
        self._update_moving(self.time_s)
        self.rebuild()


#: the progress line names the hypervisor's steal time when it took at least this share of the CPU
STEAL_REPORT_SHARE = 0.05


class ProgressReporter:
    """Reports simulated time, steps per second and an ETA at most every ``interval_s`` of wall time."""

    def __init__(self, t_end: float, interval_s: float, label: str = "", *, start_step: int = 0,
                 start_time_s: float = 0.0):
        self.t_end = t_end
        self.interval_s = interval_s
        self.label = label
        self._last = _time.monotonic()
        self._last_step = start_step
        self._last_time = start_time_s
        self._last_cpu = cpu_times()

    def __call__(self, sim: Simulation, force: bool = False) -> None:
        now = _time.monotonic()
        if not force and now - self._last < self.interval_s:
            return
        steps = sim.step - self._last_step
        rate = steps / max(now - self._last, 1e-9)
        sim_rate = (sim.time_s - self._last_time) / max(now - self._last, 1e-9)
        eta = (self.t_end - sim.time_s) / sim_rate if sim_rate > 0 else math.inf
        eta_s = "unknown" if not math.isfinite(eta) else _fmt_duration(eta)
        cpu_now = cpu_times()
        shares = cpu_shares(self._last_cpu, cpu_now)
        # a shared virtual machine's host taking the CPU: said, because it is why a run slows down
        steal = (f", CPU steal {100.0 * shares['steal']:.0f} %"
                 if shares and shares["steal"] >= STEAL_REPORT_SHARE else "")
        log.info("%st = %.3f / %.3f s (%.1f %%), step %d, %.1f steps/s, dt %.2e s, ETA %s%s",
                 self.label, sim.time_s, self.t_end, 100.0 * sim.time_s / self.t_end if self.t_end else 100.0,
                 sim.step, rate, sim._last_dt or 0.0, eta_s, steal)
        self._last, self._last_step, self._last_time, self._last_cpu = now, sim.step, sim.time_s, cpu_now


def _fmt_duration(seconds: float) -> str:
    seconds = int(seconds)
    h, rem = divmod(seconds, 3600)
    m, s = divmod(rem, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s"
