"""The shared bracketed root finder (icsi_pipette/roots.py): accuracy and convergence."""

from __future__ import annotations

import numpy as np

from icsi_pipette.roots import bracketed_roots


def test_roots_to_round_off_in_few_batched_evaluations():
    # cos x on 200 asymmetric brackets around (n - 1/2) pi. Every root within 4 ulp (the reference
    # (n - 1/2) * np.pi is itself rounded; measured 2). Regula falsi with Illinois steps converges
    # superlinearly, and the minimum step inside the bracket closes it once the secant point sits on
    # the root: 6 batched evaluations measured; bisecting from there instead took 37.
    n = np.arange(1, 201)
    true = (n - 0.5) * np.pi
    calls = []

    def f(x: np.ndarray) -> np.ndarray:
        calls.append(x.size)
        return np.cos(x)

    roots = bracketed_roots(f, true - 0.13, true + 0.07)
    assert np.max(np.abs(roots - true) / np.spacing(true)) <= 4
    assert len(calls) <= 10, len(calls)


def test_exact_zero_and_empty_input():
    r = bracketed_roots(lambda x: x - 1.0, np.array([0.0, 1.0]), np.array([2.0, 3.0]))
    np.testing.assert_allclose(r, [1.0, 1.0], rtol=0, atol=1e-15)  # secant hits 1 exactly; root at an end
    assert bracketed_roots(np.cos, np.zeros(0), np.zeros(0)).size == 0
