"""The stability study (issue 6): detectors trip for settings known to fail, the defaults survive a
long 2D run, volume drift over 100 wave periods, and the sweep machinery (plan, classify, CLI).

Measured numbers are printed (run with -s); the envelope itself is README "Stability envelope
(measured)", produced by `snakemake --cores 2 stability`."""

from __future__ import annotations

import copy
import csv
import math
import re
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml

from surfsph import stability
from surfsph.config import EnvelopeWarning, envelope_warnings, load_config, read_yaml, validate_config
from surfsph.errors import SimulationUnstable
from surfsph.sph import runner

REPO = Path(__file__).resolve().parents[1]
CONFIG = REPO / "config" / "config.yaml"
MESSAGE = re.compile(r"^unstable at step (\d+), t = (-?[0-9.]+) s, particle (\d+) at \(([-0-9., ]+)\) m "
                     r"moving at \(([-0-9., ]+)\) m/s: (.+)$")

@pytest.fixture(autouse=True)
def _restore_surfsph_logging():
    """In-process CLI calls add a stderr handler to the "surfsph" logger bound to this test's
    captured stderr; remove it afterwards, or a later test's log lines hit a closed stream."""
    import logging

    logger = logging.getLogger("surfsph")
    handlers, level = list(logger.handlers), logger.level
    yield
    for h in list(logger.handlers):
        if h not in handlers:
            logger.removeHandler(h)
    logger.setLevel(level)



@pytest.fixture(scope="module")
def cfg():
    return load_config([CONFIG])


@pytest.fixture
def stab(cfg):
    return copy.deepcopy(cfg["stability"])


# --------------------------------------------------------------------------- settings known to fail
def _dambreak_scale(a=0.05715):
    return math.sqrt(2 * 9.81 / a)


@pytest.mark.usefixtures("single_thread")
def test_cfl_one_trips_a_detector_on_the_tank(physics):
    """C = 1.0 (the schema's maximum) on the 1 m x 0.4 m tank at dx = 0.02: the sweep measured a
    density collapse at t = 0.27 s (C = 0.8 runs, with Δρ/ρ 8 %).  The message names step, time,
    particle, position, velocity and the quantity with its limit; C = 0.3 runs through (the sweep
    baseline; tests/test_failures.py has the dam-break control)."""
    physics["cfl_factor"] = 1.0
    sim = stability.build_tank(physics, dx=0.02, width_m=1.0, depth_m=0.4, settling_duration_s=0.2)
    with pytest.raises(SimulationUnstable) as exc:
        runner.run(sim, 1.0, progress_interval_wall_s=1e9)
    msg = str(exc.value)
    m = MESSAGE.match(msg)
    assert m, msg
    detector, step, t = stability.parse_failure(msg)
    assert detector in ("density_low", "density_high", "crossed_wall", "non_finite"), msg
    assert ("allowed 700 to 1300" in msg) or ("by more than" in msg) or ("non-finite" in msg), msg
    print(f"\nC = 1.0: {msg}")


@pytest.mark.usefixtures("single_thread")
@pytest.mark.parametrize("beta", [1.0, 3.0])
def test_fast_flow_toward_a_wall_leaks(physics, beta):
    """The a/dx = 10 column thrown at the back wall at 1.5 m/s (Mach 0.1): it goes through the wall
    for β = 1 — and, measured, for the default β = 3 too (with k_MK = 1.0: the wall force scale
    K = k g D is hydrostatic, the impact pressure ρ c0 v is 3-4 times larger).  The wall-crossing
    detector stops the run within 30 steps and names the particle beyond x = 0."""
    physics["boundary_spacing_ratio"] = beta
    sim = stability.build_dambreak(physics, a_over_dx=10, velocity=(-1.5, 0.0))
    with pytest.raises(SimulationUnstable) as exc:
        runner.run(sim, 0.03, progress_interval_wall_s=1e9)
    msg = str(exc.value)
    m = MESSAGE.match(msg)
    assert m and "crossed a wall by more than" in m.group(6), msg
    assert float(m.group(4).split(",")[0]) < 0.0  # beyond the back wall x = 0
    assert int(m.group(1)) <= 40, msg
    print(f"\nbeta = {beta}: {msg}")


def _still_tank_kinetic_energy(physics, duration_s=6.0, sample_s=0.2):
    """2D tank 1 m × 0.5 m at dx = 0.04, 1 s of damped settling, then ``duration_s`` of free run:
    kinetic energy Σ ½ m |v|² (J per metre of width) every ``sample_s``, and the density range."""
    sim = stability.build_tank(physics, dx=0.04, width_m=1.0, depth_m=0.5, settling_duration_s=1.0)
    runner.run(sim, 0.0, progress_interval_wall_s=1e9)
    ke, rho_dev = [], 0.0
    for i in range(1, int(round(duration_s / sample_s)) + 1):
        runner.run(sim, i * sample_s, progress_interval_wall_s=1e9)
        ke.append(0.5 * float(np.sum(sim.mass * np.sum(sim.vel**2, axis=1))))
        rho_dev = max(rho_dev, float(np.abs(sim.rho / sim.settings.reference_density_kg_m3 - 1.0).max()))
    return np.asarray(ke), rho_dev


def _assert_kinetic_energy_does_not_grow(label, ke, rho_dev):
    """The still tank's criteria: the mean over the last quarter of the record below the mean over the
    first quarter, and no sample above twice the first quarter's largest."""
    quarter = ke.size // 4
    print(f"\n{label}: KE first quarter {ke[:quarter].mean():.3f} J, last quarter {ke[-quarter:].mean():.3f} J, "
          f"max {ke.max():.3f} J; max |rho/rho0 - 1| {rho_dev:.4f}")
    assert ke[-quarter:].mean() < ke[:quarter].mean()
    assert ke.max() < 2.0 * ke[:quarter].max()


@pytest.mark.usefixtures("single_thread")
@pytest.mark.parametrize("cfl", [
    pytest.param(0.3, marks=pytest.mark.xfail(
        reason="Open (issue 3): at methods.md's C = 0.3 the predictor-corrector (the explicit midpoint rule "
               "for the acoustic pair rho, v: amplification (1 + (w dt)^4/4)^1/2 per step) outgrows the SPS and "
               "Shepard dissipation: a settled still tank gains kinetic energy from 0.18 J (t = 1.8 s) to 11 J "
               "(5.4 s), density off rho0 by up to 2.9 % (dx = 0.04; 0.4 -> 14 J from t = 1.2 s at dx = 0.02). "
               "C = 0.2, delta-SPH 0.1 or Verlet keep it still (docs/validation.md 3e).", strict=True, raises=AssertionError)),
    0.2,
])
def test_still_tank_stays_still(physics, cfl):
    """A settled tank has no energy source: after the damped settling its kinetic energy must not grow
    (methods.md §13, "kinetic energy decaying"): the mean over the last quarter of 6 s below the mean over
    the first quarter, and no sample above twice the first quarter's largest.  Measured at C = 0.2:
    0.54 J at 0.6 s -> 0.08 J at 6 s."""
    physics["cfl_factor"] = cfl
    _assert_kinetic_energy_does_not_grow(f"C = {cfl}", *_still_tank_kinetic_energy(physics))


@pytest.mark.usefixtures("single_thread")
@pytest.mark.parametrize("depth_mode", [
    pytest.param("local", marks=pytest.mark.xfail(
        reason="Open (issue 3): with the kernel gradient correction the default wall force (K from the fluid "
               "particle's depth: not a potential force, tests/test_wall_work.py) feeds the tank: kinetic energy "
               "2.6 -> 14.5 J over 6 s at C = 0.2, growing from the side walls (1.4 of 3.2 J within 0.1 m of them "
               "at t = 1 s); C = 0.1, delta-SPH 0.1 and Verlet do not stop it (docs/validation.md 3e').",
        strict=True, raises=AssertionError)),
    "wall",
])
def test_still_tank_stays_still_with_gradient_correction(physics, depth_mode):
    """The still tank of :func:`test_still_tank_stays_still` (C = 0.2, where the standard gradient
    passes) with the kernel gradient correction blended in at [0.5, 0.8] (the set-up that passes the
    slow Biesel flume) and the wall force's depth taken from the fluid particle (``local``, the
    default) or from the boundary particle (``wall``, a potential force).  Same criteria: the
    kinetic energy must not grow.  Measured with ``wall``: 2.1 J in the first quarter, 0.9 J in
    the last."""
    physics["cfl_factor"] = 0.2
    physics["boundary_force_depth"] = depth_mode
    physics["gradient_correction"] = dict(physics["gradient_correction"], mode="kgc", support=[0.5, 0.8])
    _assert_kinetic_energy_does_not_grow(f"kgc, {depth_mode}", *_still_tank_kinetic_energy(physics))


@pytest.mark.usefixtures("single_thread")
def test_still_tank_stays_still_with_mirror_walls(physics):
    """The still tank of :func:`test_still_tank_stays_still` (C = 0.2) with mirror walls
    (physics.wall_images = mirror on analytic walls, k_MK = 0.1; surfsph.sph.mirror): each wall's
    images exchange energy with the fluid as fluid pairs do, so the tank must stay as still.
    Measured (corner images included): 0.19 J in the first quarter, 0.04 J in the last."""
    physics.update(cfl_factor=0.2, boundary_model="analytic", wall_images="mirror", boundary_force_coefficient_2d=0.1)
    _assert_kinetic_energy_does_not_grow("mirror walls", *_still_tank_kinetic_energy(physics))


@pytest.mark.usefixtures("single_thread")
@pytest.mark.parametrize("walls", [
    pytest.param("full_range", marks=pytest.mark.xfail(
        reason="Open (issue 3): at h = 1.5 dx the full-range k_MK 0.1 wall of the 2D mirror set (K from the fluid "
               "particle's depth, not a potential force: tests/test_wall_work.py) feeds the tank: 0.08 -> 0.24 J "
               "over 6 s at C = 0.2 (0.25 -> 1.41 J at C = 0.1); with the force's depth from the wall or uniform, "
               "or only as the guard, it stays still (docs/validation.md 3e'').", strict=True, raises=AssertionError)),
    "guard",
])
def test_still_tank_stays_still_with_wide_mirror_walls(physics, walls):
    """The still tank of :func:`test_still_tank_stays_still` (C = 0.2) with mirror walls and the kernel
    at h = 1.5 dx, the Monaghan–Kajtar force either over its whole support at k_MK 0.1 (the 2D mirror
    set) or only within 0.25 dx of a wall at k_MK 1.0 (the guard of the 3D set, which no particle of
    still water comes close enough to feel).  Measured with the guard: 0.001 J in the first quarter
    and in the last."""
    physics.update(cfl_factor=0.2, boundary_model="analytic", wall_images="mirror", smoothing_length_ratio=1.5)
    if walls == "guard":
        physics.update(boundary_force_coefficient_2d=1.0, wall_guard_ratio=0.25)
    else:
        physics.update(boundary_force_coefficient_2d=0.1)
    _assert_kinetic_energy_does_not_grow(f"mirror walls, h 1.5 dx, {walls}", *_still_tank_kinetic_energy(physics))


def test_run_one_classifies_a_failing_point(cfg):
    """The sweep's own path: a failing point becomes an `unstable` row naming the detector and time."""
    import numba

    old = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        scenes = copy.deepcopy(cfg["stability"]["scenes"])
        scenes["dambreak"].update(initial_velocity_m_s=-1.5, duration_dimensionless=1.0)  # thrown at the wall
        spec = {"run_id": "t", "scene": "dambreak", "params": {"boundary_spacing_ratio": 1.0},
                "sweeps": ["boundary_spacing_ratio"]}
        row = stability.run_one(spec, cfg["physics"], scenes, 60.0)
    finally:
        numba.set_num_threads(old)
    outcome, reason = stability.classify(row, cfg["stability"]["tolerances"])
    assert outcome == "unstable" and row["detector"] == "crossed_wall" and float(row["failure_time_s"]) > 0
    assert reason.startswith("crossed_wall at t = ")
    assert row["message"].startswith("unstable at step ")


# --------------------------------------------------------------------------- the defaults survive
def test_defaults_run_a_long_flume_case(physics, single_thread):
    """Defaults, piston flume over the 1:5 beach (the sweep's flume, H/dx = 2): 7 wave periods with
    the waves shoaling and breaking on the beach, no detector trips, mass exact, volume within 0.5 %."""
    sim, motion = stability.build_flume(physics, 0.02, wave_height_m=0.04, period_s=1.0, depth_m=0.15,
                                        flat_length_m=2.5, beach_slope=0.2, settling_duration_s=0.2)
    masses0 = np.sort(sim.mass)
    runner.run(sim, 0.0, progress_interval_wall_s=1e9)
    v0 = float(np.sum(sim.mass / sim.rho))
    assert runner.run(sim, 7.0, progress_interval_wall_s=1e9)
    drift = float(np.sum(sim.mass / sim.rho)) / v0 - 1.0
    d = sim.diagnostics()
    print(f"\nflume defaults 7 s: {sim.step} steps, {sim.n_fluid} particles, volume drift {drift:+.2e}, "
          f"max Mach {d['mach']:.3f}, rho {d['density_min_kg_m3']:.1f}-{d['density_max_kg_m3']:.1f}")
    # mass exact: every particle keeps its own mass.  Compared as sorted arrays, not as sums: the
    # arrays are re-sorted by cell at every rebuild, and a sum in another order may differ by an ulp
    np.testing.assert_array_equal(np.sort(sim.mass), masses0)
    assert abs(drift) < 0.005


def test_progressive_wave_measures_recover_a_linear_wave():
    """The flume's measures (stability.progressive_wave_measures, used by the Biesel tests and
    benchmarks/flume_waves.py; its celerity is stability.first_harmonic_celerity, which the
    stability sweep's wave_statistics uses too) on an exact progressive wave eta = a sin(wt - kx),
    sampled as the flume samples it (T/20, window 11.5-14.5 s, gauges 1.5-14 m): the height is the
    sampled max - min, which lies between 2a cos(w dt/2) and 2a (|1 - cos(pi/20)| = 1.2 %); the
    celerity w/k is exact to round-off (a least-squares fit of eta0 + a cos wt + b sin wt reproduces a
    pure first harmonic whatever the samples), also with a dry (NaN) sample left out."""
    a, period, k = 0.05, 1.5, 2.22298
    omega = 2 * math.pi / period
    t = np.arange(0, 14.5 + 1e-9, period / 20)
    x = np.arange(1.5, 14.0 + 1e-9, 0.5)
    eta = a * np.sin(omega * t[:, None] - k * x[None, :])
    heights, celerity = stability.progressive_wave_measures(t, eta, x, omega, (11.5, 14.5))
    assert np.all(heights <= 2 * a + 1e-12) and np.all(heights >= 2 * a * math.cos(omega * period / 40) - 1e-12)
    assert abs(celerity / (omega / k) - 1.0) < 1e-9
    eta[160, 3] = np.nan  # t = 12.0 s, inside the window
    heights2, celerity2 = stability.progressive_wave_measures(t, eta, x, omega, (11.5, 14.5))
    assert np.isfinite(heights2).all() and abs(celerity2 / (omega / k) - 1.0) < 1e-9
    # a still-water level offset and a partial window: the constant term absorbs the offset
    h_mean, celerity3 = stability.wave_statistics(t, eta + 0.5, x, omega, (11.0, 14.2))
    assert abs(celerity3 / (omega / k) - 1.0) < 1e-9 and abs(h_mean - 2 * a) < 0.02 * 2 * a
    # a gauge with fewer than 4 finite samples has no phase: no celerity rather than a wrong one
    eta[:, 5] = np.nan
    assert math.isnan(stability.first_harmonic_celerity(t, eta, x, omega))


def test_first_harmonic_height_ignores_what_the_crest_to_trough_height_adds():
    """stability.first_harmonic_heights on exact records: a Stokes second-order wave
    eta = a cos θ + (a²k/4) f(kh) cos 2θ (θ = kx − ωt; its second harmonic orthogonal to the first
    over whole periods) gives 2a to round-off at every gauge; a splash of s = 0.02 m in one sample
    (a particle thrown up) raises the max − min height at that gauge by s (20 % of H = 0.1 m) and
    2a₁ by at most 4 s / N (N = 40 samples over two periods: 2 mm), the bound of the fit's
    coefficients 2/N Σ η cos ωt."""
    a, period, k, depth = 0.05, 1.5, 2.22298, 0.5
    omega = 2 * math.pi / period
    t = np.arange(11.5, 14.5 - 1e-9, period / 20)  # 40 samples, two whole periods
    x = np.arange(1.5, 3.01, 0.25)
    theta = k * x[None, :] - omega * t[:, None]
    kh = k * depth
    a2 = a * a * k / 4.0 * math.cosh(kh) * (2.0 + math.cosh(2 * kh)) / math.sinh(kh) ** 3
    eta = a * np.cos(theta) + a2 * np.cos(2 * theta)
    np.testing.assert_allclose(stability.first_harmonic_heights(t, eta, omega), 2 * a, rtol=1e-9)
    splash = 0.02
    heights0, _ = stability.progressive_wave_measures(t, eta, x, omega, (t[0], t[-1]))
    crest = int(np.argmax(eta[:, 2]))
    eta[crest, 2] += splash
    heights, _ = stability.progressive_wave_measures(t, eta, x, omega, (t[0], t[-1]))
    h1 = stability.first_harmonic_heights(t, eta, omega)
    assert abs(heights[2] - heights0[2] - splash) < 1e-12  # max − min: the splash in full
    assert abs(h1[2] - 2 * a) <= 4 * splash / t.size + 1e-12 and abs(h1[2] - 2 * a) > 0.0
    # a pure first harmonic is fitted exactly from whatever samples are finite; < 4 of them: NaN
    pure = a * np.cos(theta)
    pure[5, 4] = np.nan
    pure[3:, 6] = np.nan  # three finite samples left
    h_pure = stability.first_harmonic_heights(t, pure, omega)
    assert abs(h_pure[4] - 2 * a) < 1e-9 and math.isnan(h_pure[6])


@pytest.mark.parametrize("h_over_dx", [1.3, 2.0])
def test_mass_threshold_gauge_reads_a_still_surface(physics, h_over_dx):
    """The flume's mass-threshold gauge (stability.WaterLevelGauges with a grid; methods.md §10:
    the level where α = Σ V_b W crosses 0.5 on a vertical line of nodes) on the still lattice of the tank,
    hung from the SWL (top particles dx/2 below it), then with every particle raised by 0.3 dx.

    For a continuum half-space α = ½ exactly at the interface; the lattice's quadrature error of
    α in the bulk is 1 % (Shepard sum 1.010 at h = 1.3 dx, docs/validation.md §3c''), and with
    |dα/dz| ≳ 1/(4h) across the surface that moves the crossing by at most 0.04 h: 0.05 dx at
    h = 1.3 dx, 0.08 dx at 2.0 dx (measured: 0.0055 / 0.0010 dx at dx 0.02).  The particle gauge
    (top particle + dx/2) reads the SWL there exactly.  A bad node range is refused."""
    dx = 0.02
    physics["smoothing_length_ratio"] = h_over_dx
    sim = stability.build_tank(physics, dx=dx, width_m=1.0, depth_m=0.5)
    h = sim.settings.smoothing_length_m
    xs = np.array([0.305, 0.505, 0.695])  # inside a lattice column (x = 0.01 + 0.02 j), away from the walls
    for lift in (0.0, 0.3 * dx):
        gauge = stability.WaterLevelGauges(xs, dx, grid=sim.grid, smoothing_length_m=h, z_range_m=(0.25, 0.8))
        pos = sim.pos.copy()
        pos[:, -1] += lift
        gauge.sample(0, 0.0, pos, sim.vel, sim.rho, np.zeros_like(sim.rho), sim.mass, sim.cell_start)
        level = np.asarray(gauge.eta_kernel[0])
        assert np.all(np.abs(level - (0.5 + lift)) <= 0.04 * h), (lift, (level - 0.5 - lift) / dx)
        np.testing.assert_allclose(gauge.eta[0], 0.5 + lift, atol=1e-9)
    # one lower end per gauge (the beach's lines start above the local bed): lines of different
    # lengths read the same surface, and a line starting above the water reads dry (NaN)
    gauge = stability.WaterLevelGauges(xs, dx, grid=sim.grid, smoothing_length_m=h,
                                       z_range_m=(np.array([0.25, 0.4, 0.6]), 0.8))
    gauge.sample(0, 0.0, sim.pos, sim.vel, sim.rho, np.zeros_like(sim.rho), sim.mass, sim.cell_start)
    level = np.asarray(gauge.eta_kernel[0])
    assert np.all(np.abs(level[:2] - 0.5) <= 0.04 * h) and math.isnan(level[2]), level
    assert gauge.t == [0.0]
    with pytest.raises(ValueError, match="z_range_m"):
        stability.WaterLevelGauges(xs, dx, grid=sim.grid, smoothing_length_m=h, z_range_m=(0.8, 0.25))
    with pytest.raises(ValueError, match="z_range_m"):
        stability.WaterLevelGauges(xs, dx, grid=sim.grid, smoothing_length_m=h,
                                   z_range_m=(np.array([0.25, 0.9, 0.25]), 0.8))


@pytest.mark.slow
def test_volume_drift_over_100_wave_periods(physics, single_thread, record_property):
    """Issue 6: Σ m/ρ over 100 wave periods in 2D stays within 0.5 % with the default Shepard filter
    (every 20 steps).  The sweep's flume (h = 0.15 m, T = 1 s, H = 0.04 m, dx = 0.02 m, 1:5 beach)
    for 100 s.  Drift measured from t = 0 (after settling) and printed every 10 periods."""
    sim, motion = stability.build_flume(physics, 0.02, wave_height_m=0.04, period_s=1.0, depth_m=0.15,
                                        flat_length_m=2.5, beach_slope=0.2, settling_duration_s=0.2)
    runner.run(sim, 0.0, progress_interval_wall_s=1e9)
    v0 = float(np.sum(sim.mass / sim.rho))
    drifts = []
    for k in range(1, 11):
        assert runner.run(sim, 10.0 * k, progress_interval_wall_s=1e9)
        drifts.append(float(np.sum(sim.mass / sim.rho)) / v0 - 1.0)
        print(f"\nt = {10 * k} periods: volume drift {drifts[-1]:+.3e}, step {sim.step}")
    record_property("volume_drift_100_periods", drifts[-1])
    record_property("volume_drift_max_abs", max(abs(d) for d in drifts))
    assert max(abs(d) for d in drifts) < 0.005


# --------------------------------------------------------------------------- sweep machinery
def test_plan_has_baselines_one_at_a_time_and_pairs_without_duplicates(cfg):
    st_cfg, physics = cfg["stability"], cfg["physics"]
    specs = stability.plan_runs(st_cfg, physics)
    keys = [(s["scene"], tuple(sorted(s["params"].items()))) for s in specs]
    assert len(keys) == len(set(keys))
    assert {s["scene"] for s in specs if not s["params"]} == set(st_cfg["baseline_scenes"])
    for s in specs:  # params hold only what differs from the defaults
        for k, v in s["params"].items():
            if k in stability.PHYSICS_PARAMETERS:
                assert v != physics[k]
    for pair in st_cfg["pairs"]:
        name = stability.pair_name(pair)
        n = len(st_cfg["sweeps"][pair["x"]]["values"]) * len(st_cfg["sweeps"][pair["y"]]["values"])
        assert sum(name in s["sweeps"] for s in specs) == n, name
    ids = [s["run_id"] for s in specs]
    assert len(ids) == len(set(ids))


def _row(scene, **kw):
    row = {k: "" for k in stability.CSV_FIELDS}
    row.update({"scene": scene, "_hint": ""} | kw)
    return row


def test_classify(cfg):
    tol = cfg["stability"]["tolerances"]
    ok = _row("tank", volume_drift_rel=1e-5, density_deviation_p99=0.004, penetration_max_dx=0.0,
              pressure_error_rel=0.01, surface_drop_dx=0.1)
    assert stability.classify(ok, tol) == ("stable_accurate", "")
    bad = dict(ok, pressure_error_rel=0.03, volume_drift_rel=-0.006)
    outcome, reason = stability.classify(bad, tol)
    assert outcome == "stable_inaccurate" and "hydrostatic pressure 0.03 > 0.02" in reason and "volume drift" in reason
    flume = _row("flume", volume_drift_rel=0.0, density_deviation_p99=0.0, penetration_max_dx=0.0,
                 wave_height_rel_error=-0.2, celerity_rel_error=0.01)
    assert stability.classify(flume, tol) == ("stable_inaccurate", "wave height -0.2 > 0.05")
    unstable = _row("dambreak", detector="crossed_wall", failure_time_s=0.1, _hint="unstable")
    assert stability.classify(unstable, tol) == ("unstable", "crossed_wall at t = 0.1 s")


@pytest.mark.parametrize("message,detector", [
    ("unstable at step 9, t = 0.00685 s, particle 142 at (0.0476, 0.0095) m moving at (1.0, 2.0) m/s: "
     "density below its limit: rho = 697.4 kg/m3, allowed 700 to 1300", "density_low"),
    ("unstable at step 26, t = -0.10430 s, particle 1 at (0.1, -0.01) m moving at (0, -1) m/s: particle went "
     "through the bed by more than 0.0100 m (3 particle(s) affected)", "through_bed"),
    ("unstable at step 100, t = 1.00000 s: time step 1e-9 s fell below its floor 0.001 x initial 1e-4 s",
     "dt_floor"),
])
def test_parse_failure(message, detector):
    name, step, t = stability.parse_failure(message)
    assert name == detector and step is not None and t is not None


SMOKE = {
    "stability": {
        "baseline_scenes": ["dambreak", "tank"],
        "scenes": {"tank": {"particle_spacing_m": 0.05, "width_m": 0.5, "depth_m": 0.2, "duration_s": 0.3,
                            "settling_duration_s": 0.1},
                   "flume": {"duration_s": 1.0, "window_start_s": 0.0, "height_over_dx": 1.0, "flat_length_m": 1.0},
                   # the column thrown at the back wall (leaks: test_fast_flow_toward_a_wall_leaks)
                   "dambreak": {"initial_velocity_m_s": -1.5, "duration_dimensionless": 1.0}},
        "sweeps": {"cfl_factor": {"values": [0.3, 1.0], "scenes": ["dambreak"]},
                   "boundary_spacing_ratio": {"values": [], "scenes": []},
                   "height_over_dx": {"values": [1.0], "scenes": ["flume"]},
                   "shepard_interval_steps": {"values": [0, 20], "scenes": ["tank"]},
                   "artificial_viscosity_alpha": {"values": [], "scenes": []},
                   "sound_speed_factor": {"values": [3.0, 10.0], "scenes": ["dambreak"]},
                   "integrator": {"values": ["predictor_corrector", "verlet"], "scenes": ["tank"]}},
        "pairs": [{"x": "cfl_factor", "y": "sound_speed_factor", "scene": "dambreak"},
                  {"x": "shepard_interval_steps", "y": "integrator", "scene": "tank"}],
    }
}


def test_cli_small_sweep_writes_table_and_figures(tmp_path, capsys):
    """`surfsph stability` on a tiny overlay (9 runs, a few seconds): the CSV has one row per run with
    every parameter and an outcome, unstable rows name the detector and time, the PNGs exist."""
    from surfsph.cli import main

    overlay = tmp_path / "smoke.yaml"
    overlay.write_text(yaml.safe_dump(SMOKE))
    out = tmp_path / "stab"
    assert main(["stability", "--config", str(CONFIG), "--config", str(overlay), "--output-dir", str(out),
                 "--workers", "1"]) == 0
    capsys.readouterr()
    cfg = load_config([CONFIG, overlay])
    for name in stability.output_names(cfg["stability"]):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    with open(out / "stability.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(stability.plan_runs(cfg["stability"], cfg["physics"])) == 9
    assert set(rows[0]) == set(stability.CSV_FIELDS)
    for r in rows:
        assert r["outcome"] in stability.OUTCOMES
        assert all(r[k] != "" for k in stability.PHYSICS_PARAMETERS)
        assert float(r["wall_s"]) >= 0
        if r["outcome"] == "unstable":
            assert r["detector"] and math.isfinite(float(r["failure_time_s"]))
            assert r["message"].startswith("unstable at step ")
        if r["outcome"] == "stable_inaccurate":
            assert ">" in r["reason"]
    assert any(r["outcome"] == "unstable" and r["detector"] == "crossed_wall" for r in rows)
    assert list(out.glob(".*tmp*")) == []  # atomic writes leave no temporary files


# --------------------------------------------------------------------------- config warnings
def test_config_warns_outside_the_measured_envelope():
    raw = read_yaml(CONFIG)
    with warnings.catch_warnings():
        warnings.simplefilter("error", EnvelopeWarning)
        validate_config(raw)  # the shipped defaults lie inside the envelope: no warning
    bad = copy.deepcopy(raw)
    bad["physics"]["cfl_factor"] = 0.9
    bad["cases"]["test1a"]["overrides"] = {"physics": {"boundary_spacing_ratio": 1.0}}
    with pytest.warns(EnvelopeWarning) as rec:
        validate_config(bad)
    text = " | ".join(str(w.message) for w in rec)
    assert "physics.cfl_factor = 0.9 is outside the measured stability envelope" in text, text
    assert "case test1a: physics.boundary_spacing_ratio = 1.0" in text, text
    lo, hi = stability.SAFE_ENVELOPE["cfl_factor"]
    assert f"{lo:g} to {hi:g}" in text


def test_envelope_warnings_never_raise():
    for junk in ({}, {"physics": None}, {"physics": {"cfl_factor": "x", "integrator": ["a"]}},
                 {"physics": {}, "cases": {"a": None}}, {"cases": {"a": {"overrides": {"physics": []}}}}):
        assert isinstance(envelope_warnings(junk), list)


def test_safe_envelope_contains_the_defaults(cfg):
    for key, allowed in stability.SAFE_ENVELOPE.items():
        v = cfg["physics"][key]
        assert (v in allowed) if isinstance(allowed, set) else (allowed[0] <= v <= allowed[1]), key


def test_stability_section_defaults_are_config_yaml():
    """The schema's defaults for `stability:` are what config/config.yaml states."""
    minimal = {"run_cases": ["a"], "cases": {"a": {"crest_depth_m": 0.15, "particle_spacings_m": [0.02]}}}
    assert validate_config(minimal)["stability"] == read_yaml(CONFIG)["stability"]
