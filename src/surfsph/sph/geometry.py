"""Geometry helpers: fluid lattices and boundary particles on planes, height fields and pistons.

Positions follow the engine's convention: (n, d) with the vertical last; 2D is (x, z).
"""

from __future__ import annotations

import numpy as np


def _axis(lo: float, hi: float, spacing: float, offset: float = 0.5) -> np.ndarray:
    """Points lo + (i + offset)·spacing that lie inside [lo, hi]."""
    n = int(np.floor((hi - lo) / spacing - offset + 1e-9)) + 1
    pts = lo + (np.arange(max(n, 0)) + offset) * spacing
    return pts[pts <= hi + 1e-12]


def fill_fluid(particle_spacing_m: float, x_range, z_top_m: float, bed_fn=None, y_range=None,
               z_bottom_m: float = 0.0) -> np.ndarray:
    """Lattice of fluid particles below ``z_top_m`` (the still-water level), above the bed, inside walls.

    The lattice hangs from the free surface: layers at z_top − (k + ½)dx, so the particles' volumes
    fill exactly up to z_top.  x (and y) from the wall + dx/2.  A point is kept when it lies at least
    dx/2 above the bed z_b(x, y) (``bed_fn`` vectorised; None → flat floor at ``z_bottom_m``).
    """
    dx = particle_spacing_m
    xs = _axis(x_range[0], x_range[1], dx)
    zs = z_top_m - (np.arange(int(np.floor((z_top_m - z_bottom_m) / dx + 1e-9))) + 0.5) * dx
    if y_range is None:
        X, Z = np.meshgrid(xs, zs, indexing="ij")
        bed = bed_fn(X, np.zeros_like(X)) if bed_fn else np.full_like(X, z_bottom_m)
        keep = Z >= bed + 0.5 * dx - 1e-12
        return np.column_stack([X[keep], Z[keep]])
    ys = _axis(y_range[0], y_range[1], dx)
    X, Y, Z = np.meshgrid(xs, ys, zs, indexing="ij")
    bed = bed_fn(X, Y) if bed_fn else np.full_like(X, z_bottom_m)
    keep = Z >= bed + 0.5 * dx - 1e-12
    return np.column_stack([X[keep], Y[keep], Z[keep]])


def height_field_boundary(boundary_spacing_m: float, x_range, bed_fn, y_range=None,
                          z_max_m: float | None = None, y_line_m: float = 0.0) -> np.ndarray:
    """Boundary particles on a bed z_b(x, y) at spacing d_b in plan (2D: along x at y = y_line_m).

    On a slope of angle θ the spacing along the surface is d_b / cos θ (1.6 % more on 1:17, 12 % on 1:2).
    Points where the bed is above ``z_max_m`` (dry ground out of the fluid's reach) are left out.
    """
    db = boundary_spacing_m
    xs = np.arange(x_range[0], x_range[1] + 0.5 * db, db)
    if y_range is None:
        z = bed_fn(xs, np.full_like(xs, y_line_m))
        keep = np.ones_like(xs, dtype=bool) if z_max_m is None else z <= z_max_m
        return np.column_stack([xs[keep], z[keep]])
    ys = np.arange(y_range[0], y_range[1] + 0.5 * db, db)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    Z = bed_fn(X, Y)
    keep = np.ones_like(X, dtype=bool) if z_max_m is None else Z <= z_max_m
    return np.column_stack([X[keep], Y[keep], Z[keep]])


def vertical_wall_x(x_m: float, boundary_spacing_m: float, z_range, y_range=None, bed_fn=None,
                    y_line_m: float = 0.0, below_bed_m: float = 0.0) -> np.ndarray:
    """Boundary particles on the plane x = x_m from the bed (or z_range[0]) up to z_range[1].

    With a bed, the wall starts ``below_bed_m`` under it (overlap into the solid, see scene.py).
    """
    db = boundary_spacing_m
    zs = np.arange(z_range[0] - below_bed_m, z_range[1] + 0.5 * db, db)
    if y_range is None:
        z_bed = float(bed_fn(np.array([x_m]), np.array([y_line_m]))[0]) if bed_fn else z_range[0]
        zs = zs[zs >= z_bed - below_bed_m - 1e-12]
        return np.column_stack([np.full_like(zs, x_m), zs])
    ys = np.arange(y_range[0], y_range[1] + 0.5 * db, db)
    Y, Z = np.meshgrid(ys, zs, indexing="ij")
    if bed_fn is not None:
        keep = Z >= bed_fn(np.full_like(Y, x_m), Y) - below_bed_m - 1e-12
        Y, Z = Y[keep], Z[keep]
    return np.column_stack([np.full(Y.size, x_m), Y.ravel(), Z.ravel()])


def vertical_wall_y(y_m: float, boundary_spacing_m: float, x_range, z_top_m: float, bed_fn,
                    below_bed_m: float = 0.0) -> np.ndarray:
    """Boundary particles on the side wall y = y_m (3D), from ``below_bed_m`` under the bed up to ``z_top_m``."""
    db = boundary_spacing_m
    xs = np.arange(x_range[0], x_range[1] + 0.5 * db, db)
    out = []
    for x in xs:
        zb = float(bed_fn(np.array([x]), np.array([y_m]))[0])
        zs = np.arange(zb - below_bed_m, z_top_m + 0.5 * db, db)
        out.append(np.column_stack([np.full_like(zs, x), np.full_like(zs, y_m), zs]))
    return np.concatenate(out) if out else np.zeros((0, 3))


def box_walls_2d(boundary_spacing_m: float, width_m: float, height_m: float,
                 overhang_m: float = 0.0) -> np.ndarray:
    """Boundary particles on the floor z = 0 and the walls x = 0, x = width of a 2D tank.

    ``overhang_m`` (use the support radius 2h): the floor continues this far beyond each wall and each
    wall this far below the floor.  A Monaghan-Kajtar wall pushes only normal to itself where it is
    complete within the kernel support; without the overlap a fluid particle in a bottom corner sees
    only half of each wall and is pulled into the corner by the truncated-kernel pressure term
    ((−21.9, −21.1) m/s² at t = 0 in the 1 m × 0.5 m tank at dx = 0.02; docs/validation.md).
    """
    db = boundary_spacing_m
    n_over = int(round(overhang_m / db)) if overhang_m > 0 else 0
    xs = np.arange(-n_over, int(round(width_m / db)) + n_over + 1) * db
    zs = np.arange(1 - n_over, int(round(height_m / db)) + 1) * db
    floor = np.column_stack([xs, np.zeros_like(xs)])
    left = np.column_stack([np.zeros_like(zs), zs])
    right = np.column_stack([np.full_like(zs, width_m), zs])
    return np.concatenate([floor, left, right])


def box_walls_3d(boundary_spacing_m: float, length_m: float, width_m: float, height_m: float) -> np.ndarray:
    """Boundary particles on the floor and the four walls of a 3D box tank [0, L] × [0, W] × [0, H]."""
    db = boundary_spacing_m
    xs = np.arange(0.0, length_m + 0.5 * db, db)
    ys = np.arange(0.0, width_m + 0.5 * db, db)
    zs = np.arange(db, height_m + 0.5 * db, db)
    X, Y = np.meshgrid(xs, ys, indexing="ij")
    parts = [np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])]
    for x in (0.0, length_m):
        Y2, Z2 = np.meshgrid(ys, zs, indexing="ij")
        parts.append(np.column_stack([np.full(Y2.size, x), Y2.ravel(), Z2.ravel()]))
    inner_x = xs[1:-1]
    for y in (0.0, width_m):
        X2, Z2 = np.meshgrid(inner_x, zs, indexing="ij")
        parts.append(np.column_stack([X2.ravel(), np.full(X2.size, y), Z2.ravel()]))
    return np.concatenate(parts)


def fill_fluid_conforming(particle_spacing_m: float, x_range, z_top_m: float, bed_fn, y_range=None):
    """Fluid columns that fit the bed exactly: returns (positions, volumes).

    Each lattice column (x, y) of depth D = z_top − z_b(x, y) holds N = round(D/dx) particles at
    z_k = z_b + (k + ½) D/N with volume dx^(d−1) · D/N, so the lowest particle sits half a (local)
    spacing above the bed and the top one half a spacing below still water, wherever the bed is.
    A lattice hung from the surface instead leaves gaps of up to 1.5 dx over a sloping bed; the
    truncated kernel then pulls the bottom layer down and the fluid falls onto the bed at the start.
    Columns shallower than dx/2 get no particle.
    """
    dx = particle_spacing_m
    xs = _axis(x_range[0], x_range[1], dx)
    if y_range is None:
        cols_x = xs
        cols_y = np.zeros_like(xs)
    else:
        ys = _axis(y_range[0], y_range[1], dx)
        X, Y = np.meshgrid(xs, ys, indexing="ij")
        cols_x, cols_y = X.ravel(), Y.ravel()
    bed = np.asarray(bed_fn(cols_x, cols_y), dtype=np.float64)
    depth = z_top_m - bed
    n_layers = np.where(depth > 0, np.rint(depth / dx), 0).astype(np.int64)
    keep = n_layers > 0
    cols_x, cols_y, bed, depth, n_layers = cols_x[keep], cols_y[keep], bed[keep], depth[keep], n_layers[keep]
    dz = depth / n_layers
    col = np.repeat(np.arange(n_layers.size), n_layers)
    first = np.cumsum(n_layers) - n_layers
    k = np.arange(col.size) - first[col]
    z = bed[col] + (k + 0.5) * dz[col]
    volumes = dx ** (1 if y_range is None else 2) * dz[col]
    if y_range is None:
        return np.column_stack([cols_x[col], z]), volumes
    return np.column_stack([cols_x[col], cols_y[col], z]), volumes
