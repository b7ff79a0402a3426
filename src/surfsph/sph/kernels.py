"""Wendland C2 kernel and the Tait equation of state (methods.md §1-2).

All functions are ``@njit`` on scalars so that every neighbour loop (forces, probes, filters)
shares one definition.
"""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True, inline="always")
def wendland_normalisation(smoothing_length_m: float, dim: int) -> float:
    """α_d of the Wendland C2 kernel: 7/(4π h²) in 2D, 21/(16π h³) in 3D (Wendland 1995)."""
    h = smoothing_length_m
    if dim == 2:
        return 7.0 / (4.0 * math.pi * h * h)
    return 21.0 / (16.0 * math.pi * h * h * h)


@njit(cache=True, inline="always")
def wendland_shape(q: float) -> float:
    """Φ(q) = (1 − q/2)^4 (1 + 2q) for q ≤ 2, else 0 (unnormalised Wendland C2; Wendland 1995).

    Written as max(1 − q/2, 0)^4 (1 + 2q), without a branch on q: exactly 0 from q = 2 on (finite
    q), the same operations below it, so a loop over a Verlet list (whose skin entries lie beyond
    2h in no predictable order) pays no mispredicted branch.
    """
    a = max(1.0 - 0.5 * q, 0.0)
    a2 = a * a
    return a2 * a2 * (1.0 + 2.0 * q)


@njit(cache=True, inline="always")
def wendland(r: float, smoothing_length_m: float, normalisation: float) -> float:
    """W(r, h) = α_d Φ(r/h) (methods.md §1)."""
    return normalisation * wendland_shape(r / smoothing_length_m)


@njit(cache=True, inline="always")
def wendland_gradient_factor(r: float, smoothing_length_m: float, normalisation: float) -> float:
    """F(r) = (1/r) dW/dr = −(5 α_d / h²)(1 − q/2)^3, so that ∇_a W_ab = F(r) r_ab (methods.md §1).

    Finite at r = 0.
    """
    h = smoothing_length_m
    q = r / h
    if q >= 2.0:
        return 0.0
    a = 1.0 - 0.5 * q
    return -5.0 * normalisation / (h * h) * a * a * a


@njit(cache=True, inline="always")
def tait_pressure(density: float, reference_density: float, stiffness_b: float, gamma: float) -> float:
    """Tait: P = B[(ρ/ρ0)^γ − 1], B = ρ0 c0²/γ (Monaghan 1994; methods.md §2)."""
    return stiffness_b * ((density / reference_density) ** gamma - 1.0)


@njit(cache=True, inline="always")
def tait_density(pressure: float, reference_density: float, stiffness_b: float, gamma: float) -> float:
    """Inverse of the Tait equation: ρ = ρ0 (1 + P/B)^(1/γ)."""
    return reference_density * (1.0 + pressure / stiffness_b) ** (1.0 / gamma)


@njit(cache=True, inline="always")
def sound_speed(density: float, reference_density: float, reference_sound_speed: float,
                gamma: float) -> float:
    """Local sound speed c = c0 (ρ/ρ0)^((γ−1)/2) (methods.md §2)."""
    return reference_sound_speed * (density / reference_density) ** (0.5 * (gamma - 1.0))


def tait_stiffness(reference_density: float, reference_sound_speed: float, gamma: float) -> float:
    """B = ρ0 c0² / γ."""
    return reference_density * reference_sound_speed**2 / gamma


def reference_sound_speed(gravity: float, fall_height_m: float, max_velocity_m_s: float,
                          factor: float) -> float:
    """c0 = factor · max(√(2 g H_fall), U_max) (GPUSPH default, factor 10; methods.md §2)."""
    return factor * max(math.sqrt(2.0 * gravity * fall_height_m), max_velocity_m_s)
