"""The seed's qualitative findings as checks on the wave-averaged fields (DESIGN.md, Findings).

Reads ``means.nc`` at the primary window (``averaging.primary_window``) and writes
``findings.json``: ``{"case", "dx", "window", "checks": [{"name", "passed", "measured",
"criterion"}]}``; ``passed`` is null when a check does not apply (2D case) or its data are missing.

Regions (geometry section; x_bar = bar_seaward_edge_x_m, x_c = x_bar + bar_length_m is the bar
crest, W_b = bar_width_m):  bar section x_bar ≤ x ≤ x_c; channel = bar section with y > W_b;
trough x_c < x ≤ x_c + trough_length_m; near shore x > x_c.

Vorticity sign of the seed's circulation cells (seed §V.A, Fig. 8), derived in our frame
(x shoreward, y from the bar-side wall toward the channel-side wall, z up — right-handed):
over the bar the mean flow goes shoreward (U > 0 at small y), turns toward the channel near the
crest (V > 0 at large x), returns offshore in the channel (U < 0 at large y) and turns back onto the
bar at the seaward end (V < 0 at small x).  Hence ∂U/∂y < 0 and ∂V/∂x > 0, so
Ω = ∂V/∂x − ∂U/∂y > 0: the bar cell (which includes the rip) is anticlockwise seen from above,
matching the seed's "anticlockwise in the plan view", and Ω averaged over the bar section equals the
cell's circulation per unit area (Stokes), positive.  The near-shore cell rotates the opposite way:
Ω < 0 on average over x > x_c ("clockwise").

Checks
  rip_offshore_in_channel          transect ū(1/3 depth) mean < 0 and channel-mean U < 0
  rip_strengthens_toward_side_wall slope of −ū(1/3 depth) vs y > 0 (least squares; R² reported)
  circulation_cells_rotate_opposite mean Ω over the bar section > 0 and over x > x_c < 0
  setup_higher_behind_bar          mean over the trough x of [η̄(y < W_b) − η̄(y > W_b)] > 0
  rip_stronger_near_bed            at every channel profile station: ū(lowest wet level) < 0 and
                                   |ū(lowest)| > |ū(top wet level)|
  offshore_wave_height             gauges with 3 h0 ≤ x < x_bar (h0 = SWL, the offshore depth; beyond
                                   the piston's evanescent modes): |H̄ / H − 1| ≤ 0.10
  setup_positive_shoreward_of_break on each gauge line, the mean set-up at the gauges shoreward of the
                                   break point > 0; the break point is the highest wave at x ≥ x_bar
                                   (the seed §V: "the waves break on the bar"; over the flat offshore
                                   bed the waves only decay, so the highest wave there, next to the
                                   paddle, is no break point)
"""

from __future__ import annotations

import json
import math

import numpy as np

from .atomic import write_text_atomic
from .averaging import open_means, window_index
from .labdata import _clean

#: Tolerance of the offshore wave height on the target H (fraction).
WAVE_HEIGHT_TOLERANCE = 0.10
#: Gauges closer to the piston than this many offshore depths are skipped (evanescent modes).
EVANESCENT_DEPTHS = 3.0


def _missing(means, names) -> str | None:
    absent = [n for n in names if n not in means]
    return f"means file lacks {', '.join(absent)}" if absent else None


def _check(name: str, passed, measured: dict, criterion: str) -> dict:
    return {"name": name, "passed": None if passed is None else bool(passed),
            "measured": measured, "criterion": criterion}


def _nanmean(a) -> float:
    a = np.asarray(a, dtype=np.float64)
    ok = np.isfinite(a)
    return float(a[ok].mean()) if ok.any() else math.nan


def linear_fit(x, y) -> tuple[float, float, float, int]:
    """Least-squares line y = a + b x over the finite pairs: (slope b, intercept a, R², n)."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size < 3 or np.ptp(x) == 0.0:
        return math.nan, math.nan, math.nan, int(x.size)
    b, a = np.polyfit(x, y, 1)
    resid = y - (a + b * x)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid ** 2)) / ss_tot if ss_tot > 0 else math.nan
    return float(b), float(a), r2, int(x.size)


class _Regions:
    def __init__(self, means, case_cfg):
        g = case_cfg["geometry"]
        self.x_bar = float(g["bar_seaward_edge_x_m"])
        self.x_crest = self.x_bar + float(g["bar_length_m"])
        self.x_trough_end = self.x_crest + float(g["trough_length_m"])
        self.bar_width = float(g["bar_width_m"])
        self.X, self.Y = np.meshgrid(means["grid_x"].values, means["grid_y"].values)

    @property
    def bar_section(self):
        return (self.X >= self.x_bar) & (self.X <= self.x_crest)

    @property
    def channel(self):
        return self.bar_section & (self.Y > self.bar_width)

    @property
    def near_shore(self):
        return self.X > self.x_crest


def check_rip_offshore(means, w, reg: _Regions, three_d: bool) -> dict:
    crit = ("mean of transect_u_third (one third of the depth at the transect) < 0 and mean depth-averaged "
            f"U over the channel (y > {reg.bar_width:g} m, {reg.x_bar:g} <= x <= {reg.x_crest:g} m) < 0")
    if not three_d:
        return _check("rip_offshore_in_channel", None, {"reason": "2D case"}, crit)
    if (why := _missing(means, ["transect_u_third", "U"])):
        return _check("rip_offshore_in_channel", None, {"reason": why}, crit)
    u_third = _nanmean(means["transect_u_third"].isel(window=w).values)
    U = means["U"].isel(window=w).values
    u_chan = _nanmean(U[reg.channel])
    measured = {"transect_u_third_mean_m_s": u_third, "channel_U_mean_m_s": u_chan,
                "channel_points": int(np.isfinite(U[reg.channel]).sum())}
    passed = None if not (math.isfinite(u_third) and math.isfinite(u_chan)) else (u_third < 0 and u_chan < 0)
    return _check("rip_offshore_in_channel", passed, measured, crit)


def check_rip_toward_wall(means, w, three_d: bool) -> dict:
    crit = ("least-squares slope of -transect_u_third against y > 0 (offshore flow grows toward the "
            "channel-side wall); R^2 of the fit reported")
    if not three_d:
        return _check("rip_strengthens_toward_side_wall", None, {"reason": "2D case"}, crit)
    if (why := _missing(means, ["transect_u_third"])):
        return _check("rip_strengthens_toward_side_wall", None, {"reason": why}, crit)
    y = means["transect_y"].values
    offshore = -means["transect_u_third"].isel(window=w).values
    slope, intercept, r2, n = linear_fit(y, offshore)
    measured = {"slope_per_s": slope, "intercept_m_s": intercept, "r_squared": r2, "n_points": n,
                "offshore_speed_bar_side_m_s": float(offshore[np.isfinite(offshore)][0]) if n else None,
                "offshore_speed_wall_side_m_s": float(offshore[np.isfinite(offshore)][-1]) if n else None}
    return _check("rip_strengthens_toward_side_wall", None if not math.isfinite(slope) else slope > 0,
                  measured, crit)


def check_cells(means, w, reg: _Regions, three_d: bool) -> dict:
    crit = (f"mean vorticity dV/dx - dU/dy over the bar section ({reg.x_bar:g} <= x <= {reg.x_crest:g} m, "
            f"all y) > 0 (anticlockwise seen from above: shoreward over the bar, toward the channel, "
            f"offshore in the channel) and over the near-shore region (x > {reg.x_crest:g} m) < 0")
    if not three_d:
        return _check("circulation_cells_rotate_opposite", None, {"reason": "2D case"}, crit)
    if (why := _missing(means, ["vorticity"])):
        return _check("circulation_cells_rotate_opposite", None, {"reason": why}, crit)
    om = means["vorticity"].isel(window=w).values
    bar, shore = _nanmean(om[reg.bar_section]), _nanmean(om[reg.near_shore])
    measured = {"bar_cell_mean_vorticity_per_s": bar, "near_shore_mean_vorticity_per_s": shore,
                "expected_sign_bar_cell": "+", "expected_sign_near_shore": "-",
                "bar_cell_points": int(np.isfinite(om[reg.bar_section]).sum()),
                "near_shore_points": int(np.isfinite(om[reg.near_shore]).sum())}
    passed = None if not (math.isfinite(bar) and math.isfinite(shore)) else (bar > 0 and shore < 0)
    return _check("circulation_cells_rotate_opposite", passed, measured, crit)


def check_setup_behind_bar(means, w, reg: _Regions, three_d: bool) -> dict:
    crit = (f"mean over the trough columns ({reg.x_crest:g} < x <= {reg.x_trough_end:g} m) of "
            f"[setup(y < {reg.bar_width:g} m) - setup(y > {reg.bar_width:g} m) at the same x] > 0")
    if not three_d:
        return _check("setup_higher_behind_bar", None, {"reason": "2D case"}, crit)
    s = means["setup"].isel(window=w).values
    trough_cols = (means["grid_x"].values > reg.x_crest) & (means["grid_x"].values <= reg.x_trough_end)
    behind = reg.Y[:, 0] < reg.bar_width
    beyond = reg.Y[:, 0] > reg.bar_width
    diffs = [(_nanmean(s[behind, j]) - _nanmean(s[beyond, j])) for j in np.flatnonzero(trough_cols)]
    diff = _nanmean(diffs)
    measured = {"setup_difference_m": diff,
                "trough_behind_bar_mean_setup_m": _nanmean(s[np.ix_(behind, trough_cols)]),
                "trough_behind_channel_mean_setup_m": _nanmean(s[np.ix_(beyond, trough_cols)]),
                "channel_mean_setup_m": _nanmean(s[reg.channel]),
                "trough_columns": int(trough_cols.sum())}
    return _check("setup_higher_behind_bar", None if not math.isfinite(diff) else diff > 0, measured, crit)


def check_rip_near_bed(means, w, reg: _Regions, three_d: bool) -> dict:
    crit = (f"at every profile station in the channel (y > {reg.bar_width:g} m, {reg.x_bar:g} <= x <= "
            f"{reg.x_crest:g} m): mean u at the lowest wet level < 0 (offshore) and |u lowest| > |u top wet level|")
    if not three_d:
        return _check("rip_stronger_near_bed", None, {"reason": "2D case"}, crit)
    if (why := _missing(means, ["profile_u", "profile_z", "station_x", "station_y"])):
        return _check("rip_stronger_near_bed", None, {"reason": why}, crit)
    names = ([str(n) for n in np.asarray(means["station_name"].values).tolist()] if "station_name" in means
             else [f"station{k}" for k in range(means.sizes["station"])])
    sx, sy = means["station_x"].values, means["station_y"].values
    stations = {}
    results = []
    for k, name in enumerate(names):
        if not (sy[k] > reg.bar_width and reg.x_bar <= sx[k] <= reg.x_crest):
            continue
        u = means["profile_u"].isel(window=w, station=k).values
        z = means["profile_z"].isel(station=k).values
        ok = np.flatnonzero(np.isfinite(u) & np.isfinite(z))
        if ok.size < 2:
            stations[name] = {"reason": "fewer than two wet levels"}
            continue
        lo, hi = ok[np.argmin(z[ok])], ok[np.argmax(z[ok])]
        good = bool(u[lo] < 0 and abs(u[lo]) > abs(u[hi]))
        results.append(good)
        stations[name] = {"u_lowest_m_s": float(u[lo]), "z_lowest_m": float(z[lo]),
                          "u_top_m_s": float(u[hi]), "z_top_m": float(z[hi]), "passed": good}
    passed = all(results) if results else None
    return _check("rip_stronger_near_bed", passed, {"stations": stations}, crit)


def check_offshore_wave_height(means, w, reg: _Regions, target_height_m: float, swl_m: float) -> dict:
    x_min = EVANESCENT_DEPTHS * swl_m
    crit = (f"mean gauge wave height over {x_min:.3g} <= x < {reg.x_bar:g} m within "
            f"{100 * WAVE_HEIGHT_TOLERANCE:g} % of the target H = {target_height_m:g} m")
    if (why := _missing(means, ["gauge_x", "gauge_wave_height"])):
        return _check("offshore_wave_height", None, {"reason": why}, crit)
    gx = means["gauge_x"].values
    H = means["gauge_wave_height"].isel(window=w).values
    sel = (gx >= x_min) & (gx < reg.x_bar) & np.isfinite(H)
    if not sel.any():
        return _check("offshore_wave_height", None, {"reason": "no gauge offshore of the bar"}, crit)
    mean_h = float(H[sel].mean())
    rel = mean_h / target_height_m - 1.0
    measured = {"mean_wave_height_m": mean_h, "target_wave_height_m": target_height_m,
                "relative_error": rel, "min_m": float(H[sel].min()), "max_m": float(H[sel].max()),
                "n_gauges": int(sel.sum())}
    return _check("offshore_wave_height", abs(rel) <= WAVE_HEIGHT_TOLERANCE, measured, crit)


def check_setup_shoreward_of_break(means, w, reg: _Regions) -> dict:
    crit = (f"on each gauge line (one y), the break point is the gauge with the largest wave height at "
            f"x >= {reg.x_bar:g} m (where the bed starts to rise: the waves break on the bar); the mean "
            f"set-up over the wet gauges shoreward of it > 0")
    if (why := _missing(means, ["gauge_x", "gauge_y", "gauge_wave_height", "gauge_setup"])):
        return _check("setup_positive_shoreward_of_break", None, {"reason": why}, crit)
    gx, gy = means["gauge_x"].values, means["gauge_y"].values
    H = means["gauge_wave_height"].isel(window=w).values
    S = means["gauge_setup"].isel(window=w).values
    lines = {}
    results = []
    for y in np.unique(np.round(gy, 6)):
        on = np.isclose(gy, y, atol=1e-6)
        shoaling = on & (gx >= reg.x_bar) & np.isfinite(H)
        if not shoaling.any():
            continue
        idx = np.flatnonzero(shoaling)
        ib = idx[np.argmax(H[shoaling])]
        shore = on & (gx > gx[ib]) & np.isfinite(S)
        entry = {"break_x_m": float(gx[ib]), "break_wave_height_m": float(H[ib]),
                 "n_gauges_shoreward": int(shore.sum())}
        if np.isfinite(H[on]).any():
            iall = np.flatnonzero(on)[np.nanargmax(H[on])]
            entry["largest_wave_x_m"] = float(gx[iall])
            entry["largest_wave_height_m"] = float(H[iall])
        if shore.any():
            entry["mean_setup_shoreward_m"] = float(S[shore].mean())
            entry["passed"] = bool(S[shore].mean() > 0)
            results.append(entry["passed"])
        lines[f"y={y:g}"] = entry
    passed = all(results) if results else None
    return _check("setup_positive_shoreward_of_break", passed, {"lines": lines}, crit)


def _checks_at(means, w: int, case_cfg: dict, reg: _Regions, three_d: bool, swl: float) -> list[dict]:
    return [
        check_rip_offshore(means, w, reg, three_d),
        check_rip_toward_wall(means, w, three_d),
        check_cells(means, w, reg, three_d),
        check_setup_behind_bar(means, w, reg, three_d),
        check_rip_near_bed(means, w, reg, three_d),
        check_offshore_wave_height(means, w, reg, float(case_cfg["waves"]["height_m"]), swl),
        check_setup_shoreward_of_break(means, w, reg),
    ]


#: The headline number of each check, per window (``findings_by_window``): check -> (key, measured key).
HEADLINES = {
    "rip_offshore_in_channel": (("transect_u_third_mean_m_s", "transect_u_third_mean_m_s"),
                                ("channel_U_mean_m_s", "channel_U_mean_m_s")),
    "rip_strengthens_toward_side_wall": (("transect_offshore_slope_per_s", "slope_per_s"),),
    "circulation_cells_rotate_opposite": (("bar_cell_mean_vorticity_per_s", "bar_cell_mean_vorticity_per_s"),
                                          ("near_shore_mean_vorticity_per_s", "near_shore_mean_vorticity_per_s")),
    "setup_higher_behind_bar": (("setup_behind_bar_minus_channel_m", "setup_difference_m"),),
    "offshore_wave_height": (("offshore_wave_height_relative_error", "relative_error"),),
}


def _headline(checks: list[dict]) -> dict:
    out = {}
    for c in checks:
        for key, measured_key in HEADLINES.get(c["name"], ()):
            v = c["measured"].get(measured_key)
            out[key] = float(v) if isinstance(v, (int, float)) else None
        if c["name"] == "setup_positive_shoreward_of_break":
            vals = [ln["mean_setup_shoreward_m"] for ln in c["measured"].get("lines", {}).values()
                    if "mean_setup_shoreward_m" in ln]
            out["setup_shoreward_of_break_mean_m"] = float(np.mean(vals)) if vals else None
    return out


def _open_findings(means_path, case_cfg: dict):
    means = open_means(means_path)
    three_d = int(means.attrs.get("dimensions", case_cfg.get("dimensions", 3))) == 3 and "V" in means
    swl = float(means.attrs.get("still_water_level_m", math.nan))
    return means, _Regions(means, case_cfg), three_d, swl


def compute_findings(means_path, case_cfg: dict, dx: float | None = None) -> dict:
    """Evaluate every check on ``means_path`` at the primary window; returns the findings dict,
    with ``by_window``: every window's pass/fail and headline numbers (``findings_by_window``)."""
    window = case_cfg["averaging"]["primary_window"]
    means, reg, three_d, swl = _open_findings(means_path, case_cfg)
    with means:
        w = window_index(means, window, means_path)
        if dx is None and "particle_spacing_m" in means.attrs:
            dx = float(means.attrs["particle_spacing_m"])
        checks = _checks_at(means, w, case_cfg, reg, three_d, swl)
        by_window = _by_window(means, case_cfg, reg, three_d, swl)
    return _clean({"case": case_cfg["name"], "dx": dx, "window": window, "checks": checks,
                   "by_window": by_window})


def _by_window(means, case_cfg, reg, three_d, swl) -> list[dict]:
    rows = []
    names = [str(n) for n in np.asarray(means["window_name"].values).tolist()]
    for w, name in enumerate(names):
        checks = _checks_at(means, w, case_cfg, reg, three_d, swl)
        rows.append({"window": name, "start_s": float(means["window_start_s"].values[w]),
                     "end_s": float(means["window_end_s"].values[w]),
                     "passed": {c["name"]: c["passed"] for c in checks},
                     "n_passed": sum(c["passed"] is True for c in checks),
                     "n_applicable": sum(c["passed"] is not None for c in checks),
                     **_headline(checks)})
    return rows


def findings_by_window(means_path, case_cfg: dict) -> list[dict]:
    """Every check at every window of ``means_path``, in the file's window order: per window its
    name, start_s, end_s, ``passed`` {check: bool | None}, ``n_passed``, ``n_applicable`` and the
    checks' headline numbers (:data:`HEADLINES`, plus the mean set-up shoreward of the break over
    the gauge lines) — how the seed's findings develop over a run (the seed §V.A: "rip current
    intensity is also changing with time")."""
    means, reg, three_d, swl = _open_findings(means_path, case_cfg)
    with means:
        return _clean(_by_window(means, case_cfg, reg, three_d, swl))


def write_findings(means_path, case_cfg: dict, out_path, dx: float | None = None) -> dict:
    """Compute the findings and write them as JSON atomically; returns them."""
    result = compute_findings(means_path, case_cfg, dx)
    write_text_atomic(out_path, json.dumps(result, indent=2) + "\n")
    return result
