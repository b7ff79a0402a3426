"""Digitised laboratory data of Drønen et al. (2002) and the model–data comparison.

No digitised table of the laboratory figures is publicly available as text, so the repository ships
none; ``data/dronen2002/README.md`` specifies the files a digitiser provides.  One CSV per compared
quantity (the seed's figures, Jalali Farahani et al.):

============================  =========================================================  ===========
file                          columns                                                    seed figure
============================  =========================================================  ===========
mean_velocity.csv             x_m, y_m, u_m_s, v_m_s  (one-third-depth mean velocities)   Fig. 6 bottom
mean_surface_elevation.csv    x_m, y_m, setup_m                                          Fig. 7 bottom
transect_x11.4.csv            y_m, u_m_s  (x = probes.transect.x_m, one third of depth)  Figs. 9, 12
profiles.csv                  station, x_m, y_m, z_above_bed_m, u_m_s, v_m_s             Fig. 10
============================  =========================================================  ===========

Each file starts with ``# key: value`` header lines; the keys in :data:`REQUIRED_HEADER_KEYS`
(source, digitised_by, method, frame, units, case) are required.  Values are in the surfsph frame:
x shoreward from the piston's mean position, y longshore from the bar-side wall, heights above the
local bed, velocities positive shoreward (u) and toward the channel-side wall (v).

Metrics (per compared variable, model P_i at the lab points O_i, i = 1..n):
RMSE = sqrt(mean (P − O)²); bias = mean (P − O); Willmott (1981) index of agreement
d = 1 − Σ (P − O)² / Σ (|P − Ō| + |O − Ō|)²; Pearson correlation r.
"""

from __future__ import annotations

import csv
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .atomic import write_text_atomic
from .errors import DataError

#: Tank extent [m]: 30 m long, 4 m wide [seed].
TANK_LENGTH_M = 30.0
TANK_WIDTH_M = 4.0
#: Largest credible height above the bed of a laboratory velocity point [m].
MAX_HEIGHT_ABOVE_BED_M = 2.0

REQUIRED_HEADER_KEYS = ("source", "digitised_by", "method", "frame", "units", "case")

#: kind -> (file name pattern, columns, numeric columns, what it is)
LAB_DATASETS: dict[str, dict] = {
    "mean_velocity": {
        "file": "mean_velocity.csv",
        "columns": ("x_m", "y_m", "u_m_s", "v_m_s"),
        "figure": "seed Fig. 6 bottom: Droenen's mean velocities measured at one third of the depth",
        "model": "U, V: depth-averaged mean current (flux form) interpolated bilinearly on the probe grid",
    },
    "mean_surface_elevation": {
        "file": "mean_surface_elevation.csv",
        "columns": ("x_m", "y_m", "setup_m"),
        "figure": "seed Fig. 7 bottom: mean surface elevation (set-up) relative to still-water level",
        "model": "setup interpolated bilinearly on the probe grid",
    },
    "transect": {
        "file": "transect_x{x:g}.csv",
        "columns": ("y_m", "u_m_s"),
        "figure": "seed Figs. 9 and 12 (crosses): cross-shore mean velocity at one third of the depth "
                  "across the channel at x = probes.transect.x_m",
        "model": "transect_u_third interpolated linearly in y",
    },
    "profiles": {
        "file": "profiles.csv",
        "columns": ("station", "x_m", "y_m", "z_above_bed_m", "u_m_s", "v_m_s"),
        "figure": "seed Fig. 10: vertical profiles of the mean horizontal velocity",
        "model": "profile_u, profile_v at the matching station, interpolated linearly in height above the bed",
    },
}

#: Columns holding text rather than numbers.
TEXT_COLUMNS = ("station",)
#: How far a lab profile station may lie from a model station to be matched by position [m].
STATION_MATCH_DISTANCE_M = 0.15


def dataset_file_name(kind: str, transect_x_m: float = 11.4) -> str:
    """The CSV file name of a dataset kind (the transect's name carries its x, e.g. transect_x11.4.csv)."""
    if kind not in LAB_DATASETS:
        raise DataError(f"unknown laboratory dataset kind {kind!r} (known: {', '.join(LAB_DATASETS)})")
    return LAB_DATASETS[kind]["file"].format(x=transect_x_m)


@dataclass
class LabDataset:
    """A validated laboratory dataset: header keys (lower case), numeric columns, station names."""

    kind: str
    path: Path
    header: dict[str, str]
    values: dict[str, np.ndarray]
    stations: list[str] = field(default_factory=list)
    cases: tuple[str, ...] = ()

    @property
    def n_points(self) -> int:
        return int(next(iter(self.values.values())).size) if self.values else 0


def _parse_cases(value: str) -> tuple[str, ...]:
    return tuple(c.strip() for c in value.replace(";", ",").split(",") if c.strip())


def read_header(path: str | Path) -> tuple[dict[str, str], int]:
    """The ``# key: value`` lines before the column line: (header, line number of the column line)."""
    header: dict[str, str] = {}
    p = Path(path)
    try:
        fh = open(p, newline="", encoding="utf-8")
    except OSError as exc:
        raise DataError(f"lab data file {p}: cannot be read ({exc.strerror or exc})") from None
    with fh:
        for number, line in enumerate(fh, start=1):
            stripped = line.strip()
            if not stripped:
                continue
            if stripped.startswith("#"):
                body = stripped.lstrip("#").strip()
                if ":" in body:
                    key, value = body.split(":", 1)
                    key = key.strip().lower().replace(" ", "_").replace("-", "_")
                    if key == "digitized_by":
                        key = "digitised_by"
                    if key and key not in header:
                        header[key] = value.strip()
                continue
            return header, number
    return header, 0


def load_lab_dataset(path: str | Path, kind: str, *, tank_length_m: float = TANK_LENGTH_M,
                     tank_width_m: float = TANK_WIDTH_M, case: str | None = None) -> LabDataset:
    """Read and validate one laboratory CSV (format in the module docstring and the data README).

    Checks: the required header keys with non-empty values, the column line holding the kind's
    columns (once each), every row's field count, numbers that parse and are finite, points inside
    the tank (0 ≤ x ≤ tank_length_m, 0 ≤ y ≤ tank_width_m), heights 0 ≤ z ≤ 2 m, at least one row,
    and (with ``case``) that the header's case lists it.  Any problem is a one-line DataError
    ``lab data file <path>, line <n>: <problem>``.
    """
    if kind not in LAB_DATASETS:
        raise DataError(f"unknown laboratory dataset kind {kind!r} (known: {', '.join(LAB_DATASETS)})")
    p = Path(path)
    if not p.is_file():
        raise DataError(f"lab data file {p} does not exist")
    required_cols = LAB_DATASETS[kind]["columns"]

    def fail(line: int, problem: str):
        raise DataError(f"lab data file {p}, line {line}: {problem}")

    header, col_line = read_header(p)
    if col_line == 0:
        fail(1, f"no column line found (expected: {','.join(required_cols)})")
    missing = [k for k in REQUIRED_HEADER_KEYS if k not in header]
    if missing:
        fail(col_line, f"missing header key(s) {', '.join(missing)} (each as a '# key: value' line "
                       f"before the column line; required: {', '.join(REQUIRED_HEADER_KEYS)})")
    empty = [k for k in REQUIRED_HEADER_KEYS if not header[k]]
    if empty:
        fail(col_line, f"empty header value(s) for {', '.join(empty)}")
    cases = _parse_cases(header["case"])
    if case is not None and case not in cases:
        fail(col_line, f"header case '{header['case']}' does not include case {case}")

    with open(p, newline="", encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    names = [c.strip() for c in next(csv.reader([lines[col_line - 1]]))]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        fail(col_line, f"column(s) {', '.join(dup)} appear more than once")
    absent = [c for c in required_cols if c not in names]
    if absent:
        fail(col_line, f"missing column(s) {', '.join(absent)} (columns found: {', '.join(names)}; "
                       f"required: {', '.join(required_cols)})")
    index = {c: names.index(c) for c in required_cols}
    values: dict[str, list[float]] = {c: [] for c in required_cols if c not in TEXT_COLUMNS}
    stations: list[str] = []
    for number in range(col_line + 1, len(lines) + 1):
        raw = lines[number - 1]
        if not raw.strip() or raw.lstrip().startswith("#"):
            continue
        row = [f.strip() for f in next(csv.reader([raw]))]
        if len(row) != len(names):
            fail(number, f"{len(row)} fields, expected {len(names)} ({', '.join(names)})")
        for col in required_cols:
            text = row[index[col]]
            if col in TEXT_COLUMNS:
                if not text:
                    fail(number, f"empty {col}")
                stations.append(text)
                continue
            try:
                val = float(text)
            except ValueError:
                fail(number, f"column {col}: {text!r} is not a number")
            if not math.isfinite(val):
                fail(number, f"column {col}: {text!r} is not a finite number")
            if col == "x_m" and not 0.0 <= val <= tank_length_m:
                fail(number, f"x_m = {val:g} m is outside the tank (0 to {tank_length_m:g} m)")
            if col == "y_m" and not 0.0 <= val <= tank_width_m:
                fail(number, f"y_m = {val:g} m is outside the tank (0 to {tank_width_m:g} m)")
            if col == "z_above_bed_m" and not 0.0 <= val <= MAX_HEIGHT_ABOVE_BED_M:
                fail(number, f"z_above_bed_m = {val:g} m is outside 0 to {MAX_HEIGHT_ABOVE_BED_M:g} m")
            values[col].append(val)
    if not next(iter(values.values())):
        fail(len(lines), "no data rows after the column line")
    return LabDataset(kind=kind, path=p, header=header,
                      values={k: np.asarray(v, dtype=np.float64) for k, v in values.items()},
                      stations=stations, cases=cases)


def candidate_paths(data_dir: str | Path, case: str, kind: str, transect_x_m: float = 11.4) -> list[Path]:
    """Where a dataset is looked for: ``data_dir/<case>/<file>`` first, then ``data_dir/<file>``."""
    name = dataset_file_name(kind, transect_x_m)
    d = Path(data_dir)
    return [d / case / name, d / name]


def available_lab_data(data_dir: str | Path, case: str, transect_x_m: float = 11.4) -> dict[str, Path | None]:
    """The laboratory files present for ``case``: kind -> path (None when absent).

    A file in ``data_dir/<case>/`` belongs to that case; a file directly in ``data_dir`` counts only
    if its ``# case:`` header lists the case (or has no case key, so that loading reports it).
    """
    found: dict[str, Path | None] = {}
    for kind in LAB_DATASETS:
        found[kind] = None
        per_case, shared = candidate_paths(data_dir, case, kind, transect_x_m)
        if per_case.is_file():
            found[kind] = per_case
        elif shared.is_file():
            header, _ = read_header(shared)
            if "case" not in header or case in _parse_cases(header["case"]):
                found[kind] = shared
    return found


def lab_csv_paths(data_dir: str | Path, case_cfg: dict) -> list[str]:
    """The laboratory CSVs present for a case, sorted (Snakemake input of the compare rule)."""
    found = available_lab_data(data_dir, case_cfg["name"], float(case_cfg["probes"]["transect"]["x_m"]))
    return sorted(str(p) for p in found.values() if p is not None)


# ------------------------------------------------------------------------------------------------
# Metrics
# ------------------------------------------------------------------------------------------------

def _pairs(model, observed):
    m = np.asarray(model, dtype=np.float64)
    o = np.asarray(observed, dtype=np.float64)
    ok = np.isfinite(m) & np.isfinite(o)
    return m[ok], o[ok]


def rmse(model, observed) -> float:
    """Root-mean-square error sqrt(mean (P − O)²) over the finite pairs."""
    m, o = _pairs(model, observed)
    return float(np.sqrt(np.mean((m - o) ** 2))) if m.size else math.nan


def bias(model, observed) -> float:
    """Mean error mean(P − O) over the finite pairs (positive: model too high)."""
    m, o = _pairs(model, observed)
    return float(np.mean(m - o)) if m.size else math.nan


def willmott_skill(model, observed) -> float:
    """Willmott (1981) index of agreement d = 1 − Σ(P − O)² / Σ(|P − Ō| + |O − Ō|)², 0 ≤ d ≤ 1.

    Willmott, C. J. (1981), On the validation of models, Physical Geography 2, 184–194.
    d = 1 for identical series (also when both are the same constant).
    """
    m, o = _pairs(model, observed)
    if not m.size:
        return math.nan
    obar = o.mean()
    num = float(np.sum((m - o) ** 2))
    den = float(np.sum((np.abs(m - obar) + np.abs(o - obar)) ** 2))
    if den == 0.0:
        return 1.0 if num == 0.0 else 0.0
    return 1.0 - num / den


def pearson_r(model, observed) -> float:
    """Pearson correlation of the finite pairs; NaN with fewer than 2 pairs or a constant series."""
    m, o = _pairs(model, observed)
    if m.size < 2 or np.std(m) == 0.0 or np.std(o) == 0.0:
        return math.nan
    return float(np.corrcoef(m, o)[0, 1])


def metrics(model, observed) -> dict:
    """RMSE, bias, Willmott d and Pearson r of the finite pairs, with their count."""
    m, _ = _pairs(model, observed)
    return {"n": int(m.size), "rmse": rmse(model, observed), "bias": bias(model, observed),
            "willmott_d": willmott_skill(model, observed), "pearson_r": pearson_r(model, observed)}


# ------------------------------------------------------------------------------------------------
# Interpolation of the model to the lab points
# ------------------------------------------------------------------------------------------------

def interpolate_bilinear(grid_x, grid_y, field_yx, px, py) -> np.ndarray:
    """Bilinear interpolation of field(y, x) on a rectilinear grid at points (px, py).

    NaN outside the grid or where any of the four surrounding nodes is NaN.  A grid with a single
    row (or column) interpolates linearly along the other axis at that row only.
    """
    gx, gy = np.asarray(grid_x, float), np.asarray(grid_y, float)
    f = np.asarray(field_yx, float)
    px, py = np.atleast_1d(np.asarray(px, float)), np.atleast_1d(np.asarray(py, float))
    out = np.full(px.shape, np.nan)

    def locate(g, p):
        if g.size == 1:
            return np.zeros(p.shape, int), np.zeros(p.shape), np.isclose(p, g[0], atol=1e-9)
        i = np.clip(np.searchsorted(g, p, side="right") - 1, 0, g.size - 2)
        w = (p - g[i]) / (g[i + 1] - g[i])
        inside = (p >= g[0] - 1e-9) & (p <= g[-1] + 1e-9)
        return i, np.clip(w, 0.0, 1.0), inside

    ix, wx, inx = locate(gx, px)
    iy, wy, iny = locate(gy, py)
    ix1 = np.minimum(ix + 1, gx.size - 1)
    iy1 = np.minimum(iy + 1, gy.size - 1)
    ok = inx & iny
    val = ((1 - wx) * (1 - wy) * f[iy, ix] + wx * (1 - wy) * f[iy, ix1]
           + (1 - wx) * wy * f[iy1, ix] + wx * wy * f[iy1, ix1])
    out[ok] = val[ok]
    return out


def _interp_1d(xs, vals, p) -> np.ndarray:
    xs, vals = np.asarray(xs, float), np.asarray(vals, float)
    order = np.argsort(xs)
    xs, vals = xs[order], vals[order]
    p = np.asarray(p, float)
    out = np.full(p.shape, np.nan)
    if xs.size < 2:
        return out
    i = np.clip(np.searchsorted(xs, p, side="right") - 1, 0, xs.size - 2)
    w = (p - xs[i]) / (xs[i + 1] - xs[i])
    inside = (p >= xs[0] - 1e-9) & (p <= xs[-1] + 1e-9)
    v = (1 - w) * vals[i] + w * vals[i + 1]
    out[inside] = v[inside]
    return out


def _interp_height(heights, vals, targets) -> np.ndarray:
    ok = np.isfinite(heights) & np.isfinite(vals)
    if ok.sum() < 1:
        return np.full(np.shape(targets), np.nan)
    h, v = np.asarray(heights)[ok], np.asarray(vals)[ok]
    if h.size == 1:
        return np.where(np.isclose(targets, h[0], atol=1e-9), v[0], np.nan)
    return _interp_1d(h, v, targets)


def model_at_lab_points(means, window: int, lab: LabDataset) -> dict[str, np.ndarray] | str:
    """Model values at the lab points, per lab variable; a string reason when not applicable."""
    vals = lab.values
    if lab.kind in ("mean_velocity", "mean_surface_elevation"):
        need = ["U", "V"] if lab.kind == "mean_velocity" else ["setup"]
        if any(n not in means for n in need) or means.sizes.get("grid_y", 1) < 2:
            return "the means file has no 3D grid field " + "/".join(need)
        gx, gy = means["grid_x"].values, means["grid_y"].values

        def at(name):
            return interpolate_bilinear(gx, gy, means[name].isel(window=window).values, vals["x_m"], vals["y_m"])

        if lab.kind == "mean_velocity":
            return {"u_m_s": at("U"), "v_m_s": at("V")}
        return {"setup_m": at("setup")}
    if lab.kind == "transect":
        if "transect_u_third" not in means:
            return "the means file has no transect (2D case)"
        return {"u_m_s": _interp_1d(means["transect_y"].values,
                                    means["transect_u_third"].isel(window=window).values, vals["y_m"])}
    # profiles
    if "profile_u" not in means:
        return "the means file has no profiles (2D case)"
    names = [str(s) for s in np.asarray(means["station_name"].values).tolist()]
    sx, sy = means["station_x"].values, means["station_y"].values
    pz = means["profile_z"].values
    out = {"u_m_s": np.full(lab.n_points, np.nan), "v_m_s": np.full(lab.n_points, np.nan)}
    for i, (st, x, y, z) in enumerate(zip(lab.stations, vals["x_m"], vals["y_m"], vals["z_above_bed_m"])):
        if st in names:
            k = names.index(st)
        else:
            dist = np.hypot(sx - x, sy - y)
            k = int(np.argmin(dist))
            if dist[k] > STATION_MATCH_DISTANCE_M:
                continue
        for col, var in (("u_m_s", "profile_u"), ("v_m_s", "profile_v")):
            out[col][i] = _interp_height(pz[k], means[var].isel(window=window, station=k).values, np.array([z]))[0]
    return out


def _clean(obj):
    """JSON-safe: NaN/inf -> None, numpy scalars -> Python."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def compare_with_lab(means_path, data_dir, case_cfg: dict, out_path=None, dx: float | None = None) -> dict:
    """Score the model means (primary window) against every laboratory dataset present.

    Per dataset: ``{"status": "compared", "file", "source", "digitised_by", "n_points", "metrics":
    {variable: {n, rmse, bias, willmott_d, pearson_r}}}``; absent: ``{"status": "not available",
    "needs": "<file name>"}``; present but without a model counterpart (2D case):
    ``{"status": "not applicable", "reason"}``.  Written as JSON (atomically) when ``out_path`` is given.
    """
    from .averaging import open_means, window_index

    case = case_cfg["name"]
    transect_x = float(case_cfg["probes"]["transect"]["x_m"])
    primary = case_cfg["averaging"]["primary_window"]
    geo = case_cfg.get("geometry", {})
    present = available_lab_data(data_dir, case, transect_x)
    result: dict = {"case": case, "dx": dx, "window": primary, "data_dir": str(data_dir), "datasets": {}}
    with open_means(means_path) as means:
        w = window_index(means, primary, means_path)
        if dx is None and "particle_spacing_m" in means.attrs:
            result["dx"] = float(means.attrs["particle_spacing_m"])
        for kind, path in present.items():
            name = dataset_file_name(kind, transect_x)
            if path is None:
                result["datasets"][kind] = {"status": "not available", "needs": name,
                                            "searched": [str(p) for p in candidate_paths(data_dir, case, kind,
                                                                                         transect_x)],
                                            "figure": LAB_DATASETS[kind]["figure"]}
                continue
            lab = load_lab_dataset(path, kind, case=case,
                                   tank_length_m=TANK_LENGTH_M,
                                   tank_width_m=float(geo.get("tank_width_m", TANK_WIDTH_M)))
            model = model_at_lab_points(means, w, lab)
            if isinstance(model, str):
                result["datasets"][kind] = {"status": "not applicable", "file": str(path), "reason": model}
                continue
            result["datasets"][kind] = {
                "status": "compared", "file": str(path), "source": lab.header["source"],
                "digitised_by": lab.header["digitised_by"], "n_points": lab.n_points,
                "model": LAB_DATASETS[kind]["model"],
                "metrics": {col: metrics(model[col], lab.values[col]) for col in model},
            }
    result = _clean(result)
    if out_path is not None:
        write_text_atomic(out_path, json.dumps(result, indent=2) + "\n")
    return result
