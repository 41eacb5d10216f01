"""Timing of the analytic trace after the cached eigen-solution (prints a table)."""

import time

import numpy as np

from icsi_pipette.compare import analytic, eigen
from icsi_pipette.models import casefile


def main() -> None:
    print(f"{'case':24s} {'modes':>5s} {'closed form R + sum [ms]':>26s}")
    for name in ("fig5_empty_scaled", "fig5_mercury_scaled", "fig6_empty_scaled"):
        c = casefile.load(name)
        e = eigen.eigen(c.groups, 60)
        t = c.time_grid()
        best = np.inf
        for _ in range(20):
            t0 = time.perf_counter()
            R = analytic._closed_form_sine(e.omega, c.groups.kappa, c.groups.eta, t)
            w = c.base(t) * eigen.steady_shape(c.groups, np.ones(1))[0] - (e.gamma * e.shapes(np.ones(1))[:, 0]) @ R
            best = min(best, time.perf_counter() - t0)
        print(f"{name:24s} {60:5d} {best * 1e3:26.2f}")


if __name__ == "__main__":
    main()
