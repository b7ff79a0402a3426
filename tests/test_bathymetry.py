"""The bed function against the geometry stated in scene-dronen2002.md ("Reconstruction")."""

from __future__ import annotations

from pathlib import Path

import netCDF4
import numpy as np
import pytest

from surfsph import bathymetry as B
from surfsph.config import case_config, load_config

REPO = Path(__file__).resolve().parents[1]

# scene-dronen2002.md: x_bar = 8.0, bar 4.8 m long, 3 m wide, 0.13 m high, slopes 1/27 and 1/17,
# trough 1.9 m, crest x_c = 12.8 m, z_c = 4.8/27 + 0.13 = 0.3078 m, trough z = 4.8/27 = 0.1778 m,
# beach from x = 14.7 m up to 0.3 m above SWL; faces 1:2 ramps centred on the nominal edges.
X_BAR, X_C, X_TOE = 8.0, 12.8, 14.7
BAR_W, BAR_H = 3.0, 0.13
S_BASE, S_BEACH = 1 / 27, 1 / 17
Z_C, Z_T = 4.8 / 27 + 0.13, 4.8 / 27
RAMP = 0.13 / 0.5  # face width = bar height / face slope


@pytest.fixture(scope="module")
def cfg():
    return load_config([REPO / "config" / "config.yaml"])


@pytest.fixture(scope="module")
def t1a(cfg):
    return case_config(cfg, "test1a")


@pytest.fixture(scope="module")
def p(t1a):
    return B.bed_parameters(t1a)


def z(x, y, params):
    return B.bed_elevation(float(x), float(y), params)


def test_stated_elevations():
    assert Z_C == pytest.approx(0.3078, abs=1e-4)
    assert Z_T == pytest.approx(0.1778, abs=1e-4)


def test_still_water_level_and_offshore_depth(cfg, t1a):
    t3 = case_config(cfg, "test3")
    assert B.still_water_level(t1a) == pytest.approx(0.4578, abs=1e-4)
    assert B.still_water_level(t3) == pytest.approx(0.4078, abs=1e-4)
    assert B.crest_elevation(t1a) == pytest.approx(0.3078, abs=1e-4)
    assert B.offshore_depth(t1a) == pytest.approx(0.4578, abs=1e-4)
    assert B.offshore_depth(t3) == pytest.approx(B.still_water_level(t3))
    assert B.shoreline_x(t3) == pytest.approx(18.6, abs=0.02)  # "near the test-3 shoreline (x = 18.6 m)"


@pytest.mark.parametrize("x", [0.0, 2.0, 5.0, X_BAR - RAMP / 2 - 0.01])
@pytest.mark.parametrize("y", [0.0, 1.5, 3.5, 4.0])
def test_offshore_flat(p, x, y):
    assert z(x, y, p) == pytest.approx(0.0, abs=1e-12)


@pytest.mark.parametrize("x", [8.5, 10.0, 11.4, 12.5])
def test_bar_is_base_slope_plus_height_and_channel_is_base(p, x):
    zs = (x - X_BAR) * S_BASE
    for y in (0.0, 1.0, 1.5, BAR_W - RAMP / 2 - 0.01):
        assert z(x, y, p) == pytest.approx(zs + BAR_H, abs=1e-12)
    for y in (BAR_W + RAMP / 2 + 0.01, 3.5, 4.0):
        assert z(x, y, p) == pytest.approx(zs, abs=1e-12)
    assert z(x, 1.5, p) - z(x, 3.5, p) == pytest.approx(0.13, abs=1e-12)


def test_crest(p):
    # bar top extrapolated to the nominal crest line is z_c; the centred face halves the raise there
    x = X_C - RAMP / 2
    assert z(x, 1.5, p) == pytest.approx(Z_C - RAMP / 2 * S_BASE, abs=1e-12)
    assert z(X_C, 1.5, p) == pytest.approx(Z_T + BAR_H / 2, abs=1e-9)
    grid = B.bed_elevation_grid(np.linspace(X_BAR, X_TOE, 20001), np.full(20001, 1.5), p)
    assert grid.max() <= Z_C + 1e-12
    assert grid.max() == pytest.approx(Z_C, abs=0.006)


@pytest.mark.parametrize("x", [X_C + RAMP / 2 + 0.01, 13.5, X_TOE])
@pytest.mark.parametrize("y", [1.5, 3.5])
def test_trough_flat(p, x, y):
    assert z(x, y, p) == pytest.approx(0.1778, abs=1e-4)


def test_channel_reaches_trough_level_at_crest_line(p):
    assert z(X_C, 3.5, p) == pytest.approx(Z_T, abs=1e-12)


def test_beach_slope_by_finite_difference(p, t1a):
    swl = 0.4578
    for y in (1.5, 3.5):
        for x in (15.0, 17.0, 19.0, 22.0):
            slope = (z(x + 0.01, y, p) - z(x - 0.01, y, p)) / 0.02
            assert slope == pytest.approx(1 / 17, rel=1e-9)
    assert z(X_TOE + 1.0, 2.0, p) == pytest.approx(Z_T + 1 / 17, abs=1e-12)
    x_end = X_TOE + (swl + 0.3 - Z_T) * 17
    assert B.domain_x_end(t1a) == pytest.approx(x_end, abs=2e-3)
    assert z(x_end, 2.0, p) == pytest.approx(swl + 0.3, abs=2e-4)
    assert z(x_end + 5.0, 2.0, p) == pytest.approx(swl + 0.3, abs=2e-4)  # flat beyond the top


def test_face_ramps(p):
    w = RAMP  # 0.26 m at slope 1:2
    # seaward face: from 0 at x_bar - w/2 to the full bar at x_bar + w/2
    assert z(X_BAR - w / 2, 1.5, p) == pytest.approx(0.0, abs=1e-12)
    assert z(X_BAR, 1.5, p) == pytest.approx(BAR_H / 2, abs=1e-12)
    assert z(X_BAR + w / 2, 1.5, p) == pytest.approx(BAR_H + w / 2 * S_BASE, abs=1e-12)
    # its slope (rise/run over the base) is 1:2
    slope = (z(X_BAR - 0.02, 1.5, p) - z(X_BAR - 0.06, 1.5, p)) / 0.04
    assert slope == pytest.approx(0.5, rel=1e-9)
    # shoreward face: full height at x_c - w/2, trough at x_c + w/2
    assert z(X_C + w / 2, 1.5, p) == pytest.approx(Z_T, abs=1e-12)
    slope = (z(X_C + 0.06, 1.5, p) - z(X_C + 0.02, 1.5, p)) / 0.04
    assert slope == pytest.approx(-0.5, rel=1e-9)
    # lateral face at y = bar_width
    x = 10.0
    zs = (x - X_BAR) * S_BASE
    assert z(x, BAR_W - w / 2, p) == pytest.approx(zs + BAR_H, abs=1e-12)
    assert z(x, BAR_W, p) == pytest.approx(zs + BAR_H / 2, abs=1e-12)
    assert z(x, BAR_W + w / 2, p) == pytest.approx(zs, abs=1e-12)
    slope = (z(x, BAR_W + 0.06, p) - z(x, BAR_W + 0.02, p)) / 0.04
    assert slope == pytest.approx(-0.5, rel=1e-9)


def test_vertical_faces_when_ramp_is_zero(cfg):
    c = case_config(cfg, "test1a")
    c["geometry"] = dict(c["geometry"], bar_face_slope=1e12)
    p = B.bed_parameters(c)
    assert z(X_BAR + 1e-6, 1.5, p) == pytest.approx(BAR_H, abs=1e-6)
    assert z(X_BAR - 1e-6, 1.5, p) == pytest.approx(0.0, abs=1e-6)


def test_grid_matches_scalar(p):
    rng = np.random.default_rng(0)
    x = rng.uniform(0, 26, 500)
    y = rng.uniform(0, 4, 500)
    g = B.bed_elevation_grid(x, y, p)
    assert g.shape == (500,)
    assert np.array_equal(g, [z(a, b, p) for a, b in zip(x, y)])
    plan = B.bed_elevation_grid(x[None, :10], y[:7, None], p)
    assert plan.shape == (7, 10)


def test_parameter_vector(p):
    assert p.dtype == np.float64 and p.shape == (len(B.PARAMETER_NAMES),)
    assert p[B.P_X_BAR] == 8.0 and p[B.P_X_CREST] == pytest.approx(12.8)
    assert p[B.P_SWL] == pytest.approx(0.4578, abs=1e-4)
    assert p[B.P_RAMP_WIDTH] == pytest.approx(0.26)


def test_written_file_is_cf(tmp_path, cfg):
    c = case_config(cfg, "test3_bar2d")
    c["geometry"] = dict(c["geometry"], bathymetry_output_spacing_m=0.1)
    nc, png = tmp_path / "r" / "bathymetry.nc", tmp_path / "r" / "figures" / "bathymetry.png"
    B.write_bathymetry(c, nc, png, "abc123")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert sorted(q.name for q in nc.parent.iterdir()) == ["bathymetry.nc", "figures"]  # no temp files
    with netCDF4.Dataset(nc) as ds:
        assert ds.Conventions == "CF-1.11"
        for attr in ("title", "institution", "source", "references", "history", "config_hash"):
            assert getattr(ds, attr)
        assert ds.config_hash == "abc123"
        assert float(ds.still_water_level_m) == pytest.approx(0.4078, abs=1e-4)
        for coord in ("x", "y"):
            v = ds[coord]
            assert v.units == "m" and v.long_name
            assert "axis" not in v.ncattrs()
            assert "_FillValue" not in v.ncattrs()
        bed = ds["bed_elevation"]
        assert bed.dimensions == ("y", "x") and bed.units == "m"
        assert bed.long_name == "height of the bed above the tank floor"
        depth = ds["still_water_depth"]
        assert depth.standard_name == "sea_floor_depth_below_mean_sea_level" and depth.units == "m"
        assert "dry" in depth.comment
        x, y = ds["x"][:], ds["y"][:]
        assert x[0] == 0.0 and y[0] == 0.0 and y[-1] == pytest.approx(4.0)
        d = depth[:]
        assert not np.isnan(d).any()
        assert d[0, 0] == pytest.approx(0.4078, abs=1e-4)  # offshore depth = SWL
        assert (d[:, -1] < 0).all()  # the beach top is dry
        np.testing.assert_allclose(bed[:] + d, 0.4078, atol=1e-4)
