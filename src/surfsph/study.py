"""The study across runs: resolution (grid convergence), speed against accuracy, and a summary.

* :func:`resolution_study` — the transect of every particle spacing of one case on one axes
  (seed Fig. 12) and, with three spacings, the grid-convergence index of scalar measures
  (Roache 1994; Celik et al. 2008, "Procedure for estimation and reporting of uncertainty due to
  discretization in CFD applications", J. Fluids Eng. 130, 078001).
* :func:`speed_accuracy` — one point per run: cost in core-hours (Snakemake benchmark TSV of the
  simulate rule) against error (vs laboratory data when the comparison has numbers, vs the finest
  run of the same case, vs the wave-height target).
* :func:`summary` — ``results/study/summary.md``: every run, its cost, findings and figures.

Every input except the run's means.nc is optional; a missing one is reported "not available".
"""

from __future__ import annotations

import csv
import io
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable

import numpy as np
import xarray as xr

from .atomic import write_text_atomic
from .config import case_config, format_dx
from .errors import DataError

NOT_AVAILABLE = "not available"


# --------------------------------------------------------------------------- runs
@dataclass
class Run:
    """One simulation run and the paths of its products (DESIGN.md, "Paths")."""

    case: str
    dx_m: float
    means: Path
    variant: str = "baseline"
    variant_of: str | None = None
    dimensions: int = 3
    findings: Path | None = None
    comparison: Path | None = None
    benchmark: Path | None = None
    figures_dir: Path | None = None
    figure_names: tuple[str, ...] = ()
    wave_height_target_m: float | None = None
    primary_window: str | None = None
    bar_width_m: float | None = None
    threads: int = 1
    extra: dict = field(default_factory=dict)

    @property
    def label(self) -> str:
        return f"{self.case} dx={format_dx(self.dx_m)}" + ("" if self.variant == "baseline"
                                                          else f" ({self.variant})")


def runs_from_config(config: dict, cases: Iterable[str] | None = None, results_dir: str | Path = "results",
                     benchmarks_dir: str | Path = "benchmarks", threads: int = 1) -> list[Run]:
    """Every (case, dx) run of ``cases`` (default ``run_cases``) with the DESIGN.md paths:
    results/{case}/dx{dx}/{means.nc, findings.json, comparison.json, figures/} and
    benchmarks/results/simulate/{case}_dx{dx}.tsv.  The variant is the case's ``variant`` key
    when present, else "baseline"."""
    from .plots import figure_names

    results = Path(results_dir)
    bench = Path(benchmarks_dir)
    out = []
    for case in (list(cases) if cases else list(config.get("run_cases", []))):
        cc = case_config(config, case)
        for dx in cc["particle_spacings_m"]:
            d = format_dx(dx)
            base = results / case / f"dx{d}"
            out.append(Run(case=case, dx_m=float(dx), means=base / "means.nc",
                           variant=str(cc.get("variant", "baseline")), variant_of=cc.get("variant_of"),
                           dimensions=int(cc["dimensions"]),
                           findings=base / "findings.json", comparison=base / "comparison.json",
                           benchmark=bench / "results" / "simulate" / f"{case}_dx{d}.tsv",
                           figures_dir=base / "figures", figure_names=figure_names(cc["dimensions"]),
                           wave_height_target_m=float(cc["waves"]["height_m"]),
                           primary_window=cc["averaging"]["primary_window"],
                           bar_width_m=float(cc["geometry"]["bar_width_m"]), threads=threads))
    return out


# --------------------------------------------------------------------------- cost
def read_benchmark(path: str | Path | None, threads: int = 1) -> dict[str, Any]:
    """Cost of one job from a Snakemake ``benchmark:`` TSV (columns s, h:m:s, max_rss, max_vms,
    max_uss, max_pss, io_in, io_out, mean_load, cpu_time; one row per repeat, averaged).

    core-hours = cpu_time / 3600 (cpu_time in s, summed over the job's processes); when cpu_time
    is missing or not positive, s · threads / 3600.  Returns keys core_hours, wall_s, max_rss_mb,
    cost_source ("cpu_time", "wall_s*threads" or "not available")."""
    empty = {"core_hours": math.nan, "wall_s": math.nan, "max_rss_mb": math.nan,
             "cost_source": NOT_AVAILABLE}
    if path is None or not Path(path).is_file():
        return empty
    text = Path(path).read_text()
    rows = list(csv.DictReader(io.StringIO(text), delimiter="\t"))
    if not rows:
        return empty

    def col(name):
        vals = []
        for r in rows:
            try:
                vals.append(float(r.get(name, "nan")))
            except (TypeError, ValueError):
                vals.append(math.nan)
        vals = [v for v in vals if math.isfinite(v)]
        return float(np.mean(vals)) if vals else math.nan

    wall, cpu, rss = col("s"), col("cpu_time"), col("max_rss")
    if math.isfinite(cpu) and cpu > 0:
        ch, src = cpu / 3600.0, "cpu_time"
    elif math.isfinite(wall):
        ch, src = wall * threads / 3600.0, "wall_s*threads"
    else:
        ch, src = math.nan, NOT_AVAILABLE
    return {"core_hours": ch, "wall_s": wall, "max_rss_mb": rss, "cost_source": src}


# --------------------------------------------------------------------------- Richardson / GCI
def richardson_gci(spacings_m, values, safety_factor: float = 1.25, tol: float = 1e-12,
                   max_iter: int = 1000) -> dict[str, Any]:
    """Grid-convergence index from three solutions (Celik et al. 2008, §2; Roache 1994).

    With spacings h1 < h2 < h3 (fine to coarse; any input order), solutions f1, f2, f3,
    r21 = h2/h1, r32 = h3/h2, ε21 = f2 − f1, ε32 = f3 − f2, s = sign(ε32/ε21), the observed
    order p solves (fixed-point iteration)

        p = |ln|ε32/ε21| + q(p)| / ln r21,   q(p) = ln((r21^p − s) / (r32^p − s)),

    the extrapolated value is f_ext = (r21^p f1 − f2) / (r21^p − 1), and

        GCI_fine = 1.25 e_a / (r21^p − 1),   e_a = |(f1 − f2)/f1|     (relative)
        GCI_fine_abs = 1.25 |f2 − f1| / (r21^p − 1)                    (in the units of f).

    The convergence ratio R = ε21/ε32 classifies the sequence: 0 < R (monotone; p computed),
    R < 0 oscillatory, identical solutions "converged"; for oscillatory, divergent (p ≤ 0) or
    indeterminate sequences no order is reported (p = None) — no fake p.
    """
    h = np.asarray(spacings_m, dtype=float)
    f = np.asarray(values, dtype=float)
    if h.size != 3 or f.size != 3:
        raise DataError(f"Richardson extrapolation needs exactly three solutions, got {h.size}")
    order = np.argsort(h)
    h1, h2, h3 = (float(v) for v in h[order])
    f1, f2, f3 = (float(v) for v in f[order])
    out: dict[str, Any] = {"spacings_m": [h1, h2, h3], "values": [f1, f2, f3],
                           "r21": h2 / h1 if h1 > 0 else math.nan,
                           "r32": h3 / h2 if h2 > 0 else math.nan,
                           "epsilon21": f2 - f1, "epsilon32": f3 - f2, "convergence_ratio": None,
                           "status": None, "observed_order": None, "extrapolated": None,
                           "gci_fine_relative": None, "gci_fine_abs": None,
                           "extrapolated_relative_error": None}
    if not (np.all(np.isfinite(f)) and h1 > 0 and h1 < h2 < h3):
        out["status"] = "indeterminate: missing values or spacings not distinct"
        return out
    r21, r32 = h2 / h1, h3 / h2
    e21, e32 = f2 - f1, f3 - f2
    scale = max(abs(f1), abs(f2), abs(f3), 1e-300)
    if abs(e21) <= 1e-14 * scale and abs(e32) <= 1e-14 * scale:
        out.update(status="converged: the three solutions are identical", observed_order=None,
                   extrapolated=f1, gci_fine_relative=0.0, gci_fine_abs=0.0)
        return out
    if abs(e21) <= 1e-14 * scale or abs(e32) <= 1e-14 * scale:
        out["status"] = "indeterminate: one difference is zero"
        return out
    R = e21 / e32
    out["convergence_ratio"] = R
    if R < 0:
        out["status"] = "oscillatory (non-monotone): no observed order"
        return out
    s = 1.0
    ln_ratio = math.log(abs(e32 / e21))
    p = abs(ln_ratio) / math.log(r21)
    converged = False
    for _ in range(max_iter):
        num, den = r21 ** p - s, r32 ** p - s
        if num <= 0 or den <= 0:
            break
        p_new = abs(ln_ratio + math.log(num / den)) / math.log(r21)
        if abs(p_new - p) <= tol * max(1.0, abs(p)):
            p, converged = p_new, True
            break
        p = p_new
    # |ln|ε32/ε21| + q| hides the sign: a diverging sequence (|ε21| > |ε32| with q small) has
    # ln|ε32/ε21| + q < 0, i.e. errors grow as the spacing falls.
    if not converged:
        out["status"] = "monotone but the observed order did not converge"
        return out
    if ln_ratio + math.log((r21 ** p - s) / (r32 ** p - s)) <= 0 or p <= 0:
        out["status"] = "monotone divergence (differences grow on refinement): no observed order"
        return out
    rp = r21 ** p
    f_ext = (rp * f1 - f2) / (rp - 1.0)
    e_a = abs((f1 - f2) / f1) if f1 != 0 else math.nan
    out.update(status="monotone convergence", observed_order=p, extrapolated=f_ext,
               gci_fine_relative=safety_factor * e_a / (rp - 1.0),
               gci_fine_abs=safety_factor * abs(f2 - f1) / (rp - 1.0),
               extrapolated_relative_error=abs((f_ext - f1) / f_ext) if f_ext != 0 else math.nan)
    return out


# --------------------------------------------------------------------------- measures
def _open(path: str | Path) -> xr.Dataset:
    p = Path(path)
    if not p.is_file():
        raise DataError(f"means file {p} does not exist")
    try:
        return xr.open_dataset(p, engine="netcdf4").load()
    except (OSError, ValueError) as exc:
        raise DataError(f"cannot read {p} as netCDF: {exc}") from None


def _window(ds: xr.Dataset, window: str | None) -> int:
    names = [str(w) for w in np.asarray(ds["window_name"].values).astype(str)]
    if window is None:
        return len(names) - 1
    if window not in names:
        raise DataError(f"averaging window {window!r} not in means file (windows: {', '.join(names)})")
    return names.index(window)


def scalar_measures(ds: xr.Dataset, window: str | None = None,
                    channel_y_min_m: float | None = None) -> dict[str, float]:
    """Scalar measures of one run for the convergence study [SI units]:

    * mean_rip_speed_m_s = −⟨u_third⟩_y over the transect points in the channel
      (y ≥ channel_y_min_m, the bar width; all points if None): mean offshore velocity at one
      third of the depth (positive = offshore, the rip); NaN for 2D cases;
    * max_setup_m = max over the grid of η̄ (mean water level above SWL).
    """
    i = _window(ds, window)
    out = {"mean_rip_speed_m_s": math.nan, "max_setup_m": math.nan}
    if "transect_u_third" in ds:
        u = np.asarray(ds["transect_u_third"].isel(window=i).values, dtype=float)
        y = np.asarray(ds["transect_y"].values, dtype=float)
        sel = np.isfinite(u) & ((y >= channel_y_min_m - 1e-9) if channel_y_min_m is not None else True)
        if sel.any():
            out["mean_rip_speed_m_s"] = float(-np.mean(u[sel]))
    if "setup" in ds:
        eta = np.asarray(ds["setup"].isel(window=i).values, dtype=float)
        if np.isfinite(eta).any():
            out["max_setup_m"] = float(np.nanmax(eta))
    return out


MEASURE_LABELS = {"mean_rip_speed_m_s": "mean rip speed across transect [m/s]",
                  "max_setup_m": "maximum set-up [m]"}


def _case_info(case: str | dict) -> tuple[str, dict | None]:
    if isinstance(case, dict):
        return case["name"], case
    return str(case), None


def resolution_study(case: str | dict, dx_list, means_paths, out_png: str | Path,
                     out_json: str | Path, window: str | None = None,
                     lab_dir: str | Path | None = None):
    """Resolution study of one case (seed Fig. 12, §V.C).

    ``case`` is the case name or its resolved config (case_config), which supplies the primary
    window, the bar width (channel edge) and the outline.  Writes ``out_png`` (transect
    u_third(y) of every spacing overlaid, lab points when available, and the scalar measures vs dx
    with the Richardson-extrapolated limit) and ``out_json``::

        {"case", "window", "resolutions": [{"dx_m", "means", measures...}],
         "gci": {measure: richardson_gci(...)} | null, "gci_note"}

    The GCI uses the three finest spacings when three or more are given.  Returns the JSON dict
    and the Figure.
    """
    from matplotlib.figure import Figure

    from .plots import load_lab, save_figure, scene_outline

    name, cfg = _case_info(case)
    dx_arr = [float(d) for d in dx_list]
    paths = [Path(p) for p in means_paths]
    if len(dx_arr) != len(paths):
        raise DataError(f"resolution study of {name}: {len(dx_arr)} spacings but {len(paths)} means files")
    if not dx_arr:
        raise DataError(f"resolution study of {name}: no runs given")
    if window is None and cfg is not None:
        window = cfg["averaging"]["primary_window"]
    channel_y = float(cfg["geometry"]["bar_width_m"]) if cfg is not None else None
    order = np.argsort(dx_arr)
    dss = [_open(paths[k]) for k in order]
    dxs = [dx_arr[k] for k in order]
    res = []
    for dx, ds, k in zip(dxs, dss, order):
        res.append({"dx_m": dx, "means": str(paths[k]), **scalar_measures(ds, window, channel_y)})
    gci = None
    note = "needs three resolutions" if len(dxs) < 3 else ""
    if len(dxs) >= 3:
        gci = {}
        for m in MEASURE_LABELS:
            vals = [r[m] for r in res[:3]]
            if all(math.isfinite(v) for v in vals):
                gci[m] = richardson_gci(dxs[:3], vals)
            else:
                gci[m] = {"status": f"{NOT_AVAILABLE}: measure missing in at least one run"}
        if len(dxs) > 3:
            note = "GCI from the three finest spacings"
    win_name = window or str(np.asarray(dss[0]["window_name"].values).astype(str)[-1])
    result = {"case": name, "window": win_name, "resolutions": res, "gci": gci, "gci_note": note}

    fig = Figure(figsize=(12.0, 5.2), layout="constrained")
    mosaic = fig.subplot_mosaic([["t", "m0"], ["t", "m1"]], width_ratios=[1.5, 1.0])
    a1 = mosaic["t"]
    have_transect = all("transect_u_third" in ds for ds in dss)
    for dx, ds in zip(dxs, dss):
        i = _window(ds, window)
        if have_transect:
            a1.plot(ds["transect_y"].values, ds["transect_u_third"].isel(window=i).values, "-o", ms=3,
                    label=f"SPH dx = {format_dx(dx)} m")
        else:
            a1.plot(ds["gauge_x"].values, 100 * ds["gauge_setup"].isel(window=i).values, "-o", ms=3,
                    label=f"SPH dx = {format_dx(dx)} m")
    if have_transect:
        lab = load_lab(lab_dir, cfg if cfg is not None else name, "transect")
        if lab:
            from .plots import _pick
            ly, lu = _pick(lab, "y_m", "y"), _pick(lab, "u_m_s", "u")
            if ly is not None and lu is not None:
                a1.plot(ly, lu, "kx", ms=7, mew=1.5, label="lab (Drønen et al. 2002)")
        else:
            a1.text(0.99, 0.01, f"lab data: {NOT_AVAILABLE}", transform=a1.transAxes, ha="right",
                    fontsize=7, color="0.35")
        if cfg is not None:
            a1.axvline(scene_outline(cfg)["bar_width_m"], color="0.5", ls="--", lw=0.8)
        a1.set_xlabel("longshore y [m]")
        a1.set_ylabel("mean cross-shore velocity u at 1/3 depth [m/s] (− offshore)")
        x_t = cfg["probes"]["transect"]["x_m"] if cfg is not None else float("nan")
        a1.set_title(f"Transect at x = {x_t:g} m, case {name}, window {win_name}", fontsize=9)
    else:
        a1.set_xlabel("cross-shore x [m]")
        a1.set_ylabel("gauge set-up η̄ [cm]")
        a1.set_title(f"Gauge set-up, case {name}, window {win_name}", fontsize=9)
    a1.axhline(0.0, color="0.6", lw=0.6)
    a1.legend(fontsize=7)
    for k, (m, lab_txt) in enumerate(MEASURE_LABELS.items()):
        ax = mosaic[f"m{k}"]
        vals = np.array([r[m] for r in res], dtype=float)
        g = (gci or {}).get(m, {})
        if not np.isfinite(vals).any():
            ax.text(0.5, 0.5, f"{m}: {NOT_AVAILABLE}", transform=ax.transAxes, ha="center", fontsize=8)
        else:
            ax.plot(dxs, vals, "-o", label="SPH")
            if g.get("extrapolated") is not None and g.get("observed_order") is not None:
                ax.plot([0.0], [g["extrapolated"]], "*", ms=11, color="C3", label="Richardson limit")
                txt = (f"p = {g['observed_order']:.2f}, f_ext = {g['extrapolated']:.4g}, "
                       f"GCI_fine = {100 * g['gci_fine_relative']:.1f} %")
            else:
                txt = g.get("status") or f"GCI: {note}"
            ax.set_title(txt, fontsize=8)
            ax.legend(fontsize=7)
        ax.set_xlim(left=0.0)
        ax.set_ylabel(lab_txt, fontsize=8)
        ax.tick_params(labelsize=7)
    mosaic[f"m{len(MEASURE_LABELS) - 1}"].set_xlabel("particle spacing dx [m] (★ at dx → 0)")
    fig.suptitle(f"Resolution study, case {name}: dx = {', '.join(format_dx(d) for d in dxs)} m")
    save_figure(fig, out_png)
    write_text_atomic(out_json, json.dumps(_jsonable(result), indent=2) + "\n")
    return result, fig


def _jsonable(obj):
    if isinstance(obj, dict):
        return {k: _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return None if not math.isfinite(float(obj)) else float(obj)
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, Path):
        return str(obj)
    return obj


# --------------------------------------------------------------------------- errors
def rmse(a, b) -> float:
    """Root-mean-square difference over the points finite in both: √(mean((a − b)²))."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ok = np.isfinite(a) & np.isfinite(b)
    return float(np.sqrt(np.mean((a[ok] - b[ok]) ** 2))) if ok.any() else math.nan


def _interp_axis(values: np.ndarray, src: np.ndarray, dst: np.ndarray, axis: int) -> np.ndarray:
    """Linear interpolation along one axis (np.interp; NaN outside the source range and on
    intervals touching a NaN).  A source axis of length 1 is matched by nearest neighbour."""
    src = np.asarray(src, dtype=float)
    dst = np.asarray(dst, dtype=float)
    if src.size == 1:
        return np.repeat(np.take(values, [0], axis=axis), dst.size, axis=axis)
    if src.size == dst.size and np.allclose(src, dst, rtol=0, atol=1e-9):
        return values
    order = np.argsort(src)
    moved = np.moveaxis(values, axis, -1)[..., order]
    flat = moved.reshape(-1, src.size)
    out = np.array([np.interp(dst, src[order], row, left=np.nan, right=np.nan) for row in flat])
    return np.moveaxis(out.reshape(moved.shape[:-1] + (dst.size,)), -1, axis)


def _interp_onto(da: xr.DataArray, ref: xr.DataArray) -> np.ndarray:
    """Separable (bi)linear interpolation of ``da`` onto ``ref``'s coordinate values (numpy
    only), returned in ``ref``'s dim order."""
    da = da.transpose(*[d for d in ref.dims if d in da.dims])
    vals = np.asarray(da.values, dtype=float)
    for axis, d in enumerate(da.dims):
        vals = _interp_axis(vals, da[d].values, ref[d].values, axis)
    return vals


def errors_vs_reference(ds: xr.Dataset, ref: xr.Dataset, window: str | None) -> dict[str, float]:
    """RMSE of the transect u_third [m/s] and of the set-up field [m] of ``ds`` against ``ref``
    (the finest run of the same case), both interpolated onto the reference's points."""
    i, j = _window(ds, window), _window(ref, window)
    out = {"transect_rmse_vs_finest_m_s": math.nan, "setup_rmse_vs_finest_m": math.nan}
    if "transect_u_third" in ds and "transect_u_third" in ref:
        a = ds["transect_u_third"].isel(window=i)
        b = ref["transect_u_third"].isel(window=j)
        out["transect_rmse_vs_finest_m_s"] = rmse(_interp_onto(a, b), b.values)
    if "setup" in ds and "setup" in ref:
        a = ds["setup"].isel(window=i)
        b = ref["setup"].isel(window=j)
        out["setup_rmse_vs_finest_m"] = rmse(_interp_onto(a, b), b.values)
    return out


def offshore_wave_height(ds: xr.Dataset, window: str | None) -> tuple[float, float]:
    """(x [m], H [m]) at the most offshore gauge position (mean over gauges at that x)."""
    if "gauge_wave_height" not in ds or "gauge_x" not in ds:
        return math.nan, math.nan
    i = _window(ds, window)
    gx = np.asarray(ds["gauge_x"].values, dtype=float)
    H = np.asarray(ds["gauge_wave_height"].isel(window=i).values, dtype=float)
    if gx.size == 0:
        return math.nan, math.nan
    x0 = np.nanmin(gx)
    sel = np.isclose(gx, x0) & np.isfinite(H)
    return float(x0), (float(np.mean(H[sel])) if sel.any() else math.nan)


def read_comparison(path: str | Path | None) -> dict[str, Any]:
    """Status and numbers of a comparison.json (labdata.compare_with_lab: {"datasets": {kind:
    {"status", "metrics": {column: {"rmse", ...}}}}}) as {"status", "metrics": {path: value}}.

    Every finite numeric leaf whose key contains "rmse" is a metric (key path joined by '.', e.g.
    ``datasets.transect.metrics.u_m_s.rmse``).  The status is the file's top-level "status" when
    present, else the list of compared datasets, else "not available".
    """
    if path is None or not Path(path).is_file():
        return {"status": NOT_AVAILABLE, "metrics": {}}
    try:
        data = json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return {"status": f"unreadable ({path})", "metrics": {}}
    metrics: dict[str, float] = {}

    def walk(obj, prefix):
        if isinstance(obj, dict):
            tag = obj.get("name") or obj.get("quantity")
            for k, v in obj.items():
                key = f"{prefix}.{k}" if prefix else str(k)
                if isinstance(v, (int, float)) and not isinstance(v, bool) and "rmse" in str(k).lower():
                    if math.isfinite(float(v)):
                        metrics[f"{prefix}.{tag}.{k}" if tag and prefix else
                                (f"{tag}.{k}" if tag else key)] = float(v)
                else:
                    walk(v, key)
        elif isinstance(obj, list):
            for n, v in enumerate(obj):
                walk(v, f"{prefix}[{n}]")

    walk(data, "")
    status = data.get("status") if isinstance(data, dict) else None
    datasets = data.get("datasets") if isinstance(data, dict) else None
    if not status and isinstance(datasets, dict) and datasets:  # labdata.compare_with_lab layout
        done = [k for k, v in datasets.items() if isinstance(v, dict) and v.get("status") == "compared"]
        status = (f"compared: {', '.join(done)} ({len(done)} of {len(datasets)} datasets)" if done
                  else f"lab data {NOT_AVAILABLE}")
    status = str(status) if status else ("compared" if metrics else NOT_AVAILABLE)
    return {"status": status, "metrics": metrics}


def _first_metric(metrics: dict[str, float], word: str) -> float:
    for k, v in metrics.items():
        if word in k.lower():
            return v
    return math.nan


# --------------------------------------------------------------------------- speed/accuracy
CSV_COLUMNS = ("case", "dx_m", "variant", "dimensions", "core_hours", "wall_s", "max_rss_mb",
               "cost_source", "comparison_status", "lab_transect_rmse_m_s", "lab_setup_rmse_m",
               "lab_metrics", "reference_case", "reference_dx_m", "transect_rmse_vs_finest_m_s", "setup_rmse_vs_finest_m",
               "offshore_gauge_x_m", "offshore_wave_height_m", "wave_height_target_m",
               "wave_height_rel_error")


def speed_accuracy_table(runs: list[Run]) -> list[dict[str, Any]]:
    """One row per run (columns :data:`CSV_COLUMNS`).

    Errors: vs the lab (comparison.json numbers), vs the finest run of the same case and
    variant (:func:`errors_vs_reference`; blank for the finest itself, which is the reference) —
    or, for a case with ``variant_of``, vs that case's run at the same spacing (what the method
    change alters) — and the relative error of the offshore gauge wave height, (H − H_target)/H_target with
    H_target = waves.height_m."""
    dsets = {id(r): _open(r.means) for r in runs}
    finest: dict[tuple[str, str], Run] = {}
    for r in runs:
        key = (r.case, r.variant)
        if key not in finest or r.dx_m < finest[key].dx_m:
            finest[key] = r
    by_case_dx = {(r.case, r.dx_m): r for r in runs}
    rows = []
    for r in runs:
        ds = dsets[id(r)]
        cost = read_benchmark(r.benchmark, r.threads)
        comp = read_comparison(r.comparison)
        ref = by_case_dx.get((r.variant_of, r.dx_m)) if r.variant_of else None
        ref = ref or finest[(r.case, r.variant)]
        if ref is r:
            errs = {"transect_rmse_vs_finest_m_s": math.nan, "setup_rmse_vs_finest_m": math.nan}
        else:
            errs = errors_vs_reference(ds, dsets[id(ref)], r.primary_window)
        gx, H = offshore_wave_height(ds, r.primary_window)
        target = r.wave_height_target_m
        rel = (H - target) / target if target and math.isfinite(H) else math.nan
        rows.append({"case": r.case, "dx_m": r.dx_m, "variant": r.variant, "dimensions": r.dimensions,
                     **cost, "comparison_status": comp["status"],
                     "lab_transect_rmse_m_s": _first_metric(comp["metrics"], "transect"),
                     "lab_setup_rmse_m": _first_metric(comp["metrics"], "setup"),
                     "lab_metrics": json.dumps(comp["metrics"], sort_keys=True) if comp["metrics"] else "",
                     "reference_case": ref.case, "reference_dx_m": ref.dx_m, **errs, "offshore_gauge_x_m": gx,
                     "offshore_wave_height_m": H,
                     "wave_height_target_m": target if target is not None else math.nan,
                     "wave_height_rel_error": rel})
    return rows


def _fmt(v) -> str:
    if isinstance(v, float):
        return "" if not math.isfinite(v) else repr(v)
    return str(v)


PANELS = (("lab_transect_rmse_m_s", "transect RMSE vs lab [m/s]", 1.0),
          ("lab_setup_rmse_m", "set-up RMSE vs lab [cm]", 100.0),
          ("transect_rmse_vs_finest_m_s", "transect u_third RMSE vs finest dx or baseline [m/s]", 1.0),
          ("setup_rmse_vs_finest_m", "set-up RMSE vs finest dx or baseline [cm]", 100.0),
          ("wave_height_rel_error", "offshore wave height error (H − H_target)/H_target [%]", 100.0))


def speed_accuracy(runs: list[Run], out_png: str | Path, out_csv: str | Path):
    """Speed against accuracy: one point per run (case, dx, variant); x = cost in core-hours
    (log scale), y = each error measure of :func:`speed_accuracy_table` in its own panel (panels
    without any number are left out; a note lists them).  Writes the CSV of every number beside
    the chart.  Returns (rows, Figure)."""
    from matplotlib.figure import Figure

    from .plots import save_figure

    if not runs:
        raise DataError("speed-accuracy: no runs given")
    rows = speed_accuracy_table(runs)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for row in rows:
        w.writerow([_fmt(row[c]) for c in CSV_COLUMNS])
    write_text_atomic(out_csv, buf.getvalue())

    cost = np.array([row["core_hours"] for row in rows], dtype=float)
    panels = [p for p in PANELS if np.isfinite([row[p[0]] for row in rows]).any()]
    missing = [p[1].split(" [")[0] for p in PANELS if p not in panels]
    n = max(len(panels), 1)
    fig = Figure(figsize=(4.2 * n, 4.4), layout="constrained")
    axes = fig.subplots(1, n, squeeze=False)[0]
    cases = sorted({row["case"] for row in rows})
    # (marker, colour) pairs stay distinct for up to 30 cases (15 markers, 10 colours)
    markers = {c: "osD^v<>ph*XPd8H"[k % 15] for k, c in enumerate(cases)}
    colors = {c: f"C{k % 10}" for k, c in enumerate(cases)}
    for ax, (col, label, factor) in zip(axes, panels):
        for row in rows:
            y = row[col]
            if not (math.isfinite(y) and math.isfinite(row["core_hours"]) and row["core_hours"] > 0):
                continue
            ax.plot(row["core_hours"], factor * y, markers[row["case"]], ms=7, color=colors[row["case"]],
                    label=row["case"] if row["case"] not in ax.get_legend_handles_labels()[1] else None)
            ax.annotate(f"{format_dx(row['dx_m'])}" + ("" if row["variant"] == "baseline"
                                                        else f" {row['variant']}"),
                        (row["core_hours"], factor * y), textcoords="offset points", xytext=(4, 4),
                        fontsize=7)
        ax.set_xscale("log")
        ax.set_xlabel("cost [core-hours] (simulate rule, cpu_time/3600)")
        ax.set_ylabel(label)
        ax.axhline(0.0, color="0.7", lw=0.6)
        if ax.get_legend_handles_labels()[1]:
            ax.legend(fontsize=7, title="case (labels: dx in m)", title_fontsize=7)
    if not panels or not np.isfinite(cost).any():
        axes[0].text(0.5, 0.5, f"cost or error: {NOT_AVAILABLE}", transform=axes[0].transAxes,
                     ha="center")
    note = f"; {NOT_AVAILABLE}: " + ", ".join(missing) if missing else ""
    fig.suptitle(f"Speed vs accuracy, {len(rows)} runs{note}", fontsize=10)
    save_figure(fig, out_png)
    return rows, fig


# --------------------------------------------------------------------------- summary
def _read_findings(path: Path | None) -> dict | None:
    if path is None or not Path(path).is_file():
        return None
    try:
        return json.loads(Path(path).read_text())
    except (OSError, ValueError):
        return None


def _rel(target: Path, start: Path) -> str:
    return Path(os.path.relpath(Path(target).resolve(), Path(start).resolve())).as_posix()


def _num(v, fmt="{:.3g}") -> str:
    return fmt.format(v) if isinstance(v, (int, float)) and math.isfinite(v) else NOT_AVAILABLE


def _check_mark(passed) -> str:
    return {True: "pass", False: "FAIL", None: "n/a"}.get(passed, str(passed))


def summary(runs: list[Run], out_md: str | Path, resolution_jsons: Iterable[str | Path] = (),
            resolution_pngs: Iterable[str | Path] = (), speed_accuracy_png: str | Path | None = None,
            speed_accuracy_csv: str | Path | None = None) -> str:
    """Write ``results/study/summary.md``: a table of every run (case, dx, variant, cost in
    core-hours, wall s, max RSS, findings passed/total, comparison status), then per run its
    checks (pass / FAIL / n/a with the measured values) and relative links to its figures, then
    the resolution studies (observed order / GCI) and the speed-accuracy chart.  Missing inputs
    are listed as "not available".  Returns the Markdown text."""
    out = Path(out_md)
    base = out.parent
    lines = ["# surfsph study summary", "",
             "Runs of the Drønen (2002) bar / rip-channel study (Jalali Farahani et al.). "
             "Cost from the simulate rule's Snakemake benchmark; checks from findings.json.", "",
             "| case | dx [m] | variant | core-hours | wall [s] | max RSS [MB] | checks passed | comparison |",
             "|---|---|---|---|---|---|---|---|"]
    details = []
    for r in runs:
        cost = read_benchmark(r.benchmark, r.threads)
        comp = read_comparison(r.comparison)
        fnd = _read_findings(r.findings)
        checks = (fnd or {}).get("checks", [])
        n_pass = sum(1 for c in checks if c.get("passed") is True)
        n_appl = sum(1 for c in checks if c.get("passed") is not None)
        passed_txt = f"{n_pass}/{n_appl}" if fnd is not None else NOT_AVAILABLE
        lines.append(f"| {r.case} | {format_dx(r.dx_m)} | {r.variant} | {_num(cost['core_hours'])} | "
                     f"{_num(cost['wall_s'], '{:.0f}')} | {_num(cost['max_rss_mb'], '{:.0f}')} | "
                     f"{passed_txt} | {comp['status']} |")
        details += ["", f"## {r.label}", ""]
        details.append(f"- means: {_link(r.means, base)}")
        details.append(f"- cost: {_num(cost['core_hours'])} core-hours ({cost['cost_source']}), "
                       f"wall {_num(cost['wall_s'], '{:.0f}')} s, max RSS "
                       f"{_num(cost['max_rss_mb'], '{:.0f}')} MB")
        details.append(f"- comparison with laboratory data: {comp['status']}"
                       + ("; " + ", ".join(f"{k} = {v:.3g}" for k, v in comp["metrics"].items())
                          if comp["metrics"] else ""))
        if fnd is None:
            details.append(f"- findings: {NOT_AVAILABLE}")
        else:
            details += ["", "| check | result | measured | criterion |", "|---|---|---|---|"]
            for c in checks:
                measured = ", ".join(f"{k} = {_short(v)}" for k, v in (c.get("measured") or {}).items())
                details.append(f"| {c.get('name')} | {_check_mark(c.get('passed'))} | {measured} | "
                               f"{c.get('criterion', '')} |")
        figs = []
        for name in r.figure_names:
            p = Path(r.figures_dir) / f"{name}.png" if r.figures_dir is not None else None
            figs.append(f"[{name}]({_rel(p, base)})" if p is not None and p.is_file()
                        else f"{name}: {NOT_AVAILABLE}")
        details += ["", "- figures: " + (", ".join(figs) if figs else NOT_AVAILABLE)]
    lines += details
    lines += ["", "## Resolution studies", ""]
    res_jsons = [Path(p) for p in resolution_jsons]
    res_pngs = [Path(p) for p in resolution_pngs]
    if not res_jsons:
        lines.append(f"- {NOT_AVAILABLE}")
    for k, jp in enumerate(res_jsons):
        if not jp.is_file():
            lines.append(f"- {jp}: {NOT_AVAILABLE}")
            continue
        data = json.loads(jp.read_text())
        png = res_pngs[k] if k < len(res_pngs) else jp.with_suffix(".png")
        lines.append(f"- case {data.get('case')} (window {data.get('window')}): "
                     f"{_link(png, base)}, {_link(jp, base)}")
        for m, g in (data.get("gci") or {}).items():
            if g.get("observed_order") is not None:
                lines.append(f"  - {m}: {g['status']}, p = {g['observed_order']:.2f}, extrapolated "
                             f"{g['extrapolated']:.4g}, GCI_fine = {100 * g['gci_fine_relative']:.1f} %")
            else:
                lines.append(f"  - {m}: {g.get('status')}")
        if not data.get("gci"):
            lines.append(f"  - GCI: {data.get('gci_note') or NOT_AVAILABLE}")
    lines += ["", "## Speed and accuracy", ""]
    for p in (speed_accuracy_png, speed_accuracy_csv):
        if p is not None:
            lines.append(f"- {_link(Path(p), base)}")
    if speed_accuracy_png is None and speed_accuracy_csv is None:
        lines.append(f"- {NOT_AVAILABLE}")
    text = "\n".join(lines) + "\n"
    write_text_atomic(out, text)
    return text


def _short(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_short(x) for x in v[:6]) + (", ..." if len(v) > 6 else "") + "]"
    return str(v)


def _link(p: Path, base: Path) -> str:
    p = Path(p)
    rel = _rel(p, base)
    return f"[{p.name}]({rel})" if p.exists() else f"{rel}: {NOT_AVAILABLE}"
