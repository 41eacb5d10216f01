"""The nonlinear drag of eqs. (13)-(15) on the chain, applied as generalised forces before each step."""

from __future__ import annotations

import mujoco
import numpy as np

from icsi_pipette.models import units
from icsi_pipette.models.params import Case
from icsi_pipette.sim.physics import Physics

DRAG_POINTS = 3  # Gauss-Legendre points per segment (exact to degree 5 in s; the law itself is not a polynomial)


class ChainDrag:
    """The nonlinear drag (Case.drag) on the chain as generalised forces, from the current state.

    Per segment i (absolute angle phi_i, proximal lateral velocity ydot_i), DRAG_POINTS Gauss points
    at arc length s along it move laterally (world y) with v = ydot_i + s cos(phi_i) phi_i'; the
    force per length -f(v) (units.model_drag) times the point's weight is mapped by virtual power:
    Q_base = sum F, Q_phi_k = cos(phi_k) (h_k sum_{i>k} F_i + sum_g s_kg F_kg), and hinge j gets
    sum_{k>=j} Q_phi_k (phi_k is the sum of hinges 0..k). Explicit, like MuJoCo's passive forces.
    The cumulative sums are products with triangular matrices (cheaper than np.cumsum at N ~ 16).
    """

    def __init__(self, case: Case, physics: Physics, *, linear: bool):
        n = physics.segment_count
        self.a, self.b = units.model_drag_coefficients(case, linear=linear)
        self.base_v = physics.dof_address("base_slide")
        self.hinge_q = _contiguous(physics.hinge_qpos)
        self.hinge_v = _contiguous(physics.hinge_dofs)
        self.h = physics.segment_lengths
        xg, wg = np.polynomial.legendre.leggauss(DRAG_POINTS)
        self.s = self.h[:, None] * (1 + xg[None, :]) / 2  # (N, G) arc length along each segment
        self.w = self.h[:, None] * wg[None, :] / 2
        self.cum = np.tril(np.ones((n, n)))  # phi = cum @ hinge angles
        self.before = np.tril(self.cum, -1) * self.h[None, :]  # ydot_i - ydot_0 = before @ (cos phi phi')
        self.ones = np.ones(DRAG_POINTS)

    def __call__(self, data: mujoco.MjData) -> None:
        phi = self.cum @ data.qpos[self.hinge_q]
        tangential = np.cos(phi) * (self.cum @ data.qvel[self.hinge_v])  # lateral velocity per arc length
        ydot = self.before @ tangential + data.qvel[self.base_v]
        v = ydot[:, None] + self.s * tangential[:, None]
        av = np.abs(v)
        f = -(self.a * av + self.b * np.cbrt(av)) * v * self.w  # (N, G) point forces (units.model_drag)
        fi = f @ self.ones
        q_phi = np.cos(phi) * (self.before.T @ fi + (self.s * f) @ self.ones)  # before.T @ fi = h_k sum_{i>k} F_i
        data.qfrc_applied[self.base_v] = fi.sum()
        data.qfrc_applied[self.hinge_v] = self.cum.T @ q_phi


def _contiguous(addresses: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive addresses (cheaper to index mjData with), else the index array."""
    a = np.asarray(addresses)
    return slice(int(a[0]), int(a[-1]) + 1) if np.all(np.diff(a) == 1) else a
