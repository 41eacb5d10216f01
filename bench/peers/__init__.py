"""Peer rod simulators on the project's cantilever problem (issue 6): MuJoCo's own 1D flexcomp
rod and PyElastica's Cosserat rod, each returning a `Trace` comparable with the analytic one.

Both work in the project's scaled units (length L, time 1/f0, mass rhoA L: EI = lam, mass per
length 1, drag c = kappa) and move the base by the geometric amplitude a0/L, dividing the traces
by it, as the MuJoCo chain does (MUJOCO.md).
"""

from __future__ import annotations

import math

from icsi_pipette.models.params import Case

# The paper's geometry, used for group-only (`_scaled`) cases: radius and amplitude only.
NOMINAL_LENGTH = 1.1e-3  # m
NOMINAL_OUTER = 10e-6  # m
NOMINAL_INNER = 8e-6  # m
NOMINAL_AMPLITUDE = 12e-6  # m


def geometry(case: Case) -> dict[str, float]:
    """Scaled geometry of the tip: amplitude a0/L, outer radius Do/(2L), and the radius of the
    solid circle with the tube's radius of gyration, r = sqrt(Do^2 + Di^2)/(2L) (I/A of a ring is
    (Do^2 + Di^2)/16): the circle a rod code assumes then has the tube's slenderness."""
    p = case.physical
    ell, do, di, a0 = ((p.length, p.outer_diameter, p.inner_diameter, p.amplitude) if p is not None
                       else (NOMINAL_LENGTH, NOMINAL_OUTER, NOMINAL_INNER, NOMINAL_AMPLITUDE))
    return {"amplitude": a0 / ell, "outer_radius": do / (2 * ell),
            "gyration_radius": math.sqrt(do**2 + di**2) / (2 * ell)}
