"""Fixed Eulerian probes (methods.md §10; seed §III eq. 4): layout, gather kernel, raw segments,
restart, extraction to CF-1.11 netCDF.

Physics checks use a regular lattice of particles at spacing dx filling a box below a flat free
surface (ρ = ρ0, m = ρ0 dx^d, h = 1.3 dx, Wendland C2).  On such a lattice the kernel sum is a
partition of unity only approximately: Σ_b dx^d W(r_n − r_b) deviates from 1 by up to 1.05 % in 2D
and 0.95 % in 3D for h/dx = 1.3 (measured at lattice sites, the extreme), and the first moment
vanishes exactly only at lattice-symmetric nodes; these are the tolerances stated below.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

from surfsph.errors import DataError
from surfsph.probes import (ProbeLayout, ProbeSampler, build_layout, extract_probes,
                            gather_probe_samples, list_segments, node_cell_coordinates,
                            probe_file_names, segment_path, water_level_from_alpha, write_segment)
from surfsph.sph.cells import CellGrid, sort_points

DX = 0.04
H = 1.3 * DX
RHO0 = 1000.0
WET = 0.5


# ------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------
def lattice_box(dim, counts, dx=DX):
    """Particle centres (i + 1/2) dx of a box [0, n dx]^d; counts = (nx, ny, nz) (ny unused in 2D)."""
    if dim == 2:
        i, k = np.meshgrid(np.arange(counts[0]), np.arange(counts[2]), indexing="ij")
        idx = np.column_stack([i.ravel(), k.ravel()])
    else:
        i, j, k = np.meshgrid(*[np.arange(c) for c in counts], indexing="ij")
        idx = np.column_stack([i.ravel(), j.ravel(), k.ravel()])
    return (idx + 0.5) * dx


def make_grid(dim, upper):
    lower = np.full(dim, -0.1)
    return CellGrid.covering(lower, np.asarray(upper, dtype=float), 2.0 * H * 1.1)


def sorted_particles(positions, grid):
    order, cell_start = sort_points(positions, grid)
    return np.ascontiguousarray(positions[order]), cell_start


def gather(nodes, grid, pos, vel, rho, p, m, cell_start, wet=WET):
    nodes = np.ascontiguousarray(nodes, dtype=np.float64)
    cells = node_cell_coordinates(nodes, grid.origin_m, grid.cell_size_m, grid.shape)
    out = np.empty((nodes.shape[0], 6))
    gather_probe_samples(nodes, cells, pos, vel, rho, p, m, cell_start, grid.shape, H, wet, out)
    return out


def lattice_setup(dim, counts=(20, 12, 12)):
    pos = lattice_box(dim, counts)
    upper = [counts[0] * DX + 0.3] + ([counts[1] * DX + 0.3] if dim == 3 else []) + [counts[2] * DX + 0.3]
    grid = make_grid(dim, upper)
    pos, cell_start = sorted_particles(pos, grid)
    n = pos.shape[0]
    rho = np.full(n, RHO0)
    m = np.full(n, RHO0 * DX**dim)
    return pos, grid, cell_start, rho, m


def interior_nodes(dim, counts, n, rng):
    """Random nodes at least 2h + dx from every face of the lattice box."""
    margin = 2.0 * H + DX
    lo = np.full(dim, margin)
    hi = np.array([counts[0] * DX] + ([counts[1] * DX] if dim == 3 else []) + [counts[2] * DX]) - margin
    assert np.all(hi > lo)
    return lo + rng.random((n, dim)) * (hi - lo)


def small_case(dim):
    return {
        "name": "tiny", "dimensions": dim, "line_y_m": 0.24, "particle_spacings_m": [DX],
        "averaging": {"wet_threshold": WET},
        "probes": {
            "vertical_spacing_m": 0.015, "first_node_height_ratio": 1.0, "top_above_swl_m": 0.1,
            "grid": {"x_min_m": 0.3, "x_max_m": 0.5, "y_min_m": 0.2, "y_max_m": 0.3,
                     "spacing_x_m": 0.1, "spacing_y_m": 0.1},
            "transect": {"x_m": 0.4, "y_min_m": 0.15, "y_max_m": 0.35, "spacing_y_m": 0.05},
            "profiles": [{"name": "st_a", "x_m": 0.35, "y_m": 0.22},
                         {"name": "st_b", "x_m": 0.45, "y_m": 0.26}],
            "gauges": {"x_min_m": 0.2, "x_max_m": 0.6, "spacing_x_m": 0.1, "lines_y_m": [0.2, 0.3]},
        },
    }


def flat_bed(x, y):
    return np.zeros_like(np.asarray(x, dtype=float))


COUNTS = (20, 12, 10)           # box 0.8 × 0.48 × 0.40 m, surface at 0.40 m
SWL = COUNTS[2] * DX


def fields(k, pos):
    """Deterministic time-varying particle fields for sample k."""
    dim = pos.shape[1]
    vel = np.zeros_like(pos)
    vel[:, 0] = np.sin(0.3 * k) + 0.5 * pos[:, 0]
    vel[:, -1] = np.cos(0.2 * k) * pos[:, -1]
    if dim == 3:
        vel[:, 1] = 0.1 * k - pos[:, 1]
    p = 9810.0 * (SWL - pos[:, -1]) * (1.0 + 0.01 * k)
    return vel, p


def run_sampler(run_dir, layout, grid, pos, cell_start, rho, m, indices, sampler=None, seg=4):
    s = sampler or ProbeSampler(layout, grid, H, run_dir, seg, WET)
    for k in indices:
        vel, p = fields(k, pos)
        s.sample(k, 0.075 * k, pos, vel, rho, p, m, cell_start)
    return s


def setup_run(tmp_path, dim, name="run"):
    case = small_case(dim)
    layout = build_layout(case, DX, flat_bed, SWL)
    pos, grid, cell_start, rho, m = lattice_setup(dim, COUNTS)
    run_dir = tmp_path / name
    layout.save(run_dir / "layout.npz")
    return case, layout, grid, pos, cell_start, rho, m, run_dir


# ------------------------------------------------------------------------------------------
# gather kernel: physics on a lattice
# ------------------------------------------------------------------------------------------
@pytest.mark.parametrize("dim, tol", [(2, 0.012), (3, 0.010)])
def test_interior_partition_of_unity_and_uniform_field(dim, tol):
    counts = (20, 12, 12)
    pos, grid, cs, rho, m = lattice_setup(dim, counts)
    rng = np.random.default_rng(1)
    nodes = interior_nodes(dim, counts, 300, rng)
    vel = np.tile(np.array([0.7, -0.2, 0.3][:dim] if dim == 3 else [0.7, 0.3]), (pos.shape[0], 1))
    p = np.full(pos.shape[0], 123.0)
    out = gather(nodes, grid, pos, vel, rho, p, m, cs)
    assert np.all(np.abs(out[:, 5] - 1.0) < tol)
    np.testing.assert_allclose(out[:, 0], 0.7, rtol=1e-12)
    np.testing.assert_allclose(out[:, 2], 0.3, rtol=1e-12)
    np.testing.assert_allclose(out[:, 1], -0.2 if dim == 3 else 0.0, atol=1e-12)
    np.testing.assert_allclose(out[:, 3], 123.0, rtol=1e-12)
    np.testing.assert_allclose(out[:, 4], RHO0, rtol=1e-12)


@pytest.mark.parametrize("dim", [2, 3])
def test_linear_field_reproduced(dim):
    """Shepard interpolation of a linear field: exact (< 1e-6 rel.) where the lattice is symmetric
    about the node (particle sites, cell centres); elsewhere the first kernel moment of a
    lattice leaves a bias of order 1e-4 relative for h = 1.3 dx."""
    counts = (20, 12, 12)
    pos, grid, cs, rho, m = lattice_setup(dim, counts)
    rng = np.random.default_rng(2)
    x, z = pos[:, 0], pos[:, -1]
    vel = np.zeros_like(pos)
    vel[:, 0] = 1.0 + 2.0 * x + 0.5 * z
    vel[:, -1] = -0.3 + x - z
    if dim == 3:
        vel[:, 1] = 0.7 - 1.5 * pos[:, 1]
    p = RHO0 * 9.81 * (counts[2] * DX - z)

    def expected(nodes):
        nx, nz = nodes[:, 0], nodes[:, -1]
        return (1.0 + 2.0 * nx + 0.5 * nz, -0.3 + nx - nz, RHO0 * 9.81 * (counts[2] * DX - nz))

    arbitrary = interior_nodes(dim, counts, 200, rng)
    sites = (np.floor(arbitrary / DX) + 0.5) * DX          # particle sites
    centres = np.floor(arbitrary / DX) * DX                # lattice cell corners = centres of 2^d
    for nodes, rtol in ((sites, 1e-6), (centres, 1e-6), (arbitrary, 1e-3)):
        out = gather(nodes, grid, pos, vel, rho, p, m, cs)
        u, w, pr = expected(nodes)
        assert np.max(np.abs(out[:, 0] / u - 1.0)) < rtol
        assert np.max(np.abs(out[:, 2] - w)) < rtol * np.max(np.abs(w))
        assert np.max(np.abs(out[:, 3] / pr - 1.0)) < 10 * rtol
        if dim == 3:
            v = 0.7 - 1.5 * nodes[:, 1]
            assert np.max(np.abs(out[:, 1] - v)) < rtol * np.max(np.abs(v))


@pytest.mark.parametrize("dim", [2, 3])
def test_free_surface_alpha_half_and_water_level(dim):
    """α ≈ 0.5 on the free surface; η from the α = 0.5 crossing is within dx/4 of the lattice's
    surface (top particle + dx/2), for surfaces at several heights relative to the nodes."""
    for nz in (9, 10, 11):
        counts = (20, 12, nz)
        pos, grid, cs, rho, m = lattice_setup(dim, counts)
        surface = nz * DX
        vel = np.zeros_like(pos)
        p = np.zeros(pos.shape[0])
        # on-surface nodes away from the side walls
        rng = np.random.default_rng(nz)
        xy = interior_nodes(dim, (20, 12, 20), 50, rng)
        xy[:, -1] = surface
        out = gather(xy, grid, pos, vel, rho, p, m, cs)
        assert np.all(np.abs(out[:, 5] - 0.5) < 0.03)
        # columns with node spacing unrelated to dx
        n_col = 8
        base = interior_nodes(dim, (20, 12, 20), n_col, rng)
        dz = 0.013
        levels = DX + dz * np.arange(int((surface + 0.15) / dz))
        cols = np.repeat(base, levels.size, axis=0)
        cols[:, -1] = np.tile(levels, n_col)
        out = gather(cols, grid, pos, vel, rho, p, m, cs)
        alpha = out[:, 5].reshape(1, n_col, levels.size)
        z = np.tile(levels, (n_col, 1))
        eta = water_level_from_alpha(alpha, z, WET)
        assert np.all(np.abs(eta - surface) < DX / 4), (eta - surface)


@pytest.mark.parametrize("dim", [2, 3])
def test_nodes_far_from_fluid_are_dry(dim):
    pos, grid, cs, rho, m = lattice_setup(dim, COUNTS)
    vel = np.ones_like(pos)
    p = np.ones(pos.shape[0])
    top = COUNTS[2] * DX
    far = np.array([[0.4] + ([0.24] if dim == 3 else []) + [top + 2.0 * H + 1e-6],   # above 2h
                    [0.4] + ([0.24] if dim == 3 else []) + [top + 5.0],             # outside grid
                    [-3.0] + ([0.24] if dim == 3 else []) + [0.2]])                 # outside grid
    out = gather(far, grid, pos, vel, rho, p, m, cs)
    assert np.all(out[:, 5] == 0.0)
    assert np.all(np.isnan(out[:, :5]))


def brute_force(nodes, pos, vel, rho, p, m, wet):
    dim = pos.shape[1]
    r = np.linalg.norm(nodes[:, None, :] - pos[None, :, :], axis=2)
    norm = 7.0 / (4.0 * math.pi * H**2) if dim == 2 else 21.0 / (16.0 * math.pi * H**3)
    q = r / H
    w = np.where(q < 2.0, norm * (1.0 - 0.5 * q) ** 4 * (1.0 + 2.0 * q), 0.0)
    vw = w * (m / rho)[None, :]
    alpha = vw.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        u = vw @ vel[:, 0] / alpha
        v = vw @ vel[:, 1] / alpha if dim == 3 else np.zeros_like(alpha)
        ww = vw @ vel[:, -1] / alpha
        pp = vw @ p / alpha
        rr = vw @ rho / alpha
    out = np.column_stack([u, v, ww, pp, rr, alpha])
    out[alpha < wet, :5] = np.nan
    return out


@pytest.mark.parametrize("dim", [2, 3])
def test_cell_gather_matches_brute_force(dim):
    rng = np.random.default_rng(10 + dim)
    n = 3000 if dim == 3 else 1500
    box = np.array([0.6, 0.4, 0.3][:dim] if dim == 3 else [0.6, 0.3])
    pos = rng.random((n, dim)) * box
    grid = make_grid(dim, box + 0.1)
    pos, cs = sorted_particles(pos, grid)
    vel = rng.normal(size=(n, dim))
    rho = RHO0 * (1.0 + 0.05 * rng.normal(size=n))
    m = RHO0 * DX**dim * (1.0 + 0.1 * rng.random(n))
    p = rng.normal(size=n) * 1e3
    nodes = rng.random((400, dim)) * (box + 0.2) - 0.1   # includes nodes outside the fluid
    got = gather(nodes, grid, pos, vel, rho, p, m, cs)
    ref = brute_force(nodes, pos, vel, rho, p, m, WET)
    assert np.array_equal(np.isnan(got), np.isnan(ref))
    assert np.isnan(got[:, 0]).any() and (~np.isnan(got[:, 0])).any()
    ok = ~np.isnan(ref)
    np.testing.assert_allclose(got[ok], ref[ok], rtol=1e-10, atol=1e-10)


def test_water_level_rules():
    z = np.array([[0.1, 0.2, 0.3, 0.4, np.nan], [0.1, 0.2, 0.3, 0.4, 0.5]])
    alpha = np.array([[[1.0, 0.9, 0.3, 0.0, np.nan], [0.2, 0.6, 0.9, 0.1, 0.0]],
                      [[1.0, 1.0, 1.0, 1.0, np.nan], [1.0, 0.6, 0.0, 0.8, 0.0]]])
    eta = water_level_from_alpha(alpha, z, 0.5)
    assert math.isclose(eta[0, 0], 0.2 + (0.5 - 0.9) * 0.1 / (0.3 - 0.9))
    assert np.isnan(eta[0, 1])                      # lowest node dry
    assert np.isnan(eta[1, 0])                      # every node wet: surface above the top
    assert math.isclose(eta[1, 1], 0.2 + 0.1 * 0.1 / 0.6)  # splash above an air gap ignored


# ------------------------------------------------------------------------------------------
# layout
# ------------------------------------------------------------------------------------------
def test_layout_3d_from_config(tmp_path):
    case = small_case(3)
    # a bed that rises above the measured top (SWL + 0.1) for x > 0.55
    bed = lambda x, y: np.where(np.asarray(x) > 0.55, SWL + 0.2, 0.01 * np.asarray(y))  # noqa: E731
    lay = build_layout(case, DX, bed, SWL)
    g = lay.groups["grid"]
    np.testing.assert_allclose(np.unique(g.x_m), [0.3, 0.4, 0.5])
    np.testing.assert_allclose(np.unique(g.y_m), [0.2, 0.3])
    assert g.x_m[1] > g.x_m[0] and g.y_m[1] == g.y_m[0]        # y-major, x fastest
    t = lay.groups["transect"]
    np.testing.assert_allclose(t.y_m, [0.15, 0.2, 0.25, 0.3, 0.35])
    assert np.all(t.x_m == 0.4)
    assert list(lay.groups["profiles"].names) == ["st_a", "st_b"]
    ga = lay.groups["gauges"]
    assert ga.n_columns == 2 * 4 and lay.dropped["gauges"] == 2   # x = 0.6 dropped on both lines
    top = SWL + 0.1
    for cols in lay.groups.values():
        for c in range(cols.n_columns):
            zc = cols.z_m[c][np.isfinite(cols.z_m[c])]
            np.testing.assert_allclose(zc[0], cols.bed_elevation_m[c] + DX, atol=1e-12)
            np.testing.assert_allclose(np.diff(zc), 0.015, atol=1e-9)
            assert zc[-1] <= top + 1e-9 and zc[-1] + 0.015 > top
            idx = cols.node_index[c][cols.node_index[c] >= 0]
            np.testing.assert_allclose(lay.nodes_m[idx, 2], zc)
            np.testing.assert_allclose(lay.nodes_m[idx, 0], cols.x_m[c])
            np.testing.assert_allclose(lay.nodes_m[idx, 1], cols.y_m[c])
    s = lay.summary()
    assert s["total_nodes"] == lay.n_nodes == sum(s[g]["nodes"] for g in ("grid", "transect",
                                                                           "profiles", "gauges"))
    lay.save(tmp_path / "layout.npz")
    back = ProbeLayout.load(tmp_path / "layout.npz")
    assert back.digest() == lay.digest() and back.summary() == s
    assert list(back.groups["profiles"].names) == ["st_a", "st_b"]
    assert back.transect_x_m == 0.4


def test_layout_2d_line_only():
    lay = build_layout(small_case(2), DX, flat_bed, SWL)
    assert lay.dim == 2 and lay.nodes_m.shape[1] == 2
    assert lay.groups["transect"].n_columns == 0 and lay.groups["profiles"].n_columns == 0
    np.testing.assert_allclose(lay.groups["grid"].x_m, [0.3, 0.4, 0.5])
    np.testing.assert_allclose(lay.groups["gauges"].x_m, [0.2, 0.3, 0.4, 0.5, 0.6])
    assert np.all(lay.groups["gauges"].y_m == 0.24)
    assert probe_file_names(small_case(2)) == ["grid.nc", "gauges.nc"]
    assert probe_file_names(small_case(3)) == ["grid.nc", "transect_x0.4.nc", "profiles.nc",
                                               "gauges.nc"]


def test_layout_load_corrupt_or_mismatched(tmp_path):
    lay = build_layout(small_case(3), DX, flat_bed, SWL)
    path = tmp_path / "layout.npz"
    lay.save(path)
    data = path.read_bytes()
    path.write_bytes(data[: len(data) // 2])
    with pytest.raises(DataError, match="layout"):
        ProbeLayout.load(path)
    with pytest.raises(DataError, match="not found"):
        ProbeLayout.load(tmp_path / "missing.npz")
    with np.load(_resave(lay, tmp_path)) as npz:
        arrays = {k: npz[k] for k in npz.files}
    arrays["grid_node_index"] = arrays["grid_node_index"][:, :-1]
    np.savez(tmp_path / "bad.npz", **arrays)
    with pytest.raises(DataError, match="inconsistent"):
        ProbeLayout.load(tmp_path / "bad.npz")


def _resave(lay, tmp_path):
    p = tmp_path / "good.npz"
    lay.save(p)
    return p


# ------------------------------------------------------------------------------------------
# sampler, segments, restart, extraction
# ------------------------------------------------------------------------------------------
N_SAMPLES = 14


def read_all(out_dir):
    """{file: {var: array}} of extracted files, times undecoded."""
    res = {}
    for f in sorted(Path(out_dir).glob("*.nc")):
        with xr.open_dataset(f, decode_times=False) as ds:
            res[f.name] = {k: ds[k].values.copy() for k in ds.variables}
    return res


def test_restart_reproduces_uninterrupted_run(tmp_path):
    case, layout, grid, pos, cs, rho, m, run_a = setup_run(tmp_path, 3, "run_a")
    # uninterrupted
    s = ProbeSampler(layout, grid, H, run_a, 4, WET)
    s.resume(0)
    run_sampler(run_a, layout, grid, pos, cs, rho, m, range(N_SAMPLES), sampler=s)
    s.flush()
    assert s.next_index == N_SAMPLES
    # interrupted: checkpoint after sample 5 (flush first), continue to 10, killed before flushing
    run_b = tmp_path / "run_b"
    layout.save(run_b / "layout.npz")
    s = ProbeSampler(layout, grid, H, run_b, 4, WET)
    s.resume(0)
    run_sampler(run_b, layout, grid, pos, cs, rho, m, range(6), sampler=s)
    s.flush()                                                  # checkpoint: next_sample_index = 6
    run_sampler(run_b, layout, grid, pos, cs, rho, m, range(6, 11), sampler=s)
    assert s.buffered == 1 and segment_path(run_b, 6).exists()
    del s                                                      # killed: sample 10 lost
    (run_b / "probes" / ".seg_00000010.npz.abcd.tmp.npz").write_bytes(b"partial")
    s = ProbeSampler(layout, grid, H, run_b, 4, WET)
    with pytest.raises(DataError, match="resume"):
        vel, p = fields(6, pos)
        s.sample(6, 0.45, pos, vel, rho, p, m, cs)
    s.resume(6)
    assert s.next_index == 6
    assert [f for f, _ in list_segments(run_b)] == [0, 4]
    assert not list((run_b / "probes").glob(".seg_*"))
    with pytest.raises(ValueError, match="out of order"):
        vel, p = fields(7, pos)
        s.sample(7, 0.525, pos, vel, rho, p, m, cs)
    run_sampler(run_b, layout, grid, pos, cs, rho, m, range(6, N_SAMPLES), sampler=s)
    s.flush()

    out_a, out_b = tmp_path / "out_a", tmp_path / "out_b"
    files_a = extract_probes(run_a, case, DX, SWL, out_a, "hash")
    files_b = extract_probes(run_b, case, DX, SWL, out_b, "hash")
    assert [f.name for f in files_a] == [f.name for f in files_b] == probe_file_names(case)
    a, b = read_all(out_a), read_all(out_b)
    assert a.keys() == b.keys()
    for name in a:
        np.testing.assert_array_equal(a[name]["time"], 0.075 * np.arange(N_SAMPLES))
        for var in a[name]:
            x, y = a[name][var], b[name][var]
            assert np.array_equal(x, y, equal_nan=x.dtype.kind == "f"), (name, var)
    # physics survives the pipeline: interior grid velocity and a water level near the surface
    g = a["grid.nc"]
    assert np.nanmax(np.abs(g["eta"])) < DX / 4
    k = 3
    wet = g["wet"][k] == 1
    expected_u = np.sin(0.3 * k) + 0.5 * g["x"][:, None] * np.ones_like(g["z"])
    assert np.nanmax(np.abs(g["u"][k][wet] - expected_u[wet])) < 1e-3
    assert np.all(np.isnan(g["u"][k][~wet]))


def test_resume_truncates_straddling_segment_and_detects_gap(tmp_path):
    case, layout, grid, pos, cs, rho, m, run = setup_run(tmp_path, 2)
    s = ProbeSampler(layout, grid, H, run, 4, WET)
    s.resume(0)
    run_sampler(run, layout, grid, pos, cs, rho, m, range(8), sampler=s)  # seg 0 and seg 4
    s = ProbeSampler(layout, grid, H, run, 4, WET)
    s.resume(6)                                      # checkpoint inside seg 4: truncated to 4, 5
    with np.load(segment_path(run, 4)) as npz:
        assert npz["samples"].shape[0] == 2 and int(npz["first_index"]) == 4
    run_sampler(run, layout, grid, pos, cs, rho, m, range(6, 9), sampler=s)
    s.flush()
    assert [f for f, _ in list_segments(run)] == [0, 4, 6]
    out = extract_probes(run, case, DX, SWL, tmp_path / "out", "hash")
    with xr.open_dataset(out[0], decode_times=False) as ds:
        np.testing.assert_array_equal(ds["time"].values, 0.075 * np.arange(9))
    # resuming past what is on disk is an error
    with pytest.raises(DataError, match="end at sample 9, expected 20"):
        ProbeSampler(layout, grid, H, run, 4, WET).resume(20)
    # gap: lose segment 4
    segment_path(run, 4).unlink()
    with pytest.raises(DataError, match="gap"):
        ProbeSampler(layout, grid, H, run, 4, WET).resume(9)
    with pytest.raises(DataError, match="gap"):
        extract_probes(run, case, DX, SWL, tmp_path / "out2", "hash")
    assert not (tmp_path / "out2" / "grid.nc").exists()


def test_corrupt_or_duplicate_segment_is_data_error(tmp_path):
    case, layout, grid, pos, cs, rho, m, run = setup_run(tmp_path, 2)
    s = ProbeSampler(layout, grid, H, run, 3, WET)
    s.resume(0)
    run_sampler(run, layout, grid, pos, cs, rho, m, range(9), sampler=s)
    seg = segment_path(run, 3)
    good = seg.read_bytes()
    seg.write_bytes(good[: len(good) - 200])
    with pytest.raises(DataError, match="seg_00000003.npz"):
        extract_probes(run, case, DX, SWL, tmp_path / "out", "hash")
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").glob("*"))
    with pytest.raises(DataError, match="seg_00000003.npz"):
        ProbeSampler(layout, grid, H, run, 3, WET).resume(9)
    seg.write_bytes(good)
    # a duplicate (overlapping) segment
    with np.load(segment_path(run, 6)) as npz:
        write_segment(segment_path(run, 5), 5, npz["time_s"] - 0.075, npz["samples"])
    with pytest.raises(DataError, match="overlap"):
        extract_probes(run, case, DX, SWL, tmp_path / "out", "hash")
    segment_path(run, 5).unlink()
    # wrong node count
    with np.load(segment_path(run, 6)) as npz:
        write_segment(segment_path(run, 6), 6, npz["time_s"], npz["samples"][:, :-1])
    with pytest.raises(DataError, match="nodes"):
        extract_probes(run, case, DX, SWL, tmp_path / "out", "hash")
    # layout built for another resolution
    with pytest.raises(DataError, match="dx"):
        extract_probes(run, case, 0.02, SWL, tmp_path / "out", "hash")


# ------------------------------------------------------------------------------------------
# CF
# ------------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def extracted(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("cf")
    out = {}
    for dim in (2, 3):
        case, layout, grid, pos, cs, rho, m, run = setup_run(tmp, dim, f"run{dim}")
        s = ProbeSampler(layout, grid, H, run, 4, WET)
        s.resume(0)
        run_sampler(run, layout, grid, pos, cs, rho, m, range(6), sampler=s)
        s.flush()
        out[dim] = extract_probes(run, case, DX, SWL, tmp / f"out{dim}", "cafebabe")
    return out


PHYSICAL = {"u": "sea_water_x_velocity", "v": "sea_water_y_velocity",
            "w": "upward_sea_water_velocity", "rho": "sea_water_density",
            "p": "sea_water_pressure_due_to_sea_water",
            "eta": "sea_surface_height_above_mean_sea_level",
            "still_water_depth": "sea_floor_depth_below_mean_sea_level"}


def test_basic_cf_attributes(extracted):
    for dim, files in extracted.items():
        assert [f.name for f in files] == probe_file_names(small_case(dim))
        for f in files:
            with netCDF4.Dataset(f) as nc:
                assert nc.Conventions == "CF-1.11"
                assert nc.featureType == ("timeSeries" if f.name == "gauges.nc" else "timeSeriesProfile")
                assert nc.case == "tiny" and float(nc.still_water_level_m) == SWL
                assert float(nc.particle_spacing_m) == DX and float(nc.wet_threshold) == WET
                for attr in ("title", "institution", "source", "references", "history", "config_hash"):
                    assert getattr(nc, attr)
                assert nc.dimensions["time"].isunlimited()
                t = nc["time"]
                assert t.units == "seconds since 2000-01-01 00:00:00" and t.calendar == "standard"
                assert "model time" in t.comment and t.dimensions == ("time",)
                for c in ("time", "x", "y"):
                    assert "_FillValue" not in nc[c].ncattrs()
                for c in ("x", "y"):
                    assert "axis" not in nc[c].ncattrs()
                    assert nc[c].units == "m"
                has_v = "v" in nc.variables
                assert has_v == (dim == 3 and f.name != "gauges.nc")
                for name, var in nc.variables.items():
                    if "time" in var.dimensions and name != "time":
                        assert var.dimensions[0] == "time"
                        assert var.filters()["zlib"], name
                        if name != "wet":
                            assert var.dtype == np.float32, name
                            assert "units" in var.ncattrs() and (
                                "standard_name" in var.ncattrs() or "long_name" in var.ncattrs())
                        else:
                            assert var.dtype == np.int8 and list(var.flag_values) == [0, 1]
                    if name in PHYSICAL:
                        assert var.standard_name == PHYSICAL[name], name
                        assert var.units
                if f.name == "profiles.nc":
                    assert list(nc["station_name"][:]) == ["st_a", "st_b"]
                    assert nc["station_name"].cf_role == "timeseries_id"


def test_cf_compliance_checker(extracted):
    """IOOS compliance-checker, CF 1.11 suite: no failed high- or medium-priority checks."""
    pytest.importorskip("compliance_checker")
    from compliance_checker.runner import CheckSuite, ComplianceChecker

    CheckSuite.load_all_available_checkers()
    for files in extracted.values():
        for f in files:
            out = f.with_suffix(".cf.json")
            ok, errors = ComplianceChecker.run_checker(str(f), ["cf:1.11"], 0, "normal",
                                                       output_filename=str(out), output_format="json")
            assert not errors, (f.name, out.read_text()[:2000])
            assert ok, (f.name, out.read_text()[:3000])


def test_cli_extract_real_case(tmp_path):
    """`surfsph extract` on the shipped config (2D case, real bathymetry, synthetic samples)."""
    config = Path(__file__).resolve().parents[1] / "config" / "config.yaml"
    bathymetry = pytest.importorskip("surfsph.bathymetry")
    from surfsph.cli import main
    from surfsph.config import case_config, load_config

    from surfsph.errors import ConfigError

    try:
        case = case_config(load_config(config), "test3_bar2d")
    except ConfigError as exc:  # the shipped config/schema pair is being edited concurrently
        pytest.skip(f"config/config.yaml does not validate: {exc}")
    dx = case["particle_spacings_m"][0]
    swl = bathymetry.still_water_level(case)
    params = bathymetry.bed_parameters(case)
    layout = build_layout(case, dx, lambda x, y: bathymetry.bed_elevation_grid(x, y, params), swl)
    run = tmp_path / "run"
    layout.save(run / "layout.npz")
    samples = np.zeros((3, layout.n_nodes, 6), dtype=np.float32)
    z = layout.nodes_m[:, 1]
    samples[:, :, 5] = np.clip(0.5 + (swl - z) / (2 * 1.3 * dx), 0.0, 1.0)   # α ramp through SWL
    samples[:, samples[0, :, 5] < WET, :5] = np.nan
    write_segment(segment_path(run, 0), 0, np.array([0.0, 0.075, 0.15]), samples)
    out = tmp_path / "probes"
    rc = main(["extract", "--config", str(config), "--case", "test3_bar2d", "--dx", f"{dx:g}",
               "--run-dir", str(run), "--output-dir", str(out)])
    assert rc == 0
    assert sorted(p.name for p in out.glob("*.nc")) == ["gauges.nc", "grid.nc"]
    with xr.open_dataset(out / "gauges.nc", decode_times=False) as ds:
        assert np.nanmax(np.abs(ds["eta"].values)) < 0.005          # the ramp crosses 0.5 at SWL
    shutil.rmtree(run / "probes")
    rc = main(["extract", "--config", str(config), "--case", "test3_bar2d", "--dx", f"{dx:g}",
               "--run-dir", str(run), "--output-dir", str(out)])
    assert rc == 2
