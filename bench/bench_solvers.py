"""Analytic vs numerical solver: wall time of one trace and accuracy (prints a markdown table).

    .venv/bin/python bench/bench_solvers.py

Analytic: compare/analytic.py with 60 modes on the case's 3001-sample grid, min of repeats, once
with its caches cleared before every call (cold) and once after a first call (warm: the analytic
module memoises the time factors of a repeated case, so this is a cache hit).
Numeric: compare/numeric.py at a coarse and at the default resolution (no caches to warm).
Accuracy: e_max against the analytic trace with its automatic mode count (truncation <= 1e-4).
Writes nothing. Runs single-threaded BLAS unless OPENBLAS_NUM_THREADS is set: on the shared
2-core machine multithreaded OpenBLAS made these small dense problems 3-10x slower.
"""

from __future__ import annotations

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # before numpy loads

import functools
import math
import time
import warnings

from icsi_pipette.compare import analytic, metrics, numeric
from icsi_pipette.models import case

CASES = ("fig4_mercury", "fig5_mercury", "fig6_empty", "fig3_mercury")
REPEAT = 3
COARSE = (4, 20)  # (elements, degree)


def _clear_analytic_caches() -> None:
    for obj in vars(analytic).values():
        if isinstance(obj, functools._lru_cache_wrapper):
            obj.cache_clear()


def _best(fn, repeat: int, before=None) -> tuple[float, object]:
    best, out = math.inf, None
    for _ in range(repeat):
        if before is not None:
            before()
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def main() -> None:
    warnings.simplefilter("ignore", RuntimeWarning)  # tanh_step: harmless cosh overflow far out
    print(_row(["case", "solver", "resolution", "wall [ms]", "e_max vs analytic (auto modes)"]))
    print(_row(["---"] * 5))
    for name in CASES:
        c = case.load(name)
        ref = analytic.trace(c)
        cold, tr60 = _best(lambda: analytic.trace(c, count=60), REPEAT, before=_clear_analytic_caches)
        analytic.trace(c, count=60)
        warm, _ = _best(lambda: analytic.trace(c, count=60), REPEAT)
        e60 = metrics.compare(ref, tr60)["e_max"]
        print(_row([name, "analytic (cold)", "60 modes", f"{cold * 1e3:.1f}", f"{e60:.1e}"]))
        print(_row([name, "analytic (warm)", "60 modes", f"{warm * 1e3:.3f}", f"{e60:.1e}"]))
        for ne, p in (COARSE, (numeric.DEFAULT_ELEMENTS, numeric.DEFAULT_DEGREE)):
            dt, tr = _best(lambda: numeric.trace(c, elements=ne, degree=p), REPEAT)
            e = metrics.compare(ref, tr)["e_max"]
            print(_row([name, "numeric", f"{ne} el. x degree {p} ({tr.meta['dofs']} DOFs)", f"{dt * 1e3:.0f}", f"{e:.1e}"]))
    print(f"\n{c.samples} samples per trace; min of {REPEAT} runs; reference: analytic, automatic mode count "
          f"({ref.meta['modes']} modes for {name}).")


if __name__ == "__main__":
    main()
