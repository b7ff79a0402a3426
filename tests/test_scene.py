"""The Drønen scene as particles (issue 4): counts, geometry, conservation, start-up, restart."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
import yaml

from surfsph.bathymetry import bed_elevation_grid, bed_parameters, domain_x_end, still_water_level
from surfsph.config import case_config, load_config
from surfsph.scene import build_scene, estimate_fluid_count

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "config.yaml"


@pytest.fixture(scope="module")
def config():
    return load_config([CONFIG])


@pytest.mark.parametrize("dx, seed_count", [(0.02, 2.75e6), (0.03, 0.7e6), (0.04, 0.3e6)])
def test_fluid_counts_near_the_seeds(config, dx, seed_count):
    """Seed §V.C: ≈3 M (2.5–3 M in §IV), 0.7 M and 0.3 M fluid particles at 0.02 / 0.03 / 0.04 m.

    The seed gives round numbers; our water volume follows scene-dronen2002.md's reconstruction
    (8 m offshore flat), so agreement within 20 % is what the reconstruction can promise.
    """
    n = estimate_fluid_count(case_config(config, "test3"), dx)
    assert abs(n - seed_count) / seed_count < 0.2, n


def test_2d_scene_geometry_and_volume(config):
    """Fluid lies between bed and still water; its volume is the cross-section's water area."""
    case = case_config(config, "test3_bar2d")
    dx = 0.04
    scene = build_scene(case, dx)
    sim = scene.simulation
    swl = still_water_level(case)
    x, z = sim.pos[:, 0], sim.pos[:, 1]
    bed = scene.bed_fn(x)
    assert np.all(z < swl) and np.all(z > bed)
    # Σ V = ∫ (SWL − z_b) dx over wet lattice columns (each column exactly filled)
    volume = float(np.sum(sim.mass / sim.rho))
    xs = np.arange(0.5 * dx, domain_x_end(case), dx)
    depth = swl - scene.bed_fn(xs)
    depth = depth[np.rint(depth / dx) > 0]
    assert volume == pytest.approx(float(np.sum(depth)) * dx, rel=1e-9)
    # boundary particles only up to beach_top_above_swl above still water (+ the short back wall)
    top = swl + case["geometry"]["beach_top_above_swl_m"]
    assert sim.fixed_pos[:, 1].max() <= top + 0.1 + 1e-9
    assert scene.counts["n_piston"] > 0 and scene.counts["n_fluid"] == sim.n_fluid


def test_3d_scene_walls_and_bed(config):
    """3D scene at a coarse spacing: bed, both side walls and the piston plane carry particles
    (the geometry checked on float64 walls); and float32 walls (the default) are those points rounded."""
    case = case_config(config, "test3")
    case["particle_spacings_m"] = [0.1]
    assert case["physics"]["boundary_position_precision"] == "float32"
    single = build_scene(case, 0.1).simulation.fixed_pos
    case["physics"]["boundary_position_precision"] = "float64"
    scene = build_scene(case, 0.1)
    sim = scene.simulation
    fb = sim.fixed_pos
    width = case["geometry"]["tank_width_m"]
    assert np.any(np.isclose(fb[:, 1], 0.0)) and np.any(np.isclose(fb[:, 1], width))
    assert np.allclose(sim.moving_base[:, 0], case["waves"]["piston_x_m"])
    params = bed_parameters(case)
    on_bed = ~np.isclose(fb[:, 1], 0.0) & ~np.isclose(fb[:, 1], width) & (fb[:, 0] < domain_x_end(case) - 1e-6)
    z_bed = bed_elevation_grid(fb[on_bed, 0], fb[on_bed, 1], params)
    assert np.allclose(fb[on_bed, 2], z_bed)
    y = sim.pos[:, 1]
    assert y.min() > 0 and y.max() < width
    assert single.dtype == np.float32 and fb.dtype == np.float64
    rows = lambda p: p[np.lexsort(p.T[::-1])]  # noqa: E731  (the cell sort may order a rounded point differently)
    np.testing.assert_array_equal(rows(single), rows(fb.astype(np.float32)))


def test_2d_scene_starts_quietly(config):
    """Settling plus the piston's ramp: the first wave period at dx = 0.04 m runs without any
    detector tripping, and mass is exactly conserved (particles are never created or removed)."""
    from surfsph.sph import runner

    case = case_config(config, "test3_bar2d")
    scene = build_scene(case, 0.04)
    sim = scene.simulation
    masses0 = np.sort(sim.mass)
    assert runner.run(sim, case["waves"]["period_s"], progress_interval_wall_s=1e9)
    # every particle keeps its own mass (sorted arrays: a sum after the cell sort's reordering may differ by an ulp)
    np.testing.assert_array_equal(np.sort(sim.mass), masses0)
    assert sim.diagnostics()["mach"] < case["physics"]["limits"]["mach_warning"]


def _overlay(tmp_path: Path, duration_s: float) -> Path:
    overlay = {
        "run_cases": ["kill2d"],
        "cases": {"kill2d": {
            "crest_depth_m": 0.10, "particle_spacings_m": [0.04], "dimensions": 2, "line_y_m": 1.5,
            "overrides": {
                "run": {"duration_s": duration_s, "checkpoint_interval_wall_s": 2.0, "segment_samples": 4,
                        "settling_duration_s": 0.2, "progress_interval_wall_s": 1e4},
                "averaging": {"spinup_periods": 0, "windows": [{"name": "all", "end_s": duration_s, "periods": 1}],
                              "primary_window": "all"},
            }}},
    }
    path = tmp_path / "kill.yaml"
    path.write_text(yaml.safe_dump(overlay))
    return path


def _simulate_cmd(overlay: Path, run_dir: Path) -> list[str]:
    return [sys.executable, "-m", "surfsph.cli", "simulate", "--config", str(CONFIG), "--config", str(overlay),
            "--case", "kill2d", "--dx", "0.04", "--run-dir", str(run_dir), "--threads", "2"]


def _extract(overlay: Path, run_dir: Path, out: Path) -> dict:
    subprocess.run([sys.executable, "-m", "surfsph.cli", "extract", "--config", str(CONFIG), "--config",
                    str(overlay), "--case", "kill2d", "--dx", "0.04", "--run-dir", str(run_dir),
                    "--output-dir", str(out)], check=True, capture_output=True)
    data = {}
    for name in ("grid.nc", "gauges.nc"):
        with xr.open_dataset(out / name, decode_times=False) as ds:
            data[name] = {k: ds[k].values.copy() for k in ds.data_vars} | {"time": ds["time"].values.copy()}
    return data


def test_kill_and_resume_loses_and_duplicates_nothing(tmp_path):
    """kill -9 of a simulation after its first checkpoint, then a rerun: the probe files equal an
    uninterrupted run's exactly (issue 4 item 4, issue 6 item 4; one trial here, more marked slow)."""
    overlay = _overlay(tmp_path, 1.5)
    ref_dir, kill_dir = tmp_path / "ref", tmp_path / "kill"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    subprocess.run(_simulate_cmd(overlay, ref_dir), check=True, capture_output=True, env=env)
    proc = subprocess.Popen(_simulate_cmd(overlay, kill_dir), stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, env=env)
    deadline = time.time() + 300
    while not (kill_dir / "checkpoint.npz").exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
    time.sleep(float(np.random.default_rng().uniform(0.0, 1.5)))
    if proc.poll() is None:
        proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert not (kill_dir / "complete.json").exists() or proc.returncode == 0
    subprocess.run(_simulate_cmd(overlay, kill_dir), check=True, capture_output=True, env=env)
    ref = _extract(overlay, ref_dir, tmp_path / "ref_probes")
    got = _extract(overlay, kill_dir, tmp_path / "kill_probes")
    for name in ref:
        assert ref[name].keys() == got[name].keys()
        for key in ref[name]:
            np.testing.assert_array_equal(ref[name][key], got[name][key], err_msg=f"{name}:{key}")
