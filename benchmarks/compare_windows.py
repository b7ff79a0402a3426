"""A 3D run's gauge lines, window by window, against a reference run's (option against baseline).

Reads the wave heights (mean zero-upcrossing height) and mean levels (set-up) of ``surfsph average``'s
means.nc on the gauge lines ``--lines`` (y [m]) and, with ``--reference``, compares them with a
windows file of the same layout (``docs/*_windows_*.json``: windows[] of name, start_s, end_s and
lines[] of y_m, x_m, mean_zero_upcrossing_height_m and optionally setup_m) at the reference's
stations.  One JSON object per window that both have: per line ΔH = H_run − H_ref and Δη̄ (max
and mean |Δ|), and the spread |H(y1) − H(y2)| between the first two lines in the run and in the
reference.  Over the y-uniform offshore flat (``--x-max``) the lines should read the same waves, so
that spread is a run's own scatter: an option "changes nothing beyond the scatter" when its |ΔH| stays within it.
``--write-json`` writes the run's own windows file (every gauge of each line) for later comparisons.

    python benchmarks/compare_windows.py results/test3_mirror_sps5/dx0.04/means.nc \\
        --reference docs/test3_mirror_dx0.04_windows_readme.json
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path


def _finite(values):
    return [v for v in values if v is not None and math.isfinite(v)]


def run_windows(means_path: Path, lines_y_m) -> list[dict]:
    """The windows of a means.nc as the windows-file layout (heights m, set-up m), every gauge of
    each line sorted by x."""
    import numpy as np

    from surfsph.averaging import open_means

    with open_means(means_path) as ds:
        gx, gy = ds["gauge_x"].values, ds["gauge_y"].values
        out = []
        for iw, name in enumerate(ds["window_name"].values):
            lines = []
            for y in lines_y_m:
                sel = np.flatnonzero(np.abs(gy - y) < 1e-6)
                if sel.size == 0:
                    raise SystemExit(f"compare_windows: no gauge line at y = {y:g} m in {means_path} "
                                     f"(lines at y = {sorted(set(np.round(gy, 3).tolist()))})")
                sel = sel[np.argsort(gx[sel])]
                lines.append({"y_m": float(y), "x_m": [round(float(v), 3) for v in gx[sel]],
                              "mean_zero_upcrossing_height_m": [round(float(v), 4) for v in ds["gauge_wave_height"][iw, sel].values],
                              "setup_m": [round(float(v), 5) for v in ds["gauge_setup"][iw, sel].values]})
            out.append({"name": str(name), "start_s": float(ds["window_start_s"][iw]),
                        "end_s": float(ds["window_end_s"][iw]), "lines": lines})
    return out


def _at(line: dict, key: str, x: float):
    for xi, v in zip(line["x_m"], line.get(key) or []):
        if abs(xi - x) < 1e-6:
            return v
    return None


def compare(run: list[dict], reference: list[dict], x_max_m: float = math.inf) -> list[dict]:
    """Per window present in both: per reference line ΔH and Δ set-up at its stations up to
    ``x_max_m``, and the spread between the first two lines in run and reference."""
    by_name = {w["name"]: w for w in run}
    results = []
    for ref_w in reference:
        w = by_name.get(ref_w["name"])
        if w is None:
            continue
        if abs(w["start_s"] - ref_w["start_s"]) > 1e-6 or abs(w["end_s"] - ref_w["end_s"]) > 1e-6:
            raise SystemExit(f"compare_windows: window {ref_w['name']} spans {w['start_s']:g}-{w['end_s']:g} s "
                             f"in the run, {ref_w['start_s']:g}-{ref_w['end_s']:g} s in the reference")
        row = {"window": ref_w["name"], "start_s": ref_w["start_s"], "end_s": ref_w["end_s"], "lines": []}
        heights = {}
        for ref_line in ref_w["lines"]:
            line = next((ln for ln in w["lines"] if abs(ln["y_m"] - ref_line["y_m"]) < 1e-6), None)
            if line is None:
                raise SystemExit(f"compare_windows: the run has no line at y = {ref_line['y_m']:g} m "
                                 "(give it with --lines)")
            keep = [i for i, x in enumerate(ref_line["x_m"]) if x <= x_max_m + 1e-9]
            xs = [ref_line["x_m"][i] for i in keep]
            h_ref = [ref_line["mean_zero_upcrossing_height_m"][i] for i in keep]
            h_run = [_at(line, "mean_zero_upcrossing_height_m", x) for x in xs]
            dh = [None if a is None or b is None else round(a - b, 4) for a, b in zip(h_run, h_ref)]
            entry = {"y_m": ref_line["y_m"], "x_m": xs, "height_m": h_run, "height_diff_m": dh,
                     "max_abs_height_diff_m": max(map(abs, _finite(dh)), default=None),
                     "mean_abs_height_diff_m": _mean_abs(dh)}
            if ref_line.get("setup_m"):
                s_run = [_at(line, "setup_m", x) for x in xs]
                s_ref = [ref_line["setup_m"][i] for i in keep]
                ds_ = [None if a is None or b is None else round(a - b, 5) for a, b in zip(s_run, s_ref)]
                entry.update({"setup_m": s_run, "setup_diff_m": ds_,
                              "max_abs_setup_diff_m": max(map(abs, _finite(ds_)), default=None),
                              "mean_abs_setup_diff_m": _mean_abs(ds_)})
            heights[ref_line["y_m"]] = (xs, h_run, h_ref)
            row["lines"].append(entry)
        if len(heights) >= 2:
            (xs1, run1, ref1), (xs2, run2, ref2) = list(heights.values())[:2]
            if xs1 == xs2:
                row["run_line_spread_max_m"], row["run_line_spread_mean_m"] = _spread(run1, run2)
                row["reference_line_spread_max_m"], row["reference_line_spread_mean_m"] = _spread(ref1, ref2)
        results.append(row)
    return results


def _mean_abs(values):
    v = _finite(values)
    return round(sum(map(abs, v)) / len(v), 5) if v else None


def _spread(a, b):
    d = [abs(x - y) for x, y in zip(a, b) if x is not None and y is not None]
    return (round(max(d), 4), round(sum(d) / len(d), 4)) if d else (None, None)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("means", type=Path, help="means.nc of the run (surfsph average)")
    ap.add_argument("--reference", type=Path, help="windows file of the reference run (docs/*_windows_*.json)")
    ap.add_argument("--lines", type=float, nargs="+", default=[1.5, 3.5], help="gauge lines y [m] (default 1.5 3.5)")
    ap.add_argument("--x-max", type=float, default=math.inf,
                    help="compare only stations with x <= X [m] (e.g. the y-uniform offshore flat, where the "
                         "lines' spread is the run's own scatter)")
    ap.add_argument("--write-json", type=Path, help="write the run's windows file here")
    ap.add_argument("--run", default="", help="text for the written file's 'run' field")
    ap.add_argument("--source", default="", help="text for the written file's 'source' field")
    args = ap.parse_args(argv)
    for path in [args.means] + ([args.reference] if args.reference else []):
        if not path.is_file():
            ap.error(f"{path}: no such file")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    from surfsph.errors import DataError

    try:
        windows = run_windows(args.means, args.lines)
    except DataError as exc:
        ap.error(str(exc))
    if args.write_json:
        from surfsph.atomic import write_text_atomic

        write_text_atomic(args.write_json, json.dumps({"run": args.run, "source": args.source, "windows": windows},
                                                      indent=1) + "\n")
    if args.reference:
        try:
            reference = json.loads(args.reference.read_text())["windows"]
        except (ValueError, KeyError, TypeError) as exc:
            ap.error(f"{args.reference}: not a windows file ({exc})")
        for row in compare(windows, reference, args.x_max):
            print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
