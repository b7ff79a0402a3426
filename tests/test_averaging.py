"""Averaging (methods.md §11) against analytic fields in small synthetic probe files.

The probe files follow DESIGN.md "Probe netCDF"; they are written here from known formulas,
so every expected value below is computed from the formula, never from surfsph code.
"""

from __future__ import annotations

import math
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

from surfsph.averaging import average_probes, column_flux, vorticity, window_indices
from surfsph.errors import DataError

PERIOD = 1.5
N_PER = 20
OMEGA = 2 * math.pi / PERIOD
SWL = 0.45


def case_cfg(dimensions=3, windows=None, transect_x=11.4):
    return {
        "name": "synthetic", "dimensions": dimensions, "crest_depth_m": 0.15,
        "particle_spacings_m": [0.04],
        "waves": {"period_s": PERIOD, "height_m": 0.19},
        "run": {"probe_samples_per_period": N_PER, "duration_s": 40.0},
        "probes": {"transect": {"x_m": transect_x, "y_min_m": 3.0, "y_max_m": 3.95, "spacing_y_m": 0.05},
                   "profiles": [{"name": "bar_seaward", "x_m": 10.0, "y_m": 1.5},
                                {"name": "channel_mid", "x_m": 11.4, "y_m": 3.5}]},
        "averaging": {"wet_threshold": 0.5, "one_third_depth_fraction": 1.0 / 3.0,
                      "setup_reference": "still_water",
                      "windows": windows or [{"name": "last10", "end_s": 40.0, "periods": 10},
                                             {"name": "t40", "end_s": 40.0, "periods": 1}],
                      "primary_window": "last10"},
        "geometry": {"tank_width_m": 4.0, "bar_seaward_edge_x_m": 8.0, "bar_length_m": 4.8,
                     "bar_width_m": 3.0, "trough_length_m": 1.9},
    }


def times(t_end=40.0, t_start=0.0):
    k0, k1 = round(t_start / PERIOD * N_PER), round(t_end / PERIOD * N_PER)
    return np.arange(k0, k1 + 1) * PERIOD / N_PER


def _time_coord(t):
    return ("time", t, {"units": "seconds since 2000-01-01 00:00:00", "calendar": "standard",
                        "standard_name": "time", "comment": "model time"})


def write_columns(path, x, y, bed, t, u_fn, v_fn, eta_fn, *, dz=0.02, first=0.02, top=0.2,
                  station_names=None, history="2024-01-01T00:00:00Z: surfsph extract-probes (test)"):
    """A column probe file: node k at bed + first + k dz up to SWL + top; wet below SWL + eta."""
    x, y, bed = (np.asarray(a, dtype=float) for a in (x, y, bed))
    nlev = int(np.floor((SWL + top - bed.min() - first) / dz)) + 1
    hab = first + dz * np.arange(nlev)[None, :] + 0 * bed[:, None]
    z = bed[:, None] + hab
    z = np.where(z <= SWL + top + 1e-9, z, np.nan)
    hab = np.where(np.isfinite(z), hab, np.nan)
    T = t[:, None, None]
    X, Y, Z, HAB = x[None, :, None], y[None, :, None], z[None], hab[None]
    eta = eta_fn(t[:, None], x[None, :], y[None, :]) * np.ones((t.size, x.size))
    wet = np.isfinite(Z) & (Z < SWL + eta[:, :, None])
    u = np.where(wet, u_fn(T, X, Y, Z, HAB) * np.ones(wet.shape), np.nan)
    v = np.where(wet, v_fn(T, X, Y, Z, HAB) * np.ones(wet.shape), np.nan)
    dry_col = ~wet.any(axis=-1)
    eta = np.where(dry_col, np.nan, eta)
    f32 = np.float32
    ds = xr.Dataset(
        {
            "z": (("column", "level"), z), "height_above_bed": (("column", "level"), hab),
            "bed_elevation": ("column", bed), "still_water_depth": ("column", SWL - bed),
            "u": (("time", "column", "level"), u.astype(f32), {"standard_name": "sea_water_x_velocity"}),
            "v": (("time", "column", "level"), v.astype(f32), {"standard_name": "sea_water_y_velocity"}),
            "w": (("time", "column", "level"), np.where(wet, 0.0, np.nan).astype(f32)),
            "alpha": (("time", "column", "level"), np.where(wet, 1.0, 0.0).astype(f32)),
            "wet": (("time", "column", "level"), wet.astype(np.int8)),
            "eta": (("time", "column"), eta.astype(f32),
                    {"standard_name": "sea_surface_height_above_mean_sea_level"}),
        },
        coords={"time": _time_coord(t), "x": ("column", x, {"units": "m"}), "y": ("column", y, {"units": "m"})},
        attrs={"featureType": "timeSeriesProfile", "still_water_level_m": SWL, "history": history},
    )
    if station_names is not None:
        ds["station_name"] = ("column", np.array(station_names, dtype=object))
    ds.to_netcdf(path, engine="netcdf4", unlimited_dims=["time"])


def write_gauges(path, x, y, t, eta_fn):
    x, y = np.asarray(x, float), np.asarray(y, float)
    eta = eta_fn(t[:, None], x[None, :], y[None, :]) * np.ones((t.size, x.size))
    ds = xr.Dataset({"eta": (("time", "gauge"), eta.astype(np.float32)),
                     "bed_elevation": ("gauge", np.zeros_like(x))},
                    coords={"time": _time_coord(t), "x": ("gauge", x), "y": ("gauge", y)},
                    attrs={"featureType": "timeSeries", "still_water_level_m": SWL,
                           "history": "2024-01-01T00:00:00Z: surfsph extract-probes (test)"})
    ds.to_netcdf(path, engine="netcdf4", unlimited_dims=["time"])


def zero(T, X, Y, *rest):
    return 0.0 * T


def grid_points(xs, ys):
    X, Y = np.meshgrid(xs, ys)
    return X.ravel(), Y.ravel()


def make_probe_dir(tmp_path, *, grid_u=zero, grid_v=zero, grid_eta=zero, bed_fn=None,
                   tr_u=zero, tr_eta=zero, gauge_eta=zero, t=None, dimensions=3,
                   xs=(10.0, 10.2, 10.4, 10.6), ys=(0.1, 0.3, 0.5)):
    t = times() if t is None else t
    d = tmp_path / "probes"
    d.mkdir(exist_ok=True)
    bed_fn = bed_fn or (lambda x, y: 0.05 + 0.0 * x)
    gx, gy = grid_points(np.array(xs), np.array(ys) if dimensions == 3 else np.array([1.5]))
    write_columns(d / "grid.nc", gx, gy, bed_fn(gx, gy), t, grid_u, grid_v, grid_eta)
    if dimensions == 3:
        ty = np.arange(3.0, 3.96, 0.05)
        tx = np.full_like(ty, 11.4)
        write_columns(d / "transect_x11.4.nc", tx, ty, bed_fn(tx, ty), t, tr_u, zero, tr_eta)
        write_columns(d / "profiles.nc", [10.0, 11.4], [1.5, 3.5], [0.1, 0.12], t, tr_u, zero, tr_eta,
                      station_names=["bar_seaward", "channel_mid"])
    write_gauges(d / "gauges.nc", [1.0, 2.0, 5.0], [1.5, 1.5, 1.5], t, gauge_eta)
    return d


def run_average(tmp_path, probes, cfg=None):
    out = tmp_path / "means.nc"
    average_probes(probes, cfg or case_cfg(), 0.04, SWL, out, "abc123")
    return xr.open_dataset(out, engine="netcdf4")


# ------------------------------------------------------------------------------------------------

def test_flux_form_depth_average_matches_analytic_integral(tmp_path):
    """u = U0 + a cos(ωt) uniform in z, η = A cos(ωt + φ): Q = ⟨u (h + η)⟩ = U0 h + a A cos φ / 2."""
    U0, a, A, phi = 0.1, 0.3, 0.06, 0.7

    def u_fn(T, *r):
        return U0 + a * np.cos(OMEGA * T)

    def eta_fn(T, X, Y):
        return A * np.cos(OMEGA * T + phi)

    def bed_fn(x, y):
        return 0.05 + 0.01 * (x - 10.0) + 0.02 * y  # h from 0.39 to 0.40

    probes = make_probe_dir(tmp_path, grid_u=u_fn, grid_v=u_fn, grid_eta=eta_fn, bed_fn=bed_fn)
    with run_average(tmp_path, probes) as ds:
        w = 0  # last10
        X, Y = np.meshgrid(ds.grid_x.values, ds.grid_y.values)
        h = SWL - bed_fn(X, Y)
        expected = (U0 * h + a * A * math.cos(phi) / 2) / h  # set-up is 0 over whole periods
        np.testing.assert_allclose(ds.setup.isel(window=w).values, 0.0, atol=1e-7)
        # float32 storage of u and eta: 1e-6 relative
        np.testing.assert_allclose(ds.U.isel(window=w).values, expected, rtol=2e-6)
        np.testing.assert_allclose(ds.V.isel(window=w).values, expected, rtol=2e-6)
        np.testing.assert_allclose(ds.mean_depth.isel(window=w).values, h, atol=1e-7)
        # the plain Eulerian mean U0 is not the flux-form mean: the Stokes-like term is resolved
        assert np.all(np.abs(ds.U.isel(window=w).values - U0) > 0.015)


def test_column_flux_uniform_velocity_is_exact_for_cut_top_slab():
    """One column: nodes at 0.03, 0.05, ..; surface at 0.137 between nodes: q = u (ζ − bed)."""
    z = (0.03 + 0.02 * np.arange(10))[None, :]
    bed = np.array([0.01])
    for zeta in (0.137, 0.141, 0.15, 0.0305):
        wet = (z < zeta)[None]
        u = np.full((1, 1, 10), 0.7)
        q = column_flux(u, wet, np.array([[zeta]]), z, bed)
        assert q[0, 0] == pytest.approx(0.7 * (zeta - 0.01), rel=1e-12)
    # dry column (η undefined) carries nothing
    q = column_flux(np.full((1, 1, 10), 0.7), np.zeros((1, 1, 10), bool), np.array([[np.nan]]), z, bed)
    assert q[0, 0] == 0.0


def test_setup_recovered_exactly_and_dry_columns(tmp_path):
    """η = S(x, y) + A cos ωt → η̄ = S; a column wet less than half the time → NaN."""
    A = 0.05

    def eta_fn(T, X, Y):
        return 0.01 * (X - 10.0) - 0.004 * Y + A * np.cos(OMEGA * T)

    with run_average(tmp_path, make_probe_dir(tmp_path, grid_eta=eta_fn, gauge_eta=eta_fn)) as ds:
        X, Y = np.meshgrid(ds.grid_x.values, ds.grid_y.values)
        for w in range(2):
            np.testing.assert_allclose(ds.setup.isel(window=w).values, 0.01 * (X - 10.0) - 0.004 * Y,
                                       atol=2e-8)
        g = ds.gauge_setup.isel(window=0).values
        np.testing.assert_allclose(g, 0.01 * (np.array([1.0, 2.0, 5.0]) - 10.0) - 0.004 * 1.5, atol=2e-8)


def test_setup_relative_to_the_settled_level(tmp_path):
    """setup_reference = settled: η(t) = c + S(x) + A cos ωt for t > 0 with the settled still-water
    level η(0) = c (the boundary-gap lift of the surface) → set-up = S exactly, c removed."""
    A, c = 0.05, 0.013

    def eta_fn(T, X, Y):
        T = np.asarray(T)
        return np.where(T > 0, c + 0.01 * (X - 10.0) + A * np.cos(OMEGA * T), c)

    cfg = case_cfg()
    cfg["averaging"]["setup_reference"] = "settled"
    with run_average(tmp_path, make_probe_dir(tmp_path, grid_eta=eta_fn, gauge_eta=eta_fn), cfg) as ds:
        X, Y = np.meshgrid(ds.grid_x.values, ds.grid_y.values)
        np.testing.assert_allclose(ds.setup.isel(window=0).values, 0.01 * (X - 10.0), atol=2e-7)
        g = ds.gauge_setup.isel(window=0).values
        np.testing.assert_allclose(g, 0.01 * (np.array([1.0, 2.0, 5.0]) - 10.0), atol=2e-7)


def test_setup_nan_when_dry_more_than_half(tmp_path):
    """A column on a beach: bed above SWL + η for most of the cycle."""
    A = 0.05

    def bed_fn(x, y):
        return np.where(x > 10.5, SWL + 0.9 * A, 0.05 + 0 * x)  # x = 10.6: wet only at the crests

    def eta_fn(T, X, Y):
        return A * np.cos(OMEGA * T)

    with run_average(tmp_path, make_probe_dir(tmp_path, grid_eta=eta_fn, bed_fn=bed_fn)) as ds:
        s = ds.setup.isel(window=0).values
        assert np.all(np.isnan(s[:, -1]))
        assert np.all(np.isnan(ds.U.isel(window=0).values[:, -1]))
        np.testing.assert_allclose(s[:, :-1], 0.0, atol=1e-7)


def test_solid_body_rotation_vorticity_equals_omega(tmp_path):
    """U = −Ω y / 2, V = Ω x / 2 (uniform in depth, flat surface): ∂V/∂x − ∂U/∂y = Ω everywhere."""
    Om = 0.8

    def u_fn(T, X, Y, *r):
        return -Om * Y / 2 + 0 * T

    def v_fn(T, X, Y, *r):
        return Om * X / 2 + 0 * T

    with run_average(tmp_path, make_probe_dir(tmp_path, grid_u=u_fn, grid_v=v_fn)) as ds:
        np.testing.assert_allclose(ds.vorticity.values, Om, rtol=1e-5)
        X, Y = np.meshgrid(ds.grid_x.values, ds.grid_y.values)
        np.testing.assert_allclose(ds.U.isel(window=0).values, -Om * Y / 2, rtol=1e-6)


def test_vorticity_function_sign_for_rip_cell_rotation():
    """Anticlockwise rotation seen from above (x right, y up, z up) has Ω > 0."""
    x = np.linspace(0, 1, 5)
    y = np.linspace(0, 2, 7)
    X, Y = np.meshgrid(x, y)
    np.testing.assert_allclose(vorticity(-Y, X, x, y), 2.0)
    np.testing.assert_allclose(vorticity(3 * X + Y, 2 * X - 5 * Y, x, y), 2.0 - 1.0)


def test_one_third_depth_interpolation_of_linear_profile(tmp_path):
    """ū(z) = c0 + c1·(height above bed) (+ a wave oscillation) → u_third = c0 + c1 (h + η̄)/3."""
    c0, c1, a = -0.05, -0.4, 0.2

    def u_fn(T, X, Y, Z, HAB):
        return c0 + c1 * HAB + a * np.sin(OMEGA * T)

    def eta_fn(T, X, Y):
        return 0.01 + 0.04 * np.cos(OMEGA * T)

    def bed_fn(x, y):
        return 0.1 + 0.05 * (y - 3.0) + 0 * x

    probes = make_probe_dir(tmp_path, tr_u=u_fn, tr_eta=eta_fn, bed_fn=bed_fn)
    with run_average(tmp_path, probes) as ds:
        ty = ds.transect_y.values
        depth = SWL - bed_fn(11.4, ty) + 0.01
        np.testing.assert_allclose(ds.transect_u_third.isel(window=0).values, c0 + c1 * depth / 3,
                                   atol=2e-6)
        # profiles: Eulerian means at always-wet nodes equal the linear profile
        pz = ds.profile_z.isel(station=1).values
        pu = ds.profile_u.isel(window=0, station=1).values
        deep = np.isfinite(pz) & (pz < 0.25)
        np.testing.assert_allclose(pu[deep], c0 + c1 * pz[deep], atol=2e-6)
        assert list(ds.station_name.values) == ["bar_seaward", "channel_mid"]
        assert np.isnan(pu[np.isfinite(pz)][-1])  # top node above the crests: never wet


def test_pure_oscillation_averages_to_zero_over_whole_periods(tmp_path):
    def u_fn(T, *r):
        return 0.5 * np.cos(OMEGA * T + 0.3) + 0.2 * np.sin(2 * OMEGA * T)

    probes = make_probe_dir(tmp_path, grid_u=u_fn, grid_v=u_fn, tr_u=u_fn)
    with run_average(tmp_path, probes) as ds:
        for name in ("U", "V", "transect_u_third", "profile_u"):
            vals = ds[name].values
            assert np.nanmax(np.abs(vals)) < 1e-6, name
        assert int(ds.sizes["window"]) == 2
        np.testing.assert_allclose(ds.window_start_s.values, [25.0, 38.5])
        np.testing.assert_allclose(ds.window_end_s.values, [40.0, 40.0])


def test_window_holds_whole_periods():
    t = times()
    sel = window_indices(t, 25.0, 40.0, PERIOD / N_PER, "x.nc", "last10")
    assert sel.size == 10 * N_PER
    # 40 s is not a multiple of T/N = 0.075 s: the first sample is the first at or after 25 s
    assert 25.0 <= t[sel[0]] < 25.0 + PERIOD / N_PER and t[sel[-1]] < 40.0
    phases = np.round((t[sel] % PERIOD) / (PERIOD / N_PER)).astype(int) % N_PER
    assert np.all(np.bincount(phases, minlength=N_PER) == 10)  # every phase exactly 10 times
    sel = window_indices(t, 28.5, 30.0, PERIOD / N_PER, "x.nc", "one")  # aligned: t = 28.5 is sample 380
    assert sel.size == N_PER and t[sel[0]] == pytest.approx(28.5)


def test_window_not_covered_is_data_error(tmp_path):
    probes = make_probe_dir(tmp_path, t=times(t_end=30.0))
    with pytest.raises(DataError) as err:
        average_probes(probes, case_cfg(), 0.04, SWL, tmp_path / "means.nc", "h")
    msg = str(err.value)
    assert "does not cover averaging window" in msg and "\n" not in msg
    assert not (tmp_path / "means.nc").exists()


def test_missing_probe_file_is_data_error(tmp_path):
    probes = make_probe_dir(tmp_path)
    (probes / "profiles.nc").unlink()
    with pytest.raises(DataError, match="profiles.nc does not exist"):
        average_probes(probes, case_cfg(), 0.04, SWL, tmp_path / "means.nc", "h")


def test_gauge_wave_height_of_regular_waves(tmp_path):
    """η = H/2 cos(ωt + φ): mean zero-upcrossing height H (10-period and one-period windows)."""
    H = 0.19

    def eta_fn(T, X, Y):
        return 0.003 + H / 2 * np.cos(OMEGA * T + 0.4 * X)

    with run_average(tmp_path, make_probe_dir(tmp_path, gauge_eta=eta_fn)) as ds:
        np.testing.assert_allclose(ds.gauge_wave_height.values, H, rtol=2e-3)
        np.testing.assert_allclose(ds.gauge_setup.values, 0.003, atol=1e-7)


def test_zero_upcrossing_height_stays_within_the_series_range():
    """Each wave's crest and trough are refined by the parabola through the extreme sample and its
    neighbours only where that sample is the extreme of the three, which moves it by at most
    |a − c|/8 ≤ (max − min)/8: so every height, and their mean, is at most 1.25 (max − min) of the
    series.  A breaking-wave record with a small dip below the mean on a steep rising face (an extra
    up-crossing whose segment ends on the monotone rise) used to give a vertex far outside the
    samples: a mean height of 0.305 m for this record, whose range is 0.220 m (seen on the 2D bar
    line: 0.33 and 2.4 m at gauges whose η spans 0.13 m)."""
    from surfsph.averaging import zero_upcrossing_height

    t = np.arange(200) / 20.0  # 20 samples per period, 10 periods
    eta = 0.1 * np.sin(2 * np.pi * t)
    eta[41] = -0.0005 - eta.mean()  # a dip just below the mean on the rising face of the third wave
    eta[42] = 0.03
    eta[43] = 0.06
    eta[44] = 0.06 + (0.06 + 0.0005) * 0.999  # nearly straight through 41..44: the old vertex blew up
    span = eta.max() - eta.min()
    assert zero_upcrossing_height(eta) <= 1.25 * span
    rng = np.random.default_rng(5)
    for _ in range(200):
        e = 0.1 * np.sin(2 * np.pi * t + rng.uniform(0, 6)) + rng.normal(scale=0.02, size=t.size)
        e += np.where(rng.random(t.size) < 0.05, rng.normal(scale=0.05, size=t.size), 0.0)  # splashes
        assert zero_upcrossing_height(e) <= 1.25 * (e.max() - e.min())


def test_lowpass_rms_of_slow_modulation(tmp_path):
    """u = U0 + a cos ωt + b cos(Ωs t), Ωs = ω/5: one-period running means remove the wave and
    attenuate the slow part by the Dirichlet factor G; rms about the mean is then analytic."""
    U0, a, b = 0.05, 0.3, 0.04
    slow = OMEGA / 5

    def u_fn(T, *r):
        return U0 + a * np.cos(OMEGA * T) + b * np.cos(slow * T)

    with run_average(tmp_path, make_probe_dir(tmp_path, grid_u=u_fn, grid_v=zero)) as ds:
        dt = PERIOD / N_PER
        t_all = times()
        t = t_all[(t_all >= 25.0 - 1e-9) & (t_all < 40.0 - 1e-9)]
        assert t.size == 10 * N_PER
        G = math.sin(N_PER * slow * dt / 2) / (N_PER * math.sin(slow * dt / 2))
        starts = t[: 9 * N_PER + 1]
        lowpassed = U0 + b * G * np.cos(slow * (starts + (N_PER - 1) * dt / 2))
        mean_u = U0 + b * np.mean(np.cos(slow * t))  # 10 periods = 2 slow periods -> U0
        expected = math.sqrt(np.mean((lowpassed - mean_u) ** 2))
        np.testing.assert_allclose(ds.U_lowpass_rms.isel(window=0).values, expected, rtol=1e-4)
        np.testing.assert_allclose(ds.U.isel(window=0).values, U0, atol=1e-6)
        np.testing.assert_allclose(ds.V_lowpass_rms.isel(window=0).values, 0.0, atol=1e-7)
        assert np.all(np.isnan(ds.U_lowpass_rms.isel(window=1).values))  # one-period window


def test_two_dimensional_case(tmp_path):
    def u_fn(T, *r):
        return 0.1 + 0 * T

    probes = make_probe_dir(tmp_path, grid_u=u_fn, dimensions=2)
    with run_average(tmp_path, probes, case_cfg(dimensions=2)) as ds:
        assert ds.sizes["grid_y"] == 1 and ds.sizes["grid_x"] == 4
        assert "V" not in ds and "vorticity" not in ds and "transect_u_third" not in ds
        np.testing.assert_allclose(ds.U.values, 0.1, rtol=1e-6)
        assert ds.attrs["dimensions"] == 2


def test_cf_attributes_and_compression(tmp_path):
    with run_average(tmp_path, make_probe_dir(tmp_path)) as ds:
        assert ds.attrs["Conventions"] == "CF-1.11"
        assert ds.attrs["config_hash"] == "abc123"
        assert "surfsph extract-probes (test)" in ds.attrs["history"]
        assert ds.attrs["case"] == "synthetic" and float(ds.attrs["still_water_level_m"]) == SWL
        for name in ("setup", "U", "V", "vorticity", "transect_u_third", "profile_u", "gauge_setup"):
            assert ds[name].attrs["cell_methods"].startswith("time: mean"), name
            assert "m" in ds[name].attrs["units"] or ds[name].attrs["units"] == "s-1"
        assert ds.U.attrs["standard_name"] == "barotropic_sea_water_x_velocity"
        assert ds.setup.attrs["standard_name"] == "sea_surface_height_above_mean_sea_level"
        assert "last10" in ds.setup.attrs["comment"]
    with netCDF4.Dataset(tmp_path / "means.nc") as nc:
        assert nc["U"].filters()["zlib"]
        assert str(nc["window_name"][0]) == "last10"


def test_cli_average_findings_compare(tmp_path, monkeypatch, capsys):
    """The three commands on the repository config (case test3, dx 0.04) and synthetic probes."""
    import json
    import sys

    from surfsph import cli
    from surfsph.bathymetry import still_water_level
    from surfsph.config import case_config, load_config

    config = Path(__file__).resolve().parents[1] / "config" / "config.yaml"
    swl = still_water_level(case_config(load_config(config), "test3"))
    monkeypatch.setattr(sys.modules[__name__], "SWL", swl)
    probes = make_probe_dir(tmp_path)
    means, findings, comparison = tmp_path / "means.nc", tmp_path / "findings.json", tmp_path / "comparison.json"
    base = ["--config", str(config), "--case", "test3", "--dx", "0.04"]
    assert cli.main(["average", *base, "--probes-dir", str(probes), "--output", str(means)]) == 0
    with xr.open_dataset(means) as ds:
        assert list(ds.window_name.values) == ["t20", "t40", "last10"]
    assert cli.main(["findings", *base, "--means", str(means), "--output", str(findings)]) == 0
    assert json.loads(findings.read_text())["window"] == "last10"
    (tmp_path / "lab").mkdir()
    assert cli.main(["compare", *base, "--means", str(means), "--data-dir", str(tmp_path / "lab"),
                     "--output", str(comparison)]) == 0
    res = json.loads(comparison.read_text())
    assert res["datasets"]["transect"] == {**res["datasets"]["transect"], "status": "not available",
                                           "needs": "transect_x11.4.csv"}
    capsys.readouterr()
    assert cli.main(["average", *base, "--probes-dir", str(tmp_path / "none"), "--output", str(means)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("surfsph average: error: probe file") and err.count("\n") == 1
