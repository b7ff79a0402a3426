"""Property tests of the SPH building blocks: kernel, EOS, hydrostatic start, piston, cells, lists.

References: methods.md §1 (Wendland C2, Wendland 1995), §2 (Tait EOS, Monaghan 1994), §8 (cells and
Verlet lists), §9 (dispersion, Biesel 1951, Madsen 1971), validation/biesel_reference.csv.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest

from surfsph import piston
from surfsph.sph import cells, kernels, neighbours
from surfsph.sph.forces import equation_of_state
from surfsph.sph.solver import SolverSettings, hydrostatic_density

H = 0.026  # smoothing length used throughout (h = 1.3 dx at dx = 0.02)


def _w(r, dim, h=H):
    alpha = kernels.wendland_normalisation(h, dim)
    return np.array([kernels.wendland(float(x), h, alpha) for x in np.ravel(r)]).reshape(np.shape(r))


def _f(r, dim, h=H):
    alpha = kernels.wendland_normalisation(h, dim)
    return np.array([kernels.wendland_gradient_factor(float(x), h, alpha) for x in np.ravel(r)]).reshape(np.shape(r))


# --------------------------------------------------------------------------- kernel (methods.md §1)
@pytest.mark.parametrize("dim", [2, 3])
def test_wendland_normalised_radial(dim):
    """∫W dV = 1: Gauss-Legendre on [0, 2h] is exact for the polynomial W(r)·r^(d-1) (to round-off)."""
    x, wq = np.polynomial.legendre.leggauss(20)
    r = H * (x + 1.0)  # map [-1, 1] -> [0, 2h]
    shell = 2.0 * math.pi * r if dim == 2 else 4.0 * math.pi * r * r
    integral = H * np.sum(wq * _w(r, dim) * shell)
    assert integral == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("dim,n", [(2, 400), (3, 120)])
def test_wendland_moments_cartesian(dim, n):
    """∫W dV = 1 and ∫ r W dV = 0 on a Cartesian tensor-product rule over [-2h, 2h]^d (to 1e-6).

    Asymmetric offsets of the midpoint rule would show a wrong centre; W is C2 at q = 2, so the
    midpoint rule converges as O(n^-2) plus the C2 jump term; n chosen for < 1e-6.
    """
    edges = np.linspace(-2 * H, 2 * H, n + 1)
    c = 0.5 * (edges[1:] + edges[:-1]) + 0.1 * (edges[1] - edges[0])  # deliberately off-centre grid
    dv = (edges[1] - edges[0]) ** dim
    grids = np.meshgrid(*([c] * dim), indexing="ij")
    r = np.sqrt(sum(g * g for g in grids))
    alpha = kernels.wendland_normalisation(H, dim)
    q = r / H
    w = np.where(q < 2, alpha * (1 - q / 2) ** 4 * (1 + 2 * q), 0.0)
    # the vectorised formula equals the njit kernel
    sample = r.ravel()[:: max(1, r.size // 500)]
    np.testing.assert_allclose(_w(sample, dim), np.where(sample / H < 2, alpha * (1 - sample / H / 2) ** 4
                                                         * (1 + 2 * sample / H), 0.0), rtol=1e-14, atol=0)
    assert np.sum(w) * dv == pytest.approx(1.0, abs=1e-6)
    for g in grids:
        # first moment relative to the kernel's own centre, normalised by h
        assert abs(np.sum(g * w) * dv) / H < 1e-6


def test_wendland_compact_support_and_value():
    alpha = kernels.wendland_normalisation(H, 2)
    assert kernels.wendland(2 * H, H, alpha) == 0.0
    assert kernels.wendland(2.5 * H, H, alpha) == 0.0
    assert kernels.wendland(0.0, H, alpha) == pytest.approx(7 / (4 * math.pi * H * H))
    assert kernels.wendland_gradient_factor(2 * H, H, alpha) == 0.0
    assert kernels.wendland_normalisation(H, 3) == pytest.approx(21 / (16 * math.pi * H**3))


@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_factor_is_derivative(dim):
    """F(r) = (1/r) dW/dr against a central finite difference (relative 1e-7); finite at r = 0."""
    r = np.linspace(0.01, 1.99, 60) * H
    eps = 1e-6 * H
    dwdr = (_w(r + eps, dim) - _w(r - eps, dim)) / (2 * eps)
    np.testing.assert_allclose(_f(r, dim) * r, dwdr, rtol=1e-7, atol=1e-9 * abs(dwdr).max())
    alpha = kernels.wendland_normalisation(H, dim)
    assert kernels.wendland_gradient_factor(0.0, H, alpha) == pytest.approx(-5 * alpha / H**2)


@pytest.mark.parametrize("dim", [2, 3])
def test_gradient_antisymmetry(dim):
    """∇_a W_ab = F(|r_ab|) r_ab = −∇_b W_ba for random pairs (bitwise), and it points from a to b."""
    rng = np.random.default_rng(1)
    a = rng.uniform(-H, H, (200, dim))
    b = a + rng.uniform(-2 * H, 2 * H, (200, dim))
    alpha = kernels.wendland_normalisation(H, dim)
    for pa, pb in zip(a, b):
        rab, rba = pa - pb, pb - pa
        ga = kernels.wendland_gradient_factor(float(np.linalg.norm(rab)), H, alpha) * rab
        gb = kernels.wendland_gradient_factor(float(np.linalg.norm(rba)), H, alpha) * rba
        assert np.array_equal(ga, -gb)
        if np.linalg.norm(rab) < 2 * H:
            assert np.dot(ga, pb - pa) > 0  # W decreases away from b: gradient at a points toward b


# --------------------------------------------------------------------------- EOS (methods.md §2)
def test_tait_round_trip_and_sound_speed():
    """P(ρ) then ρ(P) returns ρ (relative 1e-13); c² = dP/dρ = c0² (ρ/ρ0)^(γ−1) (finite difference)."""
    rho0, c0, gamma = 1000.0, 31.3, 7.0
    b = kernels.tait_stiffness(rho0, c0, gamma)
    assert b == pytest.approx(rho0 * c0**2 / gamma)
    for rho in np.linspace(700.0, 1300.0, 61):
        p = kernels.tait_pressure(rho, rho0, b, gamma)
        assert kernels.tait_density(p, rho0, b, gamma) == pytest.approx(rho, rel=1e-13)
        eps = 1e-4
        dpdrho = (kernels.tait_pressure(rho + eps, rho0, b, gamma)
                  - kernels.tait_pressure(rho - eps, rho0, b, gamma)) / (2 * eps)
        c = kernels.sound_speed(rho, rho0, c0, gamma)
        assert c * c == pytest.approx(dpdrho, rel=1e-6)
    assert kernels.tait_pressure(rho0, rho0, b, gamma) == 0.0
    # vectorised EOS in the force module agrees with the scalar one
    rho = np.linspace(900.0, 1100.0, 11)
    out = np.empty_like(rho)
    equation_of_state(rho, rho0, b, gamma, out)
    np.testing.assert_allclose(out, [kernels.tait_pressure(r, rho0, b, gamma) for r in rho], rtol=1e-14)


def test_reference_sound_speed():
    """c0 = 10 max(√(2 g H_fall), U_max) (GPUSPH default, methods.md §2)."""
    assert kernels.reference_sound_speed(9.81, 0.5, 0.0, 10.0) == pytest.approx(10 * math.sqrt(2 * 9.81 * 0.5))
    assert kernels.reference_sound_speed(9.81, 0.5, 5.0, 10.0) == pytest.approx(50.0)


def test_hydrostatic_density_gives_exact_pressure(physics):
    """ρ_a = ρ0 (1 + ρ0 g (SWL − z)/B)^(1/γ) gives P(ρ_a) = ρ0 g (SWL − z) to round-off (methods.md §2)."""
    swl = 0.5
    s = SolverSettings.from_config(physics, 2, 0.02, depth_m=swl, fall_height_m=swl, still_water_level_m=swl)
    z = np.linspace(0.0, swl, 101)
    rho = hydrostatic_density(z, swl, s)
    p = np.empty_like(rho)
    equation_of_state(rho, s.reference_density_kg_m3, s.tait_stiffness_pa, s.tait_exponent, p)
    exact = s.reference_density_kg_m3 * s.gravity_m_s2 * (swl - z)
    np.testing.assert_allclose(p, exact, rtol=1e-11, atol=1e-9)


# --------------------------------------------------------------------------- piston (methods.md §9)
def _biesel_rows(reference_dir):
    with open(reference_dir / "biesel_reference.csv") as fh:
        return list(csv.DictReader(line for line in fh if not line.startswith("#")))


def test_dispersion_and_biesel_vs_table(reference_dir):
    """k, L, kh, H/S and c = ω/k against validation/biesel_reference.csv to the table's last digit
    (|error| ≤ half a unit in the last printed place)."""
    rows = _biesel_rows(reference_dir)
    assert len(rows) >= 5
    for row in rows:
        period, depth = float(row["T_s"]), float(row["h_m"])
        k = piston.wavenumber(period, depth)
        omega = 2 * math.pi / period
        assert omega**2 == pytest.approx(9.81 * k * math.tanh(k * depth), rel=1e-13)
        hs = piston.biesel_height_to_stroke(k, depth)
        computed = {"k_rad_per_m": k, "L_m": 2 * math.pi / k, "kh": k * depth, "H_over_S": hs,
                    "c_m_per_s": omega / k}
        for key, value in computed.items():
            text = row[key]
            decimals = len(text.split(".")[1]) if "." in text else 0
            assert abs(value - float(text)) <= 0.5 * 10.0**-decimals + 1e-12, (row, key, value)
        motion = piston.PistonMotion(0.1, period, depth)
        assert motion.stroke_m == pytest.approx(0.1 / hs)
        assert motion.celerity_m_s == pytest.approx(omega / k)


def test_biesel_limits():
    """Shallow water H/S → kh; deep water H/S → 2 (Biesel 1951)."""
    assert piston.biesel_height_to_stroke(1e-3, 1.0) == pytest.approx(1e-3, rel=1e-3)
    assert piston.biesel_height_to_stroke(20.0, 1.0) == pytest.approx(2.0, rel=1e-6)
    with pytest.raises(ValueError):
        piston.wavenumber(0.0, 0.5)


def test_methods_reference_values():
    """methods.md §9 quotes h = 0.5 m: k = 2.22298, L = 2.8265, H/S = 1.08205; h = 0.3 m: 2.68268, 0.79820."""
    k = piston.wavenumber(1.5, 0.5)
    assert round(k, 5) == 2.22298 and round(2 * math.pi / k, 4) == 2.8265
    assert round(piston.biesel_height_to_stroke(k, 0.5), 5) == 1.08205
    k3 = piston.wavenumber(1.5, 0.3)
    assert round(k3, 5) == 2.68268 and round(piston.biesel_height_to_stroke(k3, 0.3), 5) == 0.79820


def test_madsen_term_and_validity():
    """Madsen (1971): second-order amplitude (H²/32h)(3 cosh kh/sinh³kh − 2/m1); valid for H L²/h³ < 8π²/3."""
    ok = piston.PistonMotion(0.05, 1.5, 0.5, second_order=True)
    ursell = 0.05 * ok.wavelength_m**2 / 0.5**3
    assert ursell < 8 * math.pi**2 / 3 and ok.warnings == []
    kh = ok.k * 0.5
    expected = 0.05**2 / (32 * 0.5) * (3 * math.cosh(kh) / math.sinh(kh) ** 3 - 2 / ok.height_to_stroke)
    assert ok.second_amplitude_m == pytest.approx(expected, rel=1e-14)
    # the seed's wave on the 0.15 m bar-crest depth is far outside the range
    bad = piston.PistonMotion(0.19, 1.5, 0.15, second_order=True)
    assert len(bad.warnings) == 1 and "8 pi^2/3" in bad.warnings[0]
    # without the term there is none and no warning
    first = piston.PistonMotion(0.19, 1.5, 0.15)
    assert first.second_amplitude_m == 0.0 and first.warnings == []


def test_piston_motion_ramp_and_displacement():
    """x_p(t) = r(t)(S/2) sin ωt with r smooth from 0 to 1 over n_ramp periods; displacement along x."""
    m = piston.PistonMotion(0.1, 1.5, 0.5, ramp_periods=3.0, mean_x_m=0.2)
    assert m.position(0.0) == 0.2
    assert piston.ramp(0.0, 4.5) == 0.0 and piston.ramp(4.5, 4.5) == 1.0
    assert piston.ramp(2.25, 4.5) == pytest.approx(0.5)
    t = 4.5 + 0.375  # quarter period after the ramp: sin = 1
    assert m.position(t) == pytest.approx(0.2 + 0.5 * m.stroke_m)
    d = m.displacement(t, 3)
    assert d.shape == (3,) and d[1] == 0 and d[2] == 0 and d[0] == pytest.approx(0.5 * m.stroke_m)
    ts = np.linspace(0, 10, 20001)
    x = np.array([m.position(v) for v in ts])
    assert np.max(np.abs(np.diff(x))) < 2 * m.omega * 0.5 * m.stroke_m * (ts[1] - ts[0])  # no jumps
    assert np.max(np.abs(x - 0.2)) <= m.max_excursion_m + 1e-12


# --------------------------------------------------------------------------- cells and lists (§8)
@pytest.mark.parametrize("dim", [2, 3])
def test_counting_sort_matches_stable_argsort(dim):
    rng = np.random.default_rng(dim)
    lower, upper = np.zeros(dim), np.array([1.0, 0.7, 0.5][:dim])
    grid = cells.CellGrid.covering(lower, upper, 0.061)
    pts = rng.uniform(lower - 0.05, upper + 0.05, (3000, dim))  # some outside: clamped to edge cells
    ids = cells.cell_indices(pts, grid.origin_m, grid.cell_size_m, grid.shape)
    assert ids.min() >= 0 and ids.max() < grid.n_cells
    order, start = cells.counting_sort(ids, grid.n_cells)
    np.testing.assert_array_equal(order, np.argsort(ids, kind="stable"))
    assert start[0] == 0 and start[-1] == pts.shape[0]
    np.testing.assert_array_equal(np.diff(start), np.bincount(ids, minlength=grid.n_cells))
    # re-sorting sorted data is the identity (restart reproducibility)
    order2, _ = cells.counting_sort(ids[order], grid.n_cells)
    np.testing.assert_array_equal(order2, np.arange(pts.shape[0]))
    assert np.all(grid.upper_m >= upper)


def _brute_pairs(points, others, radius, same):
    d2 = ((points[:, None, :] - others[None, :, :]) ** 2).sum(-1)
    hit = d2 < radius * radius
    if same:
        np.fill_diagonal(hit, False)
    return hit


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("same", [True, False])
def test_neighbour_list_vs_brute_force(dim, same):
    """Every pair within the radius is listed, none beyond it, no duplicates, self excluded."""
    rng = np.random.default_rng(10 * dim + same)
    upper = np.array([0.6, 0.4, 0.3][:dim])
    radius = 0.0572
    grid = cells.CellGrid.covering(np.zeros(dim), upper, radius)
    pts = rng.uniform(0, upper, (1500 if dim == 2 else 2500, dim))
    others = pts if same else rng.uniform(0, upper, (800, dim))
    order, start_c = cells.sort_points(others, grid)
    others_sorted = np.ascontiguousarray(others[order])
    if same:
        pts = others_sorted
    hit = _brute_pairs(pts, others_sorted, radius, same)
    # default chunking; many small chunks with a buffer too narrow for most lists (the widening path);
    # and a buffer exactly as wide as the longest list (no widening: the full rows keep their last entry)
    for capacity, chunk in ((None, 65536), (2, 97), (int(hit.sum(1).max()), 97)):
        start, index = neighbours.build_list(pts, others_sorted, start_c, grid.origin_m, grid.cell_size_m,
                                             grid.shape, radius, same, capacity=capacity, chunk=chunk)
        assert start[-1] == hit.sum()
        for a in range(pts.shape[0]):
            listed = index[start[a]:start[a + 1]]
            assert len(set(listed.tolist())) == listed.size
            assert set(listed.tolist()) == set(np.flatnonzero(hit[a]).tolist())


def test_list_start_widens_to_int64_past_the_int32_range(monkeypatch):
    """build_list's ``start`` is int32 (4 B a particle) while the list fits it and int64 beyond:
    with the limit lowered to a few hundred entries the same list comes back with int64 starts
    from the chunk that crosses it on, and equal values (many small chunks: the crossing happens
    mid-list)."""
    rng = np.random.default_rng(5)
    upper = np.array([0.4, 0.3, 0.2])
    radius = 0.05
    grid = cells.CellGrid.covering(np.zeros(3), upper, radius)
    pts = rng.uniform(0, upper, (1200, 3))
    order, start_c = cells.sort_points(pts, grid)
    pts = np.ascontiguousarray(pts[order])
    args = (pts, pts, start_c, grid.origin_m, grid.cell_size_m, grid.shape, radius, True)
    start32, index32 = neighbours.build_list(*args, chunk=100, half=True)
    assert start32.dtype == np.int32 and start32[-1] > 1000
    monkeypatch.setattr(neighbours, "MAX_INT32_START", int(start32[-1]) // 3)
    start64, index64 = neighbours.build_list(*args, chunk=100, half=True)
    assert start64.dtype == np.int64
    assert np.array_equal(start64, start32) and np.array_equal(index64, index32)


@pytest.mark.parametrize("hint_factor", [0.0, 0.3, 1.0, 4.0])
def test_list_holds_no_unused_tail_whatever_its_size_hint(hint_factor):
    """build_list returns an index that owns exactly its entries (the estimate's unused tail handed
    back: with transparent huge pages it was resident, 68 B a particle for 28 B of boundary list in
    the 50k dam break), and a size hint too short, right or too long changes nothing in the list."""
    rng = np.random.default_rng(8)
    upper = np.array([0.4, 0.3, 0.2])
    grid = cells.CellGrid.covering(np.zeros(3), upper, 0.05)
    pts = rng.uniform(0, upper, (1500, 3))
    order, start_c = cells.sort_points(pts, grid)
    pts = np.ascontiguousarray(pts[order])
    args = (pts, pts, start_c, grid.origin_m, grid.cell_size_m, grid.shape, 0.05, True)
    start, index = neighbours.build_list(*args, chunk=128, half=True)
    hinted = neighbours.build_list(*args, chunk=128, half=True, size_hint=int(hint_factor * index.size))
    for s, i in ((start, index), hinted):
        assert i.base is None and i.size == s[-1] > 1000
    assert np.array_equal(hinted[0], start) and np.array_equal(hinted[1], index)


@pytest.mark.parametrize("dim", [2, 3])
def test_run_encoded_list_is_the_plain_list(dim):
    """The run-encoded boundary list (``runs=True``) holds exactly the plain list's neighbours, in the
    same order, as maximal runs of consecutive indices (no run could be merged with the next unless
    it is 128 long), and counts them: on random points, and on a dense line of points whose lists
    are longer than the fill's first scratch row (512, widened) and than one run (split at 128)."""
    rng = np.random.default_rng(70 + dim)
    upper = np.array([0.6, 0.4, 0.3][:dim])
    radius = 0.0572
    grid = cells.CellGrid.covering(np.zeros(dim), upper, radius)
    pts = rng.uniform(0, upper, (1500 if dim == 2 else 2500, dim))
    # random boundary points, and a line of points z = 0.1 at spacing radius/400 along x (up to 800
    # consecutive indices inside the radius of a point just above it, more than the fill's first
    # scratch row holds (512: it is widened) and than one run (128: split); cells are wider than the
    # radius, so a row is consecutive across the cells the scan visits)
    xs = np.arange(0.0, 0.6, radius / 400)
    plane = np.zeros((xs.size, dim))
    plane[:, 0] = xs
    plane[:, dim - 1] = 0.1
    if dim == 3:
        plane[:, 1] = 0.2
    for others in (rng.uniform(0, upper, (800, dim)), plane):
        order, start_c = cells.sort_points(others, grid)
        others = np.ascontiguousarray(others[order])
        for capacity, chunk in ((None, 65536), (2, 97)):
            start, index = neighbours.build_list(pts, others, start_c, grid.origin_m, grid.cell_size_m,
                                                 grid.shape, radius, False, capacity=capacity, chunk=chunk)
            r_start, runs = neighbours.build_list(pts, others, start_c, grid.origin_m, grid.cell_size_m,
                                                         grid.shape, radius, False, capacity=capacity,
                                                         chunk=chunk, runs=True)
            assert neighbours.pairs_in_runs(runs) == start[-1] > 0
            e_start, e_index = neighbours.expand_runs(r_start, runs)
            np.testing.assert_array_equal(e_start, start)
            np.testing.assert_array_equal(e_index, index)
            first, length = runs >> neighbours.RUN_LENGTH_BITS, (runs & 127) + 1
            assert np.all(runs >= 0) and np.all(length <= 128)
            for a in range(pts.shape[0]):
                k0, k1 = r_start[a], r_start[a + 1]
                if k1 - k0 < 2:
                    continue
                # a run that could be merged with the next would be consecutive with it and below 128
                joinable = (first[k0:k1 - 1] + length[k0:k1 - 1] == first[k0 + 1:k1]) & (length[k0:k1 - 1] < 128)
                assert not joinable.any()
        if others is plane:
            assert length.max() == 128  # the long rows were split
            assert start.size > 1 and np.diff(start).max() > 512  # the scratch row was widened
    with pytest.raises(ValueError, match="different set"):
        neighbours.build_list(pts, pts, start_c, grid.origin_m, grid.cell_size_m, grid.shape, radius, True,
                              runs=True)


@pytest.mark.parametrize("dim", [2, 3])
@pytest.mark.parametrize("half", [False, True])
def test_neighbour_list_outside_the_grid_and_on_the_radius(dim, half):
    """The list is exact at the scan's edges: points beyond the grid (clamped into its edge cells),
    cells wider than the radius, and a lattice whose pairs lie exactly on the radius (excluded:
    d² < radius² is strict) or a hair inside it (listed).  The lattice spacing is
    a power of two, so its squared distances are exact whatever the order of the sum."""
    rng = np.random.default_rng(60 + dim + 2 * half)
    spacing = 2.0**-6
    cells_across = np.array([32, 16, 10][:dim]) if dim == 2 else np.array([16, 12, 8])
    upper = cells_across * spacing
    radius = 3 * spacing
    lattice = np.stack(np.meshgrid(*[np.arange(-4, n + 4) * spacing for n in cells_across], indexing="ij"),
                       -1).reshape(-1, dim)
    scattered = rng.uniform(-2 * radius, upper + 2 * radius, (2000, dim))
    for cell_side in (radius, 1.7 * radius):
        grid = cells.CellGrid.covering(np.zeros(dim), upper, cell_side)
        lattice_pairs = []
        for radius_listed in (radius, radius * (1 + 1e-12)):
            for name, pts in (("lattice", lattice), ("scattered", scattered)):
                order, start_c = cells.sort_points(pts, grid)
                pts = np.ascontiguousarray(pts[order])
                start, index = neighbours.build_list(pts, pts, start_c, grid.origin_m, grid.cell_size_m,
                                                     grid.shape, radius_listed, True, half=half)
                listed_pairs = 0
                for first in range(0, pts.shape[0], 500):  # brute force in slices of 500 points
                    d2 = ((pts[first:first + 500, None, :] - pts[None, :, :]) ** 2).sum(-1)
                    for a in range(first, min(first + 500, pts.shape[0])):
                        near = np.flatnonzero(d2[a - first] < radius_listed**2)
                        near = near[near > a] if half else near[near != a]
                        np.testing.assert_array_equal(index[start[a]:start[a + 1]], near)  # both ascending
                        listed_pairs += near.size
                assert start[-1] == listed_pairs
                if name == "lattice":
                    lattice_pairs.append(listed_pairs)
        assert lattice_pairs[1] > lattice_pairs[0]  # the pairs exactly on the radius: out, then in


@pytest.mark.parametrize("dim", [2, 3])
def test_half_list_and_blocks(dim):
    """Half list (pair symmetry): each pair within the radius exactly once, under its lower index, in
    increasing order; and the coloured blocks keep the writes of same-colour blocks apart: block k
    writes to [start_k, reach_k) and reach_k <= start_(k+C) for C colours (neighbours.symmetric_blocks);
    with two colours each block is as short as the reach of the one before allows."""
    rng = np.random.default_rng(40 + dim)
    upper = np.array([0.6, 0.4, 0.3][:dim])
    radius = 0.0572
    grid = cells.CellGrid.covering(np.zeros(dim), upper, radius)
    pts = rng.uniform(0, upper, (1500 if dim == 2 else 2500, dim))
    order, start_c = cells.sort_points(pts, grid)
    pts = np.ascontiguousarray(pts[order])
    hit = np.triu(_brute_pairs(pts, pts, radius, True))
    for capacity, chunk in ((None, 65536), (2, 97), (int(hit.sum(1).max()), 97)):
        start, index = neighbours.build_list(pts, pts, start_c, grid.origin_m, grid.cell_size_m, grid.shape,
                                             radius, True, capacity=capacity, chunk=chunk, half=True)
        assert start[-1] == hit.sum()
        for a in range(pts.shape[0]):
            listed = index[start[a]:start[a + 1]]
            assert np.all(np.diff(listed) > 0) and (listed.size == 0 or listed[0] > a)
            assert set(listed.tolist()) == set(np.flatnonzero(hit[a]).tolist())
    for n_colours in (2, 3, 4):
        for min_block in (1, 16, 200):
            blocks = neighbours.symmetric_blocks(start, index, min_block, True, n_colours)
            assert blocks[0] == 0 and blocks[-1] == pts.shape[0] and np.all(np.diff(blocks) > 0)
            reach = [max([blocks[k + 1]] + [int(index[start[a + 1] - 1]) + 1
                                            for a in range(blocks[k], blocks[k + 1]) if start[a + 1] > start[a]])
                     for k in range(blocks.size - 1)]
            for k in range(blocks.size - 1 - n_colours):
                assert reach[k] <= blocks[k + n_colours]
            if n_colours == 2:  # the two-colour blocks as they were: each as short as the previous one's reach allows
                n = pts.shape[0]
                for k in range(1, blocks.size - 1):
                    assert blocks[k + 1] == min(n, max(blocks[k] + min_block, reach[k - 1]))
            if n_colours == neighbours.PAIR_COLOURS:  # the kernels' colouring is the default
                assert np.array_equal(blocks, neighbours.symmetric_blocks(start, index, min_block, True))
    with pytest.raises(ValueError, match="half list"):
        neighbours.build_list(pts, pts[:10], start_c, grid.origin_m, grid.cell_size_m, grid.shape, radius,
                              False, half=True)


def test_blocks_dealt_by_cost():
    """neighbours.deal_blocks: each block of the colour dealt exactly once, a part's blocks in increasing
    order, and the busiest part within Graham's (1969) bound for longest-processing-time-first,
    4/3 − 1/(3P) of the best possible partition (found by trying every assignment); block_costs
    counts a block's listed pairs, PARTICLE_COST per particle and run_cost per boundary-list entry."""
    import itertools

    rng = np.random.default_rng(11)
    for trial in range(60):
        n_blocks = int(rng.integers(1, 14))
        cost = rng.lognormal(0.0, 0.6, n_blocks) * 1e5
        n_colours = int(rng.integers(2, 4))
        for colour in range(n_colours):
            mine = list(range(colour, n_blocks, n_colours))
            for n_threads in (1, 2, 3):
                order, part_start = neighbours.deal_blocks(cost, colour, n_colours, n_threads)
                n_parts = min(n_threads, max(len(mine), 1))
                assert part_start.size == n_parts + 1 and part_start[0] == 0 and part_start[-1] == len(mine)
                assert sorted(order.tolist()) == mine
                loads = []
                for p in range(n_parts):
                    part = order[part_start[p]:part_start[p + 1]]
                    assert np.all(np.diff(part) > 0)
                    loads.append(cost[part].sum())
                if not mine:
                    continue
                best = min(max(np.bincount(owner, weights=cost[mine], minlength=n_parts))
                           for owner in itertools.product(range(n_parts), repeat=len(mine)))
                assert max(loads) <= (4 / 3 - 1 / (3 * n_parts)) * best * (1 + 1e-12)
    start = np.array([0, 3, 3, 10, 12])  # pairs per particle 3, 0, 7, 2
    runs_a = np.array([0, 1, 1, 2, 2])
    runs_b = np.array([0, 0, 2, 2, 5])
    got = neighbours.block_costs(np.array([0, 1, 4]), start, runs_a, runs_b, 3.0)
    pc = neighbours.PARTICLE_COST
    assert np.allclose(got, [3 + pc + 3 * (1 + 0), 9 + 3 * pc + 3 * (1 + 5)])
    got = neighbours.block_costs(np.array([0, 4]), start, start[:0], start[:0], 3.0)
    assert np.allclose(got, [12 + 4 * pc])


def test_max_displacement():
    rng = np.random.default_rng(3)
    a = rng.normal(size=(500, 3))
    b = a + rng.normal(scale=1e-3, size=a.shape)
    assert neighbours.max_displacement(b, a) == pytest.approx(np.linalg.norm(b - a, axis=1).max(), rel=1e-14)
    assert neighbours.max_displacement(a[:0], a[:0]) == 0.0
    a2 = rng.normal(size=(100, 2))
    assert neighbours.max_displacement(a2 + [0.3, 0.4], a2) == pytest.approx(0.5)


@pytest.mark.parametrize("n", [0, 1, 63, 64, 65, 5000])
@pytest.mark.parametrize("dim", [2, 3])
def test_max_reductions_match_numpy(n, dim):
    """The sliced max reductions (max speed, max |f|, the rebuild guard's displacement) equal numpy's
    max over the rows, to the bit, fewer rows than slices included; a NaN anywhere is the answer."""
    from surfsph.sph import forces, integrate

    rng = np.random.default_rng(n + dim)
    rows = rng.normal(size=(n, dim))
    reference = (rows + rng.normal(scale=1e-3, size=rows.shape)).astype(np.float32)
    norms2 = (rows**2).sum(1)
    assert integrate.max_row_norm_squared(rows) == (norms2.max() if n else 0.0)
    assert integrate.max_speed(rows) == forces.max_row_norm(rows) == (math.sqrt(norms2.max()) if n else 0.0)
    d = rows - reference
    # the scan's order of the sum: x, z, then y
    dist2 = d[:, 0] ** 2 + d[:, -1] ** 2 + (d[:, 1] ** 2 if dim == 3 else 0.0)
    assert integrate.max_row_distance_squared(rows, reference) == (dist2.max() if n else 0.0)
    assert neighbours.max_displacement(rows, reference) == (math.sqrt(dist2.max()) if n else 0.0)
    for where in {0, n // 2, n - 1} if n else ():
        with_nan = rows.copy()
        with_nan[where, dim - 1] = np.nan
        assert math.isnan(integrate.max_speed(with_nan))
        assert math.isnan(neighbours.max_displacement(with_nan, reference))
