"""One batched bracketed root finder, shared by the exact-beam spectra (compare/analytic.py's
eigenvalues, models/spectrum.py's beam_modes)."""

from __future__ import annotations

from typing import Callable

import numpy as np


def bracketed_roots(f: Callable[[np.ndarray], np.ndarray], lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """The sign change of f in each bracket [lo, hi] (K,) -> (K,).

    Vectorised Illinois iteration (regula falsi that halves the stale end's value): keeps every
    root bracketed like bisection and converges superlinearly; bisection only where the secant
    point falls outside the bracket (round-off) or is NaN. f maps an array of points to their
    values (batched); each step evaluates only the brackets not yet at round-off width (4 eps |hi|).
    """
    lo, hi = np.asarray(lo, float).copy(), np.asarray(hi, float).copy()
    if lo.size == 0:
        return lo
    flo, fhi = f(lo), f(hi)
    side = np.zeros(lo.size, int)  # which end moved last: -1 lo, +1 hi
    active = np.arange(lo.size)
    for _ in range(100):
        active = active[hi[active] - lo[active] > 4 * np.finfo(float).eps * np.abs(hi[active])]
        if active.size == 0:
            break
        l, h, fl, fh, sd = lo[active], hi[active], flo[active], fhi[active], side[active]
        denom = fh - fl
        mid = np.where(denom != 0, h - fh * (h - l) / np.where(denom != 0, denom, 1.0), 0.5 * (l + h))
        # at least 2 eps |h| inside either end (Dekker's minimum step): a secant point that sits on the
        # root then closes the bracket next step; bisecting instead took ~20 halvings per root
        delta = 2 * np.finfo(float).eps * np.abs(h)
        mid = np.where((mid >= l) & (mid <= h), np.clip(mid, l + delta, h - delta), 0.5 * (l + h))
        fm = f(mid)
        left = np.sign(fm) == np.sign(fl)  # the root is in [mid, hi]
        l, fl_new = np.where(left, mid, l), np.where(left, fm, fl)
        h, fh_new = np.where(~left, mid, h), np.where(~left, fm, fh)
        # Illinois: the end that did not move twice running has its value halved
        fh_new = np.where(left & (sd == -1), 0.5 * fh_new, fh_new)
        fl_new = np.where(~left & (sd == 1), 0.5 * fl_new, fl_new)
        exact = fm == 0
        lo[active], hi[active] = np.where(exact, mid, l), np.where(exact, mid, h)
        flo[active], fhi[active], side[active] = fl_new, fh_new, np.where(left, -1, 1)
    return 0.5 * (lo + hi)
