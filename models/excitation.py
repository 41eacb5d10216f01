"""The base motion w*(0, t*): the piezo-driven shoulder's lateral history, scaled (t* = f0 t, w* = w / a0)."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

KINDS = ("decaying_sine", "tanh_step", "sampled")
ONSETS = ("impulsive", "smooth")


@dataclasses.dataclass(frozen=True)
class BaseMotion:
    """Scaled base history w*(0, t*) = S(t*) g(t*), with g the kind's shape.

    decaying_sine: g = exp(-eta t) sin(2 pi t); tanh_step: g = tanh(step_rate t);
    sampled: g = cubic interpolation of (t_samples, w_samples), 0 before the first sample and
    held after the last. S = 1 (impulsive) or 1 - exp(-(t/onset_time)^2) (smooth).
    """

    kind: str
    eta: float = 0.0
    step_rate: float = 0.0
    onset: str = "impulsive"
    onset_time: float = 0.0
    t_samples: tuple[float, ...] = ()
    w_samples: tuple[float, ...] = ()
    phase: float = 0.0  # decaying_sine only: sin(2 pi t + phase); the tilt variant's out-of-plane base

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return self._shape(t) * self._onset(t)

    def _shape(self, t: np.ndarray) -> np.ndarray:
        if self.kind == "decaying_sine":
            return np.where(t >= 0, np.exp(-self.eta * t) * np.sin(2 * np.pi * t + self.phase), 0.0)
        if self.kind == "tanh_step":
            return np.where(t >= 0, np.tanh(self.step_rate * t), 0.0)
        return self._sampled(t, 0)

    def _shape_derivatives(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(g', g'') of the kind's shape."""
        if self.kind == "decaying_sine":
            e, w = np.exp(-self.eta * t), 2 * np.pi
            wt = w * t + self.phase
            return (e * (w * np.cos(wt) - self.eta * np.sin(wt)),
                    e * ((self.eta**2 - w**2) * np.sin(wt) - 2 * self.eta * w * np.cos(wt)))
        if self.kind == "tanh_step":
            th = np.tanh(self.step_rate * t)  # no cosh overflow
            return self.step_rate * (1 - th**2), -2 * self.step_rate**2 * th * (1 - th**2)
        return self._sampled(t, 1), self._sampled(t, 2)

    def _onset(self, t: np.ndarray) -> np.ndarray:
        if self.onset == "impulsive":
            return np.ones_like(t)
        return np.where(t >= 0, -np.expm1(-((t / self.onset_time) ** 2)), 0.0)

    @functools.cached_property
    def _spline(self):
        """The sampled history's natural cubic spline, built once (a frozen dataclass caches it)."""
        from scipy.interpolate import CubicSpline

        return CubicSpline(np.asarray(self.t_samples), np.asarray(self.w_samples), bc_type="natural")

    def _sampled(self, t: np.ndarray, order: int) -> np.ndarray:
        """The spline's `order`-th derivative: 0 before the first sample; after the last, the held
        value (order 0) or 0."""
        ts = self._spline.x
        tc = np.clip(t, ts[0], ts[-1])
        if order == 0:
            return np.where(t < ts[0], 0.0, np.where(t > ts[-1], self.w_samples[-1], self._spline(tc)))
        return np.where((t >= ts[0]) & (t <= ts[-1]), self._spline(tc, order), 0.0)

    def velocity(self, t: np.ndarray | float) -> np.ndarray:
        """dw*(0,t*)/dt* (one-sided from the right at t = 0)."""
        t = np.asarray(t, dtype=float)
        g, s = self._shape(t), self._onset(t)
        dg = self._shape_derivatives(t)[0]
        ds = np.zeros_like(t) if self.onset == "impulsive" else 2 * t / self.onset_time**2 * np.exp(-((t / self.onset_time) ** 2))
        return np.where(t >= 0, dg * s + g * ds, 0.0)

    def acceleration(self, t: np.ndarray | float) -> np.ndarray:
        """d^2 w*(0,t*)/dt*^2 for t* > 0 (the impulsive start's jump is in `initial_velocity`)."""
        t = np.asarray(t, dtype=float)
        g, s = self._shape(t), self._onset(t)
        dg, ddg = self._shape_derivatives(t)
        if self.onset == "impulsive":
            return np.where(t >= 0, ddg, 0.0)
        u = (t / self.onset_time) ** 2
        ds = 2 * t / self.onset_time**2 * np.exp(-u)
        dds = (2 / self.onset_time**2) * (1 - 2 * u) * np.exp(-u)
        return np.where(t >= 0, ddg * s + 2 * dg * ds + g * dds, 0.0)

    @property
    def initial_velocity(self) -> float:
        """The base velocity jump at t* = 0+ that an impulsive start imposes on a beam at rest."""
        return float(self.velocity(0.0))

