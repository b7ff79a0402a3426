"""The stability study (issue 6): where this WCSPH code fails, measured on cheap 2D scenes.

Scenes (built here; the test suite's builders in tests/conftest.py and tests/test_validation.py are
the same constructions):

* ``tank``     — the hydrostatic tank of methods.md §13 (fluid lattice at rest in a box);
* ``dambreak`` — the Martin & Moyce (1952) collapsing column, n² = 2, against the back wall;
* ``flume``    — a piston flume (Biesel stroke, ramped start) over a flat bed that ends in a
  plane beach (the waves shoal and break on it instead of reflecting from an end wall).

The sweep (config ``stability:``) varies, one at a time around the physics defaults, the time-step
factor C, the boundary spacing ratio β, particles per wave height H/dx, the Shepard interval,
artificial viscosity α, the sound-speed factor and the integrator, plus the configured pairs
(heat maps).  Every run is classified (:func:`classify`):

* ``unstable``           — a failure detector of methods.md §12 tripped (which one, and when);
* ``stable_inaccurate``  — ran to the end but an error crossed its tolerance (which, by how much);
* ``stable_accurate``    — ran to the end within every tolerance;
* ``budget_exceeded``    — still running after ``run_wall_limit_s`` of wall time (not classified).

Outputs (all written atomically): ``stability.csv`` (one row per run: every parameter, the outcome,
the measured errors and the wall time), one heat map per pair ``heatmap_<x>__<y>_<scene>.png``,
``envelope.png`` (the one-at-a-time sweeps) and ``envelope.json`` (the measured safe range of each
parameter, from which README's "Stability envelope (measured)" table is written).

Import cost: this module imports only numpy at the top (surfsph.config imports it for
:data:`SAFE_ENVELOPE`); the solver and matplotlib are imported where used.
"""

from __future__ import annotations

import copy
import csv
import io
import itertools
import json
import logging
import math
import re
import time
from pathlib import Path

import numpy as np

log = logging.getLogger("surfsph.stability")

G = 9.81

#: Martin & Moyce (1952), Phil. Trans. R. Soc. A 244:312-324, doi:10.1098/rsta.1952.0006, n² = 2:
#: surge-front Z = x_front/a against T = t √(2g/a), as reproduced in public validation suites
#: (the table of ../shared/reference/validation/dambreak_martin_moyce.csv, shipped here so that the
#: study runs from a clean clone).  Public suites shift simulated time by +0.175 in T (gate delay).
MARTIN_MOYCE_T = np.array([0.00, 0.41, 0.84, 1.19, 1.43, 1.63, 1.82, 1.97, 2.20, 2.32, 2.50, 2.64, 2.82, 2.96])
MARTIN_MOYCE_Z = np.array([1.00, 1.11, 1.23, 1.44, 1.67, 1.89, 2.11, 2.33, 2.56, 2.78, 3.00, 3.22, 3.44, 3.67])
MARTIN_MOYCE_SHIFT = 0.175

#: The swept physics keys (config ``physics:``) and the one scene key (flume particles per wave height).
PHYSICS_PARAMETERS = ("cfl_factor", "boundary_spacing_ratio", "shepard_interval_steps",
                      "artificial_viscosity_alpha", "sound_speed_factor", "integrator")
SCENE_PARAMETERS = ("height_over_dx",)
PARAMETERS = PHYSICS_PARAMETERS + SCENE_PARAMETERS
SCENES = ("tank", "dambreak", "flume")
OUTCOMES = ("stable_accurate", "stable_inaccurate", "unstable", "budget_exceeded")

#: The measured safe envelope of this code (``surfsph stability`` with config/config.yaml's
#: ``stability:`` section, README "Stability envelope (measured)"): the range of each physics
#: setting inside which every scene of the sweep ran without a detector tripping.  A setting
#: outside it is not forbidden — surfsph.config warns (envelope_warnings) and runs it.
#: Keys: (min, max) for numbers; a set of allowed values for the integrator.
SAFE_ENVELOPE = {
    # measured with k_MK(2D) = 1.0 (results/stability/, 97 runs); see README for the accuracy inside it
    "cfl_factor": (0.1, 0.6),            # tank C = 1.0 and dam break C = 0.8 (c0 factor 3, 20) / 1.0 trip
    "boundary_spacing_ratio": (1.5, 3.0),  # β = 1: flume bed leak (t = 3.5 s), dam-break leaks at C >= 0.5
    "sound_speed_factor": (3.0, 20.0),   # never tripped at C <= 0.6 (3 and 5: Δρ/ρ 5-10 %, volume drift 0.7-1.3 %)
    "artificial_viscosity_alpha": (0.0, 0.5),  # never tripped; flume waves decay (α = 0.5: H −48 %)
    "shepard_interval_steps": (1, 100),  # 0 (off): the flume goes through the bed at t = 4.4 s
    "integrator": {"predictor_corrector", "verlet"},
}

CSV_FIELDS = (
    "run_id", "scene", "sweeps", *PARAMETERS, "particle_spacing_m", "n_fluid", "sound_speed_m_s",
    "outcome", "reason", "detector", "failure_time_s", "failure_step", "message",
    "duration_s", "time_reached_s", "steps", "volume_drift_rel", "density_deviation_p99", "density_deviation_max",
    "penetration_max_dx", "mach_max", "pressure_error_rel", "surface_drop_dx", "front_error_max",
    "wave_height_m", "wave_height_rel_error", "celerity_rel_error", "kinetic_energy_final_j", "wall_s",
)


# =========================================================================== scene builders
def build_tank(physics: dict, *, dx: float = 0.02, width_m: float = 1.0, depth_m: float = 0.5,
               wall_height_m: float | None = None, overhang: bool = True, fall_height_m: float | None = None,
               dim: int = 2, **sim_kwargs):
    """Hydrostatic tank (methods.md §13): fluid lattice hanging from the SWL, hydrostatic density,
    mass ρ dx^dim, boundary particles at dx/β on the floor and the walls, wall planes for the checks.
    ``fall_height_m`` (default: the depth) sets c0 by methods.md §2's rule.  ``dim = 3``: a square
    box width_m × width_m (``overhang`` does not apply: geometry.box_walls_3d).
    (Same construction as tests/conftest.py ``build_tank``.)"""
    from .sph import geometry
    from .sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density

    s = SolverSettings.from_config(physics, dim, dx, depth_m=depth_m,
                                   fall_height_m=depth_m if fall_height_m is None else fall_height_m,
                                   still_water_level_m=depth_m)
    top = wall_height_m if wall_height_m is not None else depth_m + 0.3
    if dim == 3:
        fluid = geometry.fill_fluid(dx, (0.0, width_m), depth_m, y_range=(0.0, width_m))
        rho = hydrostatic_density(fluid[:, 2], depth_m, s)
        bnd = geometry.box_walls_3d(dx / s.boundary_spacing_ratio, width_m, width_m, top)
        w = width_m
        walls = Walls(planes=np.array([[0, 0, 0, 0, 0, 1.0], [0, 0, 0, 1.0, 0, 0], [w, 0, 0, -1.0, 0, 0],
                                       [0, 0, 0, 0, 1.0, 0], [0, w, 0, 0, -1.0, 0]], dtype=float))
        return Simulation(s, fluid, np.zeros_like(fluid), rho, rho * dx**3, bnd, [-0.1, -0.1, -0.1],
                          [w + 0.1, w + 0.1, top + 0.2], walls=walls, **sim_kwargs)
    fluid = geometry.fill_fluid(dx, (0.0, width_m), depth_m)
    rho = hydrostatic_density(fluid[:, 1], depth_m, s)
    bnd = geometry.box_walls_2d(dx / s.boundary_spacing_ratio, width_m, top,
                                overhang_m=s.support_radius_m if overhang else 0.0)
    walls = Walls(planes=np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0], [width_m, 0.0, -1.0, 0.0]]))
    return Simulation(s, fluid, np.zeros_like(fluid), rho, rho * dx**2, bnd, [-0.1, -0.1],
                      [width_m + 0.1, top + 0.2], walls=walls, **sim_kwargs)


def build_dambreak(physics: dict, *, a_m: float = 0.05715, a_over_dx: float = 20, length_a: float = 5.0,
                   velocity=(0.0, 0.0), overhang: bool = True, dim: int = 2, width_a: float = 1.0,
                   **sim_kwargs):
    """Martin & Moyce (1952) column a × 2a (n² = 2) against the left wall of a tank length_a·a long.

    a = 2.25 in = 0.05715 m as in the experiment; c0 from H_fall = 2a (methods.md §2); K = k_MK g D
    with D = 2a.  ``velocity`` throws the whole column (e.g. at the back wall).  (Same construction
    as tests/conftest.py ``build_dambreak``.)  ``dim = 3``: the same column as a slice width_a·a wide
    between two side walls y = 0 and y = width_a·a (free-slip walls make it the 2D problem, so the
    same Martin & Moyce front applies; the walls then include the two side planes)."""
    from .sph import geometry
    from .sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density

    if dim not in (2, 3):
        raise ValueError(f"build_dambreak: dim is {dim!r}; allowed: 2 or 3")
    dx = a_m / a_over_dx
    column = 2.0 * a_m
    length = length_a * a_m
    top = 3.0 * a_m
    s = SolverSettings.from_config(physics, dim, dx, depth_m=column, fall_height_m=column,
                                   still_water_level_m=column)
    db = dx / s.boundary_spacing_ratio
    if dim == 2:
        fluid = geometry.fill_fluid(dx, (0.0, a_m), column)
        bnd = geometry.box_walls_2d(db, length, top, overhang_m=s.support_radius_m if overhang else 0.0)
        walls = Walls(planes=np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0], [length, 0.0, -1.0, 0.0]]))
    else:
        width = width_a * a_m
        fluid = geometry.fill_fluid(dx, (0.0, a_m), column, y_range=(0.0, width))
        bnd = geometry.box_walls_3d(db, length, width, top) if s.boundary_model == "particles" else np.zeros((0, 3))
        walls = Walls(planes=np.array([[0, 0, 0, 0, 0, 1.0], [0, 0, 0, 1.0, 0, 0], [length, 0, 0, -1.0, 0, 0],
                                       [0, 0, 0, 0, 1.0, 0], [0, width, 0, 0, -1.0, 0]], dtype=np.float64))
    rho = hydrostatic_density(fluid[:, -1], column, s)
    vel = np.zeros_like(fluid)
    vel[:, 0], vel[:, -1] = velocity[0], velocity[-1]
    margin = 4 * dx
    upper = [length + margin, top + margin] if dim == 2 else [length + margin, width + margin, top + margin]
    return Simulation(s, fluid, vel, rho, rho * dx**dim, bnd, [-margin] * dim, upper,
                      walls=walls, **sim_kwargs)


def build_flume(physics: dict, dx: float, *, wave_height_m: float = 0.1, period_s: float = 1.5,
                depth_m: float = 0.5, flat_length_m: float = 12.0, ramp_periods: float = 1.0,
                beach_slope: float | None = None, beach_top_above_swl_m: float = 0.1,
                settling_duration_s: float = 0.0, sample_interval_s: float | None = None,
                second_order: bool = False):
    """2D piston flume: paddle (moving boundary particles) at mean x = 0, flat bed of depth h.

    ``second_order``: add Madsen's (1971) second-order paddle term (piston.PistonMotion), which
    suppresses the free second harmonic a first-order paddle radiates.

    ``beach_slope=None``: a vertical end wall at ``flat_length_m`` (the construction of
    tests/test_validation.py ``build_flume``: lattice hung from the SWL).  With a slope: the flat bed
    ends at x_toe = ``flat_length_m`` in a plane beach rising to ``beach_top_above_swl_m`` above
    still water, where a short end wall closes the domain; the fluid fills each lattice column
    bed-to-surface (geometry.fill_fluid_conforming, as scene.py).  Returns (simulation, PistonMotion).
    """
    from . import piston
    from .sph import geometry
    from .sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density

    motion = piston.PistonMotion(wave_height_m, period_s, depth_m, ramp_periods=ramp_periods,
                                 second_order=second_order, gravity_m_s2=physics["gravity_m_s2"])
    s = SolverSettings.from_config(physics, 2, dx, depth_m=depth_m, fall_height_m=depth_m + 0.5 * wave_height_m,
                                   still_water_level_m=depth_m)
    db = dx / s.boundary_spacing_ratio
    h2 = s.support_radius_m  # surfaces overlap by 2h at the corners
    x0 = -motion.max_excursion_m - h2
    top = depth_m + (0.3 if beach_slope is None else beach_top_above_swl_m)
    sim_kwargs = dict(moving_boundary_displacement=lambda t: motion.displacement(t, 2),
                      sample_interval_s=sample_interval_s if sample_interval_s else period_s / 20,
                      settling_duration_s=settling_duration_s)
    if beach_slope is None:
        x_end = flat_length_m
        fluid = geometry.fill_fluid(dx, (0.0, x_end), depth_m)
        rho = hydrostatic_density(fluid[:, 1], depth_m, s)
        mass = rho * dx**2
        n0 = int(math.floor(x0 / db))
        xs = np.arange(n0, int(round((x_end + h2) / db)) + 1) * db
        floor = np.column_stack([xs, np.zeros_like(xs)])
        end_wall = geometry.vertical_wall_x(x_end, db, (-h2, top))
        fixed = np.concatenate([floor, end_wall])
        walls = Walls(planes=np.array([[0.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 0.0], [x_end, 0.0, -1.0, 0.0]]),
                      moving_plane_rows=(1,))
        lower, upper = [x0 - 0.1, -0.1], [x_end + 0.1, top + 0.3]
    else:
        x_toe = flat_length_m
        x_end = x_toe + top / beach_slope

        def bed(x, y=None):
            return np.maximum(0.0, (np.asarray(x, dtype=np.float64) - x_toe) * beach_slope)

        fluid, volume = geometry.fill_fluid_conforming(dx, (0.0, x_end), depth_m, bed)
        rho = hydrostatic_density(fluid[:, 1], depth_m, s)
        mass = rho * volume
        x_far = x_end + h2
        floor = geometry.height_field_boundary(db, (x0, x_far), bed, z_max_m=top + 1e-9)
        end_wall = geometry.vertical_wall_x(x_end, db, (0.0, top + 0.1), bed_fn=bed, below_bed_m=h2)
        fixed = np.concatenate([floor, end_wall])
        bx = np.arange(x0 - h2, x_far + h2 + 0.5 * dx, 0.5 * dx)
        walls = Walls(planes=np.array([[0.0, 0.0, 1.0, 0.0], [x_end, 0.0, -1.0, 0.0]]),
                      bed_heights=np.ascontiguousarray(bed(bx)[:, None]), bed_origin_x=float(bx[0]),
                      bed_origin_y=0.0, bed_spacing=0.5 * dx, moving_plane_rows=(0,))
        lower, upper = [x0 - h2, -2 * h2], [x_far + h2, top + 0.3]
    paddle = geometry.vertical_wall_x(0.0, db, (-h2, top))
    sim = Simulation(s, fluid, np.zeros_like(fluid), rho, mass, fixed, lower, upper,
                     moving_boundary_positions=paddle, walls=walls, **sim_kwargs)
    return sim, motion


# =========================================================================== measuring one run
def _penetration(sim) -> float:
    """Largest distance [m] of a fluid particle beyond any wall plane or below the bed (0 if none)."""
    pos = sim.pos
    d = sim.settings.dim
    worst = 0.0
    planes = sim._current_planes()
    for p in planes:
        s = (pos - p[:d]) @ p[d:]
        worst = max(worst, float(-s.min()))
    w = sim.walls
    if w.bed_heights.shape[0] > 1:
        bx = w.bed_origin_x + w.bed_spacing * np.arange(w.bed_heights.shape[0])
        zb = np.interp(pos[:, 0], bx, w.bed_heights[:, 0])
        worst = max(worst, float(np.max(zb - pos[:, -1])))
    return max(worst, 0.0)


class _Monitor:
    """Collects the per-run measures at the end of every chunk of simulated time."""

    def __init__(self, sim):
        self.sim = sim
        self.rho0 = sim.settings.reference_density_kg_m3
        self.volume0 = None
        self.density_dev = 0.0
        self.density_p99 = 0.0
        self.penetration = 0.0
        self.mach = 0.0

    def update(self) -> None:
        sim = self.sim
        if self.volume0 is None and sim.time_s >= 0.0:
            self.volume0 = float(np.sum(sim.mass / sim.rho))
        dev = np.abs(sim.rho / self.rho0 - 1.0)
        self.density_dev = max(self.density_dev, float(np.max(dev)))
        self.density_p99 = max(self.density_p99, float(np.percentile(dev, 99.0)))
        self.penetration = max(self.penetration, _penetration(sim))
        vmax = float(np.sqrt(np.max(np.einsum("ij,ij->i", sim.vel, sim.vel)))) if sim.n_fluid else 0.0
        self.mach = max(self.mach, vmax / sim.settings.reference_sound_speed_m_s)

    def volume_drift(self) -> float:
        if self.volume0 is None:
            return math.nan
        return float(np.sum(self.sim.mass / self.sim.rho)) / self.volume0 - 1.0


class WaterLevelGauges:
    """Water level at fixed x: highest fluid particle within dx/2 of x, plus dx/2 (the stability
    sweep's flume, :func:`run_flume` and :func:`surfsph.beach.run_beach` read their levels with
    it).  With ``grid`` (the solver's CellGrid), ``smoothing_length_m`` and ``z_range_m`` also
    methods.md §10's mass-threshold gauge (``eta_kernel``): a vertical line of fixed nodes dx/4
    apart from z_range_m[0] to z_range_m[1] at each x (each end a number or one per gauge: the
    beach's lines start just above the local bed), the kernel completeness
    α_n = Σ_b V_b W_nb gathered there (probes.gather_probe_samples) and the level where α crosses
    0.5 interpolated linearly (probes.water_level_from_alpha; NaN when the lowest node is dry or
    every node wet).  Over a still lattice hung from the SWL the two agree; in a moving wave the
    particle gauge reads a single particle's excursion, the mass threshold a kernel average.
    ``t`` holds the sample times."""

    def __init__(self, xs, dx, grid=None, smoothing_length_m: float | None = None, z_range_m=None):
        self.xs, self.dx = np.asarray(xs, dtype=float), dx
        self.t, self.eta, self.eta_kernel = [], [], []
        self._grid = grid
        if grid is not None:
            from .probes import node_cell_coordinates

            if z_range_m is None or len(z_range_m) != 2:
                raise ValueError("the mass-threshold gauge needs z_range_m = (lo, hi)")
            lo, hi = (np.broadcast_to(np.asarray(v, dtype=float), self.xs.shape) for v in z_range_m)
            if not (smoothing_length_m and smoothing_length_m > 0 and np.all(hi > lo)):
                raise ValueError("the mass-threshold gauge needs smoothing_length_m > 0 and z_range_m = (lo, hi), hi > lo")
            columns = [np.arange(a, b + 1e-9, 0.25 * dx) for a, b in zip(lo, hi)]
            n_levels = max(c.size for c in columns)
            # node elevations per gauge, bottom to top, NaN above a shorter line's top
            self._z_nodes = np.full((self.xs.size, n_levels), np.nan)
            for j, c in enumerate(columns):
                self._z_nodes[j, :c.size] = c
            self._is_node = np.isfinite(self._z_nodes)
            xs_nodes = np.broadcast_to(self.xs[:, None], self._z_nodes.shape)[self._is_node]
            self._nodes = np.ascontiguousarray(np.column_stack([xs_nodes, self._z_nodes[self._is_node]]))
            self._node_cells = node_cell_coordinates(self._nodes, grid.origin_m, grid.cell_size_m, grid.shape)
            self._h = float(smoothing_length_m)
            self._out = np.empty((self._nodes.shape[0], 6))
            self._alpha = np.full((1,) + self._z_nodes.shape, np.nan)

    def sample(self, index, t, pos, vel, rho, p, mass, cell_start):
        x, z = pos[:, 0], pos[:, 1]
        row = []
        for xg in self.xs:
            m = np.abs(x - xg) < 0.5 * self.dx
            row.append(z[m].max() + 0.5 * self.dx if m.any() else np.nan)
        self.t.append(t)
        self.eta.append(row)
        if self._grid is not None:
            from .probes import gather_probe_samples, water_level_from_alpha

            gather_probe_samples(self._nodes, self._node_cells, pos, vel, rho, p, mass, cell_start,
                                 self._grid.shape, self._h, 0.5, self._out)
            self._alpha[0][self._is_node] = self._out[:, 5]
            self.eta_kernel.append(water_level_from_alpha(self._alpha, self._z_nodes, 0.5)[0])

    def flush(self):
        pass

    def resume(self, index):
        pass


def first_harmonic_celerity(times_s, eta_m, gauges_x_m, omega_rad_s) -> float:
    """Phase celerity ω/k [m/s] of a progressive wave recorded at fixed gauges.

    At each gauge j the first harmonic is fitted by least squares, η ≈ η0 + a cos ωt + b sin ωt
    over the samples given (NaN samples, a dry gauge, left out), so its phase is
    φ_j = atan2(a, b) (η = A sin(ωt − kx) gives φ = −kx); k = −dφ/dx is the least-squares slope of the
    unwrapped phases across the gauges.  Returns NaN when a gauge has fewer than 4 finite samples
    or the fitted k is not positive.  (Serves both the Biesel flume measures and the stability
    sweep's flume scene.)"""
    coef = _first_harmonic_fit(times_s, eta_m, omega_rad_s)
    if not np.isfinite(coef).all():
        return math.nan
    phase = np.arctan2(coef[:, 0], coef[:, 1])
    k_fit = -np.polyfit(np.asarray(gauges_x_m, dtype=float), np.unwrap(phase), 1)[0]
    return float(omega_rad_s / k_fit) if k_fit > 0 else math.nan


def _first_harmonic_fit(times_s, eta_m, omega_rad_s) -> np.ndarray:
    """Per gauge j, (a_j, b_j) of the least-squares fit η ≈ η0 + a cos ωt + b sin ωt over the finite
    samples; NaN for a gauge with fewer than 4 of them."""
    t = np.asarray(times_s, dtype=float)
    eta = np.asarray(eta_m, dtype=float)
    coef = np.full((eta.shape[1], 2), np.nan)
    for j in range(eta.shape[1]):
        ok = np.isfinite(eta[:, j])
        if ok.sum() < 4:
            continue
        basis = np.column_stack([np.ones(ok.sum()), np.cos(omega_rad_s * t[ok]), np.sin(omega_rad_s * t[ok])])
        coef[j] = np.linalg.lstsq(basis, eta[ok, j], rcond=None)[0][1:]
    return coef


def first_harmonic_heights(times_s, eta_m, omega_rad_s) -> np.ndarray:
    """Height 2 a₁ = 2 (a² + b²)^½ [m] of the first harmonic at each gauge (the fit of
    :func:`first_harmonic_celerity`; NaN for a gauge with fewer than 4 finite samples).

    Biesel's transfer function (methods.md §9) is a statement about this harmonic: a crest-to-trough
    height adds whatever else is in the record (a splash of one particle, free harmonics), while a
    spike s in one of N samples spread over whole periods moves 2 a₁ by at most 4 s / N."""
    coef = _first_harmonic_fit(times_s, eta_m, omega_rad_s)
    return 2.0 * np.hypot(coef[:, 0], coef[:, 1])


def progressive_wave_measures(times_s, eta_m, gauges_x_m, omega_rad_s, window_s):
    """(heights [m] per gauge, celerity [m/s]) of a progressive wave recorded at fixed gauges.

    Height: max − min of η over ``window_s`` = (t0, t1) at each gauge (NaN samples left out).
    Celerity: :func:`first_harmonic_celerity` over the same window."""
    t = np.asarray(times_s, dtype=float)
    eta = np.asarray(eta_m, dtype=float)
    w = (t >= window_s[0] - 1e-9) & (t <= window_s[1] + 1e-9)
    heights = np.nanmax(eta[w], axis=0) - np.nanmin(eta[w], axis=0)
    return heights, first_harmonic_celerity(t[w], eta[w], gauges_x_m, omega_rad_s)


def run_flume(physics: dict, dx: float, gauges_x, t_window, **flume_kw) -> dict:
    """Run :func:`build_flume` to ``t_window[1]`` and measure its waves at ``gauges_x`` [m]
    (:class:`WaterLevelGauges`, :func:`progressive_wave_measures`; methods.md §13's Biesel check,
    tests/test_validation.py).  Returns the simulation, the paddle motion, the heights, the
    celerity and its linear value ω/k, and the first-harmonic heights 2 a₁ per gauge, read by the
    highest-particle gauge, and the same three (``kernel_*``) read by methods.md §10's
    mass-threshold gauge on nodes from h/2 to h + 3H (h the depth, H the wave height); and both
    records η − h (``eta_m``, ``kernel_eta_m``: samples × gauges) at the sample times ``times_s``."""
    from .sph import runner

    sim, motion = build_flume(physics, dx, **flume_kw)
    depth = motion.depth_m
    gauges = WaterLevelGauges(gauges_x, dx, grid=sim.grid, smoothing_length_m=sim.settings.smoothing_length_m,
                              z_range_m=(0.5 * depth, depth + 3.0 * motion.wave_height_m))
    sim.add_sampler(gauges)
    runner.run(sim, t_window[1], progress_interval_wall_s=1e9)
    eta = np.asarray(gauges.eta) - motion.depth_m
    heights, celerity = progressive_wave_measures(gauges.t, eta, gauges_x, motion.omega, t_window)
    eta_k = np.asarray(gauges.eta_kernel) - motion.depth_m
    heights_k, celerity_k = progressive_wave_measures(gauges.t, eta_k, gauges_x, motion.omega, t_window)
    t = np.asarray(gauges.t)
    w = (t >= t_window[0] - 1e-9) & (t <= t_window[1] + 1e-9)
    return {"sim": sim, "motion": motion, "heights": heights, "celerity": celerity,
            "celerity_linear": motion.celerity_m_s,
            "kernel_heights": heights_k, "kernel_celerity": celerity_k,
            "kernel_first_harmonic_heights": first_harmonic_heights(t[w], eta_k[w], motion.omega),
            "times_s": t, "eta_m": eta, "kernel_eta_m": eta_k,
            "first_harmonic_heights": first_harmonic_heights(t[w], eta[w], motion.omega)}


def wave_statistics(times, eta, gauges_x, omega, window):
    """(mean wave height, celerity) over ``window`` = (t0, t1) at the gauges.

    Height: crest-to-trough (max − min) in each whole wave period of the window at each gauge,
    averaged over periods and gauges (the particle gauges are noisy; one max − min over the whole
    window is dominated by a single splash).  Celerity: ω/k with k from the x-gradient of the
    first-harmonic phase over those whole periods (:func:`first_harmonic_celerity`)."""
    t = np.asarray(times)
    eta = np.asarray(eta, dtype=float)
    period = 2.0 * math.pi / omega
    n_periods = int(math.floor((window[1] - window[0]) / period + 1e-6))
    if n_periods < 1:
        return math.nan, math.nan
    heights = []
    for k in range(n_periods):
        a, b = window[0] + k * period, window[0] + (k + 1) * period
        m = (t >= a - 1e-9) & (t <= b + 1e-9)
        if m.sum() >= 4:
            with np.errstate(all="ignore"):
                heights.append(np.nanmax(eta[m], axis=0) - np.nanmin(eta[m], axis=0))
    if not heights:
        return math.nan, math.nan
    h_mean = float(np.nanmean(np.asarray(heights)))
    w = (t >= window[0] - 1e-9) & (t <= window[0] + n_periods * period + 1e-9)
    return h_mean, first_harmonic_celerity(t[w], eta[w], gauges_x, omega)


def _physics_for(base_physics: dict, params: dict) -> dict:
    physics = copy.deepcopy(base_physics)
    for key in PHYSICS_PARAMETERS:
        if key in params:
            physics[key] = params[key]
    return physics


DETECTORS = (  # (substring of the SimulationUnstable message, short detector name)
    ("non-finite", "non_finite"), ("density below", "density_low"), ("density above", "density_high"),
    ("left the domain box", "left_domain"), ("crossed a wall", "crossed_wall"),
    ("went through the bed", "through_bed"), ("fell below its floor", "dt_floor"), ("max|v|/c0", "mach_limit"),
)
_FAIL = re.compile(r"unstable at step (\d+), t = ([-0-9.eE+]+) s")


def parse_failure(message: str) -> tuple[str, int | None, float | None]:
    """(detector name, step, time) of a SimulationUnstable message."""
    detector = next((name for key, name in DETECTORS if key in message), "other")
    m = _FAIL.search(message)
    return detector, (int(m.group(1)) if m else None), (float(m.group(2)) if m else None)


def run_one(spec: dict, base_physics: dict, scenes_cfg: dict, wall_limit_s: float) -> dict:
    """Build and run one sweep point; returns its CSV row (measures, outcome not yet classified)."""
    from .errors import SimulationUnstable
    from .sph import runner

    scene = spec["scene"]
    params = spec["params"]
    physics = _physics_for(base_physics, params)
    sc = scenes_cfg[scene]
    row = {k: "" for k in CSV_FIELDS}
    row.update(run_id=spec["run_id"], scene=scene, sweeps=";".join(spec["sweeps"]))
    for key in PHYSICS_PARAMETERS:
        row[key] = physics[key]
    row["height_over_dx"] = params.get("height_over_dx", sc.get("height_over_dx", "")) if scene == "flume" else ""
    t_wall0 = time.perf_counter()
    gauges = motion = None
    if scene == "tank":
        dx = sc["particle_spacing_m"]
        sim = build_tank(physics, dx=dx, width_m=sc["width_m"], depth_m=sc["depth_m"],
                         settling_duration_s=sc["settling_duration_s"])
        t_end = sc["duration_s"]
        chunk = sc["duration_s"] / 50.0  # 20 snapshots in the last 40 %
    elif scene == "dambreak":
        a = sc["column_width_m"]
        scale = math.sqrt(2 * G / a)
        sim = build_dambreak(physics, a_m=a, a_over_dx=sc["width_over_dx"], length_a=sc["tank_length_widths"],
                             velocity=(sc["initial_velocity_m_s"], 0.0))
        dx = sim.settings.particle_spacing_m
        t_end = sc["duration_dimensionless"] / scale
        chunk = 0.05 / scale
    elif scene == "flume":
        ratio = float(params.get("height_over_dx", sc["height_over_dx"]))
        dx = sc["wave_height_m"] / ratio
        sim, motion = build_flume(physics, dx, wave_height_m=sc["wave_height_m"], period_s=sc["period_s"],
                                  depth_m=sc["depth_m"], flat_length_m=sc["flat_length_m"],
                                  ramp_periods=sc["ramp_periods"], beach_slope=sc["beach_slope"],
                                  settling_duration_s=sc["settling_duration_s"])
        xs = np.arange(sc["gauges_x_min_m"], sc["gauges_x_max_m"] + 1e-9, sc["gauge_spacing_m"])
        gauges = WaterLevelGauges(xs, dx)
        sim.add_sampler(gauges)
        t_end = sc["duration_s"]
        chunk = sc["period_s"] / 20.0
    else:
        raise ValueError(f"unknown stability scene {scene!r}")
    row.update(particle_spacing_m=dx, n_fluid=sim.n_fluid, sound_speed_m_s=sim.settings.reference_sound_speed_m_s,
               duration_s=t_end)
    mon = _Monitor(sim)
    late = []  # tank: (pos, rho) over the last 40 % for the pressure profile
    front = []  # dam break: (T, Z)
    t0 = sim.time_s
    targets = [t for t in np.arange(math.ceil(t0 / chunk) * chunk, t_end + 0.5 * chunk, chunk) if t > t0 + 1e-12]
    if not targets or abs(targets[-1] - t_end) > 1e-9:
        targets.append(t_end)
    outcome_hint = ""
    try:
        for t in targets:
            runner.run(sim, min(t, t_end), progress_interval_wall_s=1e9)
            mon.update()
            if scene == "tank" and sim.time_s >= 0.6 * t_end - 1e-9:
                late.append((sim.pos.copy(), sim.rho.copy()))
            if scene == "dambreak":
                front.append((sim.time_s * scale, float(sim.pos[:, 0].max()) / a))
            if time.perf_counter() - t_wall0 > wall_limit_s and sim.time_s < t_end - 1e-9:
                outcome_hint = "budget_exceeded"
                row["message"] = (f"stopped after {time.perf_counter() - t_wall0:.0f} s wall at t = "
                                  f"{sim.time_s:.4f} s of {t_end:.4f} s (run_wall_limit_s = {wall_limit_s:g})")
                break
    except SimulationUnstable as exc:
        msg = " ".join(str(exc).split())
        detector, step, t_fail = parse_failure(msg)
        row.update(detector=detector, failure_step=step if step is not None else "",
                   failure_time_s=t_fail if t_fail is not None else "", message=msg)
        outcome_hint = "unstable"
    row["wall_s"] = round(time.perf_counter() - t_wall0, 3)
    row.update(time_reached_s=sim.time_s, steps=sim.step, volume_drift_rel=mon.volume_drift(),
               density_deviation_max=mon.density_dev, density_deviation_p99=mon.density_p99, penetration_max_dx=mon.penetration / dx, mach_max=mon.mach,
               kinetic_energy_final_j=sim.diagnostics()["kinetic_energy_j"] if np.all(np.isfinite(sim.vel)) else math.nan)
    if scene == "tank" and late:
        row.update(_tank_measures(late, sc, sim))
    if scene == "dambreak" and front:
        T = np.array([f[0] for f in front])
        Z = np.array([f[1] for f in front])
        m = (T <= 2.5 + 1e-9) & (T >= 0.25 - 1e-9)
        if m.any():
            err = Z[m] - np.interp(T[m] + MARTIN_MOYCE_SHIFT, MARTIN_MOYCE_T, MARTIN_MOYCE_Z)
            row["front_error_max"] = float(np.max(np.abs(err)))
    if scene == "flume" and gauges is not None and gauges.t:
        h_mean, c = wave_statistics(gauges.t, np.asarray(gauges.eta) - sc["depth_m"], gauges.xs, motion.omega,
                                    (sc["window_start_s"], t_end))
        if math.isfinite(h_mean):
            row.update(wave_height_m=h_mean, wave_height_rel_error=h_mean / sc["wave_height_m"] - 1.0,
                       celerity_rel_error=c / motion.celerity_m_s - 1.0 if math.isfinite(c) else math.nan)
    row["_hint"] = outcome_hint
    return row


def _tank_measures(late, sc, sim) -> dict:
    """Interior pressure per depth bin (0.2 W < x < 0.8 W, 0.2 D < z < 0.8 D, six bins), averaged over
    the last 40 % of the run, against ρ0 g (η − z̄) with η the mean free surface measured over the
    same snapshots (highest particle of each interior lattice column + dx/2); and the surface drop
    SWL − η in dx.  Measuring against η rather than the nominal SWL separates the pressure-gradient
    error from the surface lift of the boundary gap (≈ 0.4 dx here; a 0.4 dx lift alone is 8 % of
    ρ0 g (SWL − z) 0.1 m below the surface), which the surface-drop criterion checks on its own."""
    s = sim.settings
    D, W, dx = sc["depth_m"], sc["width_m"], sc["particle_spacing_m"]
    rho0, b, gam = s.reference_density_kg_m3, s.tait_stiffness_pa, s.tait_exponent
    edges = np.linspace(0.2 * D, 0.8 * D, 7)
    p_sum = np.zeros(edges.size - 1)
    z_sum = np.zeros_like(p_sum)
    cnt = np.zeros_like(p_sum)
    surface = []
    for pos, rho in late:
        x, z = pos[:, 0], pos[:, 1]
        p = b * ((rho / rho0) ** gam - 1.0)
        inner = (x > 0.2 * W) & (x < 0.8 * W) & np.isfinite(p)
        k = np.digitize(z, edges) - 1
        ok = inner & (k >= 0) & (k < edges.size - 1)
        np.add.at(p_sum, k[ok], p[ok])
        np.add.at(z_sum, k[ok], z[ok])
        np.add.at(cnt, k[ok], 1)
        if inner.any():
            cols = np.floor(x[inner] / dx).astype(int)
            top = np.full(cols.max() + 1, -np.inf)
            np.maximum.at(top, cols, z[inner])
            surface.append(np.mean(top[np.isfinite(top)]) + 0.5 * dx)
    out = {}
    eta = float(np.mean(surface)) if surface else D
    if cnt.min() > 0:
        zb = z_sum / cnt
        ph = rho0 * s.gravity_m_s2 * (eta - zb)
        out["pressure_error_rel"] = float(np.max(np.abs(p_sum / cnt - ph) / ph))
    if surface:
        out["surface_drop_dx"] = float((D - eta) / dx)
    return out


# =========================================================================== classification
def classify(row: dict, tol: dict) -> tuple[str, str]:
    """(outcome, reason) of a measured row against the tolerances of config ``stability.tolerances``."""
    hint = row.get("_hint", "")
    if hint == "unstable":
        return "unstable", f"{row['detector']} at t = {float(row['failure_time_s']):.4g} s"
    if hint == "budget_exceeded":
        return "budget_exceeded", row["message"]
    failed = []

    def check(key, limit, label, fmt="{:.3g}", absolute=True):
        v = row.get(key, "")
        if v == "" or v is None:
            return
        v = float(v)
        if not math.isfinite(v):
            failed.append(f"{label} not finite")
        elif (abs(v) if absolute else v) > limit:
            failed.append(f"{label} {fmt.format(v)} > {fmt.format(limit)}")

    check("volume_drift_rel", tol["volume_drift_rel"], "volume drift")
    check("density_deviation_p99", tol["density_variation_rel"], "density variation")
    check("penetration_max_dx", tol["penetration_dx"], "penetration/dx")
    if row["scene"] == "tank":
        check("pressure_error_rel", tol["hydrostatic_pressure_rel"], "hydrostatic pressure")
        check("surface_drop_dx", tol["surface_drop_dx"], "surface drop/dx")
    if row["scene"] == "dambreak":
        check("front_error_max", tol["front_position"], "front |Z - Z_MM|")
    if row["scene"] == "flume":
        check("wave_height_rel_error", tol["wave_height_rel"], "wave height")
        check("celerity_rel_error", tol["celerity_rel"], "celerity")
        if row.get("wave_height_rel_error", "") == "":
            failed.append("no wave record in the window")
    if failed:
        return "stable_inaccurate", "; ".join(failed)
    return "stable_accurate", ""


# =========================================================================== planning
def _same(a, b) -> bool:
    if isinstance(a, str) or isinstance(b, str):
        return a == b
    return abs(float(a) - float(b)) <= 1e-12 * max(1.0, abs(float(a)))


def plan_runs(stab: dict, physics: dict) -> list[dict]:
    """The sweep points: a baseline per scene, one-at-a-time sweeps and the pairs (deduplicated).

    Each point is {"run_id", "scene", "params": {parameter: value}, "sweeps": [names]}; params hold
    only the settings that differ from the defaults (physics: section, scene height_over_dx).
    """
    points: dict = {}

    def default_of(key, scene):
        if key in PHYSICS_PARAMETERS:
            return physics[key]
        return stab["scenes"]["flume"]["height_over_dx"]

    def add(scene, params, sweep):
        clean = {k: v for k, v in params.items() if not _same(v, default_of(k, scene))}
        if "height_over_dx" in clean and scene != "flume":
            return
        key = (scene, tuple(sorted((k, str(v)) for k, v in clean.items())))
        entry = points.setdefault(key, {"scene": scene, "params": clean, "sweeps": []})
        if sweep not in entry["sweeps"]:
            entry["sweeps"].append(sweep)

    for scene in stab["baseline_scenes"]:
        add(scene, {}, "baseline")
    for key, sweep in stab["sweeps"].items():
        for scene in sweep["scenes"]:
            for v in sweep["values"]:
                add(scene, {key: v}, key)
    for pair in stab["pairs"]:
        xs = stab["sweeps"][pair["x"]]["values"]
        ys = stab["sweeps"][pair["y"]]["values"]
        for vx, vy in itertools.product(xs, ys):
            add(pair["scene"], {pair["x"]: vx, pair["y"]: vy}, pair_name(pair))
    out = []
    for i, p in enumerate(points.values()):
        p["run_id"] = f"{i:03d}_{p['scene']}" + "".join(f"_{_abbrev(k)}{v}" for k, v in sorted(p["params"].items()))
        out.append(p)
    return out


def pair_name(pair: dict) -> str:
    return f"pair:{pair['x']}x{pair['y']}@{pair['scene']}"


def _abbrev(key: str) -> str:
    return {"cfl_factor": "C", "boundary_spacing_ratio": "beta", "shepard_interval_steps": "shep",
            "artificial_viscosity_alpha": "alpha", "sound_speed_factor": "cf", "integrator": "",
            "height_over_dx": "Hdx"}[key]


def _cost(spec: dict, physics: dict, stab: dict) -> float:
    """Rough relative cost (for longest-first scheduling)."""
    p = _physics_for(physics, spec["params"])
    f = p["sound_speed_factor"] / max(p["cfl_factor"], 1e-3)
    base = {"tank": 1.0, "dambreak": 0.2, "flume": 2.0}[spec["scene"]]
    if spec["scene"] == "flume":
        r = float(spec["params"].get("height_over_dx", stab["scenes"]["flume"]["height_over_dx"]))
        base *= (r / stab["scenes"]["flume"]["height_over_dx"]) ** 3
    if p["integrator"] == "verlet":
        base *= 0.5
    return base * f


# =========================================================================== the sweep
def _worker_init() -> None:
    import numba

    numba.set_num_threads(1)
    logging.getLogger("surfsph.solver").setLevel(logging.ERROR)  # Mach warnings: max Mach is in the table


def _run_spec(args):
    spec, physics, scenes, wall_limit = args
    try:
        return run_one(spec, physics, scenes, wall_limit)
    except Exception as exc:  # a crash of one point is a result, not the end of the sweep
        row = {k: "" for k in CSV_FIELDS}
        row.update(run_id=spec["run_id"], scene=spec["scene"], sweeps=";".join(spec["sweeps"]),
                   message=f"{type(exc).__name__}: {exc}", detector="exception")
        row["_hint"] = "unstable"
        row["failure_time_s"] = math.nan
        return row


def run_sweep(config: dict, output_dir, *, workers: int | None = None, only: list[str] | None = None) -> dict:
    """Run the configured sweep; write stability.csv, envelope.json and the PNGs into ``output_dir``.

    Returns {"rows": [...], "files": [...], "envelope": {...}}.  Runs in ``workers`` processes
    with one Numba thread each (small 2D scenes are fastest on one thread).
    """
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing as mp

    stab = config["stability"]
    physics = config["physics"]
    output_dir = Path(output_dir)
    specs = plan_runs(stab, physics)
    if only:
        specs = [s for s in specs if s["scene"] in only]
    specs.sort(key=lambda s: -_cost(s, physics, stab))
    workers = max(1, int(workers or stab["workers"]))
    log.info("stability sweep: %d runs on %d worker(s)", len(specs), workers)
    jobs = [(s, physics, stab["scenes"], stab["run_wall_limit_s"]) for s in specs]
    rows = []
    t0 = time.perf_counter()
    # one Numba thread per worker via numba.set_num_threads in _worker_init; never through
    # os.environ: numba re-reads NUMBA_NUM_THREADS and refuses a change once its threads run
    if workers == 1:
        _worker_init()
        results = map(_run_spec, jobs)
        pool = None
    else:
        from concurrent.futures import as_completed

        pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                   initializer=_worker_init)
        results = (f.result() for f in as_completed([pool.submit(_run_spec, j) for j in jobs]))
    try:
        for row in results:
            row["outcome"], row["reason"] = classify(row, stab["tolerances"])
            rows.append(row)
            log.info("[%d/%d] %s: %s %s (%.1f s wall)", len(rows), len(specs), row["run_id"], row["outcome"],
                     row["reason"], float(row["wall_s"] or 0))
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    rows.sort(key=lambda r: r["run_id"])
    log.info("stability sweep done in %.0f s wall", time.perf_counter() - t0)
    files = write_outputs(rows, stab, physics, output_dir)
    return {"rows": rows, "files": files, "envelope": measured_envelope(rows, physics)}


def _fmt(v):
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.6g}"
    return v


def write_csv(rows: list[dict], path) -> None:
    from .atomic import atomic_path

    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_FIELDS, extrasaction="ignore", lineterminator="\n")
    w.writeheader()
    for r in rows:
        w.writerow({k: _fmt(r.get(k, "")) for k in CSV_FIELDS})
    with atomic_path(path) as tmp:
        tmp.write_text(buf.getvalue())


def read_csv(path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def measured_envelope(rows: list[dict], physics: dict) -> dict:
    """For each swept parameter: the values run, and the contiguous range around the default within
    which no run of the one-at-a-time sweep of that parameter was unstable (per scene and overall)."""
    out = {}
    for key in PARAMETERS:
        sweep_rows = [r for r in rows if key in str(r["sweeps"]).split(";") or r["sweeps"] == "baseline"
                      or "baseline" in str(r["sweeps"]).split(";")]
        per_scene = {}
        for scene in SCENES:
            rs = [r for r in sweep_rows if r["scene"] == scene and
                  (key in str(r["sweeps"]).split(";") or "baseline" in str(r["sweeps"]).split(";"))]
            if not any(key in str(r["sweeps"]).split(";") for r in rs):
                continue
            vals = {}
            for r in rs:
                v = r[key]
                vals.setdefault(_key(v), []).append(r["outcome"])
            per_scene[scene] = {str(k): sorted(set(v)) for k, v in sorted(vals.items(), key=lambda kv: _sortkey(kv[0]))}
        if not per_scene:
            continue
        stable_everywhere = None
        for scene, vals in per_scene.items():
            ok = {k for k, outs in vals.items() if "unstable" not in outs and "budget_exceeded" not in outs}
            stable_everywhere = ok if stable_everywhere is None else stable_everywhere & ok
        out[key] = {"per_scene": per_scene, "stable_in_all_scenes": sorted(stable_everywhere or [], key=_sortkey),
                    "accurate_in_all_scenes": sorted(_accurate_everywhere(per_scene), key=_sortkey)}
    return out


def _accurate_everywhere(per_scene):
    acc = None
    for vals in per_scene.values():
        ok = {k for k, outs in vals.items() if outs == ["stable_accurate"]}
        acc = ok if acc is None else acc & ok
    return acc or set()


def _key(v):
    try:
        f = float(v)
        return f"{f:g}"
    except (TypeError, ValueError):
        return str(v)


def _sortkey(v):
    try:
        return (0, float(v), "")
    except (TypeError, ValueError):
        return (1, 0.0, str(v))


# =========================================================================== figures
_COLOURS = {"stable_accurate": "#3a9d4a", "stable_inaccurate": "#f0b429", "unstable": "#d64545",
            "budget_exceeded": "#9e9e9e"}
_SHORT = {"volume drift": "vol", "density variation": "Δρ", "penetration/dx": "pen", "hydrostatic pressure": "p",
          "surface drop/dx": "surf", "front |Z - Z_MM|": "front", "wave height": "H", "celerity": "c",
          "no wave record in the window": "noH"}


def _cell_text(r: dict) -> str:
    if r["outcome"] == "unstable":
        t = r.get("failure_time_s", "")
        try:
            return f"{r['detector']}\nt={float(t):.3g}s"
        except (TypeError, ValueError):
            return str(r["detector"])
    if r["outcome"] == "stable_inaccurate":
        labels = []
        for part in str(r["reason"]).split("; "):
            for k, s in _SHORT.items():
                if part.startswith(k):
                    labels.append(s)
        return ",".join(labels)
    if r["outcome"] == "budget_exceeded":
        return "budget"
    return "ok"


def heatmap(rows: list[dict], pair: dict, physics: dict, stab: dict, path) -> None:
    """Outcome of every (x, y) point of a pair on its scene: colour = class, text = what failed."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    from .atomic import atomic_path

    xk, yk, scene = pair["x"], pair["y"], pair["scene"]
    xs = [_key(v) for v in stab["sweeps"][xk]["values"]]
    ys = [_key(v) for v in stab["sweeps"][yk]["values"]]
    grid = {}
    name = pair_name(pair)
    for r in rows:  # only this pair's points (every other parameter at its default)
        if r["scene"] == scene and name in str(r["sweeps"]).split(";"):
            grid[(_key(r[xk]), _key(r[yk]))] = r
    fig, ax = plt.subplots(figsize=(1.2 * len(xs) + 2.5, 0.9 * len(ys) + 2.0))
    for j, vy in enumerate(ys):
        for i, vx in enumerate(xs):
            r = grid.get((vx, vy))
            colour = _COLOURS[r["outcome"]] if r else "white"
            ax.add_patch(plt.Rectangle((i - 0.5, j - 0.5), 1, 1, facecolor=colour, edgecolor="white", lw=2))
            if r:
                ax.text(i, j, _cell_text(r), ha="center", va="center", fontsize=7)
    ax.set_xlim(-0.5, len(xs) - 0.5)
    ax.set_ylim(-0.5, len(ys) - 0.5)
    ax.set_xticks(range(len(xs)), xs)
    ax.set_yticks(range(len(ys)), ys)
    ax.set_xlabel(xk)
    ax.set_ylabel(yk)
    d = (_key(physics[xk]), _key(physics[yk]))
    if d[0] in xs and d[1] in ys:
        ax.plot(xs.index(d[0]), ys.index(d[1]), marker="s", ms=30, mfc="none", mec="black", mew=1.5)
    ax.set_title(f"{scene}: outcome vs {xk} and {yk}\n(black box: the defaults)", fontsize=9)
    ax.legend(handles=[Patch(color=c, label=k) for k, c in _COLOURS.items()], loc="upper left",
              bbox_to_anchor=(1.01, 1.0), fontsize=8)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def envelope_chart(rows: list[dict], stab: dict, physics: dict, path) -> None:
    """One panel per swept parameter: outcome per (scene, value) of the one-at-a-time sweeps."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Patch

    from .atomic import atomic_path

    keys = [k for k in stab["sweeps"] if stab["sweeps"][k]["scenes"]]
    fig, axes = plt.subplots(len(keys), 1, figsize=(10, 1.3 + 1.0 * sum(len(stab["sweeps"][k]["scenes"]) for k in keys)),
                             squeeze=False, gridspec_kw={"height_ratios": [len(stab["sweeps"][k]["scenes"]) for k in keys]})
    for ax, key in zip(axes[:, 0], keys):
        values = [_key(v) for v in stab["sweeps"][key]["values"]]
        scenes = stab["sweeps"][key]["scenes"]
        for j, scene in enumerate(scenes):
            for i, v in enumerate(values):
                match = [r for r in rows if r["scene"] == scene and _key(r[key]) == v
                         and (key in str(r["sweeps"]).split(";"))]
                # a one-at-a-time point: every other swept parameter at its default
                match = [r for r in match if all(_same(r[o], physics[o]) for o in PHYSICS_PARAMETERS if o != key)
                         and (scene != "flume" or key == "height_over_dx"
                              or _same(r["height_over_dx"], stab["scenes"]["flume"]["height_over_dx"]))]
                r = match[0] if match else None
                ax.add_patch(plt.Rectangle((i - 0.5, j - 0.5), 1, 1, edgecolor="white", lw=2,
                                           facecolor=_COLOURS[r["outcome"]] if r else "white"))
                if r:
                    ax.text(i, j, _cell_text(r), ha="center", va="center", fontsize=6.5)
        ax.set_xlim(-0.5, len(values) - 0.5)
        ax.set_ylim(-0.5, len(scenes) - 0.5)
        ax.set_xticks(range(len(values)), values, fontsize=8)
        ax.set_yticks(range(len(scenes)), scenes, fontsize=8)
        ax.set_title(key, fontsize=9, loc="left")
    fig.legend(handles=[Patch(color=c, label=k) for k, c in _COLOURS.items()], loc="lower center", ncol=4, fontsize=8)
    fig.suptitle("Stability envelope: one-at-a-time sweeps around the defaults", fontsize=10)
    fig.tight_layout(rect=(0, 0.04, 1, 0.97))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)


def heatmap_name(pair: dict) -> str:
    return f"heatmap_{pair['x']}__{pair['y']}_{pair['scene']}.png"


def output_names(stab: dict) -> list[str]:
    """The files `surfsph stability` writes into its output directory (the rule's outputs)."""
    return ["stability.csv", "envelope.json", "envelope.png"] + [heatmap_name(p) for p in stab["pairs"]]


def write_outputs(rows: list[dict], stab: dict, physics: dict, output_dir) -> list[Path]:
    from .atomic import write_text_atomic

    output_dir = Path(output_dir)
    output_dir.mkdir(parents=True, exist_ok=True)
    files = []
    for pair in stab["pairs"]:
        p = output_dir / heatmap_name(pair)
        heatmap(rows, pair, physics, stab, p)
        files.append(p)
    p = output_dir / "envelope.png"
    envelope_chart(rows, stab, physics, p)
    files.append(p)
    p = output_dir / "envelope.json"
    counts = {k: sum(r["outcome"] == k for r in rows) for k in OUTCOMES}
    write_text_atomic(p, json.dumps({"runs": len(rows), "outcomes": counts, "physics_defaults": physics,
                                     "wall_s_total": float(sum(float(r["wall_s"] or 0) for r in rows)),
                                     "parameters": measured_envelope(rows, physics)}, indent=2))
    files.append(p)
    p = output_dir / "stability.csv"  # last: the rule's first output
    write_csv(rows, p)
    files.append(p)
    return files


def replot(config: dict, output_dir) -> list[Path]:
    """Rewrite envelope.json and the figures from an existing stability.csv (no simulation)."""
    output_dir = Path(output_dir)
    rows = read_csv(output_dir / "stability.csv")
    return write_outputs(rows, config["stability"], config["physics"], output_dir)
