"""Laboratory CSV format, loader errors, metrics (Willmott 1981) and the model–data comparison."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr

from surfsph.errors import DataError
from surfsph.labdata import (available_lab_data, bias, compare_with_lab, interpolate_bilinear,
                             load_lab_dataset, metrics, pearson_r, rmse, willmott_skill)

HEADER = {
    "source": "Droenen et al. (2002) as reproduced in Jalali Farahani et al., Fig. 9 (crosses)",
    "digitised_by": "A. Tester, 2025-01-01",
    "method": "WebPlotDigitizer 4.6, manual points",
    "frame": "y = 3.0 + y_fig (figure y from the bar-side edge of the channel)",
    "units": "y_m m, u_m_s m/s",
    "case": "test1a",
}


def write_csv(path, columns, rows, header=None, drop=()):
    h = dict(HEADER if header is None else header)
    lines = [f"# {k}: {v}" for k, v in h.items() if k not in drop]
    lines.append(",".join(columns))
    lines += [",".join(str(v) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_valid_file_loads(tmp_path):
    p = write_csv(tmp_path / "transect_x11.4.csv", ["y_m", "u_m_s"], [(3.1, -0.05), (3.9, -0.2)])
    lab = load_lab_dataset(p, "transect", case="test1a")
    assert lab.n_points == 2 and lab.cases == ("test1a",)
    np.testing.assert_allclose(lab.values["u_m_s"], [-0.05, -0.2])
    assert lab.header["method"].startswith("WebPlotDigitizer")


@pytest.mark.parametrize("drop,needle", [(("digitised_by",), "missing header key(s) digitised_by"),
                                         (("frame", "units"), "missing header key(s) frame, units")])
def test_missing_header_key(tmp_path, drop, needle):
    p = write_csv(tmp_path / "t.csv", ["y_m", "u_m_s"], [(3.1, -0.05)], drop=drop)
    with pytest.raises(DataError) as err:
        load_lab_dataset(p, "transect")
    msg = str(err.value)
    column_line = 1 + len(HEADER) - len(drop)
    assert needle in msg and str(p) in msg and f"line {column_line}:" in msg
    assert "\n" not in msg


def test_bad_number_names_line_and_column(tmp_path):
    p = write_csv(tmp_path / "t.csv", ["y_m", "u_m_s"], [(3.1, -0.05), (3.2, "abc")])
    with pytest.raises(DataError, match=r"line 9: column u_m_s: 'abc' is not a number"):
        load_lab_dataset(p, "transect")
    p = write_csv(tmp_path / "t.csv", ["y_m", "u_m_s"], [(3.1, "nan")])
    with pytest.raises(DataError, match=r"line 8: column u_m_s: 'nan' is not a finite number"):
        load_lab_dataset(p, "transect")


def test_out_of_tank(tmp_path):
    p = write_csv(tmp_path / "v.csv", ["x_m", "y_m", "u_m_s", "v_m_s"], [(12.0, 1.0, 0.1, 0.0), (12.0, 4.5, 0.1, 0.0)])
    with pytest.raises(DataError) as err:
        load_lab_dataset(p, "mean_velocity")
    assert "line 9: y_m = 4.5 m is outside the tank (0 to 4 m)" in str(err.value)
    p = write_csv(tmp_path / "v.csv", ["x_m", "y_m", "u_m_s", "v_m_s"], [(31.0, 1.0, 0.1, 0.0)])
    with pytest.raises(DataError, match="x_m = 31 m is outside the tank"):
        load_lab_dataset(p, "mean_velocity")


def test_missing_column_and_field_count(tmp_path):
    p = write_csv(tmp_path / "s.csv", ["x_m", "y_m"], [(12.0, 1.0)])
    with pytest.raises(DataError, match="line 7: missing column\\(s\\) setup_m"):
        load_lab_dataset(p, "mean_surface_elevation")
    p = write_csv(tmp_path / "s.csv", ["x_m", "y_m", "setup_m"], [(12.0, 1.0)])
    with pytest.raises(DataError, match="line 8: 2 fields, expected 3"):
        load_lab_dataset(p, "mean_surface_elevation")


def test_case_mismatch_and_availability(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    assert all(v is None for v in available_lab_data(data, "test1a").values())
    write_csv(data / "transect_x11.4.csv", ["y_m", "u_m_s"], [(3.5, -0.1)])  # header case: test1a
    assert available_lab_data(data, "test1a")["transect"] == data / "transect_x11.4.csv"
    assert available_lab_data(data, "test3")["transect"] is None
    (data / "test3").mkdir()
    write_csv(data / "test3" / "transect_x11.4.csv", ["y_m", "u_m_s"], [(3.5, -0.1)],
              header={**HEADER, "case": "test3"})
    assert available_lab_data(data, "test3")["transect"] == data / "test3" / "transect_x11.4.csv"
    with pytest.raises(DataError, match="does not include case test3"):
        load_lab_dataset(data / "transect_x11.4.csv", "transect", case="test3")


def test_metrics_hand_example():
    model, obs = [1.0, 2.0, 3.0], [1.0, 1.0, 5.0]
    assert rmse(model, obs) == pytest.approx(math.sqrt(5.0 / 3.0))
    assert bias(model, obs) == pytest.approx(-1.0 / 3.0)
    # Ō = 7/3; Σ(|P−Ō| + |O−Ō|)² = (8/3)² + (5/3)² + (10/3)² = 21; Σ(P−O)² = 5
    assert willmott_skill(model, obs) == pytest.approx(1.0 - 5.0 / 21.0)
    assert pearson_r(model, obs) == pytest.approx(np.corrcoef(model, obs)[0, 1])
    same = [0.1, -0.3, 0.25, 0.0]
    assert willmott_skill(same, same) == 1.0 and rmse(same, same) == 0.0
    assert pearson_r(same, same) == pytest.approx(1.0)
    m = metrics([1.0, np.nan, 3.0], [1.0, 2.0, 3.0])
    assert m["n"] == 2 and m["rmse"] == 0.0


def test_bilinear_exact_for_bilinear_field():
    gx, gy = np.array([0.0, 1.0, 2.0]), np.array([0.0, 0.5])
    X, Y = np.meshgrid(gx, gy)
    f = 1 + 2 * X - 3 * Y + 0.5 * X * Y
    px, py = np.array([0.3, 1.7, 2.5]), np.array([0.25, 0.4, 0.1])
    out = interpolate_bilinear(gx, gy, f, px, py)
    np.testing.assert_allclose(out[:2], 1 + 2 * px[:2] - 3 * py[:2] + 0.5 * px[:2] * py[:2])
    assert np.isnan(out[2])  # outside the grid


def _means(path):
    gx = np.round(np.arange(8.0, 14.01, 0.2), 6)
    gy = np.round(np.arange(0.1, 3.91, 0.2), 6)
    X, Y = np.meshgrid(gx, gy)
    U, V, S = 0.1 - 0.05 * Y, 0.02 * (X - 10), 0.001 * (X - 8)
    ty = np.round(np.arange(3.0, 3.96, 0.05), 6)
    z = np.array([0.04, 0.08, 0.12])
    ds = xr.Dataset(
        {"window_name": ("window", np.array(["last10"], dtype=object)),
         "U": (("window", "grid_y", "grid_x"), U[None]), "V": (("window", "grid_y", "grid_x"), V[None]),
         "setup": (("window", "grid_y", "grid_x"), S[None]),
         "transect_u_third": (("window", "transect_y"), (-0.1 * (ty - 2.5))[None]),
         "station_name": ("station", np.array(["channel_mid"], dtype=object)),
         "station_x": ("station", [11.4]), "station_y": ("station", [3.5]),
         "profile_z": (("station", "level"), z[None]),
         "profile_u": (("window", "station", "level"), (-0.2 + z)[None, None]),
         "profile_v": (("window", "station", "level"), (0 * z)[None, None])},
        coords={"grid_x": gx, "grid_y": gy, "transect_y": ty},
        attrs={"particle_spacing_m": 0.02})
    ds.to_netcdf(path, engine="netcdf4")
    return path


def test_compare_with_lab(tmp_path):
    data = tmp_path / "data"
    data.mkdir()
    means = _means(tmp_path / "means.nc")
    y = np.array([3.1, 3.4, 3.8])
    write_csv(data / "transect_x11.4.csv", ["y_m", "u_m_s"], list(zip(y, -0.1 * (y - 2.5))))
    pts = [(9.1, 0.7), (12.3, 2.9), (10.0, 3.5)]
    write_csv(data / "mean_velocity.csv", ["x_m", "y_m", "u_m_s", "v_m_s"],
              [(x, yy, 0.1 - 0.05 * yy + 0.01, 0.02 * (x - 10)) for x, yy in pts])
    write_csv(data / "profiles.csv", ["station", "x_m", "y_m", "z_above_bed_m", "u_m_s", "v_m_s"],
              [("channel_mid", 11.4, 3.5, 0.06, -0.14, 0.0), ("somewhere", 11.45, 3.45, 0.1, -0.1, 0.0)])
    cfg = {"name": "test1a", "probes": {"transect": {"x_m": 11.4}}, "averaging": {"primary_window": "last10"},
           "geometry": {"tank_width_m": 4.0}}
    out = tmp_path / "comparison.json"
    compare_with_lab(means, data, cfg, out, dx=0.02)
    res = json.loads(out.read_text())
    assert res["case"] == "test1a" and res["window"] == "last10" and res["dx"] == 0.02
    d = res["datasets"]
    tm = d["transect"]["metrics"]["u_m_s"]
    assert d["transect"]["status"] == "compared" and tm["n"] == 3
    assert tm["rmse"] == pytest.approx(0.0, abs=1e-12) and tm["willmott_d"] == pytest.approx(1.0)
    vu = d["mean_velocity"]["metrics"]["u_m_s"]
    assert vu["bias"] == pytest.approx(-0.01) and vu["rmse"] == pytest.approx(0.01)
    assert d["mean_velocity"]["metrics"]["v_m_s"]["rmse"] == pytest.approx(0.0, abs=1e-12)
    pm = d["profiles"]["metrics"]["u_m_s"]  # model u = -0.2 + z: -0.14 at 0.06, -0.1 at 0.1
    assert pm["n"] == 2 and pm["rmse"] == pytest.approx(0.0, abs=1e-12)
    assert d["mean_surface_elevation"] == {
        "status": "not available", "needs": "mean_surface_elevation.csv",
        "searched": [str(data / "test1a" / "mean_surface_elevation.csv"), str(data / "mean_surface_elevation.csv")],
        "figure": d["mean_surface_elevation"]["figure"]}


def test_no_lab_data_shipped_in_repository():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1] / "data" / "dronen2002"
    assert not list(root.rglob("*.csv")), "the repository ships no digitised values"
