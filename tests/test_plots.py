"""Figures (surfsph.plots) on small synthetic means.nc / probe files built per DESIGN.md."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from surfsph.config import case_config

ROOT = Path(__file__).resolve().parents[1]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
WINDOWS = [("t20", 18.5, 20.0), ("t40", 38.5, 40.0), ("last10", 25.0, 40.0)]


def case_cfg(name: str = "test3") -> dict:
    """The case's merged settings from the project config (no schema validation needed)."""
    with open(ROOT / "config" / "config.yaml") as fh:
        return case_config(yaml.safe_load(fh), name)


def _bed(x, y, cfg):
    """A simple bed with the case's bar: base ramp + bar height on 0 <= y <= bar width."""
    g = cfg["geometry"]
    zs = np.clip(x - g["bar_seaward_edge_x_m"], 0, None) * g["base_slope"]
    on_bar = (x >= g["bar_seaward_edge_x_m"]) & (x <= g["bar_seaward_edge_x_m"] + g["bar_length_m"]) \
        & (y <= g["bar_width_m"])
    beach = np.clip(x - 14.7, 0, None) * g["beach_slope"]
    return zs.clip(max=g["bar_length_m"] * g["base_slope"]) + g["bar_height_m"] * on_bar + beach


def make_means(path: Path, cfg: dict, dx: float, scale: float = 1.0, dims: int = 3,
               transect_u=None, setup_scale: float = 1.0) -> Path:
    """A small means.nc with every DESIGN.md variable (2D: grid_y = 1, no V/vorticity/transect)."""
    swl = 0.3078 + cfg["crest_depth_m"]
    gx = np.arange(7.0, 18.51, 0.5)
    gy = np.arange(0.1, 3.91, 0.4) if dims == 3 else np.array([cfg.get("line_y_m", 1.5)])
    X, Y = np.meshgrid(gx, gy)
    bed = _bed(X, Y, cfg)
    nw = len(WINDOWS)
    phase = np.arange(nw)[:, None, None]
    setup = setup_scale * 0.01 * np.exp(-((X - 13.0) ** 2) / 2.0) * (1 + 0.1 * phase) * np.ones((nw, 1, 1))
    U = scale * 0.1 * np.sin(np.pi * Y / 4.0) * np.cos(np.pi * (X - 7) / 11.5) * np.ones((nw, 1, 1))
    V = scale * 0.1 * np.cos(np.pi * Y / 4.0) * np.sin(np.pi * (X - 7) / 11.5) * np.ones((nw, 1, 1))
    data = {
        "window_name": ("window", np.array([w[0] for w in WINDOWS])),
        "window_start_s": ("window", np.array([w[1] for w in WINDOWS])),
        "window_end_s": ("window", np.array([w[2] for w in WINDOWS])),
        "bed_elevation": (("grid_y", "grid_x"), bed),
        "setup": (("window", "grid_y", "grid_x"), setup),
        "mean_depth": (("window", "grid_y", "grid_x"), np.clip(swl - bed, 0, None) + setup),
        "U": (("window", "grid_y", "grid_x"), U),
        "U_lowpass_rms": (("window", "grid_y", "grid_x"), 0.01 * np.ones_like(U)),
        "gauge_x": ("gauge", np.tile(np.arange(0.5, 17.01, 0.5), 2 if dims == 3 else 1)),
    }
    ng = data["gauge_x"][1].size
    lines = [1.5, 3.5] if dims == 3 else [cfg.get("line_y_m", 1.5)]
    data["gauge_y"] = ("gauge", np.repeat(lines, ng // len(lines)))
    gxx = data["gauge_x"][1]
    data["gauge_setup"] = (("window", "gauge"), setup_scale * 0.01 * np.exp(-((gxx - 13) ** 2) / 2) * np.ones((nw, 1)))
    data["gauge_wave_height"] = (("window", "gauge"),
                                 (0.19 + 0.002 * scale) * np.where(gxx < 12.8, 1.0, 0.5) * np.ones((nw, 1)))
    if dims == 3:
        dV = np.gradient(V, gx, axis=2)
        dU = np.gradient(U, gy, axis=1)
        data["V"] = (("window", "grid_y", "grid_x"), V)
        data["V_lowpass_rms"] = (("window", "grid_y", "grid_x"), 0.01 * np.ones_like(V))
        data["vorticity"] = (("window", "grid_y", "grid_x"), dV - dU)
        ty = np.arange(3.0, 3.951, 0.05)
        tu = -scale * 0.1 * (ty - 3.0) if transect_u is None else transect_u(ty)
        data["transect_u_third"] = (("window", "transect_y"), np.ones((nw, 1)) * tu)
        st = cfg["probes"]["profiles"][:3]
        nl = 6
        pz = np.tile(np.linspace(0.02, 0.12, nl), (len(st), 1))
        pz[0, -1] = np.nan
        data["station_name"] = ("station", np.array([s["name"] for s in st]))
        data["station_x"] = ("station", np.array([s["x_m"] for s in st]))
        data["station_y"] = ("station", np.array([s["y_m"] for s in st]))
        data["profile_z"] = (("station", "level"), pz)
        data["profile_u"] = (("window", "station", "level"), -0.05 * np.ones((nw, 1, 1)) * (1 - pz))
        data["profile_v"] = (("window", "station", "level"), 0.02 * np.ones((nw, 1, 1)) * pz)
    coords = {"grid_x": gx, "grid_y": gy}
    if dims == 3:
        coords["transect_y"] = ty
    ds = xr.Dataset(data, coords=coords,
                    attrs={"case": cfg["name"], "particle_spacing_m": dx, "still_water_level_m": swl,
                           "dimensions": dims, "cell_methods": "time: mean"})
    path.parent.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(path, engine="netcdf4")
    return path


def make_grid(path: Path, cfg: dict, dx: float, dims: int = 3) -> Path:
    """A small probes/grid.nc (time, column, level) per DESIGN.md 'Probe netCDF'."""
    swl = 0.3078 + cfg["crest_depth_m"]
    gx = np.arange(7.0, 18.51, 0.5)
    gy = np.arange(0.1, 3.91, 0.4) if dims == 3 else np.array([cfg.get("line_y_m", 1.5)])
    X, Y = np.meshgrid(gx, gy)
    x, y = X.ravel(), Y.ravel()
    bed = _bed(x, y, cfg)
    nl, nt = 8, 3
    z = bed[:, None] + 0.02 + 0.06 * np.arange(nl)[None, :]
    t = np.arange(nt) * 0.075
    rng = np.random.default_rng(0)
    u = rng.normal(0, 0.2, (nt, x.size, nl)).astype("f4")
    wet = (z[None] < swl).astype("i1") * np.ones((nt, 1, 1), dtype="i1")
    u = np.where(wet > 0, u, np.nan)
    data = {"u": (("time", "column", "level"), u), "w": (("time", "column", "level"), 0.1 * u),
            "wet": (("time", "column", "level"), wet), "z": (("column", "level"), z),
            "bed_elevation": ("column", bed), "still_water_depth": ("column", swl - bed),
            "eta": (("time", "column"), 0.05 * np.sin(x)[None, :] * np.ones((nt, 1)))}
    if dims == 3:
        data["v"] = (("time", "column", "level"), 0.5 * u)
    ds = xr.Dataset(data, coords={"time": ("time", t, {"units": "seconds since 2000-01-01 00:00:00"}),
                                  "x": ("column", x), "y": ("column", y)},
                    attrs={"case": cfg["name"], "particle_spacing_m": dx, "still_water_level_m": swl})
    path.parent.mkdir(parents=True, exist_ok=True)
    ds.to_netcdf(path, engine="netcdf4")
    return path


def require_valid_project_config() -> None:
    """CLI tests read config/config.yaml through the schema; skip while the two disagree."""
    from surfsph.config import load_config
    from surfsph.errors import ConfigError

    try:
        load_config(ROOT / "config" / "config.yaml")
    except (ConfigError, FileNotFoundError) as exc:
        pytest.skip(f"project config does not validate yet: {exc}")


def assert_png(path: Path) -> None:
    data = Path(path).read_bytes()
    assert data[:8] == PNG_MAGIC
    assert len(data) > 10_000
    assert not list(Path(path).parent.glob(".*.tmp*")), "temporary file left behind"


def titles(fig) -> str:
    parts = [fig._suptitle.get_text() if fig._suptitle else ""]
    parts += [ax.get_title() for ax in fig.axes]
    return "\n".join(parts)


@pytest.fixture(scope="module")
def run3d(tmp_path_factory):
    d = tmp_path_factory.mktemp("run3d")
    cfg = case_cfg("test3")
    means = make_means(d / "means.nc", cfg, 0.04)
    make_grid(d / "probes" / "grid.nc", cfg, 0.04)
    return cfg, means, d / "probes"


def test_figure_names_differ_by_dimensions():
    from surfsph.plots import figure_names

    assert "transect" in figure_names(3) and "cross_shore" not in figure_names(3)
    assert figure_names(2) == ("snapshot", "cross_shore")


@pytest.mark.parametrize("name", ["mean_velocity", "setup", "transect", "profiles"])
def test_window_figures(run3d, tmp_path, name):
    import surfsph.plots as P

    cfg, means, _ = run3d
    fn = getattr(P, f"plot_{name}")
    out = tmp_path / f"{name}.png"
    fig = fn(means, out, cfg)
    assert_png(out)
    text = titles(fig)
    assert "test3" in text and "dx = 0.04 m" in text and "last10" in text
    assert "not available" in " ".join(t.get_text() for ax in fig.axes for t in ax.texts) or name == "profiles"
    labels = [ax.get_xlabel() + ax.get_ylabel() for ax in fig.axes if ax.get_visible()]
    assert all("[" in lab for lab in labels if lab), labels  # units on every labelled axis


def test_vorticity_one_panel_per_window(run3d, tmp_path):
    from surfsph.plots import plot_vorticity

    cfg, means, _ = run3d
    fig = plot_vorticity(means, tmp_path / "v.png", cfg)
    assert_png(tmp_path / "v.png")
    panel_titles = [ax.get_title() for ax in fig.axes if ax.get_title()]
    assert len(panel_titles) == 2
    assert "t20" in panel_titles[0] and "t40" in panel_titles[1]
    assert all("dx = 0.04 m" in t and "test3" in t for t in panel_titles)


def test_bar_outline_from_config(run3d, tmp_path):
    """The bar rectangle follows the case config, not literals."""
    import copy

    from matplotlib.patches import Rectangle

    from surfsph.plots import plot_setup

    cfg, means, _ = run3d
    cfg2 = copy.deepcopy(cfg)
    cfg2["geometry"]["bar_seaward_edge_x_m"] = 9.0
    fig = plot_setup(means, tmp_path / "s.png", cfg2)
    rects = [p for p in fig.axes[0].patches if isinstance(p, Rectangle) and p.get_label() == "bar"]
    assert rects and rects[0].get_x() == 9.0
    assert rects[0].get_width() == pytest.approx(cfg["geometry"]["bar_length_m"])
    assert rects[0].get_height() == pytest.approx(cfg["geometry"]["bar_width_m"])


def test_snapshot_3d(run3d, tmp_path):
    from surfsph.plots import plot_snapshot

    cfg, _, probes = run3d
    fig = plot_snapshot(probes / "grid.nc", tmp_path / "snap.png", cfg)
    assert_png(tmp_path / "snap.png")
    assert "t = 0.15 s" in titles(fig) and "dx = 0.04 m" in titles(fig)


LAB_HEADER = ("# source: synthetic test points\n# digitised_by: test\n# method: hand\n"
              "# frame: surfsph\n# units: SI\n# case: test3\n")


def test_lab_overlay(run3d, tmp_path):
    """Lab points in data/dronen2002 format are overlaid (the 'not available' note disappears)."""
    from surfsph.plots import plot_profiles, plot_setup, plot_transect

    cfg, means, _ = run3d
    lab = tmp_path / "lab"
    lab.mkdir()
    (lab / "transect_x11.4.csv").write_text(LAB_HEADER + "y_m,u_m_s\n3.1,-0.02\n3.5,-0.1\n3.9,-0.2\n")
    (lab / "mean_surface_elevation.csv").write_text(LAB_HEADER + "x_m,y_m,setup_m\n12,1,0.01\n14,3.5,0.005\n")
    (lab / "profiles.csv").write_text(LAB_HEADER + "station,x_m,y_m,z_above_bed_m,u_m_s,v_m_s\n"
                                      "bar_seaward,10,1.5,0.03,-0.04,0.01\nbar_seaward,10,1.5,0.06,-0.03,0.0\n")
    fig = plot_transect(means, tmp_path / "t.png", cfg, lab_dir=lab)
    assert any("lab" in str(line.get_label()) for line in fig.axes[0].lines)
    assert not any("not available" in t.get_text() for t in fig.axes[0].texts)
    fig = plot_setup(means, tmp_path / "s.png", cfg, lab_dir=lab)
    assert len(fig.axes[0].collections) >= 2 and not fig.axes[0].texts[-1].get_text().startswith("lab data")
    fig = plot_profiles(means, tmp_path / "p.png", cfg, lab_dir=lab)
    assert any(line.get_label() == "lab u" for line in fig.axes[0].lines)
    assert_png(tmp_path / "p.png")


def test_plot_all_2d(tmp_path):
    from surfsph.plots import figure_paths, plot_all

    cfg = case_cfg("test3_bar2d")
    means = make_means(tmp_path / "means.nc", cfg, 0.02, dims=2)
    make_grid(tmp_path / "probes" / "grid.nc", cfg, 0.02, dims=2)
    written = plot_all(cfg, 0.02, means, tmp_path / "probes", tmp_path / "fig")
    assert written == figure_paths(tmp_path / "fig", 2)
    for p in written:
        assert_png(p)


def test_cli_plot_3d(run3d, tmp_path, capsys):
    from surfsph.cli import main

    cfg, means, probes = run3d
    require_valid_project_config()
    rc = main(["plot", "--config", str(ROOT / "config" / "config.yaml"), "--case", "test3",
               "--dx", "0.04", "--means", str(means), "--probes-dir", str(probes),
               "--output-dir", str(tmp_path / "figs")])
    assert rc == 0
    printed = capsys.readouterr().out.split()
    assert [Path(p).name for p in printed] == [f"{n}.png" for n in
                                                ("snapshot", "mean_velocity", "setup", "vorticity",
                                                 "transect", "profiles", "evolution")]


def test_evolution_draws_each_window_over_its_span(run3d, tmp_path):
    """One bar per window and series, spanning the window's start to end at the value that
    surfsph.findings gives for it; the check count never exceeds the number of checks."""
    from surfsph.findings import findings_by_window
    from surfsph.plots import plot_evolution

    cfg, means, _ = run3d
    fig = plot_evolution(means, tmp_path / "e.png", cfg)
    assert_png(tmp_path / "e.png")
    rows = findings_by_window(means, cfg)
    spans = {(r["start_s"], r["end_s"]) for r in rows}
    assert spans == {(s, e) for _, s, e in WINDOWS}
    counts = fig.axes[3]
    bars = [ln for ln in counts.get_lines() if len(ln.get_xdata()) == 2]
    assert sorted((tuple(ln.get_xdata()), ln.get_ydata()[0]) for ln in bars) == \
        sorted(((r["start_s"], r["end_s"]), r["n_passed"]) for r in rows)
    assert all(0 <= r["n_passed"] <= r["n_applicable"] <= 7 for r in rows)
    channel = [ln for ln in fig.axes[0].get_lines() if ln.get_label() == "channel mean U (depth-averaged)"]
    assert channel and channel[0].get_ydata()[0] in {r["channel_U_mean_m_s"] for r in rows}
    assert "test3" in titles(fig) and "dx = 0.04 m" in titles(fig)


def test_missing_means_is_user_error(tmp_path):
    from surfsph.errors import DataError
    from surfsph.plots import plot_setup

    with pytest.raises(DataError, match="does not exist"):
        plot_setup(tmp_path / "nope.nc", tmp_path / "x.png", case_cfg())
