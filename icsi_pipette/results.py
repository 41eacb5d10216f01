"""The results every solver returns: plain data, no solver imports (array shapes in each docstring)."""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np


@dataclasses.dataclass(frozen=True)
class Trace:
    """Lateral deflection at one station x* along the tip.

    t_star: (S,) times t* = f0 t; w_star: (S,) w(x*, t*) / a0; base_star: (S,) w*(0, t*) as
    the solver realised it; meta: method-specific numbers (modes used, N, dt, tracking error...);
    w_z_star: (S,) the out-of-plane deflection of 3D cases (Case.tilt), w_star staying in-plane (y).
    """

    method: str
    station: float
    t_star: np.ndarray
    w_star: np.ndarray
    base_star: np.ndarray
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)
    w_z_star: np.ndarray | None = None

    def columns(self, si: tuple[float, float] | None = None) -> dict[str, np.ndarray]:
        """Named output columns, each (S,): t_star, w_star, base_star (and w_z_star in 3D); with
        si = (f0 [Hz], a0 [m]) of a physical case also t_s, base_m, w_m (and w_z_m)."""
        cols = {"t_star": self.t_star, "w_star": self.w_star, "base_star": self.base_star}
        if self.w_z_star is not None:
            cols["w_z_star"] = self.w_z_star
        if si is not None:
            f0, a0 = si
            cols |= {"t_s": np.asarray(self.t_star) / f0, "base_m": np.asarray(self.base_star) * a0,
                     "w_m": np.asarray(self.w_star) * a0}
            if self.w_z_star is not None:
                cols["w_z_m"] = np.asarray(self.w_z_star) * a0
        return cols


@dataclasses.dataclass(frozen=True)
class Mode:
    """One natural mode: omega in rad per unit t*, damping ratio kappa / (2 omega)."""

    n: int
    omega: float
    damping_ratio: float

    @property
    def state(self) -> str:
        if abs(self.damping_ratio - 1.0) < 1e-9:  # kappa = 2 omega set on purpose, up to round-off
            return "critical"
        return "underdamped" if self.damping_ratio < 1.0 else "overdamped"

    def as_dict(self) -> dict[str, Any]:
        return {"n": self.n, "omega_star": self.omega, "damping_ratio": self.damping_ratio, "damping": self.state}
