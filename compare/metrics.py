"""Distances between two traces on the same time grid."""

from __future__ import annotations

import numpy as np

from icsi_pipette.errors import SimulationError
from icsi_pipette.results import Trace


def compare(reference: Trace, other: Trace) -> dict[str, float]:
    """Distances of other.w_star from reference.w_star, both (S,) on the same uniform t* grid:
    e_max = max|w - w_ref| / max|w_ref|, rms (same scale), peak_ref = max|w_ref| (units of a0),
    peak_diff (relative), and lag_star, the time lag (t*) of `other` behind `reference` from the
    cross-correlation peak."""
    if reference.t_star.shape != other.t_star.shape or not np.allclose(reference.t_star, other.t_star):
        raise ValueError("traces are on different time grids")
    for tr in (reference, other):
        if not np.all(np.isfinite(tr.w_star)):  # NaN would pass silently through max and argmax
            raise SimulationError(f"{tr.method} trace has non-finite values (accepted: finite w_star)")
    a, b = reference.w_star, other.w_star
    scale = float(np.max(np.abs(a)))
    diff = b - a
    dt = float(reference.t_star[1] - reference.t_star[0])
    xc = np.correlate(b - b.mean(), a - a.mean(), mode="full")
    k = int(np.argmax(xc))
    shift = 0.0
    if 0 < k < len(xc) - 1:  # parabolic refinement of the peak
        y0, y1, y2 = xc[k - 1], xc[k], xc[k + 1]
        denom = y0 - 2 * y1 + y2
        shift = 0.5 * (y0 - y2) / denom if denom != 0 else 0.0
    lag = (k - (len(a) - 1) + shift) * dt
    return {
        "e_max": float(np.max(np.abs(diff)) / scale),
        "rms": float(np.sqrt(np.mean(diff**2)) / scale),
        "peak_ref": scale,
        "peak_diff": float((np.max(np.abs(b)) - scale) / scale),
        "lag_star": float(lag),
    }
