"""Study across runs (surfsph.study): Richardson/GCI, benchmark cost, speed-accuracy, summary."""

from __future__ import annotations

import csv
import dataclasses
import json
import math

import numpy as np
import pytest

from surfsph.study import (NOT_AVAILABLE, Run, read_benchmark, resolution_study, richardson_gci,
                           speed_accuracy, summary)
from test_plots import PNG_MAGIC, ROOT, case_cfg, make_means, require_valid_project_config

BENCH_HEADER = "s\th:m:s\tmax_rss\tmax_vms\tmax_uss\tmax_pss\tio_in\tio_out\tmean_load\tcpu_time\n"


# ---------------------------------------------------------------- Richardson / GCI
def test_richardson_recovers_second_order_and_limit():
    f0, C = 0.25, 40.0
    h = [0.02, 0.03, 0.04]  # non-uniform refinement ratios 1.5 and 4/3
    g = richardson_gci(h[::-1], [f0 + C * x * x for x in h[::-1]])  # any input order
    assert g["status"] == "monotone convergence"
    assert g["observed_order"] == pytest.approx(2.0, abs=1e-8)
    assert g["extrapolated"] == pytest.approx(f0, abs=1e-10)
    f1, f2 = f0 + C * 0.02 ** 2, f0 + C * 0.03 ** 2
    assert g["gci_fine_abs"] == pytest.approx(1.25 * abs(f2 - f1) / (1.5 ** 2 - 1), rel=1e-8)
    assert g["gci_fine_relative"] == pytest.approx(g["gci_fine_abs"] / f1, rel=1e-8)


def test_richardson_reports_oscillation_without_order():
    g = richardson_gci([0.02, 0.03, 0.04], [1.0, 1.2, 0.9])
    assert g["status"].startswith("oscillatory")
    assert g["observed_order"] is None and g["extrapolated"] is None and g["gci_fine_abs"] is None
    assert g["convergence_ratio"] < 0


def test_richardson_reports_divergence():
    g = richardson_gci([0.01, 0.02, 0.04], [1.0, 1.3, 1.4])
    assert "divergence" in g["status"] and g["observed_order"] is None


# ---------------------------------------------------------------- cost
def test_core_hours_from_benchmark_tsv(tmp_path):
    p = tmp_path / "b.tsv"
    p.write_text(BENCH_HEADER + "3600.0\t1:00:00\t2048.5\t3000\t1\t1\t0\t0\t195.0\t7020.0\n")
    b = read_benchmark(p)
    assert b["core_hours"] == pytest.approx(7020.0 / 3600.0)
    assert b["wall_s"] == 3600.0 and b["max_rss_mb"] == 2048.5 and b["cost_source"] == "cpu_time"
    q = tmp_path / "c.tsv"
    q.write_text("s\tmax_rss\n1800\t10\n")
    assert read_benchmark(q, threads=4)["core_hours"] == pytest.approx(1800 * 4 / 3600)
    assert read_benchmark(q, threads=4)["cost_source"] == "wall_s*threads"
    assert math.isnan(read_benchmark(tmp_path / "none.tsv")["core_hours"])


# ---------------------------------------------------------------- resolution study
def test_resolution_study_three_spacings(tmp_path):
    cfg = case_cfg("test3")
    dxs = [0.02, 0.03, 0.04]
    paths = []
    for dx in dxs:  # rip speed and set-up converge with p = 2 toward known limits
        amp = 0.2 - 50 * dx ** 2
        paths.append(make_means(tmp_path / f"dx{dx}" / "means.nc", cfg, dx,
                                transect_u=lambda y, a=amp: -a * np.ones_like(y),
                                setup_scale=1.0 - 100 * dx ** 2))
    res, fig = resolution_study(cfg, dxs, paths, tmp_path / "rs.png", tmp_path / "rs.json")
    assert (tmp_path / "rs.png").read_bytes()[:8] == PNG_MAGIC
    data = json.loads((tmp_path / "rs.json").read_text())
    assert [r["dx_m"] for r in data["resolutions"]] == dxs
    rip = data["gci"]["mean_rip_speed_m_s"]
    assert rip["observed_order"] == pytest.approx(2.0, abs=1e-6)
    assert rip["extrapolated"] == pytest.approx(0.2, abs=1e-8)
    setup = data["gci"]["max_setup_m"]
    assert setup["observed_order"] == pytest.approx(2.0, abs=1e-6)
    assert len(fig.axes[0].lines) >= 3
    assert "test3" in fig._suptitle.get_text()


def test_resolution_study_two_spacings_no_gci(tmp_path):
    cfg = case_cfg("test3")
    paths = [make_means(tmp_path / f"{dx}.nc", cfg, dx) for dx in (0.02, 0.04)]
    res, _ = resolution_study(cfg, [0.02, 0.04], paths, tmp_path / "r.png", tmp_path / "r.json")
    assert res["gci"] is None and "three" in res["gci_note"]


# ---------------------------------------------------------------- speed / accuracy and summary
def _runs(tmp_path, with_findings=True):
    cfg = case_cfg("test3")
    runs = []
    for dx, cpu, u_amp in ((0.02, 36000.0, 0.2), (0.04, 3600.0, 0.1)):
        base = tmp_path / "results" / "test3" / f"dx{dx:g}"
        means = make_means(base / "means.nc", cfg, dx,
                           transect_u=lambda y, a=u_amp: -a * np.ones_like(y),
                           setup_scale=1.0 if dx == 0.02 else 0.5)
        bench = tmp_path / "benchmarks" / f"test3_dx{dx:g}.tsv"
        bench.parent.mkdir(parents=True, exist_ok=True)
        bench.write_text(BENCH_HEADER + f"{cpu / 2}\t0\t500\t0\t0\t0\t0\t0\t200\t{cpu}\n")
        if with_findings:
            (base / "findings.json").write_text(json.dumps({
                "case": "test3", "dx": dx, "window": "last10", "checks": [
                    {"name": "rip_offshore", "passed": dx == 0.02, "measured": {"u_m_s": -u_amp},
                     "criterion": "u < 0 in channel"},
                    {"name": "wave_height_2d", "passed": None, "measured": {}, "criterion": "2D only"}]}))
        (base / "figures").mkdir(exist_ok=True)
        (base / "figures" / "setup.png").write_bytes(PNG_MAGIC + b"0" * 100)
        runs.append(Run(case="test3", dx_m=dx, means=means, findings=base / "findings.json",
                        comparison=base / "comparison.json", benchmark=bench,
                        figures_dir=base / "figures", figure_names=("setup", "transect"),
                        wave_height_target_m=0.19, primary_window="last10", bar_width_m=3.0))
    return runs


def test_speed_accuracy_numbers(tmp_path):
    runs = _runs(tmp_path)
    rows, fig = speed_accuracy(runs, tmp_path / "sa.png", tmp_path / "sa.csv")
    assert (tmp_path / "sa.png").read_bytes()[:8] == PNG_MAGIC
    with open(tmp_path / "sa.csv") as fh:
        got = {float(r["dx_m"]): r for r in csv.DictReader(fh)}
    fine, coarse = got[0.02], got[0.04]
    assert float(fine["core_hours"]) == pytest.approx(10.0)
    assert float(coarse["core_hours"]) == pytest.approx(1.0)
    assert float(coarse["wall_s"]) == pytest.approx(1800.0)
    # transect: constant -0.2 vs -0.1 -> RMSE 0.1 m/s; the finest is the reference (blank)
    assert float(coarse["transect_rmse_vs_finest_m_s"]) == pytest.approx(0.1, rel=1e-6)
    assert fine["transect_rmse_vs_finest_m_s"] == ""
    # set-up field: s(x) vs s(x)/2 on the same points -> RMSE = sqrt(mean(s^2))/2
    import xarray as xr
    s = xr.open_dataset(runs[0].means)["setup"].isel(window=2).values
    assert float(coarse["setup_rmse_vs_finest_m"]) == pytest.approx(0.5 * np.sqrt(np.mean(s ** 2)), rel=1e-6)
    # offshore gauge (x = 0.5 m): H = 0.19 + 0.002 (make_means, scale 1) vs target 0.19
    assert float(fine["offshore_gauge_x_m"]) == pytest.approx(0.5)
    assert float(fine["wave_height_rel_error"]) == pytest.approx(0.002 / 0.19, rel=1e-6)
    assert fine["comparison_status"] == NOT_AVAILABLE
    assert fig.axes[0].get_xscale() == "log"


def test_speed_accuracy_plots_many_cases(tmp_path):
    """The options overlay has 11 cases: every case gets its own marker and colour (the chart once
    ran out of markers after 10 and failed with a KeyError)."""
    base = _runs(tmp_path)
    runs = [dataclasses.replace(base[k % 2], case=f"case{k:02d}") for k in range(12)]
    rows, fig = speed_accuracy(runs, tmp_path / "sa.png", tmp_path / "sa.csv")
    assert len(rows) == 12
    styles = {(ln.get_marker(), ln.get_color()) for ln in fig.axes[0].lines if ln.get_marker() != "None"}
    assert len(styles) == 12


def test_speed_accuracy_uses_lab_numbers(tmp_path):
    runs = _runs(tmp_path)
    runs[1].comparison.write_text(json.dumps({"status": "compared", "quantities": [
        {"name": "transect", "rmse_m_s": 0.031}, {"name": "setup", "rmse_m": 0.004}]}))
    rows, _ = speed_accuracy(runs, tmp_path / "sa.png", tmp_path / "sa.csv")
    assert rows[1]["lab_transect_rmse_m_s"] == pytest.approx(0.031)
    assert rows[1]["lab_setup_rmse_m"] == pytest.approx(0.004)
    assert rows[1]["comparison_status"] == "compared"
    assert math.isnan(rows[0]["lab_transect_rmse_m_s"])


def test_read_comparison_labdata_layout(tmp_path):
    from surfsph.study import read_comparison

    p = tmp_path / "comparison.json"
    p.write_text(json.dumps({"case": "test3", "datasets": {
        "transect": {"status": "compared", "metrics": {"u_m_s": {"n": 3, "rmse": 0.02, "bias": 0.01}}},
        "profiles": {"status": "not available", "needs": "profiles.csv"}}}))
    c = read_comparison(p)
    assert c["status"].startswith("compared: transect (1 of 2")
    assert c["metrics"] == {"datasets.transect.metrics.u_m_s.rmse": 0.02}
    assert read_comparison(tmp_path / "absent.json")["status"] == NOT_AVAILABLE


def test_interpolation_onto_other_points():
    import xarray as xr

    from surfsph.study import _interp_onto

    a = xr.DataArray(np.add.outer(2.0 * np.arange(3.0), np.arange(4.0)), dims=("grid_y", "grid_x"),
                     coords={"grid_y": np.arange(3.0), "grid_x": np.arange(4.0)})
    ref = xr.DataArray(np.zeros((2, 3)), dims=("grid_y", "grid_x"),
                       coords={"grid_y": [0.5, 1.5], "grid_x": [0.25, 1.0, 2.5]})
    assert np.allclose(_interp_onto(a, ref), np.add.outer(2 * ref.grid_y.values, ref.grid_x.values))
    far = ref.assign_coords(grid_x=[0.25, 1.0, 9.0])
    assert np.isnan(_interp_onto(a, far)[:, 2]).all()


def test_summary_lists_every_run_and_check(tmp_path):
    runs = _runs(tmp_path)
    out = tmp_path / "results" / "study" / "summary.md"
    text = summary(runs, out, resolution_jsons=[tmp_path / "missing.json"])
    assert out.read_text() == text
    assert "| test3 | 0.02 |" in text and "| test3 | 0.04 |" in text
    assert "| rip_offshore | pass |" in text and "| rip_offshore | FAIL |" in text
    assert "| wave_height_2d | n/a |" in text
    assert "1/1" in text and "0/1" in text  # passed / applicable
    assert "[setup](../test3/dx0.02/figures/setup.png)" in text
    assert f"transect: {NOT_AVAILABLE}" in text
    assert "10 core-hours" in text


def test_summary_copes_with_missing_inputs(tmp_path):
    runs = _runs(tmp_path, with_findings=False)
    for r in runs:
        r.benchmark = None
    text = summary(runs, tmp_path / "s.md")
    assert f"findings: {NOT_AVAILABLE}" in text
    assert text.count(NOT_AVAILABLE) >= 4


def test_cli_study_subcommands(tmp_path, capsys):
    from surfsph.cli import main

    require_valid_project_config()
    cfg = case_cfg("test3")
    results = tmp_path / "results"
    for dx in (0.02, 0.03, 0.04):
        make_means(results / "test3" / f"dx{dx:g}" / "means.nc", cfg, dx, scale=1 + 10 * dx)
    conf = ["--config", str(ROOT / "config" / "config.yaml")]
    rc = main(["study", "resolution", *conf, "--case", "test3", "--results-dir", str(results),
               "--output-png", str(tmp_path / "r.png"), "--output-json", str(tmp_path / "r.json")])
    assert rc == 0 and json.loads((tmp_path / "r.json").read_text())["gci"] is not None
    rc = main(["study", "speed-accuracy", *conf, "--case", "test3", "--results-dir", str(results),
               "--benchmarks-dir", str(tmp_path / "bench"), "--output-png", str(tmp_path / "sa.png"),
               "--output-csv", str(tmp_path / "sa.csv")])
    assert rc == 0 and (tmp_path / "sa.csv").read_text().count("\n") == 4
    rc = main(["study", "summary", *conf, "--case", "test3", "--results-dir", str(results),
               "--resolution-json", str(tmp_path / "r.json"), "--output", str(tmp_path / "s.md")])
    assert rc == 0 and "| test3 | 0.03 |" in (tmp_path / "s.md").read_text()
    rc = main(["study", "resolution", *conf, "--case", "test3", "--dx", "0.05",
               "--output-png", str(tmp_path / "x.png"), "--output-json", str(tmp_path / "x.json")])
    assert rc == 2 and "not configured" in capsys.readouterr().err
