"""MuJoCo's semi-implicit Euler as the chain's modes see it: the per-mode map, its stability limit,
the drag correction and the pre-warp that makes the discrete roots equal the exact ones.

A mode (omega, explicit drag c) steps as z^2 - (2 - c dt - omega^2 dt^2) z + (1 - c dt) = 0
(docs/CALIBRATION.md derives it). Pure numpy.
"""

from __future__ import annotations

import math

import numpy as np


def euler_drag(kappa: float, dt: float | None) -> float:
    """kappa_m with 1 - kappa_m dt = exp(-kappa dt) (explicit Euler drag decays exactly per step)."""
    if dt is None or kappa == 0.0:
        return float(kappa)
    return float(-math.expm1(-kappa * dt) / dt)


def prewarp(omega: np.ndarray, kappa: float, dt: float | None) -> np.ndarray:
    """Continuous model frequencies W (same shape) whose semi-implicit Euler roots (explicit drag
    euler_drag(kappa, dt)) equal exp(s dt) of the exact modes s = -kappa/2 +- sqrt(kappa^2/4 - omega^2)."""
    omega = np.asarray(omega, float)
    if dt is None:
        return omega.copy()
    km = euler_drag(kappa, dt)
    disc = omega**2 - kappa**2 / 4
    wd = np.sqrt(np.abs(disc))
    c = np.where(disc >= 0, np.cos(wd * dt), np.cosh(wd * dt))
    w2 = (2.0 - km * dt - 2.0 * math.exp(-kappa * dt / 2) * c) / dt**2
    return np.sqrt(w2)


def euler_roots(omega: float, kappa_m: float, dt: float) -> np.ndarray:
    """The two roots (complex) of semi-implicit Euler's modal map for frequency omega, drag kappa_m."""
    return np.roots([1.0, -(2.0 - kappa_m * dt - omega**2 * dt**2), 1.0 - kappa_m * dt])


def stable_timestep(omega_max: float, kappa_m: float) -> float:
    """Largest dt with omega_max^2 dt^2 + 2 kappa_m dt < 4 (both Euler roots inside the unit circle)."""
    return float((-kappa_m + math.sqrt(kappa_m**2 + 4 * omega_max**2)) / omega_max**2)


def euler_equivalent(omega: float, drag: float, dt: float) -> tuple[float, float]:
    """The continuous mode (omega_n, kappa_n) whose exact roots exp(s dt) are the roots of
    semi-implicit Euler's modal map z^2 - (2 - c dt - w^2 dt^2) z + (1 - c dt) for a model mode
    (w, c): s_1 s_2 = omega_n^2, -(s_1 + s_2) = kappa_n, s = ln z / dt (either root pair)."""
    s = np.log(euler_roots(omega, drag, dt).astype(complex)) / dt
    return float(np.sqrt(np.abs(s[0] * s[1]))), float(-np.real(s[0] + s[1]))
