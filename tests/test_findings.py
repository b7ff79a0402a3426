"""Findings (seed §V) on constructed mean fields: a rip cell passes, its mirror image fails.

The fields come from stream functions with analytic velocities and vorticity (Ω = −∇²ψ for
U = ∂ψ/∂y, V = −∂ψ/∂x), written in the DESIGN.md "Means" layout.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr

from surfsph.findings import compute_findings, linear_fit, write_findings

X_BAR, X_CREST, W, WB, TROUGH = 8.0, 12.8, 4.0, 3.0, 1.9
X_SHORE = 18.6
SWL = 0.41
H_TARGET = 0.19


def case_cfg(dimensions=3):
    return {
        "name": "test3" if dimensions == 3 else "test3_bar2d", "dimensions": dimensions,
        "waves": {"period_s": 1.5, "height_m": H_TARGET},
        "geometry": {"tank_width_m": W, "bar_seaward_edge_x_m": X_BAR, "bar_length_m": X_CREST - X_BAR,
                     "bar_width_m": WB, "trough_length_m": TROUGH},
        "averaging": {"primary_window": "last10"},
        "probes": {"transect": {"x_m": 11.4}},
    }


def rip_fields(X, Y, sign=1.0, A=0.05, B=0.03):
    """ψ = sign·[A sin(π(x − x_bar)/L_b) sin(πy/W) on the bar section − B sin(π(x − x_c)/L_s) sin(πy/W)
    near shore]: U = ∂ψ/∂y, V = −∂ψ/∂x, Ω = −∇²ψ (positive over the bar for sign = +1)."""
    lb, ls, ky = X_CREST - X_BAR, X_SHORE - X_CREST, math.pi / W
    U = np.zeros_like(X)
    V = np.zeros_like(X)
    Om = np.zeros_like(X)
    for amp, x0, L in ((A, X_BAR, lb), (-B, X_CREST, ls)):
        kx = math.pi / L
        inside = (X >= x0) & (X <= x0 + L)
        sx, cx = np.sin(kx * (X - x0)), np.cos(kx * (X - x0))
        sy, cy = np.sin(ky * Y), np.cos(ky * Y)
        U += np.where(inside, sign * amp * sx * ky * cy, 0.0)
        V += np.where(inside, -sign * amp * kx * cx * sy, 0.0)
        Om += np.where(inside, sign * amp * (kx ** 2 + ky ** 2) * sx * sy, 0.0)
    return U, V, Om


def make_means(path, sign=1.0, dimensions=3, wave_scale=1.0, offshore_decay=0.0, set_down=-0.002,
               setup_at_break=0.004):
    gx = np.round(np.arange(7.0, 18.41, 0.2), 6)
    gy = np.round(np.arange(0.1, 3.91, 0.2), 6) if dimensions == 3 else np.array([1.5])
    X, Y = np.meshgrid(gx, gy)
    U, V, Om = rip_fields(X, Y, sign)
    trough = (X > X_CREST) & (X <= X_CREST + TROUGH)
    setup = 0.004 + np.where(trough, sign * 0.003 * np.tanh((WB - Y) / 0.2), 0.0)
    gauge_x = np.concatenate([np.arange(0.5, 17.01, 0.25)] * 2)
    gauge_y = np.repeat([1.5, 3.5], gauge_x.size // 2)
    # shoaling to a break point at x = 11 m, then decay; set-down offshore, set-up shoreward
    # (offshore_decay > 0: the waves also decay along the flat, so the largest is next to the paddle)
    gh = wave_scale * H_TARGET * np.where(gauge_x <= 11.0, 1.0 + 0.02 * np.maximum(gauge_x - X_BAR, 0),
                                          (1.0 + 0.06) * np.exp(-(gauge_x - 11.0) / 3.0))
    gh *= 1.0 + offshore_decay * np.maximum(X_BAR - gauge_x, 0.0)
    gs = np.where(gauge_x <= 11.0, set_down, setup_at_break + 0.001 * (gauge_x - 11.0))
    data = {
        "window_name": ("window", np.array(["last10", "t40"], dtype=object)),
        "window_start_s": ("window", [25.0, 38.5]), "window_end_s": ("window", [40.0, 40.0]),
        "bed_elevation": (("grid_y", "grid_x"), 0.1 + 0 * X),
        "setup": (("window", "grid_y", "grid_x"), np.stack([setup, setup])),
        "mean_depth": (("window", "grid_y", "grid_x"), np.stack([0.3 + setup] * 2)),
        "U": (("window", "grid_y", "grid_x"), np.stack([U, U])),
        "U_lowpass_rms": (("window", "grid_y", "grid_x"), np.stack([0 * U, 0 * U])),
        "gauge_x": ("gauge", gauge_x), "gauge_y": ("gauge", gauge_y),
        "gauge_setup": (("window", "gauge"), np.stack([gs, gs])),
        "gauge_wave_height": (("window", "gauge"), np.stack([gh, gh])),
    }
    coords = {"grid_x": gx, "grid_y": gy}
    if dimensions == 3:
        ty = np.round(np.arange(3.0, 3.96, 0.05), 6)
        u_third = rip_fields(np.full_like(ty, 11.4), ty, sign)[0]
        z = np.array([0.04, 0.08, 0.12, 0.16, 0.20, np.nan])
        prof = []
        for name, x, y in (("bar_crest", 12.4, 1.5), ("channel_seaward", 10.0, 3.5), ("channel_mid", 11.4, 3.5)):
            base = rip_fields(np.array([x]), np.array([y]), sign)[0][0]
            prof.append(base * (1.6 - 2.5 * np.nan_to_num(z, nan=0.0)) + 0 * z)  # |u| larger near the bed
        prof = np.array(prof)
        data.update({
            "V": (("window", "grid_y", "grid_x"), np.stack([V, V])),
            "V_lowpass_rms": (("window", "grid_y", "grid_x"), np.stack([0 * V, 0 * V])),
            "vorticity": (("window", "grid_y", "grid_x"), np.stack([Om, Om])),
            "transect_u_third": (("window", "transect_y"), np.stack([u_third, u_third])),
            "station_name": ("station", np.array(["bar_crest", "channel_seaward", "channel_mid"], dtype=object)),
            "station_x": ("station", [12.4, 10.0, 11.4]), "station_y": ("station", [1.5, 3.5, 3.5]),
            "profile_z": (("station", "level"), np.stack([z] * 3)),
            "profile_u": (("window", "station", "level"), np.stack([prof, prof])),
            "profile_v": (("window", "station", "level"), np.stack([0 * prof, 0 * prof])),
        })
        coords["transect_y"] = ty
    ds = xr.Dataset(data, coords=coords, attrs={"case": "test3", "particle_spacing_m": 0.02,
                                                "still_water_level_m": SWL, "dimensions": dimensions})
    ds.to_netcdf(path, engine="netcdf4")
    return path


def by_name(result):
    return {c["name"]: c for c in result["checks"]}


def test_constructed_rip_cell_passes_every_check(tmp_path):
    res = compute_findings(make_means(tmp_path / "means.nc"), case_cfg(), 0.02)
    assert res["case"] == "test3" and res["dx"] == 0.02 and res["window"] == "last10"
    checks = by_name(res)
    assert set(checks) == {"rip_offshore_in_channel", "rip_strengthens_toward_side_wall",
                           "circulation_cells_rotate_opposite", "setup_higher_behind_bar",
                           "rip_stronger_near_bed", "offshore_wave_height", "setup_positive_shoreward_of_break"}
    for name, c in checks.items():
        assert c["passed"] is True, (name, c)
        assert c["criterion"]
    assert checks["rip_offshore_in_channel"]["measured"]["channel_U_mean_m_s"] < 0
    m = checks["rip_strengthens_toward_side_wall"]["measured"]
    assert m["slope_per_s"] > 0 and 0.9 < m["r_squared"] <= 1.0
    assert checks["circulation_cells_rotate_opposite"]["measured"]["bar_cell_mean_vorticity_per_s"] > 0
    assert checks["setup_higher_behind_bar"]["measured"]["setup_difference_m"] > 0
    stations = checks["rip_stronger_near_bed"]["measured"]["stations"]
    assert set(stations) == {"channel_seaward", "channel_mid"}  # bar_crest is not in the channel


def test_mirror_image_fails_the_rip_checks(tmp_path):
    """Reversing the circulation (and the set-up contrast) fails every 3D finding; the 2D-applicable
    wave checks are unaffected."""
    checks = by_name(compute_findings(make_means(tmp_path / "means.nc", sign=-1.0), case_cfg(), 0.02))
    for name in ("rip_offshore_in_channel", "rip_strengthens_toward_side_wall",
                 "circulation_cells_rotate_opposite", "setup_higher_behind_bar", "rip_stronger_near_bed"):
        assert checks[name]["passed"] is False, name
    assert checks["offshore_wave_height"]["passed"] is True
    assert checks["setup_positive_shoreward_of_break"]["passed"] is True


def test_two_dimensional_case_marks_3d_checks_not_applicable(tmp_path):
    out = tmp_path / "findings.json"
    write_findings(make_means(tmp_path / "means.nc", dimensions=2), case_cfg(2), out, 0.02)
    res = json.loads(out.read_text())
    assert set(res) == {"case", "dx", "window", "checks", "by_window"}
    checks = by_name(res)
    for name in ("rip_offshore_in_channel", "rip_strengthens_toward_side_wall",
                 "circulation_cells_rotate_opposite", "setup_higher_behind_bar", "rip_stronger_near_bed"):
        assert checks[name]["passed"] is None
    assert checks["offshore_wave_height"]["passed"] is True
    assert checks["setup_positive_shoreward_of_break"]["passed"] is True


def test_offshore_wave_height_outside_tolerance_fails(tmp_path):
    checks = by_name(compute_findings(make_means(tmp_path / "m.nc", wave_scale=0.85), case_cfg(), 0.02))
    c = checks["offshore_wave_height"]
    assert c["passed"] is False
    assert c["measured"]["relative_error"] == pytest.approx(0.85 * 1.0 - 1.0, abs=0.02)


def test_break_point_is_the_highest_wave_on_the_bar_not_next_to_the_paddle(tmp_path):
    """Waves decaying along the flat (largest at x = 0.5 m) and shoaling to a break at 11 m over the
    bar, with a set-down of 6 mm seaward of the break: the set-up shoreward of the break passes (with
    the paddle's gauge as the break point the set-down would dominate the mean and it would fail);
    a set-down shoreward of the break fails."""
    checks = by_name(compute_findings(make_means(tmp_path / "a.nc", offshore_decay=0.05, set_down=-0.006),
                                      case_cfg(), 0.02))
    c = checks["setup_positive_shoreward_of_break"]
    assert c["passed"] is True
    for line in c["measured"]["lines"].values():
        assert line["break_x_m"] == pytest.approx(11.0) and line["largest_wave_x_m"] == pytest.approx(0.5)
        assert line["mean_setup_shoreward_m"] > 0
    checks = by_name(compute_findings(make_means(tmp_path / "b.nc", offshore_decay=0.05, setup_at_break=-0.01),
                                      case_cfg(), 0.02))
    assert checks["setup_positive_shoreward_of_break"]["passed"] is False


def test_findings_by_window_follow_each_window(tmp_path):
    """A means file whose second window holds the mirror-image circulation: by window, the first
    passes all seven checks and the second fails the five rip checks, with the headline numbers
    reversed in sign; the primary window's checks equal the first row's."""
    good = make_means(tmp_path / "good.nc")
    mirror = make_means(tmp_path / "mirror.nc", sign=-1.0)
    with xr.open_dataset(good) as a, xr.open_dataset(mirror) as b:
        mixed = a.load().copy()
        b = b.load()
        for name, var in mixed.data_vars.items():
            if "window" in var.dims and name not in ("window_name", "window_start_s", "window_end_s"):
                mixed[name] = xr.concat([var.isel(window=0), b[name].isel(window=1)], dim="window")
    path = tmp_path / "mixed.nc"
    mixed.to_netcdf(path, engine="netcdf4")
    res = compute_findings(path, case_cfg(), 0.02)
    first, second = res["by_window"]
    assert (first["window"], second["window"]) == ("last10", "t40")
    assert (first["start_s"], first["end_s"], second["start_s"]) == (25.0, 40.0, 38.5)
    assert first["n_passed"] == first["n_applicable"] == 7 and second["n_passed"] == 2
    assert first["passed"] == {c["name"]: c["passed"] for c in res["checks"]}
    assert second["passed"]["rip_offshore_in_channel"] is False and second["passed"]["offshore_wave_height"] is True
    for key in ("channel_U_mean_m_s", "transect_u_third_mean_m_s", "bar_cell_mean_vorticity_per_s",
                "setup_behind_bar_minus_channel_m"):
        assert first[key] == pytest.approx(-second[key], rel=1e-9, abs=1e-12), key
    assert first["channel_U_mean_m_s"] < 0 and first["setup_shoreward_of_break_mean_m"] > 0


def test_linear_fit_r_squared():
    y = np.array([3.0, 3.25, 3.5, 3.75])
    slope, intercept, r2, n = linear_fit(y, 0.2 * y - 0.5)
    assert (slope, intercept, r2, n) == (pytest.approx(0.2), pytest.approx(-0.5), pytest.approx(1.0), 4)
    slope, _, r2, _ = linear_fit(y, np.array([0.0, 1.0, 0.0, 1.0]))
    # by hand: x̄ = 3.375, Sxy = 0.25, Sxx = 0.3125 -> b = 0.8; R² = b² Sxx / Syy = 0.2
    assert slope == pytest.approx(0.8) and r2 == pytest.approx(0.2)
