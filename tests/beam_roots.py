"""Independent reference numbers for the tests: beam wavenumbers solved here with brentq."""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import brentq


def roots(func, guess, n: int) -> np.ndarray:
    """n roots (n,) of func, the k-th bracketed in [guess(k) - 0.5, guess(k) + 0.5] (k = 1..n)."""
    return np.array([brentq(func, guess(k) - 0.5, guess(k) + 0.5, xtol=1e-14) for k in range(1, n + 1)])


def cantilever_wavenumbers(n: int) -> np.ndarray:
    """k_n (n,) of the clamped-free beam, 1 + cos k cosh k = 0 (1.8751, 4.6941, ...)."""
    # divided by cosh k: the same roots without overflow at k ~ 190
    return roots(lambda k: math.cos(k) + 1 / math.cosh(k), lambda m: (m - 0.5) * math.pi, n)


def clamped_pinned_wavenumbers(n: int) -> np.ndarray:
    """k_n (n,) of the clamped-pinned beam, tan k = tanh k (3.9266, 7.0686, ...)."""
    return roots(lambda k: math.sin(k) - math.cos(k) * math.tanh(k), lambda m: (m + 0.25) * math.pi, n)
