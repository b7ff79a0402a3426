"""Wave-averaged fields from the probe records: ``results/{case}/dx{dx}/means.nc`` (DESIGN.md, Means).

Definitions (methods.md §11, seed §V).  ⟨·⟩ is the mean over the samples of one averaging window.

Windows
    A window is a whole number P of wave periods T ending at ``end_s``: start = end − P·T, and the
    samples with start ≤ t < end are used.  The probes sample every T/N exactly
    (N = ``run.probe_samples_per_period``), so a window holds exactly P·N samples; a record that does
    not cover a window (or has gaps in it) is a :class:`DataError`.  Because whole periods are used,
    a pure oscillation averages to zero (to round-off).

Set-up
    η in the probe files is already relative to still-water level (SWL), so the set-up is
    η̄ = ⟨η⟩ over the instants at which η is defined (the column is wet); η̄ = NaN when the column is
    dry at more than half of the window's instants.  (DESIGN.md writes ⟨η⟩ − SWL for a surface
    elevation measured from the floor; with η relative to SWL the subtraction is already done.)
    ``mean_depth`` = h + η̄ with h the still-water depth.

Depth-averaged current (flux form)
    q(t) = ∫_bed^{ζ(t)} u dz with ζ = SWL + η the instantaneous surface, evaluated on each column of
    nodes z_0 < z_1 < … as Σ_k u_k Δz_k over the wet nodes.  Node k's slab runs between the midpoints
    to its neighbours, (z_{k−1} + z_k)/2 … (z_k + z_{k+1})/2; the lowest wet node's slab extends
    down to the bed and the topmost wet node's slab (the highest wet node below ζ) ends exactly at
    ζ (cut or extended); every slab is also cut at ζ.  Dry nodes contribute 0, and a dry column
    (η undefined) has q = 0.  For a velocity uniform in z the sum is the exact integral u·(ζ − bed);
    otherwise it is the midpoint rule (second order in the node spacing).
    Q = ⟨q⟩,  U = Q / (h + η̄)   (likewise V from v).  U = NaN where h + η̄ < half a particle spacing.

Vorticity of the mean depth-averaged flow
    Ω = ∂V/∂x − ∂U/∂y by second-order central differences on the probe lattice (one-sided first-order
    differences at the lattice edges; ``numpy.gradient``).  Exact for fields linear in x and y.

Eulerian means at fixed nodes
    ū_k = mean of u_k over the instants at which node k is wet; NaN if it is wet at fewer than half of
    the window's instants.  Profiles at the stations are these means at each level.

One-third-depth velocity (Drønen's measurement height)
    On the transect columns: ū linearly interpolated in height above the bed to
    f·(h + η̄) with f = ``averaging.one_third_depth_fraction``; NaN if that height is outside the range
    of nodes with a defined mean (no extrapolation).

Low-passed variability
    Ũ_j = ⟨q⟩_T,j / (h + ⟨η⟩_T,j): the one-period running mean (N consecutive samples, wholly inside
    the window) of the depth-averaged flow; U_lowpass_rms = sqrt(mean_j (Ũ_j − U)²), the rms about
    the window mean U.  A one-period window has a single running mean, so the rms is undefined (NaN).

Gauges
    gauge_setup = ⟨η⟩ as above; gauge_wave_height = mean zero-upcrossing wave height: η − ⟨η⟩ is cut
    at its zero up-crossings and each complete wave's height is max − min, the extremes refined by a
    parabola through the extreme sample and its neighbours.  A window with fewer than two
    up-crossings (one period) is treated as one periodic wave: H = max − min over the window.
    Dry instants at a gauge (swash) count as troughs (filled with the window minimum); NaN if the
    gauge is dry more than half the window.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import xarray as xr

from .atomic import atomic_path
from .errors import DataError
from .provenance import global_attributes

#: Seconds per time unit of a CF "<unit> since <date>" string.
_TIME_UNIT_S = {"seconds": 1.0, "second": 1.0, "s": 1.0, "minutes": 60.0, "minute": 60.0,
                "hours": 3600.0, "hour": 3600.0, "days": 86400.0, "day": 86400.0}
#: Model time t = 0 (conventions.md: model time as seconds since this date).
MODEL_EPOCH = np.datetime64("2000-01-01T00:00:00", "ns")
#: Samples per block of the depth integration (bounds the temporaries to a few block-sized arrays).
_TIME_BLOCK = 40


# ----------------------------------------------------------------------------------------------
# Reading probe files
# ----------------------------------------------------------------------------------------------

def transect_file_name(case_cfg: dict) -> str:
    """Probe file of the transect, e.g. ``transect_x11.4.nc`` (from probes.transect.x_m)."""
    return f"transect_x{case_cfg['probes']['transect']['x_m']:g}.nc"


def probe_file_names(case_cfg: dict) -> list[str]:
    """The probe files a case produces (DESIGN.md, Probe netCDF): grid.nc, then for 3D cases
    transect_x{x}.nc and profiles.nc when those probes are configured, then gauges.nc."""
    names = ["grid.nc"]
    if int(case_cfg.get("dimensions", 3)) == 3:
        probes = case_cfg.get("probes", {})
        if probes.get("transect"):
            names.append(transect_file_name(case_cfg))
        if probes.get("profiles"):
            names.append("profiles.nc")
    names.append("gauges.nc")
    return names


def open_probe_file(path: str | Path) -> xr.Dataset:
    """Open a probe netCDF file lazily (times not decoded); a missing/unreadable file is a DataError."""
    p = Path(path)
    if not p.is_file():
        raise DataError(f"probe file {p} does not exist (run the extract_probes stage first)")
    try:
        return xr.open_dataset(p, engine="netcdf4", decode_times=False)
    except (OSError, ValueError, RuntimeError) as exc:
        raise DataError(f"probe file {p} cannot be read as netCDF: {exc}") from None


def model_time_s(ds: xr.Dataset, path) -> np.ndarray:
    """Model time [s] of a probe file's ``time`` coordinate (CF "<unit> since <date>", t = 0 at 2000-01-01)."""
    if "time" not in ds.variables:
        raise DataError(f"probe file {path} has no time coordinate")
    units = str(ds["time"].attrs.get("units", "seconds since 2000-01-01 00:00:00"))
    m = re.match(r"\s*(\w+)\s+since\s+(.+?)\s*$", units)
    if not m or m.group(1).lower() not in _TIME_UNIT_S:
        raise DataError(f"probe file {path}: time units {units!r} are not '<seconds|minutes|hours|days> since <date>'")
    factor = _TIME_UNIT_S[m.group(1).lower()]
    try:
        ref = np.datetime64(m.group(2).strip().replace(" ", "T").rstrip("Z"), "ns")
    except ValueError:
        raise DataError(f"probe file {path}: cannot parse the reference date in time units {units!r}") from None
    offset_s = (ref - MODEL_EPOCH) / np.timedelta64(1, "s")
    t = np.asarray(ds["time"].values, dtype=np.float64) * factor + offset_s
    if t.size and np.any(np.diff(t) <= 0):
        raise DataError(f"probe file {path}: time is not strictly increasing")
    return t


def _require(ds: xr.Dataset, names, path) -> None:
    missing = [n for n in names if n not in ds.variables]
    if missing:
        raise DataError(f"probe file {path} lacks variable(s) {', '.join(missing)} (DESIGN.md, Probe netCDF)")


def window_bounds(window: dict, period_s: float) -> tuple[float, float]:
    """(start_s, end_s) of a window of ``periods`` whole wave periods ending at ``end_s``."""
    end = float(window["end_s"])
    return end - int(window["periods"]) * period_s, end


def window_indices(time_s: np.ndarray, start_s: float, end_s: float, sample_interval_s: float,
                   path, window_name: str) -> np.ndarray:
    """Indices of the samples with start ≤ t < end; DataError unless all P·N of them are present.

    Comparisons allow 0.1 % of the sample interval for round-off in the stored times.
    """
    tol = 1e-3 * sample_interval_s
    expected = int(round((end_s - start_s) / sample_interval_s))
    if time_s.size == 0 or time_s[0] > start_s + tol or time_s[-1] < end_s - sample_interval_s - tol:
        span = f"{time_s[0]:g} s to {time_s[-1]:g} s" if time_s.size else "no samples"
        raise DataError(f"probe file {path}: record ({span}) does not cover averaging window {window_name} "
                        f"({start_s:g} s to {end_s:g} s); run the simulation long enough or change "
                        f"averaging.windows")
    sel = np.flatnonzero((time_s >= start_s - tol) & (time_s < end_s - tol))
    if sel.size != expected:
        raise DataError(f"probe file {path}: averaging window {window_name} ({start_s:g} s to {end_s:g} s) "
                        f"holds {sel.size} samples, expected {expected} at {sample_interval_s:g} s intervals "
                        f"(gaps in the record?)")
    return sel


def _check_sampling(time_s: np.ndarray, sample_interval_s: float, path) -> None:
    if time_s.size >= 2:
        dt = np.diff(time_s)
        if np.max(np.abs(dt - sample_interval_s)) > 1e-3 * sample_interval_s:
            raise DataError(f"probe file {path}: samples are not every {sample_interval_s:g} s "
                            f"(period / run.probe_samples_per_period); found intervals "
                            f"{dt.min():g} s to {dt.max():g} s")


# ----------------------------------------------------------------------------------------------
# Pure array functions (the definitions of the module docstring)
# ----------------------------------------------------------------------------------------------

def mean_over_defined(values: np.ndarray, min_fraction: float = 0.5) -> np.ndarray:
    """Mean over axis 0 of the finite values; NaN where fewer than ``min_fraction`` of them are finite.

    Set-up η̄ = ⟨η⟩ over wet instants, and Eulerian node means over wet instants.
    """
    finite = np.isfinite(values)
    count = finite.sum(axis=0)
    total = np.where(finite, values, 0.0).sum(axis=0)
    n = values.shape[0]
    with np.errstate(invalid="ignore", divide="ignore"):
        mean = total / count
    return np.where(count >= min_fraction * n, mean, np.nan)


def slab_bounds(z_nodes: np.ndarray, bed_elevation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Nominal slab limits of the nodes of each column (columns, levels) [m above the floor].

    lower_k = (z_{k−1} + z_k)/2 (bed for k = 0), upper_k = (z_k + z_{k+1})/2 (+inf for the top node).
    NaN-padded levels (short columns) get NaN limits.
    """
    z = np.asarray(z_nodes, dtype=np.float64)
    mid = 0.5 * (z[:, :-1] + z[:, 1:])
    lower = np.concatenate([np.asarray(bed_elevation, dtype=np.float64)[:, None], mid], axis=1)
    upper = np.concatenate([mid, np.full((z.shape[0], 1), np.nan)], axis=1)
    upper = np.where(np.isfinite(z) & ~np.isfinite(upper), np.inf, upper)
    lower = np.where(np.isfinite(z), lower, np.nan)
    return lower, upper


def column_flux(velocity: np.ndarray, wet: np.ndarray, surface_elevation: np.ndarray,
                z_nodes: np.ndarray, bed_elevation: np.ndarray) -> np.ndarray:
    """Instantaneous volume flux per unit width q = ∫_bed^ζ u dz [m²/s] of each column.

    velocity, wet: (time, column, level); surface_elevation ζ = SWL + η: (time, column), NaN when
    dry; z_nodes: (column, level) node elevations; bed_elevation: (column,).  Slabs as in the module
    docstring: midpoints between nodes, the lowest wet node's slab down to the bed, the topmost wet
    node below ζ extended/cut to ζ, dry nodes 0, dry column 0.
    """
    lower, upper = slab_bounds(z_nodes, bed_elevation)
    zeta = np.asarray(surface_elevation, dtype=np.float64)[:, :, None]
    bed = np.asarray(bed_elevation, dtype=np.float64)[None, :, None]
    nlev = lower.shape[1]
    level = np.arange(nlev)[None, None, :]
    wet_b = np.asarray(wet, dtype=bool) & np.isfinite(velocity) & np.isfinite(lower)[None]
    with np.errstate(invalid="ignore"):
        below = wet_b & (lower[None] < zeta)                    # wet nodes whose slab starts below ζ
    k_top = np.where(below, level, -1).max(axis=-1, keepdims=True)
    k_low = np.where(wet_b, level, nlev).min(axis=-1, keepdims=True)
    lo = np.where(level == k_low, bed, lower[None])
    up = np.where(level == k_top, np.inf, upper[None])
    with np.errstate(invalid="ignore"):
        thickness = np.clip(np.minimum(up, zeta) - lo, 0.0, None)
    thickness = np.where(wet_b & np.isfinite(zeta), thickness, 0.0)
    return np.sum(np.where(wet_b, velocity, 0.0) * thickness, axis=-1)


def depth_averaged_mean(flux: np.ndarray, still_water_depth: np.ndarray, setup: np.ndarray,
                        min_depth_m: float) -> np.ndarray:
    """Flux-form depth-averaged mean current U = ⟨q⟩ / (h + η̄) [m/s]; NaN where h + η̄ < min_depth_m."""
    depth = still_water_depth + setup
    with np.errstate(invalid="ignore", divide="ignore"):
        u = flux.mean(axis=0) / depth
    return np.where(np.isfinite(depth) & (depth >= min_depth_m), u, np.nan)


def running_mean(values: np.ndarray, n: int) -> np.ndarray:
    """Means of every n consecutive samples along axis 0 (``valid`` mode; NaN-free input)."""
    c = np.cumsum(np.concatenate([np.zeros((1,) + values.shape[1:]), values], axis=0), axis=0)
    return (c[n:] - c[:-n]) / n


def lowpass_rms(flux: np.ndarray, eta: np.ndarray, still_water_depth: np.ndarray, mean_current: np.ndarray,
                samples_per_period: int, min_depth_m: float) -> np.ndarray:
    """rms about the window mean of the one-period running mean of the depth-averaged current [m/s].

    Ũ_j = ⟨q⟩_T,j / (h + ⟨η⟩_T,j), rms = sqrt(mean_j (Ũ_j − U)²); NaN for a one-period window.
    A running depth is NaN when the column is dry at more than half of that period's instants.
    """
    n = samples_per_period
    if flux.shape[0] < 2 * n:
        return np.full(flux.shape[1:], np.nan)
    q_lp = running_mean(flux, n)
    finite = np.isfinite(eta)
    eta_sum = running_mean(np.where(finite, eta, 0.0), n) * n
    count = running_mean(finite.astype(np.float64), n) * n
    with np.errstate(invalid="ignore", divide="ignore"):
        eta_lp = np.where(count >= 0.5 * n, eta_sum / count, np.nan)
        depth = still_water_depth[None] + eta_lp
        u_lp = np.where(depth >= min_depth_m, q_lp / depth, np.nan)
        dev2 = (u_lp - mean_current[None]) ** 2
        ok = np.isfinite(dev2)
        rms = np.sqrt(np.where(ok, dev2, 0.0).sum(axis=0) / ok.sum(axis=0))
    return np.where(ok.sum(axis=0) > 0, rms, np.nan)


def vorticity(u: np.ndarray, v: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Ω = ∂V/∂x − ∂U/∂y [1/s] of fields (y, x): central differences, one-sided at the edges."""
    if len(x) < 2 or len(y) < 2:
        return np.full(u.shape, np.nan)
    return np.gradient(v, x, axis=1, edge_order=1) - np.gradient(u, y, axis=0, edge_order=1)


def interpolate_at_height(values: np.ndarray, heights: np.ndarray, target: float) -> float:
    """Linear interpolation of values(height) at ``target`` over the finite entries; NaN outside."""
    ok = np.isfinite(values) & np.isfinite(heights)
    if not np.isfinite(target) or ok.sum() == 0:
        return math.nan
    h, val = heights[ok], values[ok]
    order = np.argsort(h)
    h, val = h[order], val[order]
    if target < h[0] - 1e-12 or target > h[-1] + 1e-12:
        return math.nan
    return float(np.interp(target, h, val))


def _refined_extreme(series: np.ndarray, i: int, sign: float, periodic: bool) -> float:
    """Extreme value near sample i from the parabola through i−1, i, i+1 (sign +1 max, −1 min).

    The vertex of the parabola through (−1, a), (0, b), (1, c) is b − (a − c)²/(8(a − 2b + c)) at
    p = (a − c)/(2(a − 2b + c)).  It is used only where b is the extreme of the three samples
    (sign·b ≥ sign·a and sign·b ≥ sign·c): then |p| ≤ ½ and the refinement moves b by at most
    |a − c|/8.  Elsewhere — a sample that is the largest of its wave segment but sits on a
    monotone stretch of the series, at the segment's end — the vertex lies outside the three
    samples and its value is unbounded (a nearly straight run gives a near-zero denominator), so
    the sample itself is returned."""
    n = series.size
    if periodic:
        a, b, c = series[(i - 1) % n], series[i], series[(i + 1) % n]
    elif 0 < i < n - 1:
        a, b, c = series[i - 1], series[i], series[i + 1]
    else:
        return float(series[i])
    if sign * (b - a) < 0.0 or sign * (b - c) < 0.0:  # not the extreme of its neighbours
        return float(b)
    denom = a - 2.0 * b + c
    if sign * denom >= 0.0:  # flat: a, b, c equal
        return float(b)
    return float(b - (a - c) ** 2 / (8.0 * denom))


def zero_upcrossing_height(eta: np.ndarray) -> float:
    """Mean zero-upcrossing wave height [m] of a series spanning whole periods (module docstring)."""
    e = np.asarray(eta, dtype=np.float64)
    finite = np.isfinite(e)
    if finite.sum() < 0.5 * e.size or e.size < 3:
        return math.nan
    e = np.where(finite, e, np.nanmin(e))
    d = e - e.mean()
    up = np.flatnonzero((d[:-1] < 0.0) & (d[1:] >= 0.0))
    if up.size < 2:
        i_max, i_min = int(np.argmax(d)), int(np.argmin(d))
        return _refined_extreme(d, i_max, 1.0, True) - _refined_extreme(d, i_min, -1.0, True)
    heights = []
    for a, b in zip(up[:-1], up[1:]):
        seg = slice(a, b + 2)  # from the last sample below zero to the first at/after the next up-crossing
        part = d[seg]
        i_max = a + int(np.argmax(part))
        i_min = a + int(np.argmin(part))
        heights.append(_refined_extreme(d, i_max, 1.0, False) - _refined_extreme(d, i_min, -1.0, False))
    return float(np.mean(heights))


def lattice(x: np.ndarray, y: np.ndarray, path) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Map columns at (x, y) onto their regular lattice: (grid_x, grid_y, ix, iy).

    Positions are matched to 1 µm.  Lattice points without a column stay NaN in the outputs; two
    columns at the same point are a DataError.
    """
    xr_ = np.round(np.asarray(x, dtype=np.float64), 6)
    yr_ = np.round(np.asarray(y, dtype=np.float64), 6)
    gx, ix = np.unique(xr_, return_inverse=True)
    gy, iy = np.unique(yr_, return_inverse=True)
    flat = iy * gx.size + ix
    if np.unique(flat).size != flat.size:
        raise DataError(f"probe file {path}: two grid columns share one (x, y) position")
    return gx, gy, ix, iy


# ----------------------------------------------------------------------------------------------
# The stage
# ----------------------------------------------------------------------------------------------

def _cell_methods(window: dict, start: float, end: float, interval: float) -> str:
    return (f"time: mean (interval: {interval:g} s comment: window {window['name']}, "
            f"{int(window['periods'])} wave period(s) from {start:g} s to {end:g} s model time)")


def _column_data(ds: xr.Dataset, sel: np.ndarray, names, wet_threshold: float):
    """Arrays (time, column, level) of the selected samples: velocities and the wet mask."""
    sub = ds.isel(time=sel)
    out = {n: np.asarray(sub[n].values, dtype=np.float64) for n in names}
    if "wet" in sub.variables:
        wet = np.asarray(sub["wet"].values)
        wet = np.where(np.isfinite(wet), wet, 0).astype(bool) if wet.dtype.kind == "f" else wet.astype(bool)
    else:
        wet = np.asarray(sub["alpha"].values, dtype=np.float64) >= wet_threshold
    for n in names:
        wet &= np.isfinite(out[n])
    eta = np.asarray(sub["eta"].values, dtype=np.float64)
    return out, wet, eta


def _strings(values) -> list[str]:
    """Station names from a string variable (decoded strings, bytes, or a 2D char array)."""
    arr = np.asarray(values)
    if arr.dtype.kind == "S" and arr.ndim == 2:
        return [b"".join(row).decode().strip() for row in arr]
    return [(v.decode() if isinstance(v, bytes) else str(v)).strip() for v in arr.reshape(-1)]


def settled_level(ds: xr.Dataset, time_s: np.ndarray, enabled: bool) -> np.ndarray:
    """The model's still-water level η0 per column: η at t = 0, after the damped settling and
    before the piston moves (0 where the column is dry then, or when ``enabled`` is False).

    Set-up is reported as ⟨η⟩ − η0 (averaging.setup_reference = "settled"): the Monaghan-Kajtar
    wall holds the fluid a little above the bed (≈ dx/2 at dx = 0.1 m), which lifts the whole free
    surface by an amount of the order of the set-up itself; measuring against the settled level
    removes that offset, the same way a laboratory zeroes its gauges in still water.
    """
    n = ds["eta"].shape[1]
    if not enabled or time_s.size == 0 or abs(float(time_s[0])) > 1e-9:
        return np.zeros(n)
    eta0 = np.asarray(ds["eta"].isel(time=0).values, dtype=np.float64)
    return np.where(np.isfinite(eta0), eta0, 0.0)


def average_probes(probes_dir, case_cfg: dict, particle_spacing_m: float, still_water_level_m: float,
                   out_path, config_hash: str) -> xr.Dataset:
    """Average a case's probe files over every configured window and write ``means.nc`` atomically.

    Returns the dataset written.  Raises DataError for missing/inconsistent probe files or windows
    the records do not cover.  See the module docstring for every definition (methods.md §11).
    """
    probes_dir = Path(probes_dir)
    three_d = int(case_cfg.get("dimensions", 3)) == 3
    period = float(case_cfg["waves"]["period_s"])
    n_per = int(case_cfg["run"]["probe_samples_per_period"])
    interval = period / n_per
    avg = case_cfg["averaging"]
    wet_threshold = float(avg.get("wet_threshold", 0.5))
    fraction = float(avg.get("one_third_depth_fraction", 1.0 / 3.0))
    windows = list(avg["windows"])
    min_depth = 0.5 * float(particle_spacing_m)
    swl = float(still_water_level_m)
    settled_reference = avg.get("setup_reference", "settled") == "settled"

    paths = {name: probes_dir / name for name in probe_file_names(case_cfg)}
    files = {name: open_probe_file(p) for name, p in paths.items()}
    try:
        histories = []
        times = {}
        for name, ds in files.items():
            t = model_time_s(ds, paths[name])
            _check_sampling(t, interval, paths[name])
            times[name] = t
            file_swl = ds.attrs.get("still_water_level_m")
            if file_swl is not None and abs(float(file_swl) - swl) > 1e-6:
                raise DataError(f"probe file {paths[name]}: still_water_level_m = {float(file_swl):g} m "
                                f"differs from the case's {swl:g} m (stale probe files?)")
            hist = str(ds.attrs.get("history", "")).strip()
            if hist and hist not in histories:
                histories.append(hist)
        bounds = [window_bounds(w, period) for w in windows]
        sels = {name: [window_indices(times[name], s, e, interval, paths[name], w["name"])
                       for w, (s, e) in zip(windows, bounds)] for name in files}

        nw = len(windows)
        data_vars: dict = {}
        coords: dict = {}

        # ---- grid -------------------------------------------------------------------------
        g = files["grid.nc"]
        vel_names = ["u", "v"] if three_d else ["u"]
        _require(g, ["x", "y", "z", "bed_elevation", "still_water_depth", "eta", *vel_names], paths["grid.nc"])
        gx, gy, ix, iy = lattice(g["x"].values, g["y"].values, paths["grid.nc"])
        z_nodes = np.asarray(g["z"].values, dtype=np.float64)
        bed = np.asarray(g["bed_elevation"].values, dtype=np.float64)
        h = np.asarray(g["still_water_depth"].values, dtype=np.float64)
        shape = (gy.size, gx.size)

        def to_lattice(col_values):
            out = np.full(col_values.shape[:-1] + shape, np.nan)
            out[..., iy, ix] = col_values
            return out

        fields = {k: np.full((nw, g.sizes["column"]), np.nan) for k in
                  ("setup", "U", "V", "U_lowpass_rms", "V_lowpass_rms")}
        eta0_grid = settled_level(g, times["grid.nc"], settled_reference)
        for iw, sel in enumerate(sels["grid.nc"]):
            vel, wet, eta = _column_data(g, sel, vel_names, wet_threshold)
            zeta = swl + eta
            setup = mean_over_defined(eta) - eta0_grid
            fields["setup"][iw] = setup
            for comp, key in zip(vel_names, ("U", "V")):
                q = np.concatenate([column_flux(vel[comp][i:i + _TIME_BLOCK], wet[i:i + _TIME_BLOCK],
                                                zeta[i:i + _TIME_BLOCK], z_nodes, bed)
                                    for i in range(0, zeta.shape[0], _TIME_BLOCK)])
                mean_current = depth_averaged_mean(q, h, setup, min_depth)
                fields[key][iw] = mean_current
                fields[f"{key}_lowpass_rms"][iw] = lowpass_rms(q, eta, h, mean_current, n_per, min_depth)

        cm = [_cell_methods(w, s, e, interval) for w, (s, e) in zip(windows, bounds)]
        cm_all = "time: mean (interval: {:g} s comment: per window, see window_name, window_start_s, " \
                 "window_end_s)".format(interval)
        win_comment = "; ".join(cm)
        coords["grid_x"] = ("grid_x", gx, {"long_name": "cross-shore position of the probe grid columns "
                                                         "(shoreward, from the piston's mean position)",
                                             "units": "m"})
        coords["grid_y"] = ("grid_y", gy, {"long_name": "longshore position of the probe grid columns "
                                                         "(from the bar-side wall)", "units": "m"})
        data_vars["window_name"] = ("window", np.array([w["name"] for w in windows], dtype=object),
                                    {"long_name": "averaging window name"})
        data_vars["window_start_s"] = ("window", np.array([b[0] for b in bounds]),
                                       {"long_name": "start of the averaging window (model time, inclusive)",
                                        "units": "s"})
        data_vars["window_end_s"] = ("window", np.array([b[1] for b in bounds]),
                                     {"long_name": "end of the averaging window (model time, exclusive)",
                                      "units": "s"})
        # CF §7.3: "time: mean" names the time coordinate; each window's mean is at the window's middle,
        # with the window as its bounds (model time, as in the probe files)
        coords["time"] = ("window", np.array([0.5 * (b[0] + b[1]) for b in bounds]), {
            "standard_name": "time", "long_name": "middle of the averaging window (model time)",
            "units": "seconds since 2000-01-01 00:00:00", "calendar": "standard",
            "units_metadata": "leap_seconds: none", "bounds": "time_bounds"})
        data_vars["time_bounds"] = (("window", "nv"), np.array([[b[0], b[1]] for b in bounds]),
                                    {"units": "seconds since 2000-01-01 00:00:00", "calendar": "standard"})
        data_vars["bed_elevation"] = (("grid_y", "grid_x"), to_lattice(bed),
                                      {"long_name": "bed elevation above the flat tank floor", "units": "m"})
        setup_l = to_lattice(fields["setup"])
        h_l = to_lattice(h)
        data_vars["setup"] = (("window", "grid_y", "grid_x"), setup_l, {
            "standard_name": "sea_surface_height_above_mean_sea_level", "units": "m",
            "long_name": "wave set-up: mean water level above still-water level (SWL as mean sea level)",
            "cell_methods": cm_all, "comment": "mean over the instants the column is wet; NaN if dry "
                                               "more than half the window. " + win_comment})
        data_vars["mean_depth"] = (("window", "grid_y", "grid_x"), h_l[None] + setup_l, {
            "standard_name": "sea_floor_depth_below_sea_surface", "units": "m",
            "long_name": "mean water depth h + setup", "cell_methods": cm_all})
        flux_comment = ("flux form U = <integral from bed to eta of u dz> / (h + setup), dry nodes 0, "
                        "slabs between node midpoints, lowest wet slab to the bed, top wet slab to eta "
                        "(methods.md section 11). " + win_comment)
        data_vars["U"] = (("window", "grid_y", "grid_x"), to_lattice(fields["U"]), {
            "standard_name": "barotropic_sea_water_x_velocity", "units": "m s-1",
            "long_name": "depth-averaged mean cross-shore current (shoreward positive)",
            "cell_methods": cm_all, "comment": flux_comment})
        rms_cm = f"time: mean (interval: {period:g} s comment: one-period running mean) time: standard_deviation"
        rms_comment = ("rms about the window mean of the one-period running mean of the depth-averaged "
                       "current; NaN for one-period windows. " + win_comment)
        data_vars["U_lowpass_rms"] = (("window", "grid_y", "grid_x"), to_lattice(fields["U_lowpass_rms"]), {
            "long_name": "rms of the low-passed depth-averaged cross-shore current about its mean",
            "units": "m s-1", "cell_methods": rms_cm, "comment": rms_comment})
        if three_d:
            data_vars["V"] = (("window", "grid_y", "grid_x"), to_lattice(fields["V"]), {
                "standard_name": "barotropic_sea_water_y_velocity", "units": "m s-1",
                "long_name": "depth-averaged mean longshore current (toward the channel-side wall positive)",
                "cell_methods": cm_all, "comment": flux_comment})
            data_vars["V_lowpass_rms"] = (("window", "grid_y", "grid_x"), to_lattice(fields["V_lowpass_rms"]), {
                "long_name": "rms of the low-passed depth-averaged longshore current about its mean",
                "units": "m s-1", "cell_methods": rms_cm, "comment": rms_comment})
            U_l, V_l = data_vars["U"][1], data_vars["V"][1]
            vort = np.stack([vorticity(U_l[i], V_l[i], gx, gy) for i in range(nw)])
            data_vars["vorticity"] = (("window", "grid_y", "grid_x"), vort, {
                "long_name": "vertical vorticity of the mean depth-averaged current, dV/dx - dU/dy "
                             "(positive anticlockwise seen from above in the x-y frame)",
                "units": "s-1", "cell_methods": cm_all,
                "comment": "central differences on the probe lattice, one-sided at its edges. " + win_comment})

        # ---- transect -----------------------------------------------------------------------
        tname = transect_file_name(case_cfg)
        if three_d and tname in files:
            tr = files[tname]
            _require(tr, ["y", "height_above_bed", "still_water_depth", "eta", "u"], paths[tname])
            ty = np.asarray(tr["y"].values, dtype=np.float64)
            order = np.argsort(ty)
            hab = np.asarray(tr["height_above_bed"].values, dtype=np.float64)
            th = np.asarray(tr["still_water_depth"].values, dtype=np.float64)
            u_third = np.full((nw, ty.size), np.nan)
            for iw, sel in enumerate(sels[tname]):
                vel, wet, eta = _column_data(tr, sel, ["u"], wet_threshold)
                ubar = mean_over_defined(np.where(wet, vel["u"], np.nan))
                setup = mean_over_defined(eta)
                for c in range(ty.size):
                    u_third[iw, c] = interpolate_at_height(ubar[c], hab[c], fraction * (th[c] + setup[c]))
            coords["transect_y"] = ("transect_y", ty[order], {
                "long_name": f"longshore position of the transect columns at x = "
                             f"{case_cfg['probes']['transect']['x_m']:g} m", "units": "m"})
            data_vars["transect_u_third"] = (("window", "transect_y"), u_third[:, order], {
                "standard_name": "sea_water_x_velocity", "units": "m s-1",
                "long_name": f"mean cross-shore velocity at {fraction:.4g} of the local mean depth above the bed",
                "cell_methods": cm_all,
                "comment": "Eulerian means over wet instants, interpolated linearly in height to "
                           "fraction * (h + setup) above the bed (Droenen's measurement height). " + win_comment})

        # ---- profiles -----------------------------------------------------------------------
        if three_d and "profiles.nc" in files:
            pf = files["profiles.nc"]
            _require(pf, ["x", "y", "height_above_bed", "u", "v", "eta"], paths["profiles.nc"])
            names = _strings(pf["station_name"].values) if "station_name" in pf.variables else \
                [f"station{i}" for i in range(pf.sizes["column"])]
            prof = {k: np.full((nw, pf.sizes["column"], pf.sizes["level"]), np.nan) for k in ("u", "v")}
            for iw, sel in enumerate(sels["profiles.nc"]):
                vel, wet, _ = _column_data(pf, sel, ["u", "v"], wet_threshold)
                for k in ("u", "v"):
                    prof[k][iw] = mean_over_defined(np.where(wet, vel[k], np.nan))
            data_vars["station_name"] = ("station", np.array(names, dtype=object),
                                         {"long_name": "profile station name", "cf_role": "profile_id"})
            data_vars["station_x"] = ("station", np.asarray(pf["x"].values, dtype=np.float64),
                                      {"long_name": "cross-shore position of the profile station", "units": "m"})
            data_vars["station_y"] = ("station", np.asarray(pf["y"].values, dtype=np.float64),
                                      {"long_name": "longshore position of the profile station", "units": "m"})
            data_vars["profile_z"] = (("station", "level"), np.asarray(pf["height_above_bed"].values, dtype=np.float64),
                                      {"long_name": "height of the node above the bed", "units": "m",
                                       "positive": "up"})
            for k, comp in (("u", "x"), ("v", "y")):
                data_vars[f"profile_{k}"] = (("window", "station", "level"), prof[k], {
                    "standard_name": f"sea_water_{comp}_velocity", "units": "m s-1",
                    "long_name": f"Eulerian mean {'cross-shore' if k == 'u' else 'longshore'} velocity at the node",
                    "cell_methods": cm_all,
                    "comment": "mean over the instants the node is wet; NaN if wet at fewer than half "
                               "of them. " + win_comment})

        # ---- gauges ---------------------------------------------------------------------------
        gg = files["gauges.nc"]
        _require(gg, ["x", "y", "eta"], paths["gauges.nc"])
        ng = gg.sizes["gauge"]
        g_setup = np.full((nw, ng), np.nan)
        g_height = np.full((nw, ng), np.nan)
        eta0_gauges = settled_level(gg, times["gauges.nc"], settled_reference)
        for iw, sel in enumerate(sels["gauges.nc"]):
            eta = np.asarray(gg["eta"].isel(time=sel).values, dtype=np.float64)
            g_setup[iw] = mean_over_defined(eta) - eta0_gauges
            g_height[iw] = [zero_upcrossing_height(eta[:, j]) for j in range(ng)]
        data_vars["gauge_x"] = ("gauge", np.asarray(gg["x"].values, dtype=np.float64),
                                {"long_name": "cross-shore position of the water-level gauge", "units": "m"})
        data_vars["gauge_y"] = ("gauge", np.asarray(gg["y"].values, dtype=np.float64),
                                {"long_name": "longshore position of the water-level gauge", "units": "m"})
        data_vars["gauge_setup"] = (("window", "gauge"), g_setup, {
            "standard_name": "sea_surface_height_above_mean_sea_level", "units": "m",
            "long_name": "wave set-up at the gauge (mean water level above SWL)", "cell_methods": cm_all,
            "comment": win_comment})
        data_vars["gauge_wave_height"] = (("window", "gauge"), g_height, {
            "standard_name": "sea_surface_wave_mean_height", "units": "m",
            "long_name": "mean zero-upcrossing wave height", "cell_methods": cm_all,
            "comment": "zero up-crossings of eta - <eta>; extremes refined by a parabola; a window "
                       "with fewer than two up-crossings is one periodic wave. " + win_comment})

        ds = xr.Dataset(data_vars=data_vars, coords=coords)
        attrs = global_attributes(
            f"surfsph wave-averaged fields, case {case_cfg.get('name', '?')}, particle spacing "
            f"{particle_spacing_m:g} m", config_hash, particle_spacing_m=particle_spacing_m,
            previous_history="\n".join(histories) or None,
            comment="Wave-averaged fields over whole wave periods (methods.md section 11). Model time "
                    "t = 0 is 2000-01-01 00:00:00. Frame: x shoreward from the piston's mean position, "
                    "y longshore from the bar-side wall, z up from the flat floor.")
        attrs.update({"case": str(case_cfg.get("name", "")), "particle_spacing_m": float(particle_spacing_m),
                      "still_water_level_m": swl, "dimensions": 3 if three_d else 2,
                      "wave_period_s": period, "probe_samples_per_period": n_per})
        ds.attrs = attrs
    finally:
        for f in files.values():
            f.close()

    write_means(ds, out_path)
    return ds


def write_means(ds: xr.Dataset, out_path) -> None:
    """Write ``ds`` atomically with zlib on the float data variables (no fill value on coordinates)."""
    encoding = {}
    for name, var in ds.variables.items():
        if name in ds.coords or name.endswith("_bounds"):
            encoding[name] = {"_FillValue": None}
        elif var.dtype.kind == "f":
            encoding[name] = {"zlib": True, "complevel": 4, "shuffle": True, "_FillValue": np.nan}
    with atomic_path(out_path) as tmp:
        ds.to_netcdf(tmp, engine="netcdf4", encoding=encoding)


def open_means(path) -> xr.Dataset:
    """Open a means.nc (DataError if missing or unreadable); the caller closes it."""
    p = Path(path)
    if not p.is_file():
        raise DataError(f"means file {p} does not exist (run the average stage first)")
    try:
        return xr.open_dataset(p, engine="netcdf4")
    except (OSError, ValueError, RuntimeError) as exc:
        raise DataError(f"means file {p} cannot be read as netCDF: {exc}") from None


def window_index(means: xr.Dataset, name: str, path="means.nc") -> int:
    """Index of the window called ``name`` in a means dataset (DataError if absent)."""
    names = [str(n) for n in np.asarray(means["window_name"].values).tolist()]
    if name not in names:
        raise DataError(f"{path}: averaging window {name!r} not found (has {', '.join(names)}); "
                        f"rerun the average stage after changing averaging.windows")
    return names.index(name)
