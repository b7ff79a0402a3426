"""Set-down and set-up on a plane beach (methods.md §13): the theory of surfsph.beach and its analysis.

The SPH run itself is in tests/test_validation.py (slow); here the formulas are checked against
their own derivations and the analysis against synthetic records whose answer is known.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from surfsph.beach import (analyse_setup, set_down_m, setup_slope_factor,
                           setup_slope_factor_from_variance)
from surfsph.piston import wavenumber

G = 9.81


def test_set_down_shallow_and_deep_limits():
    """η̄ = −H² k / (8 sinh 2kh) → −H²/(16 h) as kh → 0 (Longuet-Higgins & Stewart 1964, shallow
    water) and → 0 as kh → ∞; the relative deviation at kh = 0.01 is (2kh)²/6 ≈ 7e-5."""
    h, H = 0.2, 0.05
    k = 0.01 / h
    assert set_down_m(H, k, h) == pytest.approx(-H**2 / (16 * h), rel=1e-4)
    assert abs(set_down_m(H, 20.0 / h, h)) < 1e-12


def test_set_down_from_the_momentum_balance():
    """Outside the breakers the mean momentum balance with a conserved energy flux is
    dS_xx/dx = −ρ g h dη̄/dx, S_xx = E (2n − 1/2), E = ρ g H²/8 (Longuet-Higgins & Stewart 1964).
    Integrating it numerically up a gentle slope from deep water, with H from energy-flux
    conservation (linear shoaling), gives the closed form's η̄ to the integration's accuracy
    (midpoint rule over 4 000 steps: measured 1.5e-7 relative; tolerance 1e-5)."""
    T = 1.2
    omega = 2 * math.pi / T
    h = np.linspace(0.6, 0.1, 4001)
    k = np.array([wavenumber(T, float(d), G) for d in h])
    n = 0.5 * (1 + 2 * k * h / np.sinh(2 * k * h))
    cg = n * omega / k
    H = 0.03 * np.sqrt(cg[0] / cg)  # E cg constant
    S = G * H**2 / 8 * (2 * n - 0.5)  # per unit density
    eta = np.zeros_like(h)
    eta[0] = set_down_m(H[0], k[0], h[0])
    for i in range(1, h.size):  # dη̄ = −dS / (g h), h at the midpoint
        eta[i] = eta[i - 1] - (S[i] - S[i - 1]) / (G * 0.5 * (h[i] + h[i - 1]))
    assert eta[-1] == pytest.approx(float(set_down_m(H[-1], k[-1], h[-1])), rel=1e-5)


def test_setup_slope_factor_from_the_momentum_balance():
    """Inside the surf zone H = γ (h + η̄) and S_xx = (3/16) ρ g H² (shallow water): integrating
    dS_xx/dx = −ρ g (h + η̄) dη̄/dx on a plane beach gives a straight η̄(h) whose slope is
    −K = −1/(1 + 8/(3γ²)) (Bowen, Inman & Simmons 1968); at γ = 0.8, K = 0.1935."""
    for gamma in (0.5, 0.8, 1.0):
        h = np.linspace(0.1, 0.01, 20001)
        eta = np.zeros_like(h)
        for i in range(1, h.size):
            # (3/8) γ² D dD = −D dη̄ with D = h + η̄, so dη̄ = −(3/8) γ² (dh + dη̄): solve for dη̄
            dh = h[i] - h[i - 1]
            eta[i] = eta[i - 1] - (3 / 8) * gamma**2 * dh / (1 + (3 / 8) * gamma**2)
        slope = np.polyfit(h, eta, 1)[0]
        assert -slope == pytest.approx(float(setup_slope_factor(gamma)), rel=1e-9)
    assert setup_slope_factor(0.8) == pytest.approx(0.19355, abs=1e-5)


def test_setup_slope_factor_from_variance():
    """For a sinusoid, ⟨η'²⟩ = H²/8 and the variance form equals Bowen et al.'s K(γ); for a saw
    tooth of the same height (⟨η'²⟩ = H²/12) it equals K(γ √(2/3))."""
    D, gamma = 0.06, 0.9
    H = gamma * D
    assert setup_slope_factor_from_variance(H**2 / 8, D) == pytest.approx(float(setup_slope_factor(gamma)), rel=1e-12)
    assert setup_slope_factor_from_variance(H**2 / 12, D) == pytest.approx(
        float(setup_slope_factor(gamma * math.sqrt(2 / 3))), rel=1e-12)
    t = np.linspace(0, 1, 200001)[:-1]
    saw = H * (t - 0.5)  # one period of a saw tooth of height H
    assert np.var(saw) == pytest.approx(H**2 / 12, rel=1e-6)


def _synthetic(K, gamma, noise=0.0, seed=1):
    """A beach record with a known answer: set-down −H²k/(8 sinh 2kh) seaward of the break at
    h_b = 0.08 m, then η̄ = η̄_b − K (h − h_b) and H = γ (h + η̄) shoreward; a sinusoid per gauge."""
    T = 1.2
    omega = 2 * math.pi / T
    x = np.arange(0.75, 5.0, 0.1)
    h = np.minimum(0.25, 0.25 - (x - 2.5) / 12)
    h_b = 0.08
    k = np.array([wavenumber(T, float(d), G) for d in h])
    H = np.where(h > h_b, 0.06 * (1 + 0.3 * (0.25 - h) / 0.17), 0.0)
    H_b = 0.06 * 1.3
    eta_b = float(set_down_m(H_b, wavenumber(T, h_b, G), h_b))
    setdown = set_down_m(H, k, h)
    mean = np.where(h > h_b, setdown, eta_b - K * (h - h_b))
    H = np.where(h > h_b, H, gamma * (h + mean))
    H[np.argmin(np.abs(h - h_b))] = H_b * 1.01  # the largest height marks the break point
    t = np.arange(0.0, 21.6 + 1e-9, T / 20)
    rng = np.random.default_rng(seed)
    eta = mean[None, :] + 0.5 * H[None, :] * np.cos(omega * t[:, None] - k[None, :] * x[None, :] + 0.3)
    eta[0] = 0.0  # settled still water at t = 0
    eta += noise * rng.standard_normal(eta.shape)
    return t, eta, x, h, mean, H


def test_analyse_setup_recovers_a_known_record():
    t, eta, x, h, mean, H = _synthetic(K=0.19, gamma=0.8)
    a = analyse_setup(t, eta, x, h, (9.6, 21.6), 1.2, G, inner_surf_min_depth_m=0.03)
    assert a["n_periods"] == 10 and a["breaks"]
    np.testing.assert_allclose(a["setup_m"], mean, atol=1e-12)
    np.testing.assert_allclose(a["wave_height_m"], H, rtol=0.01)  # 20 samples a period: peak refinement
    assert a["break_depth_m"] == pytest.approx(0.08, abs=0.005)
    assert a["K_fit"] == pytest.approx(0.19, rel=1e-6)
    assert a["gamma_mean"] == pytest.approx(0.8, rel=0.01)
    # a sinusoid: shape factor 1/8, and the variance form of K is K(γ)
    assert a["shape_factor_mean"] == pytest.approx(1 / 8, rel=0.01)
    assert a["K_shape_mean"] == pytest.approx(a["K_gamma_mean"], rel=0.01)
    out = a["outside"]
    np.testing.assert_allclose(a["theory_set_down_m"][out], mean[out], rtol=0.03)
    # a wrong K is seen as such
    t, eta, x, h, mean, H = _synthetic(K=0.10, gamma=0.8)
    b = analyse_setup(t, eta, x, h, (9.6, 21.6), 1.2, G, inner_surf_min_depth_m=0.03)
    assert b["K_fit"] == pytest.approx(0.10, rel=1e-6) and b["K_gamma_mean"] == pytest.approx(0.1935, rel=0.02)


def test_analyse_setup_without_breaking_has_no_surf_zone():
    """Waves that only decay (largest H at the deepest gauge) have no break point on the beach."""
    t, eta, x, h, mean, H = _synthetic(K=0.19, gamma=0.8)
    decaying = eta.copy()
    decaying[1:] = mean[None, :] + (eta[1:] - mean[None, :]) * np.linspace(1.0, 0.3, x.size)[None, :] * 0.06 / H
    a = analyse_setup(t, decaying, x, h, (9.6, 21.6), 1.2, G)
    assert not a["breaks"] and a["break_index"] == 0 and not a["inside"].any() and "K_fit" not in a
    assert a["outside"].all() and np.isfinite(a["theory_set_down_m"]).all()  # all of it is outside the breakers


def test_analyse_setup_rejects_a_record_not_starting_at_rest():
    t, eta, x, h, _, _ = _synthetic(K=0.19, gamma=0.8)
    with pytest.raises(ValueError, match="t = 0"):
        analyse_setup(t[1:], eta[1:], x, h, (9.6, 21.6), 1.2, G)
