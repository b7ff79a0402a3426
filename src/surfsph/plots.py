"""Figures of one run (case, particle spacing): the seed's Figs. 5-10 and a 2D cross-shore figure.

Every figure is a PNG written atomically (:func:`surfsph.atomic.atomic_path`).  Each plotting
function takes file paths, builds a :class:`matplotlib.figure.Figure` without pyplot (no global
state, Agg canvas), writes it and returns it so tests can inspect titles and axes.

Figures (seed = Jalali Farahani et al., §V; lab = Drønen et al. 2002):

=================  =========  ==========================================================
file               seed fig.  content
=================  =========  ==========================================================
snapshot.png       5          instantaneous speed at the last probe sample (grid.nc):
                              3D: depth-averaged |(u, v)| in plan view; 2D: |(u, w)| in x-z
mean_velocity.png  6          depth-averaged mean current (U, V) vectors over |U|
setup.png          7          mean water level above SWL η̄ [cm]
vorticity.png      8          ω = ∂V/∂x − ∂U/∂y with vectors, one panel per window
transect.png       9          mean u at one third of the depth along x = probes.transect.x_m
profiles.png       10         mean u, v against height above the bed at the stations
cross_shore.png    (2D)       wave height H(x) and set-up η̄(x) at the gauges over the bed
=================  =========  ==========================================================

Outlines drawn on plan views (numbers from the case config, never literals): the bar
(x_bar ≤ x ≤ x_bar + L_bar, 0 ≤ y ≤ W_bar), the rip channel (same x, W_bar ≤ y ≤ W_tank), the
trough's shoreward end and the still-water shoreline (bed elevation = SWL).

Laboratory points are overlaid when :mod:`surfsph.labdata` finds them for the case; otherwise
the figure says "lab data: not available".
"""

from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from .atomic import atomic_path
from .config import format_dx
from .errors import DataError

#: Figure names (without .png) written for a 3D and a 2D case, in plotting order.
FIGURES_3D = ("snapshot", "mean_velocity", "setup", "vorticity", "transect", "profiles", "evolution")
FIGURES_2D = ("snapshot", "cross_shore")

#: Lab-data kinds (labdata.py) used by each figure.
LAB_KINDS = {"mean_velocity": "mean_velocity", "setup": "mean_surface_elevation",
             "transect": "transect", "profiles": "profiles"}

_DPI = 110


def figure_names(dimensions: int) -> tuple[str, ...]:
    """The figure names (file stems) that apply to a case of ``dimensions`` (2 or 3)."""
    return FIGURES_3D if int(dimensions) == 3 else FIGURES_2D


def figure_paths(output_dir: str | Path, dimensions: int) -> list[Path]:
    """The PNG paths :func:`plot_all` writes for a case of ``dimensions`` into ``output_dir``."""
    return [Path(output_dir) / f"{name}.png" for name in figure_names(dimensions)]


# --------------------------------------------------------------------------- helpers
def save_figure(fig: Figure, out_png: str | Path) -> Path:
    """Write ``fig`` as PNG onto a temporary path and rename it onto ``out_png`` (atomic)."""
    out = Path(out_png)
    with atomic_path(out) as tmp:
        fig.savefig(tmp, format="png", dpi=_DPI)
    return out


def _new_figure(width_in: float, height_in: float) -> Figure:
    return Figure(figsize=(width_in, height_in), layout="constrained")


def still_water_level_m(case_cfg: dict, ds: xr.Dataset | None = None) -> float:
    """SWL above the tank floor [m]: the file attribute when present, else z_c + crest depth,
    with z_c = base_slope · L_bar + bar height (scene-dronen2002.md, "bar crest")."""
    if ds is not None and "still_water_level_m" in ds.attrs:
        return float(ds.attrs["still_water_level_m"])
    try:
        from .bathymetry import still_water_level  # the single source of truth when present
        return float(still_water_level(case_cfg))
    except ImportError:
        geo = case_cfg["geometry"]
        crest = geo["base_slope"] * geo["bar_length_m"] + geo["bar_height_m"]
        return float(crest + case_cfg["crest_depth_m"])


def scene_outline(case_cfg: dict) -> dict[str, float]:
    """Plan-view outline numbers of the scene from the case config [m]."""
    geo = case_cfg["geometry"]
    x0 = float(geo["bar_seaward_edge_x_m"])
    x1 = x0 + float(geo["bar_length_m"])
    return {"bar_x0_m": x0, "bar_x1_m": x1, "bar_width_m": float(geo["bar_width_m"]),
            "tank_width_m": float(geo["tank_width_m"]),
            "trough_x1_m": x1 + float(geo.get("trough_length_m", 0.0))}


def _draw_plan_outline(ax, case_cfg: dict, ds: xr.Dataset | None = None, color: str = "k") -> None:
    """Bar and rip-channel rectangles, trough end and the SWL shoreline on a plan-view axes."""
    o = scene_outline(case_cfg)
    ax.add_patch(Rectangle((o["bar_x0_m"], 0.0), o["bar_x1_m"] - o["bar_x0_m"], o["bar_width_m"],
                           fill=False, ec=color, lw=1.2, ls="-", label="bar"))
    ax.add_patch(Rectangle((o["bar_x0_m"], o["bar_width_m"]), o["bar_x1_m"] - o["bar_x0_m"],
                           o["tank_width_m"] - o["bar_width_m"], fill=False, ec=color, lw=0.9,
                           ls="--", label="rip channel"))
    ax.plot([o["trough_x1_m"]] * 2, [0.0, o["tank_width_m"]], color=color, lw=0.6, ls=":")
    if ds is not None and "bed_elevation" in ds and ds.sizes.get("grid_y", 1) > 1:
        swl = still_water_level_m(case_cfg, ds)
        bed = np.asarray(ds["bed_elevation"].values, dtype=float)
        if np.nanmin(bed) < swl < np.nanmax(bed):
            ax.contour(ds["grid_x"].values, ds["grid_y"].values, bed, levels=[swl], colors=color,
                       linewidths=1.0, linestyles="-.")
            ax.plot([], [], color=color, lw=1.0, ls="-.", label="shoreline (bed = SWL)")
    ax.set_xlabel("cross-shore x [m] (shoreward +)")
    ax.set_ylabel("longshore y [m]")
    ax.set_ylim(0.0, o["tank_width_m"])
    ax.set_aspect("equal")


def _open(path: str | Path) -> xr.Dataset:
    p = Path(path)
    if not p.is_file():
        raise DataError(f"input file {p} does not exist")
    try:
        return xr.open_dataset(p, engine="netcdf4").load()
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read {p} as netCDF: {exc}") from None


def _need(ds: xr.Dataset, names: tuple[str, ...], path: str | Path, what: str) -> None:
    missing = [n for n in names if n not in ds]
    if missing:
        raise DataError(f"{path}: variable(s) {', '.join(missing)} missing, needed for the {what} "
                        f"figure (DESIGN.md 'Means')")


def window_names(ds: xr.Dataset) -> list[str]:
    """The averaging-window names of a means dataset, in file order."""
    return [str(w) for w in np.asarray(ds["window_name"].values).astype(str)]


def window_index(ds: xr.Dataset, window: str | None, case_cfg: dict) -> int:
    """Index of ``window`` (default: averaging.primary_window) along the ``window`` dim."""
    names = window_names(ds)
    name = window or case_cfg.get("averaging", {}).get("primary_window") or names[-1]
    if name not in names:
        raise DataError(f"averaging window {name!r} not in means file (windows: {', '.join(names)})")
    return names.index(name)


def window_label(ds: xr.Dataset, i: int) -> str:
    """'last10 (25.0-40.0 s)': window name and time span."""
    name = window_names(ds)[i]
    t0 = float(ds["window_start_s"].values[i])
    t1 = float(ds["window_end_s"].values[i])
    return f"{name} ({t0:.1f}–{t1:.1f} s)"


def run_title(what: str, case: str, dx_m: float, window: str) -> str:
    """Figure title: quantity, case, particle spacing and averaging window (or time)."""
    return f"{what}\ncase {case}, dx = {format_dx(dx_m)} m, {window}"


def _dx_of(ds: xr.Dataset, dx_m: float | None) -> float:
    if dx_m is not None:
        return float(dx_m)
    if "particle_spacing_m" in ds.attrs:
        return float(ds.attrs["particle_spacing_m"])
    raise DataError("particle spacing unknown: pass dx_m or set the particle_spacing_m attribute")


# --------------------------------------------------------------------------- lab data
def _columns(obj: Any) -> dict[str, np.ndarray]:
    """A lab dataset (pandas DataFrame, xarray Dataset, mapping, structured array) as columns."""
    if obj is None:
        return {}
    if isinstance(getattr(obj, "values", None), dict):  # labdata.LabDataset
        cols = {str(k): np.asarray(v) for k, v in obj.values.items()}
        if getattr(obj, "stations", None):
            cols["station"] = np.asarray(obj.stations)
        return cols
    if isinstance(obj, xr.Dataset):
        return {str(k): np.asarray(obj[k].values) for k in list(obj.data_vars) + list(obj.coords)}
    if hasattr(obj, "columns") and hasattr(obj, "__getitem__") and not isinstance(obj, dict):
        return {str(c): np.asarray(obj[c]) for c in obj.columns}
    if isinstance(obj, np.ndarray) and obj.dtype.names:
        return {n: np.asarray(obj[n]) for n in obj.dtype.names}
    if hasattr(obj, "data") and not isinstance(obj, dict):  # e.g. a dataclass holding columns
        return _columns(obj.data)
    if isinstance(obj, dict):
        return {str(k): np.asarray(v) for k, v in obj.items() if np.ndim(v) == 1}
    return {}


def _pick(cols: dict[str, np.ndarray], *candidates: str) -> np.ndarray | None:
    lower = {k.lower(): k for k in cols}
    for c in candidates:
        if c.lower() in lower:
            try:
                return np.asarray(cols[lower[c.lower()]], dtype=float)
            except (TypeError, ValueError):
                return None
    return None


def _read_lab_csv(path: Path) -> dict[str, np.ndarray]:
    """Fallback CSV reader: '#' comment header lines, one header row of names, numbers below."""
    lines = [ln for ln in path.read_text().splitlines() if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        return {}
    reader = csv.reader(io.StringIO("\n".join(lines)))
    header = [h.strip() for h in next(reader)]
    rows = list(reader)
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        vals = [r[j].strip() if j < len(r) else "" for r in rows]
        try:
            out[name] = np.array([float(v) if v else np.nan for v in vals])
        except ValueError:
            out[name] = np.array(vals)
    return out


def load_lab(lab_dir: str | Path | None, case: str | dict, kind: str) -> dict[str, np.ndarray] | None:
    """Laboratory points of ``kind`` (labdata.LAB_DATASETS: mean_velocity, mean_surface_elevation,
    transect, profiles) for ``case`` (name or case config) as columns, or None when not available.

    Uses :func:`surfsph.labdata.available_lab_data` / :func:`~surfsph.labdata.load_lab_dataset`
    (a malformed file is a DataError); without that module, looks for ``{lab_dir}/*{kind}*.csv``
    and reads it with the documented CSV layout ('#' header comments, then a column line).
    """
    transect_x = 11.4
    if isinstance(case, dict):
        transect_x = float(case.get("probes", {}).get("transect", {}).get("x_m", transect_x))
        case = case["name"]
    if lab_dir is None or not Path(lab_dir).is_dir():
        return None
    try:
        from . import labdata
    except ImportError:
        labdata = None
    if labdata is not None and hasattr(labdata, "available_lab_data"):
        found = labdata.available_lab_data(lab_dir, case, transect_x)
        entry = found.get(kind) if isinstance(found, dict) else None
        if entry is None and not isinstance(found, dict):
            entry = next((p for p in (found or []) if kind in Path(str(p)).name), None)
        if entry is None:
            return None
        if isinstance(entry, (list, tuple)):
            entry = entry[0] if entry else None
        if isinstance(entry, (str, Path)):
            entry = labdata.load_lab_dataset(entry, kind, case=case)
        cols = _columns(entry)
        return cols or None
    matches = sorted(Path(lab_dir).glob(f"{case}/{kind}*.csv")) + sorted(Path(lab_dir).glob(f"{kind}*.csv"))
    if not matches:
        return None
    cols = _read_lab_csv(matches[0])
    return cols or None


def _lab_xy(cols):
    return _pick(cols, "x_m", "x"), _pick(cols, "y_m", "y")


def _note_no_lab(ax, kind: str) -> None:
    ax.text(0.99, 0.01, f"lab data ({kind}): not available", transform=ax.transAxes, ha="right",
            va="bottom", fontsize=7, color="0.2",
            bbox={"facecolor": "white", "alpha": 0.75, "edgecolor": "none", "pad": 1.5})


# --------------------------------------------------------------------------- Fig. 5
def _grid_lattice(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Column index of each lattice point (ny, nx) from x(column), y(column); -1 where absent."""
    x = np.round(np.asarray(ds["x"].values, dtype=float), 9)
    y = np.round(np.asarray(ds["y"].values, dtype=float), 9)
    xs, ys = np.unique(x), np.unique(y)
    index = -np.ones((ys.size, xs.size), dtype=int)
    index[np.searchsorted(ys, y), np.searchsorted(xs, x)] = np.arange(x.size)
    return xs, ys, index


def plot_snapshot(grid_path: str | Path, out_png: str | Path, case_cfg: dict,
                  dx_m: float | None = None) -> Figure:
    """Seed Fig. 5: instantaneous speed at the last probe sample of ``grid.nc``.

    3D: depth-averaged horizontal speed s = ⟨√(u² + v²)⟩_z over the wet nodes of each column,
    plan view with the bar/channel outline.  2D: √(u² + w²) at every wet node in the x-z plane
    with the bed and the instantaneous surface η (relative to SWL) drawn.
    """
    ds = _open(grid_path)
    _need(ds, ("u", "x", "z"), grid_path, "snapshot")
    dx = _dx_of(ds, dx_m)
    it = ds.sizes["time"] - 1
    t_s = _time_seconds(ds)[it]
    u = np.asarray(ds["u"].isel(time=it).values, dtype=float)
    wet = np.asarray(ds["wet"].isel(time=it).values) > 0 if "wet" in ds else np.isfinite(u)
    dims = int(case_cfg.get("dimensions", 3))
    fig = _new_figure(10.0, 4.8)
    ax = fig.add_subplot()
    if dims == 3:
        v = np.asarray(ds["v"].isel(time=it).values, dtype=float) if "v" in ds else np.zeros_like(u)
        speed = np.where(wet, np.hypot(u, v), np.nan)
        n_wet = np.isfinite(speed).sum(axis=1)
        col_speed = np.where(n_wet > 0, np.nansum(speed, axis=1) / np.maximum(n_wet, 1), np.nan)
        xs, ys, idx = _grid_lattice(ds)
        field = np.where(idx >= 0, col_speed[np.clip(idx, 0, None)], np.nan)
        pc = ax.pcolormesh(xs, ys, np.ma.masked_invalid(field), shading="nearest", cmap="jet")
        fig.colorbar(pc, ax=ax, label="depth-averaged speed |(u, v)| [m/s]")
        _draw_plan_outline(ax, case_cfg, None)
        ax.set_xlim(xs.min() - 0.1, xs.max() + 0.1)
        what = "Instantaneous depth-averaged speed (seed Fig. 5)"
    else:
        w = np.asarray(ds["w"].isel(time=it).values, dtype=float) if "w" in ds else np.zeros_like(u)
        speed = np.where(wet, np.hypot(u, w), np.nan)
        xcol = np.asarray(ds["x"].values, dtype=float)
        z = np.asarray(ds["z"].values, dtype=float)
        xx = np.broadcast_to(xcol[:, None], z.shape)
        ok = np.isfinite(speed) & np.isfinite(z)
        sc = ax.scatter(xx[ok], z[ok], c=speed[ok], s=6, marker="s", cmap="jet")
        fig.colorbar(sc, ax=ax, label="speed |(u, w)| [m/s]")
        swl = still_water_level_m(case_cfg, ds)
        if "bed_elevation" in ds:
            order = np.argsort(xcol)
            bed = np.asarray(ds["bed_elevation"].values, dtype=float)[order]
            ax.fill_between(xcol[order], 0.0, bed, color="0.8", label="bed")
        ax.axhline(swl, color="b", lw=0.8, ls="--", label=f"SWL ({swl:.3f} m)")
        if "eta" in ds:
            order = np.argsort(xcol)
            eta = np.asarray(ds["eta"].isel(time=it).values, dtype=float)[order]
            ax.plot(xcol[order], swl + eta, color="k", lw=0.8, label="surface η")
        ax.set_xlabel("cross-shore x [m] (shoreward +)")
        ax.set_ylabel("elevation above tank floor z [m]")
        ax.legend(loc="lower left", fontsize=7)
        what = f"Instantaneous speed in the x-z plane at y = {case_cfg.get('line_y_m', float('nan')):g} m"
    ax.set_title(run_title(what, case_cfg["name"], dx, f"t = {t_s:.2f} s (last sample)"))
    save_figure(fig, out_png)
    return fig


def _time_seconds(ds: xr.Dataset) -> np.ndarray:
    """Model time in s from the CF time coordinate (seconds since 2000-01-01 00:00:00)."""
    t = ds["time"].values
    if np.issubdtype(np.asarray(t).dtype, np.datetime64):
        return (t - np.datetime64("2000-01-01T00:00:00")) / np.timedelta64(1, "s")
    if np.issubdtype(np.asarray(t).dtype, np.timedelta64):
        return t / np.timedelta64(1, "s")
    return np.asarray(t, dtype=float)


# --------------------------------------------------------------------------- Figs. 6-8
def _quiver(ax, ds, U, V, stride: int = 1, color: str = "k", scale: float | None = None):
    x = ds["grid_x"].values[::stride]
    y = ds["grid_y"].values[::stride]
    Us, Vs = U[::stride, ::stride], V[::stride, ::stride]
    return ax.quiver(x, y, Us, Vs, color=color, scale=scale, scale_units="xy" if scale else None,
                     angles="xy", width=0.0022, pivot="middle")


def _arrow_scale(U, V, spacing_m: float) -> float:
    """quiver scale (m/s per m of plot): the 95th-percentile speed spans 1.5 grid spacings."""
    s = np.hypot(U, V)
    ref = np.nanpercentile(s, 95) if np.isfinite(s).any() else 1.0
    return max(float(ref), 1e-6) / (1.5 * spacing_m)


def _grid_spacing(ds) -> float:
    x = np.asarray(ds["grid_x"].values, dtype=float)
    return float(np.median(np.diff(x))) if x.size > 1 else 1.0


def plot_mean_velocity(means_path: str | Path, out_png: str | Path, case_cfg: dict,
                       window: str | None = None, lab_dir: str | Path | None = None,
                       dx_m: float | None = None) -> Figure:
    """Seed Fig. 6: depth-averaged mean current (U, V) = Q/(h + η̄) as vectors over |U| [m/s],
    lab vectors (measured at one third of the depth, Drønen et al. 2002) in red when available."""
    ds = _open(means_path)
    _need(ds, ("U", "V", "grid_x", "grid_y"), means_path, "mean velocity")
    dx = _dx_of(ds, dx_m)
    i = window_index(ds, window, case_cfg)
    U = np.asarray(ds["U"].isel(window=i).values, dtype=float)
    V = np.asarray(ds["V"].isel(window=i).values, dtype=float)
    fig = _new_figure(10.0, 4.8)
    ax = fig.add_subplot()
    pc = ax.pcolormesh(ds["grid_x"].values, ds["grid_y"].values, np.ma.masked_invalid(np.hypot(U, V)),
                       shading="nearest", cmap="viridis")
    fig.colorbar(pc, ax=ax, label="mean depth-averaged speed |U| [m/s]")
    scale = _arrow_scale(U, V, _grid_spacing(ds))
    q = _quiver(ax, ds, U, V, color="w", scale=scale)
    ref = 1.5 * _grid_spacing(ds) * scale
    ax.quiverkey(q, 0.9, 1.02, ref, f"{ref:.2f} m/s (SPH)", labelpos="W", coordinates="axes",
                 fontproperties={"size": 7})
    lab = load_lab(lab_dir, case_cfg, LAB_KINDS["mean_velocity"])
    lx, ly = _lab_xy(lab or {})
    lu, lv = _pick(lab or {}, "u_m_s", "u"), _pick(lab or {}, "v_m_s", "v")
    if lab and lx is not None and ly is not None and lu is not None and lv is not None:
        ax.quiver(lx, ly, lu, lv, color="r", scale=scale, scale_units="xy", angles="xy",
                  width=0.003, pivot="middle", label="lab (1/3 depth)")
    else:
        _note_no_lab(ax, LAB_KINDS["mean_velocity"])
    _draw_plan_outline(ax, case_cfg, ds, color="0.9")
    ax.set_xlim(float(ds["grid_x"].min()) - 0.1, float(ds["grid_x"].max()) + 0.1)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.7)
    ax.set_title(run_title("Mean depth-averaged current (seed Fig. 6)", case_cfg["name"], dx,
                           window_label(ds, i)))
    save_figure(fig, out_png)
    return fig


def plot_setup(means_path: str | Path, out_png: str | Path, case_cfg: dict,
               window: str | None = None, lab_dir: str | Path | None = None,
               dx_m: float | None = None) -> Figure:
    """Seed Fig. 7: mean water level above SWL, η̄ = ⟨η⟩ − SWL, in cm; lab points as coloured
    circles on the same colour scale when available."""
    ds = _open(means_path)
    _need(ds, ("setup", "grid_x", "grid_y"), means_path, "set-up")
    dx = _dx_of(ds, dx_m)
    i = window_index(ds, window, case_cfg)
    eta_cm = 100.0 * np.asarray(ds["setup"].isel(window=i).values, dtype=float)
    lab = load_lab(lab_dir, case_cfg, LAB_KINDS["setup"])
    lx, ly = _lab_xy(lab or {})
    lab_cm = None
    if lab:
        m = _pick(lab, "setup_m", "eta_mean_m", "setup")
        c = _pick(lab, "setup_cm", "eta_mean_cm")
        lab_cm = 100.0 * m if m is not None else c
    finite = eta_cm[np.isfinite(eta_cm)]
    vals = np.concatenate([finite, lab_cm[np.isfinite(lab_cm)]]) if lab_cm is not None else finite
    lim = float(np.max(np.abs(vals))) if vals.size else 1.0
    lim = lim if lim > 0 else 1.0
    fig = _new_figure(10.0, 4.8)
    ax = fig.add_subplot()
    pc = ax.pcolormesh(ds["grid_x"].values, ds["grid_y"].values, np.ma.masked_invalid(eta_cm),
                       shading="nearest", cmap="RdBu_r", vmin=-lim, vmax=lim)
    fig.colorbar(pc, ax=ax, label="mean water level above SWL η̄ [cm]")
    if np.isfinite(eta_cm).sum() > 3 and np.nanmax(eta_cm) > np.nanmin(eta_cm):
        cs = ax.contour(ds["grid_x"].values, ds["grid_y"].values, np.ma.masked_invalid(eta_cm),
                        levels=10, colors="k", linewidths=0.4)
        ax.clabel(cs, fontsize=6, fmt="%.1f")
    if lab_cm is not None and lx is not None and ly is not None:
        ax.scatter(lx, ly, c=lab_cm, cmap="RdBu_r", vmin=-lim, vmax=lim, edgecolors="k", s=30,
                   label="lab")
    else:
        _note_no_lab(ax, LAB_KINDS["setup"])
    _draw_plan_outline(ax, case_cfg, ds)
    ax.set_xlim(float(ds["grid_x"].min()) - 0.1, float(ds["grid_x"].max()) + 0.1)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.7)
    ax.set_title(run_title("Mean set-up η̄ (seed Fig. 7)", case_cfg["name"], dx, window_label(ds, i)))
    save_figure(fig, out_png)
    return fig


def plot_vorticity(means_path: str | Path, out_png: str | Path, case_cfg: dict,
                   windows: tuple[str, ...] | list[str] | None = None,
                   dx_m: float | None = None) -> Figure:
    """Seed Fig. 8: mean vorticity ω = ∂V/∂x − ∂U/∂y [1/s] with (U, V) vectors, one panel per
    window (default: the configured one-period windows, i.e. the seed's t20 and t40 snapshots
    of one wave period each; all windows if none).  Positive ω is anticlockwise in the plan view
    (x right, y up)."""
    ds = _open(means_path)
    _need(ds, ("vorticity", "U", "V"), means_path, "vorticity")
    dx = _dx_of(ds, dx_m)
    names = window_names(ds)
    if windows is None:
        one_period = [w["name"] for w in case_cfg.get("averaging", {}).get("windows", [])
                      if w.get("periods") == 1 and w["name"] in names]
        windows = one_period or names
    idx = [window_index(ds, w, case_cfg) for w in windows]
    vort = [np.asarray(ds["vorticity"].isel(window=i).values, dtype=float) for i in idx]
    finite = np.concatenate([v[np.isfinite(v)] for v in vort]) if vort else np.array([])
    lim = float(np.nanpercentile(np.abs(finite), 98)) if finite.size else 1.0
    lim = lim if lim > 0 else 1.0
    fig = _new_figure(10.0, 4.2 * len(idx) + 0.6)
    axes = fig.subplots(len(idx), 1, squeeze=False)[:, 0]
    spacing = _grid_spacing(ds)
    for ax, i, w in zip(axes, idx, vort):
        U = np.asarray(ds["U"].isel(window=i).values, dtype=float)
        V = np.asarray(ds["V"].isel(window=i).values, dtype=float)
        pc = ax.pcolormesh(ds["grid_x"].values, ds["grid_y"].values, np.ma.masked_invalid(w),
                           shading="nearest", cmap="RdBu_r", vmin=-lim, vmax=lim)
        fig.colorbar(pc, ax=ax, label="mean vorticity ω [1/s] (+ anticlockwise)")
        _quiver(ax, ds, U, V, color="k", scale=_arrow_scale(U, V, spacing))
        _draw_plan_outline(ax, case_cfg, ds, color="0.3")
        ax.set_xlim(float(ds["grid_x"].min()) - 0.1, float(ds["grid_x"].max()) + 0.1)
        ax.set_title(run_title("Mean vorticity and current (seed Fig. 8)", case_cfg["name"], dx,
                               window_label(ds, i)), fontsize=9)
    save_figure(fig, out_png)
    return fig


# --------------------------------------------------------------------------- Fig. 9
def plot_transect(means_path: str | Path, out_png: str | Path, case_cfg: dict,
                  window: str | None = None, lab_dir: str | Path | None = None,
                  dx_m: float | None = None) -> Figure:
    """Seed Fig. 9: mean cross-shore velocity at one third of the local mean depth above the bed
    along x = probes.transect.x_m, against y; every window drawn, the primary one bold;
    lab points as 'x' markers (Drønen et al. 2002).  Negative u is offshore (the rip)."""
    ds = _open(means_path)
    _need(ds, ("transect_u_third", "transect_y"), means_path, "transect")
    dx = _dx_of(ds, dx_m)
    i0 = window_index(ds, window, case_cfg)
    fig = _new_figure(7.0, 4.6)
    ax = fig.add_subplot()
    y = ds["transect_y"].values
    for i, name in enumerate(window_names(ds)):
        u = ds["transect_u_third"].isel(window=i).values
        ax.plot(y, u, marker="o" if i == i0 else None, ms=3, lw=2.2 if i == i0 else 0.9,
                alpha=1.0 if i == i0 else 0.6, label=f"SPH {window_label(ds, i)}")
    lab = load_lab(lab_dir, case_cfg, LAB_KINDS["transect"])
    ly, lu = (_pick(lab, "y_m", "y"), _pick(lab, "u_m_s", "u")) if lab else (None, None)
    if ly is not None and lu is not None:
        ax.plot(ly, lu, "kx", ms=7, mew=1.5, label="lab (Drønen et al. 2002)")
    else:
        _note_no_lab(ax, LAB_KINDS["transect"])
    o = scene_outline(case_cfg)
    ax.axvline(o["bar_width_m"], color="0.5", ls="--", lw=0.8)
    ax.text(o["bar_width_m"], ax.get_ylim()[1], " bar edge", fontsize=7, va="top", color="0.4")
    ax.axhline(0.0, color="0.5", lw=0.6)
    ax.set_xlabel("longshore y [m] (side wall at y = %g m)" % o["tank_width_m"])
    ax.set_ylabel("mean cross-shore velocity u at 1/3 depth [m/s] (− offshore)")
    ax.legend(fontsize=7)
    x_t = case_cfg.get("probes", {}).get("transect", {}).get("x_m", float("nan"))
    ax.set_title(run_title(f"Transect at x = {x_t:g} m, one third of the depth (seed Fig. 9)",
                           case_cfg["name"], dx, window_label(ds, i0)))
    save_figure(fig, out_png)
    return fig


# --------------------------------------------------------------------------- development in time
def plot_evolution(means_path: str | Path, out_png: str | Path, case_cfg: dict,
                   dx_m: float | None = None) -> Figure:
    """How the seed's findings develop over the run (seed §V.A: the circulations' "strength and
    centre of rotation are changing with time. Rip current intensity is also changing with time"):
    the headline numbers of surfsph.findings at every averaging window of means.nc, each drawn as a
    bar over its time span — the rip (channel-mean depth-averaged U and the transect's mean u at one
    third of the depth, negative offshore), the cells' mean vorticity Ω = ∂V/∂x − ∂U/∂y (bar cell
    expected > 0, near-shore cell < 0), the set-up contrasts, and the number of checks passed."""
    from .findings import findings_by_window

    ds = _open(means_path)
    _need(ds, ("window_name", "window_start_s", "window_end_s"), means_path, "evolution")
    dx = _dx_of(ds, dx_m)
    rows = sorted(findings_by_window(means_path, case_cfg), key=lambda r: (r["end_s"], r["start_s"]))
    fig = _new_figure(8.0, 9.0)
    axes = fig.subplots(4, 1, sharex=True)
    panels = [
        (axes[0], "mean current [m/s] (− offshore)",
         [("channel_U_mean_m_s", "channel mean U (depth-averaged)", "C0"),
          ("transect_u_third_mean_m_s", "transect mean u at 1/3 depth", "C3")], 1.0),
        (axes[1], "mean vorticity Ω [1/s]",
         [("bar_cell_mean_vorticity_per_s", "bar section (seed: > 0)", "C2"),
          ("near_shore_mean_vorticity_per_s", "near shore (seed: < 0)", "C4")], 1.0),
        (axes[2], "mean level contrast [mm]",
         [("setup_behind_bar_minus_channel_m", "set-up behind bar − behind channel", "C1"),
          ("setup_shoreward_of_break_mean_m", "set-up shoreward of the break", "C5")], 1e3),
    ]
    for ax, ylabel, series, scale in panels:
        for key, label, color in series:
            first = True
            for r in rows:
                v = r.get(key)
                if v is None:
                    continue
                ax.plot([r["start_s"], r["end_s"]], [scale * v, scale * v], color=color, lw=2.0,
                        label=label if first else None)
                ax.plot([r["end_s"]], [scale * v], "o", color=color, ms=3)
                first = False
        ax.axhline(0.0, color="0.5", lw=0.6)
        ax.set_ylabel(ylabel, fontsize=8)
        if ax.get_legend_handles_labels()[0]:
            ax.legend(fontsize=7, loc="best")
        else:
            ax.text(0.5, 0.5, "not available in this means file", transform=ax.transAxes,
                    ha="center", va="center", fontsize=8, color="0.4")
    ax = axes[3]
    for r in rows:
        ax.plot([r["start_s"], r["end_s"]], [r["n_passed"]] * 2, color="k", lw=2.0)
        ax.plot([r["end_s"]], [r["n_passed"]], "ko", ms=3)
        ax.text(r["start_s"], r["n_passed"] + 0.15, r["window"], fontsize=6, rotation=45, va="bottom")
    n_checks = max((len(r["passed"]) for r in rows), default=7)
    ax.set_ylim(-0.3, n_checks + 1.5)
    ax.set_ylabel(f"checks passed [of {n_checks}]", fontsize=8)
    ax.set_xlabel("time [s] (each bar spans its averaging window)")
    axes[0].set_title(run_title("Development of the seed's findings (surfsph findings, by window)",
                                case_cfg["name"], dx, f"{len(rows)} windows"), fontsize=9)
    save_figure(fig, out_png)
    return fig


# --------------------------------------------------------------------------- Fig. 10
def plot_profiles(means_path: str | Path, out_png: str | Path, case_cfg: dict,
                  window: str | None = None, lab_dir: str | Path | None = None,
                  dx_m: float | None = None) -> Figure:
    """Seed Fig. 10: vertical structure of the mean current; one panel per station with the
    Eulerian means u (cross-shore) and v (longshore) against height above the bed, plus a small
    plan view locating the stations.  Lab profiles overlaid as markers when available."""
    ds = _open(means_path)
    _need(ds, ("profile_u", "profile_z", "station_name"), means_path, "profiles")
    dx = _dx_of(ds, dx_m)
    i = window_index(ds, window, case_cfg)
    names = [str(s) for s in np.asarray(ds["station_name"].values).astype(str)]
    n = len(names)
    ncol = min(4, n + 1)
    nrow = int(np.ceil((n + 1) / ncol))
    fig = _new_figure(3.0 * ncol, 3.0 * nrow + 0.5)
    axes = fig.subplots(nrow, ncol, squeeze=False).ravel()
    lab = load_lab(lab_dir, case_cfg, LAB_KINDS["profiles"])
    lab_station = None
    if lab:
        for key in ("station", "station_name"):
            if key in lab:
                lab_station = np.asarray(lab[key]).astype(str)
    z_all = np.asarray(ds["profile_z"].values, dtype=float)
    speeds = [np.asarray(ds[v].isel(window=i).values, dtype=float) for v in ("profile_u", "profile_v")
              if v in ds]
    finite = np.concatenate([a[np.isfinite(a)] for a in speeds])
    vlim = 1.1 * float(np.max(np.abs(finite))) if finite.size and np.max(np.abs(finite)) > 0 else 0.1
    for k, name in enumerate(names):
        ax = axes[k]
        z = z_all[k]
        u = ds["profile_u"].isel(window=i, station=k).values
        ax.plot(u, z, "b-o", ms=2.5, label="u (cross-shore)")
        if "profile_v" in ds:
            ax.plot(ds["profile_v"].isel(window=i, station=k).values, z, "g-s", ms=2.5,
                    label="v (longshore)")
        if lab_station is not None:
            sel = lab_station == name
            lz = _pick(lab, "z_above_bed_m", "height_above_bed_m", "z_m", "z")
            lu, lv = _pick(lab, "u_m_s", "u"), _pick(lab, "v_m_s", "v")
            if lz is not None and lu is not None and sel.any():
                ax.plot(lu[sel], lz[sel], "bx", label="lab u")
            if lz is not None and lv is not None and sel.any():
                ax.plot(lv[sel], lz[sel], "g+", label="lab v")
        ax.axvline(0.0, color="0.6", lw=0.6)
        ax.set_xlim(-vlim, vlim)  # one scale for every station
        xs, ys = float(ds["station_x"].values[k]), float(ds["station_y"].values[k])
        ax.set_title(f"{name} (x = {xs:g}, y = {ys:g} m)", fontsize=8)
        ax.set_xlabel("mean velocity [m/s]", fontsize=8)
        ax.set_ylabel("height above bed [m]", fontsize=8)
        ax.tick_params(labelsize=7)
        if k == 0:
            ax.legend(fontsize=6)
    plan = axes[n]
    _draw_plan_outline(plan, case_cfg, ds if "bed_elevation" in ds else None)
    plan.plot(ds["station_x"].values, ds["station_y"].values, "r^", ms=5)
    for k, name in enumerate(names):
        plan.annotate(str(k + 1), (ds["station_x"].values[k], ds["station_y"].values[k]), fontsize=6)
    if "grid_x" in ds:
        plan.set_xlim(float(ds["grid_x"].min()), float(ds["grid_x"].max()))
    plan.set_title("station positions" + ("" if lab else "; lab profiles: not available"), fontsize=8)
    plan.tick_params(labelsize=6)
    plan.xaxis.label.set_size(7)
    plan.yaxis.label.set_size(7)
    for ax in axes[n + 1:]:
        ax.set_visible(False)
    fig.suptitle(run_title("Mean velocity profiles (seed Fig. 10)", case_cfg["name"], dx,
                           window_label(ds, i)))
    save_figure(fig, out_png)
    return fig


# --------------------------------------------------------------------------- 2D cross-shore
def plot_cross_shore(means_path: str | Path, out_png: str | Path, case_cfg: dict,
                     window: str | None = None, gauges_path: str | Path | None = None,
                     dx_m: float | None = None) -> Figure:
    """2D cases: mean zero-upcrossing wave height H(x) and set-up η̄(x) at the gauges (top two
    panels, target H = waves.height_m dashed) over the bed profile z_b(x) and SWL (bottom).
    The bed comes from means.nc (grid) and, when given, gauges.nc bed_elevation(gauge)."""
    ds = _open(means_path)
    _need(ds, ("gauge_x", "gauge_wave_height", "gauge_setup"), means_path, "cross-shore")
    dx = _dx_of(ds, dx_m)
    i = window_index(ds, window, case_cfg)
    gx = np.asarray(ds["gauge_x"].values, dtype=float)
    line_y = case_cfg.get("line_y_m")
    sel = np.ones(gx.size, dtype=bool)
    if line_y is not None and "gauge_y" in ds:
        gy = np.asarray(ds["gauge_y"].values, dtype=float)
        nearest = gy[np.argmin(np.abs(gy - line_y))]
        sel = np.isclose(gy, nearest)
    order = np.argsort(gx[sel])
    x = gx[sel][order]
    H = np.asarray(ds["gauge_wave_height"].isel(window=i).values, dtype=float)[sel][order]
    eta = np.asarray(ds["gauge_setup"].isel(window=i).values, dtype=float)[sel][order]
    swl = still_water_level_m(case_cfg, ds)
    bx, bz = _bed_line(case_cfg, line_y, x)
    if not bx and "bed_elevation" in ds and "grid_x" in ds:
        bx.append(np.asarray(ds["grid_x"].values, dtype=float))
        bz.append(np.asarray(ds["bed_elevation"].values, dtype=float).reshape(-1, bx[-1].size)[0])
    if len(bx) != 1 and gauges_path is not None and Path(gauges_path).is_file():
        g = _open(gauges_path)
        if "bed_elevation" in g:
            bx.append(np.asarray(g["x"].values, dtype=float))
            bz.append(np.asarray(g["bed_elevation"].values, dtype=float))
    fig = _new_figure(9.0, 7.5)
    a1, a2, a3 = fig.subplots(3, 1, sharex=True)
    a1.plot(x, H, "b-o", ms=3, label="SPH H (mean zero-upcrossing)")
    a1.axhline(case_cfg["waves"]["height_m"], color="k", ls="--", lw=0.8,
               label=f"target H = {case_cfg['waves']['height_m']:g} m")
    a1.set_ylabel("wave height H [m]")
    a1.legend(fontsize=7)
    a2.plot(x, 100.0 * eta, "r-o", ms=3)
    a2.axhline(0.0, color="0.5", lw=0.6)
    a2.set_ylabel("set-up η̄ [cm]")
    if bx:
        xb = np.concatenate(bx)
        zb = np.concatenate(bz)
        o = np.argsort(xb)
        a3.fill_between(xb[o], 0.0, zb[o], color="0.75", label="bed")
    a3.axhline(swl, color="b", ls="--", lw=0.8, label=f"SWL ({swl:.3f} m above floor)")
    o_ = scene_outline(case_cfg)
    for a in (a1, a2, a3):
        a.axvspan(o_["bar_x0_m"], o_["bar_x1_m"], color="y", alpha=0.12, lw=0)
    a3.set_ylabel("z above tank floor [m]")
    a3.set_xlabel("cross-shore x [m] (shoreward +; shaded: bar section)")
    a3.legend(fontsize=7, loc="upper left")
    fig.suptitle(run_title(f"Cross-shore wave height and set-up at y = {line_y} m",
                           case_cfg["name"], dx, window_label(ds, i)))
    save_figure(fig, out_png)
    return fig


def _bed_line(case_cfg: dict, line_y: float | None, x_gauges: np.ndarray):
    """Bed profile z_b(x) along y = line_y from :mod:`surfsph.bathymetry` (the single source of
    truth), from x = 0 to the domain end; ([], []) when that module or the config is incomplete."""
    if line_y is None:
        return [], []
    try:
        from .bathymetry import bed_elevation_grid, bed_parameters, domain_x_end
        x_end = float(domain_x_end(case_cfg))
        spacing = float(case_cfg["geometry"].get("bathymetry_output_spacing_m", 0.02))
        x = np.arange(0.0, x_end + 0.5 * spacing, spacing)
        z = bed_elevation_grid(x, np.full_like(x, float(line_y)), bed_parameters(case_cfg))
        return [x], [np.asarray(z, dtype=float)]
    except Exception:  # noqa: BLE001 - optional: fall back to the beds stored in the files
        return [], []


# --------------------------------------------------------------------------- all
def plot_all(case_cfg: dict, dx_m: float, means_path: str | Path, probes_dir: str | Path,
             output_dir: str | Path, lab_dir: str | Path | None = None) -> list[Path]:
    """Write every figure that applies to the case (see :data:`FIGURES_3D`/:data:`FIGURES_2D`)
    into ``output_dir``; returns the paths written, in order."""
    out = Path(output_dir)
    probes = Path(probes_dir)
    dims = int(case_cfg["dimensions"])
    written: list[Path] = []
    for name in figure_names(dims):
        path = out / f"{name}.png"
        if name == "snapshot":
            plot_snapshot(probes / "grid.nc", path, case_cfg, dx_m)
        elif name == "mean_velocity":
            plot_mean_velocity(means_path, path, case_cfg, None, lab_dir, dx_m)
        elif name == "setup":
            plot_setup(means_path, path, case_cfg, None, lab_dir, dx_m)
        elif name == "vorticity":
            plot_vorticity(means_path, path, case_cfg, None, dx_m)
        elif name == "transect":
            plot_transect(means_path, path, case_cfg, None, lab_dir, dx_m)
        elif name == "profiles":
            plot_profiles(means_path, path, case_cfg, None, lab_dir, dx_m)
        elif name == "evolution":
            plot_evolution(means_path, path, case_cfg, dx_m)
        elif name == "cross_shore":
            plot_cross_shore(means_path, path, case_cfg, None, probes / "gauges.nc", dx_m)
        written.append(path)
    return written
