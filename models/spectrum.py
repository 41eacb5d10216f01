"""The exact beam's spectrum: clamped-base frequencies, tip participations and static gain.

lam X^(4) + zeta X" + mu X = 0 on [0, 1] with the boundary rows X(0), X'(0), X"(1) and the tip row
(free, spring, pinned), in the bounded basis e^{-ax}, e^{a(x-1)}, cos bx, sin bx (no cancellation
at large k). What sim/calibration.py matches the chain to.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from icsi_pipette.errors import PipetteError
from icsi_pipette.models.params import Groups
from icsi_pipette.roots import bracketed_roots


def bc_matrix(mu, g: Groups) -> tuple[np.ndarray, np.ndarray]:
    """4x4 boundary rows of lam X'''' + zeta X'' + mu X = 0 on the bounded basis
    (e^{-ax}, e^{a(x-1)}, cos bx, sin bx), rows X(0), X'(0), X''(1), tip; and the row X(1) (4,).
    An array mu (K,) gives (K, 4, 4) and (K, 4): a whole frequency scan in one call."""
    lam, zeta = g.lam, g.zeta
    mu = np.asarray(mu, float)
    disc = np.sqrt(zeta * zeta - 4.0 * lam * mu)
    a = np.sqrt(np.maximum(-zeta + disc, 0.0) / (2.0 * lam))
    b = np.sqrt((zeta + disc) / (2.0 * lam))

    # the basis and its derivatives at x = 0 and 1 need one exp, one cos and one sin; the rows are
    # written in place (np.stack's overhead dominated the root refinement's small batches)
    e, c, s = np.exp(-a), np.cos(b), np.sin(b)
    a2, b2 = a * a, b * b
    rows = np.empty(a.shape + (4, 4))
    rows[..., 0, :] = 1.0, 0.0, 1.0, 0.0  # X(0), then X(0)[1] = e below
    rows[..., 0, 1] = e
    rows[..., 1, 0], rows[..., 1, 1], rows[..., 1, 2], rows[..., 1, 3] = -a, a * e, 0.0, b  # X'(0)
    rows[..., 2, 0], rows[..., 2, 1], rows[..., 2, 2], rows[..., 2, 3] = a2 * e, a2, -b2 * c, -b2 * s  # X''(1)
    x1 = np.empty(a.shape + (4,))
    x1[..., 0], x1[..., 1], x1[..., 2], x1[..., 3] = e, 1.0, c, s  # X(1)
    if g.tip == "pinned":
        rows[..., 3, :] = x1
    else:  # X'''(1), minus phi X(1) for the spring
        a3, b3 = a2 * a, b2 * b
        rows[..., 3, 0], rows[..., 3, 1], rows[..., 3, 2], rows[..., 3, 3] = -a3 * e, a3, b3 * s, -b3 * c
        if g.tip == "spring":
            rows[..., 3, :] -= g.phi * x1
    return rows, x1


def transfer(mu: np.ndarray, g: Groups) -> np.ndarray:
    """Tip / base H(mu) (K,) of the beam at each mu (K,) (mu = s^2 + kappa s, real; mu < 0 between
    resonances)."""
    a, r1 = bc_matrix(mu, g)
    rhs = np.zeros(a.shape[:-1] + (1,))
    rhs[..., 0, 0] = 1.0
    return np.einsum("ki,ki->k", r1, np.linalg.solve(a, rhs)[..., 0])


def beam_static_gain(g: Groups) -> float:
    """H(0): tip deflection per unit static base offset (1 free, 0 pinned, 3/(3 + phi) spring, zeta = 0)."""
    if g.tip == "free":
        return 1.0
    if g.tip == "pinned":
        return 0.0
    beta = math.sqrt(g.zeta / g.lam)

    def rows(x: float) -> np.ndarray:  # basis 1, x, and cos/sin(beta x) (zeta > 0) or x^2, x^3
        if beta > 0:
            c, s = math.cos(beta * x), math.sin(beta * x)
            return np.array([[1, x, c, s], [0, 1, -beta * s, beta * c],
                             [0, 0, -beta**2 * c, -beta**2 * s], [0, 0, beta**3 * s, -beta**3 * c]])
        return np.array([[1, x, x * x, x**3], [0, 1, 2 * x, 3 * x * x], [0, 0, 2, 6 * x], [0, 0, 0, 6]], float)

    r0, r1 = rows(0.0), rows(1.0)
    a = np.array([r0[0], r0[1], r1[2], r1[3] - g.phi * r1[0]])
    return float(r1[0] @ np.linalg.solve(a, np.array([1.0, 0.0, 0.0, 0.0])))


class UnresolvedRoots(PipetteError):
    """The scan found fewer real roots than asked: two merging ones (just below a flutter load) or
    a load at or past the critical one. sim/calibration.py `exact_modes` then asks the analytic
    eigen-solver (compare/eigen.py), which resolves the first and refuses the second."""


@functools.lru_cache(maxsize=128)
def beam_modes(g: Groups, count: int) -> tuple[np.ndarray, np.ndarray]:
    """The beam's first `count` clamped-base frequencies omega_n (undamped part; damping kappa only
    shifts s) and tip participations P_n (for pinned: zeros). Returns two (count,) arrays.

    Raises UnresolvedRoots when the scan finds fewer real roots (near or past flutter/buckling)."""
    def det(om: np.ndarray) -> np.ndarray:
        return np.linalg.det(bc_matrix(-om * om, g)[0])

    k = np.arange(0.05, (count + 2.5) * math.pi, 0.02)  # wavenumbers; roots ~ pi apart
    oms = math.sqrt(g.lam) * k**2
    d = det(oms)  # the whole scan in one batched call
    idx = np.nonzero(np.sign(d[:-1]) != np.sign(d[1:]))[0]
    # the n-th root lies below (n + 1/4) pi for every tip (free (n - 1/2) pi ... pinned (n + 1/4) pi);
    # past flutter modes 1 and 2 leave the real axis and the count below (count + 0.35) pi falls short
    idx = idx[k[idx] < (count + 0.35) * math.pi]
    if len(idx) < count:
        raise UnresolvedRoots(f"zeta = {g.zeta:g}: the scan finds fewer than {count} real modes (near or beyond "
                              f"the flutter/buckling load for lambda = {g.lam:g}); accepted: a smaller zeta")
    return _frozen(bracketed_roots(det, oms[idx[:count]], oms[idx[:count] + 1]), g)


def modes_at(g: Groups, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """beam_modes for frequencies found elsewhere (the analytic eigen-solver): (omega, P_n)."""
    return _frozen(np.array(omega, dtype=float), g)


def _frozen(om: np.ndarray, g: Groups) -> tuple[np.ndarray, np.ndarray]:
    """(omega, P_n) read-only: P_n the residue of H in mu at -omega^2 = 1 / (d(1/H)/dmu) (pinned: 0)."""
    p = np.zeros(len(om))
    if g.tip != "pinned":
        mu0, dm = -om * om, 1e-5 * om * om
        d_inv = (1 / transfer(mu0 + dm, g) - 1 / transfer(mu0 - dm, g)) / (2 * dm)
        p = 1.0 / d_inv / (om * om)
    om.setflags(write=False)
    p.setflags(write=False)
    return om, p
