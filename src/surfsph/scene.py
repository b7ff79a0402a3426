"""The Drønen (2002) bar / rip-channel scene as SPH particles (issue 4; seed §III–IV).

Everything geometric comes from the case config through the bathymetry stage's bed function
(``surfsph.bathymetry``), the single source of truth shared with the probe layout.

* Fluid: columns on a lattice at spacing dx, each filled from the bed to still water with
  round(depth/dx) evenly spaced particles (geometry.fill_fluid_conforming), inside the walls,
  shoreward of the piston's mean position.
* Boundary (Monaghan–Kajtar particles at d_b = dx/β): the bed (bar faces included) from behind
  the piston's rearmost position to the domain end, the side walls y = 0 and y = W (3D), and a
  short back wall at the domain end; all only up to ``beach_top_above_swl_m`` above still water —
  none on dry ground beyond the fluid's reach.  The domain ends where the beach reaches that height.
* Piston: a moving plane of boundary particles at x = x_p(t) (Biesel stroke, ramp, optional Madsen
  second order), from the floor to the same top.
* 2D (x–z) versions along a cross-shore line y = line_y_m use the bed profile on that line.
"""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from .bathymetry import bed_elevation_grid, bed_parameters, domain_x_end, still_water_level
from .piston import PistonMotion
from .sph import geometry
from .sph.solver import Simulation, SolverSettings, Walls, hydrostatic_density


@dataclass
class Scene:
    """A built scene: the simulation plus what the run needs to know about it."""

    simulation: Simulation
    piston: PistonMotion
    still_water_level_m: float
    particle_spacing_m: float
    dim: int
    counts: dict
    bed_fn: object

    def describe(self) -> str:
        return json.dumps(self.counts, indent=2)


def _bed_function(case_cfg: dict):
    params = bed_parameters(case_cfg)
    if case_cfg["dimensions"] == 2:
        line_y = float(case_cfg["line_y_m"])

        def bed_fn(x, y=None):
            x = np.asarray(x, dtype=np.float64)
            return bed_elevation_grid(x, np.full_like(x, line_y), params)
    else:
        def bed_fn(x, y):
            return bed_elevation_grid(x, y, params)
    return bed_fn


def build_scene(case_cfg: dict, particle_spacing_m: float, *, sample_interval_s: float | None = None) -> Scene:
    """Particles, boundaries, piston and walls of a case at particle spacing ``particle_spacing_m``."""
    dim = int(case_cfg["dimensions"])
    dx = float(particle_spacing_m)
    geo, waves, physics = case_cfg["geometry"], case_cfg["waves"], case_cfg["physics"]
    swl = still_water_level(case_cfg)
    depth = swl  # the offshore flat is the tank floor, z = 0
    x_end = domain_x_end(case_cfg)
    width = geo["tank_width_m"]
    top = swl + geo["beach_top_above_swl_m"]
    bed_fn = _bed_function(case_cfg)
    piston = PistonMotion(waves["height_m"], waves["period_s"], depth, ramp_periods=waves["ramp_periods"],
                          second_order=waves["second_order"], gravity_m_s2=physics["gravity_m_s2"],
                          mean_x_m=waves["piston_x_m"])
    settings = SolverSettings.from_config(physics, dim, dx, depth_m=depth,
                                          fall_height_m=depth + 0.5 * waves["height_m"],
                                          still_water_level_m=swl)
    h2 = settings.support_radius_m
    db = dx / settings.boundary_spacing_ratio
    x_piston = waves["piston_x_m"]
    x_back = x_piston - piston.max_excursion_m - h2  # bed reaches behind the paddle's rearmost position

    # Every boundary surface runs on 2h past its ends (into the solid or behind the next wall):
    # a Monaghan-Kajtar wall pushes only normal to itself where it is complete within the kernel
    # support, so without the overlap the ends of the side walls push fluid at the wall/bed
    # corners down into the bed (seen at the shoreline corners before this overlap).
    x_far = x_end + h2
    # analytic walls (physics.boundary_model) act through the planes and the bed height field below;
    # the boundary particles are then not built at all
    particles = settings.boundary_model == "particles"
    if dim == 3:
        fluid, volume = geometry.fill_fluid_conforming(dx, (x_piston, x_end), swl, bed_fn, y_range=(0.0, width))
        if particles:
            bed = geometry.height_field_boundary(db, (x_back, x_far), bed_fn, y_range=(-h2, width + h2),
                                                 z_max_m=top)
            walls_y = [geometry.vertical_wall_y(y, db, (x_back, x_far), top, bed_fn, below_bed_m=h2)
                       for y in (0.0, width)]
            back = geometry.vertical_wall_x(x_end, db, (0.0, top + 0.1), y_range=(-h2, width + h2),
                                            bed_fn=bed_fn, below_bed_m=h2)
            # in the solver's storage type (physics.boundary_position_precision), so that the
            # float64 build copy is gone before the simulation allocates its work arrays
            fixed = np.concatenate([bed, *walls_y, back]).astype(settings.boundary_position_dtype, copy=False)
            del bed, walls_y, back  # (the build's peak memory: one copy of the walls)
            piston_particles = geometry.vertical_wall_x(x_piston, db, (-h2, top), y_range=(-h2, width + h2))
        else:
            fixed = piston_particles = np.zeros((0, 3))
        lower = [x_back - h2, -2 * h2, -2 * h2]
        upper = [x_far + h2, width + 2 * h2, top + 0.3]
        planes = np.array([
            [x_piston, 0, 0, 1.0, 0, 0],   # piston (moves)
            [0, 0, 0, 0, 1.0, 0],          # side wall y = 0
            [0, width, 0, 0, -1.0, 0],     # side wall y = W
            [x_end, 0, 0, -1.0, 0, 0],     # back wall
        ])
        bx = np.arange(x_back, x_far + 0.5 * dx, 0.5 * dx)
        by = np.arange(0.0, width + 0.25 * dx, 0.5 * dx)
        bed_heights = bed_fn(bx[:, None], by[None, :])
        walls = Walls(planes=planes, bed_heights=np.ascontiguousarray(bed_heights), bed_origin_x=float(bx[0]),
                      bed_origin_y=0.0, bed_spacing=0.5 * dx, moving_plane_rows=(0,))
    else:
        bed2 = lambda x, y: bed_fn(x)  # noqa: E731
        fluid, volume = geometry.fill_fluid_conforming(dx, (x_piston, x_end), swl, bed2)
        if particles:
            bed = geometry.height_field_boundary(db, (x_back, x_far), bed2, z_max_m=top)
            back = geometry.vertical_wall_x(x_end, db, (0.0, top + 0.1), bed_fn=bed2, below_bed_m=h2)
            fixed = np.concatenate([bed, back]).astype(settings.boundary_position_dtype, copy=False)
            del bed, back
            piston_particles = geometry.vertical_wall_x(x_piston, db, (-h2, top))
        else:
            fixed = piston_particles = np.zeros((0, 2))
        lower = [x_back - h2, -2 * h2]
        upper = [x_far + h2, top + 0.3]
        planes = np.array([[x_piston, 0, 1.0, 0], [x_end, 0, -1.0, 0]])
        bx = np.arange(x_back, x_far + 0.5 * dx, 0.5 * dx)
        walls = Walls(planes=planes, bed_heights=np.ascontiguousarray(bed_fn(bx)[:, None]),
                      bed_origin_x=float(bx[0]), bed_origin_y=0.0, bed_spacing=0.5 * dx, moving_plane_rows=(0,))

    rho = hydrostatic_density(fluid[:, -1], swl, settings)
    mass = rho * volume
    del volume
    fluid_volume_m3 = float(np.sum(mass / rho))
    n_fluid, n_fixed = int(fluid.shape[0]), int(fixed.shape[0])
    # the arrays are handed over (copy_inputs=False): the simulation reorders them in place
    sim = Simulation(settings, fluid, np.zeros_like(fluid), rho, mass, fixed, lower, upper,
                     moving_boundary_positions=piston_particles,
                     moving_boundary_displacement=lambda t: piston.displacement(t, dim),
                     walls=walls, sample_interval_s=sample_interval_s,
                     settling_duration_s=case_cfg["run"]["settling_duration_s"],
                     settling_damping_time_s=case_cfg["run"]["settling_damping_time_s"], copy_inputs=False)
    del fluid, rho, mass, fixed
    counts = {
        "dimensions": dim, "particle_spacing_m": dx, "smoothing_length_m": settings.smoothing_length_m,
        "n_fluid": n_fluid, "n_fixed_boundary": n_fixed,
        "n_piston": int(piston_particles.shape[0]), "still_water_level_m": swl, "domain_x_end_m": x_end,
        "reference_sound_speed_m_s": settings.reference_sound_speed_m_s,
        "piston_stroke_m": piston.stroke_m, "piston_height_to_stroke": piston.height_to_stroke,
        "wavelength_offshore_m": piston.wavelength_m, "fluid_volume_m3": fluid_volume_m3,
        "cells": [int(v) for v in sim.grid.shape], "cell_size_m": sim.grid.cell_size_m,
    }
    if dim == 2:
        counts["line_y_m"] = float(case_cfg["line_y_m"])
    return Scene(simulation=sim, piston=piston, still_water_level_m=swl, particle_spacing_m=dx, dim=dim,
                 counts=counts, bed_fn=bed_fn)


def estimate_fluid_count(case_cfg: dict, particle_spacing_m: float) -> int:
    """Fluid particle count without building the scene (water volume / dx^d on the bed grid)."""
    dx = particle_spacing_m
    swl = still_water_level(case_cfg)
    x_end = domain_x_end(case_cfg)
    bed_fn = _bed_function(case_cfg)
    xs = np.arange(0.5 * dx, x_end, dx)
    if case_cfg["dimensions"] == 2:
        depth = np.clip(swl - bed_fn(xs) - 0.5 * dx, 0, None)
        return int(np.sum(np.floor(depth / dx + 0.5)))
    ys = np.arange(0.5 * dx, case_cfg["geometry"]["tank_width_m"], dx)
    depth = np.clip(swl - bed_fn(xs[:, None], ys[None, :]) - 0.5 * dx, 0, None)
    return int(np.sum(np.floor(depth / dx + 0.5)))
