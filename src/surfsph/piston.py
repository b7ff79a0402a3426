"""Piston wavemaker: linear dispersion, Biesel transfer function, paddle motion (methods.md §9)."""

from __future__ import annotations

import math

import numpy as np


def wavenumber(period_s: float, depth_m: float, gravity_m_s2: float = 9.81) -> float:
    """k from ω² = g k tanh(k h) by Newton iteration (starting from the deep/shallow blend)."""
    if period_s <= 0 or depth_m <= 0:
        raise ValueError("period and depth must be positive")
    omega = 2.0 * math.pi / period_s
    k0 = omega * omega / gravity_m_s2
    k = k0 / math.sqrt(math.tanh(k0 * depth_m))  # Eckart-like first guess
    for _ in range(50):
        t = math.tanh(k * depth_m)
        f = gravity_m_s2 * k * t - omega * omega
        df = gravity_m_s2 * (t + k * depth_m * (1.0 - t * t))
        step = f / df
        k -= step
        if abs(step) < 1e-14 * k:
            break
    return k


def biesel_height_to_stroke(wavenumber_rad_m: float, depth_m: float) -> float:
    """Biesel (1951) piston transfer function H/S = 2(cosh 2kh − 1)/(sinh 2kh + 2kh)."""
    kh2 = 2.0 * wavenumber_rad_m * depth_m
    return 2.0 * (math.cosh(kh2) - 1.0) / (math.sinh(kh2) + kh2)


def ramp(t_s: float, ramp_duration_s: float) -> float:
    """Smooth start r(t) = ½(1 − cos(π t/t_ramp)) for t < t_ramp, then 1."""
    if ramp_duration_s <= 0 or t_s >= ramp_duration_s:
        return 1.0
    if t_s <= 0:
        return 0.0
    return 0.5 * (1.0 - math.cos(math.pi * t_s / ramp_duration_s))


class PistonMotion:
    """Paddle position x_p(t) = r(t)[(S/2) sin ωt + second-order term] (methods.md §9).

    Madsen (1971) second-order term: (H²/(32 h)) (3 cosh kh / sinh³ kh − 2/m1) sin 2ωt, m1 = H/S,
    valid for Ursell-like H L²/h³ < 8π²/3 (checked; a warning list is kept in ``warnings``).
    """

    def __init__(self, wave_height_m: float, period_s: float, depth_m: float, *, ramp_periods: float = 3.0,
                 second_order: bool = False, gravity_m_s2: float = 9.81, mean_x_m: float = 0.0):
        self.wave_height_m = wave_height_m
        self.period_s = period_s
        self.depth_m = depth_m
        self.omega = 2.0 * math.pi / period_s
        self.k = wavenumber(period_s, depth_m, gravity_m_s2)
        self.wavelength_m = 2.0 * math.pi / self.k
        self.height_to_stroke = biesel_height_to_stroke(self.k, depth_m)
        self.stroke_m = wave_height_m / self.height_to_stroke
        self.ramp_s = ramp_periods * period_s
        self.mean_x_m = mean_x_m
        self.warnings: list[str] = []
        kh = self.k * depth_m
        self.second_amplitude_m = 0.0
        if second_order:
            ursell = wave_height_m * self.wavelength_m**2 / depth_m**3
            if ursell >= 8.0 * math.pi**2 / 3.0:
                self.warnings.append(f"Madsen second-order term outside its validity: H L^2/h^3 = {ursell:.1f} "
                                     f">= 8 pi^2/3 = {8 * math.pi**2 / 3:.1f}")
            self.second_amplitude_m = (wave_height_m**2 / (32.0 * depth_m)
                                       * (3.0 * math.cosh(kh) / math.sinh(kh) ** 3 - 2.0 / self.height_to_stroke))

    @property
    def celerity_m_s(self) -> float:
        return self.omega / self.k

    def position(self, t_s: float) -> float:
        """Paddle x position at time t [m]."""
        r = ramp(t_s, self.ramp_s)
        wt = self.omega * t_s
        return self.mean_x_m + r * (0.5 * self.stroke_m * math.sin(wt) + self.second_amplitude_m * math.sin(2 * wt))

    def displacement(self, t_s: float, dim: int) -> np.ndarray:
        """Rigid displacement vector of the paddle's particles from their mean position."""
        out = np.zeros(dim)
        out[0] = self.position(t_s) - self.mean_x_m
        return out

    @property
    def max_excursion_m(self) -> float:
        return 0.5 * self.stroke_m + abs(self.second_amplitude_m)
