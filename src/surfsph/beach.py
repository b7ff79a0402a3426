"""Wave set-down and set-up on a plane beach (methods.md §13): the theory and a 2D SPH check.

Radiation-stress theory for regular waves on a plane beach of still-water depth h(x):

* outside the breakers (Longuet-Higgins & Stewart 1964), the mean water level η̄ is set down by

      η̄ = −H² k / (8 sinh 2kh)

  with H the local wave height and k the local linear wavenumber (ω² = g k tanh kh);
* inside the surf zone, where the height is a fixed fraction γ of the local total depth,
  H = γ (h + η̄), the mean momentum balance gives (Bowen, Inman & Simmons 1968)

      dη̄/dx = −K dh/dx,   K = 1 / (1 + 8 / (3 γ²)),

  so η̄ rises linearly with the fall of the bed; methods.md asks to fit γ from the computed
  H/(h + η̄) rather than assume it (γ ≈ 0.78–0.8).  That K takes the wave energy of a sinusoid,
  ρ g H²/8; with the measured variance ⟨η'²⟩ in its place (Svendsen 1984) the same balance gives
  K = 1/(1 + D²/(3⟨η'²⟩)), D = h + η̄, for waves of any shape.

:func:`run_beach` runs a piston flume with a plane beach (:func:`surfsph.stability.build_flume`)
and reads each gauge by methods.md §10's mass-threshold gauge (α = 0.5 on a vertical line of nodes
from just above the local bed to above the crests); :func:`analyse_setup` turns the records into
the mean level, the wave height and both comparisons.  ``benchmarks/beach_setup.py`` prints them.
"""

from __future__ import annotations

import math

import numpy as np

from .averaging import zero_upcrossing_height
from .piston import wavenumber


def set_down_m(wave_height_m, wavenumber_rad_m, depth_m):
    """Set-down η̄ = −H² k / (8 sinh 2kh) [m] outside the breakers (Longuet-Higgins & Stewart 1964)."""
    h = np.asarray(depth_m, dtype=np.float64)
    k = np.asarray(wavenumber_rad_m, dtype=np.float64)
    return -np.asarray(wave_height_m, dtype=np.float64) ** 2 * k / (8.0 * np.sinh(2.0 * k * h))


def setup_slope_factor(breaker_index):
    """K = 1 / (1 + 8 / (3 γ²)) of dη̄/dx = −K dh/dx inside the surf zone (Bowen et al. 1968)."""
    g = np.asarray(breaker_index, dtype=np.float64)
    return 1.0 / (1.0 + 8.0 / (3.0 * g * g))


def setup_slope_factor_from_variance(elevation_variance_m2, total_depth_m):
    """K = 1 / (1 + D² / (3 ⟨η'²⟩)) for waves of any shape in shallow water.

    With E = ρ g ⟨η'²⟩ and S_xx = (3/2) E (shallow water), a variance that is a fixed fraction of
    D² = (h + η̄)² turns dS_xx/dx = −ρ g D dη̄/dx into dη̄/dx = −K dh/dx with this K.  For a
    sinusoid ⟨η'²⟩ = H²/8 and it is :func:`setup_slope_factor` of γ = H/D; a surf-zone bore has a
    smaller ⟨η'²⟩ for its height (Svendsen's (1984) shape factor B0 = ⟨η'²⟩/H², 1/12 for a saw
    tooth), hence a smaller set-up slope for the same γ."""
    q = 3.0 * np.asarray(elevation_variance_m2, dtype=np.float64) / np.asarray(total_depth_m, dtype=np.float64) ** 2
    return 1.0 / (1.0 + 1.0 / q)


def run_beach(physics: dict, dx: float, gauges_x_m, end_time_s: float, *, depth_m: float,
              wave_height_m: float, period_s: float, beach_slope: float, flat_length_m: float,
              ramp_periods: float = 2.0, settling_duration_s: float = 0.3,
              progress: float | None = None) -> dict:
    """Run a 2D piston flume (flat bed of depth ``depth_m`` to ``flat_length_m``, then a plane beach
    of ``beach_slope``; :func:`surfsph.stability.build_flume`) to ``end_time_s`` and record the
    mass-threshold water level at each gauge, sampled every T/20 from t = 0 (the settled still
    water, before the paddle moves).  A gauge's nodes run from max(dx, 0.3 d) above the bed (d the
    local still-water depth, so the lowest node stays wet in the troughs) to 2.5 H above the SWL.
    Returns the times, the levels above the SWL (samples × gauges), the local still-water depths,
    the simulation and the paddle motion."""
    from .sph import runner
    from .stability import WaterLevelGauges, build_flume

    gauges_x = np.asarray(gauges_x_m, dtype=np.float64)
    sim, motion = build_flume(physics, dx, wave_height_m=wave_height_m, period_s=period_s, depth_m=depth_m,
                              flat_length_m=flat_length_m, ramp_periods=ramp_periods, beach_slope=beach_slope,
                              settling_duration_s=settling_duration_s, sample_interval_s=period_s / 20.0)
    bed = np.maximum(0.0, (gauges_x - flat_length_m) * beach_slope)
    local_depth = depth_m - bed
    if np.any(local_depth < 2.0 * dx):
        raise ValueError(f"gauges must stand in at least 2 dx of still water (shallowest {local_depth.min():.4f} m, "
                         f"2 dx = {2 * dx:.4f} m)")
    gauges = WaterLevelGauges(gauges_x, dx, grid=sim.grid, smoothing_length_m=sim.settings.smoothing_length_m,
                              z_range_m=(bed + np.maximum(dx, 0.3 * local_depth), depth_m + 2.5 * wave_height_m))
    sim.add_sampler(gauges)
    runner.run(sim, end_time_s, progress_interval_wall_s=1e9 if progress is None else float(progress))
    eta = np.asarray(gauges.eta_kernel) - depth_m
    return {"sim": sim, "motion": motion, "times_s": np.asarray(gauges.t), "eta_m": eta,
            "gauges_x_m": gauges_x, "still_water_depth_m": local_depth}


def analyse_setup(times_s, eta_m, gauges_x_m, still_water_depth_m, window_s, period_s,
                  gravity_m_s2: float = 9.81, inner_surf_min_depth_m: float = 0.0,
                  min_wet_fraction: float = 1.0) -> dict:
    """Mean level, wave height and the two theory comparisons from a :func:`run_beach` record.

    Per gauge over the window (whole periods): set-up η̄ − η0 (η0 the level at t = 0, the settled
    still water, which removes the wall's hold on the surface) and the mean zero-upcrossing height
    H (:func:`surfsph.averaging.zero_upcrossing_height`).  The break point is the gauge of largest H;
    when that gauge is offshore (the deepest), the waves do not break over the gauges
    (``breaks`` False) and there is no inner surf zone to fit.
    Outside the breakers (gauges seaward of it; every gauge when the waves do not break): the
    theory's set-down from each gauge's own H and k(h).  Inside (gauges shoreward of the break point, in at least ``inner_surf_min_depth_m`` of
    still water and wet — their lowest node under water — for at least ``min_wet_fraction`` of the
    window's samples: a gauge that goes dry drops troughs from its mean and fills them with the
    window's minimum in H): η̄ fitted by least squares as a line in h, whose slope −dη̄/dh is the
    measured K; γ = H/(h + η̄) per gauge, and K(γ) from its mean, minimum and maximum; and K from
    each gauge's own elevation variance (:func:`setup_slope_factor_from_variance`, the same
    momentum balance without assuming a sinusoidal wave), with the shape factor ⟨η'²⟩/H²."""
    t = np.asarray(times_s, dtype=np.float64)
    eta = np.asarray(eta_m, dtype=np.float64)
    x = np.asarray(gauges_x_m, dtype=np.float64)
    h = np.asarray(still_water_depth_m, dtype=np.float64)
    t0, t1 = window_s
    n_periods = int(math.floor((t1 - t0) / period_s + 1e-6))
    if n_periods < 1 or abs(t[0]) > 1e-9:
        raise ValueError("the window must hold a whole period and the record must start at t = 0")
    w = (t >= t0 - 1e-9) & (t < t0 + n_periods * period_s - 1e-9)
    eta0 = eta[0]
    mean_level = np.array([np.nanmean(eta[w, i]) for i in range(x.size)]) - eta0
    heights = np.array([zero_upcrossing_height(eta[w, i]) for i in range(x.size)])
    wet_fraction = np.isfinite(eta[w]).mean(axis=0)
    variance = np.array([np.nanvar(eta[w, i]) for i in range(x.size)])
    i_break = int(np.nanargmax(heights))
    breaks = bool(h[i_break] < h.max() - 1e-9)  # the largest height stands on the beach, not offshore
    omega = 2.0 * math.pi / period_s
    k = np.array([wavenumber(period_s, float(d), gravity_m_s2) for d in h])
    outside = (np.arange(x.size) < i_break) if breaks else np.ones(x.size, dtype=bool)
    theory_set_down = np.where(outside, set_down_m(heights, k, h), np.nan)
    inside = breaks & (np.arange(x.size) > i_break) & (h >= inner_surf_min_depth_m) & np.isfinite(mean_level) \
        & np.isfinite(heights) & (wet_fraction >= min_wet_fraction - 1e-12)
    result = {"gauges_x_m": x, "still_water_depth_m": h, "setup_m": mean_level, "wave_height_m": heights,
              "wet_fraction": wet_fraction, "breaks": breaks, "break_index": i_break, "break_x_m": float(x[i_break]),
              "break_height_m": float(heights[i_break]), "break_depth_m": float(h[i_break]),
              "theory_set_down_m": theory_set_down,
              "outside": outside, "inside": inside, "omega_rad_s": omega, "n_periods": n_periods}
    if inside.sum() >= 3:
        slope, intercept = np.polyfit(h[inside], mean_level[inside], 1)
        gamma = heights[inside] / (h[inside] + mean_level[inside])
        k_shape = setup_slope_factor_from_variance(variance[inside], h[inside] + mean_level[inside])
        result.update(K_fit=float(-slope), intercept_m=float(intercept), gamma=gamma,
                      gamma_mean=float(np.mean(gamma)), gamma_min=float(np.min(gamma)),
                      gamma_max=float(np.max(gamma)),
                      K_gamma_mean=float(setup_slope_factor(np.mean(gamma))),
                      K_gamma_min=float(setup_slope_factor(np.min(gamma))),
                      K_gamma_max=float(setup_slope_factor(np.max(gamma))),
                      shape_factor=variance[inside] / heights[inside] ** 2, K_shape=k_shape,
                      K_shape_mean=float(np.mean(k_shape)), K_shape_min=float(np.min(k_shape)),
                      K_shape_max=float(np.max(k_shape)),
                      shape_factor_mean=float(np.mean(variance[inside] / heights[inside] ** 2)))
    return result
