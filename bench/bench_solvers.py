"""Analytic vs numerical solver: wall time of one trace and accuracy (prints a markdown table).

    .venv/bin/python bench/bench_solvers.py

Analytic: compare/analytic.py with 60 modes on the case's 3001-sample grid, min of repeats, once
with its caches cleared before every call (cold), once with only the time factors cleared (eigen
cached: a new base motion or grid for known groups) and once after a first call (warm: the
analytic module memoises the time factors of a repeated case, so this is a cache hit).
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
from icsi_pipette.models import casefile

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


def run(quick: bool = False, *, cases: tuple[str, ...] | None = None, repeat: int = REPEAT) -> list[dict]:
    """One row per (case, solver, resolution): wall_s (min of `repeat`), e_max against the analytic
    trace with its automatic mode count, samples, modes or DOFs. quick: the first case only."""
    warnings.simplefilter("ignore", RuntimeWarning)  # tanh_step: harmless cosh overflow far out
    rows: list[dict] = []
    for name in cases or (CASES[:1] if quick else CASES):
        c = casefile.load(name)
        ref = analytic.trace(c)
        common = {"case": name, "samples": c.samples, "ref_modes": ref.meta.get("modes")}
        cold, tr60 = _best(lambda: analytic.trace(c, count=60), repeat, before=_clear_analytic_caches)
        analytic.trace(c, count=60)
        eig, _ = _best(lambda: analytic.trace(c, count=60), repeat, before=analytic._time_factors.cache_clear)
        warm, _ = _best(lambda: analytic.trace(c, count=60), repeat)
        e60 = metrics.compare(ref, tr60)["e_max"]
        rows.append({**common, "solver": "analytic (cold)", "resolution": "60 modes", "wall_s": cold, "e_max": e60})
        rows.append({**common, "solver": "analytic (eigen cached)", "resolution": "60 modes", "wall_s": eig,
                     "e_max": e60})
        rows.append({**common, "solver": "analytic (warm)", "resolution": "60 modes", "wall_s": warm, "e_max": e60})
        for ne, p in (COARSE, (numeric.DEFAULT_ELEMENTS, numeric.DEFAULT_DEGREE)):
            dt, tr = _best(lambda: numeric.trace(c, elements=ne, degree=p), repeat)
            e = metrics.compare(ref, tr)["e_max"]
            rows.append({**common, "solver": "numeric", "resolution": f"{ne} el. x degree {p} ({tr.meta['dofs']} DOFs)",
                         "elements": ne, "degree": p, "dofs": tr.meta["dofs"], "wall_s": dt, "e_max": e})
    return rows


def main() -> None:
    rows = run(False)
    print(_row(["case", "solver", "resolution", "wall [ms]", "e_max vs analytic (auto modes)"]))
    print(_row(["---"] * 5))
    for r in rows:
        ms = r["wall_s"] * 1e3
        print(_row([r["case"], r["solver"], r["resolution"], f"{ms:.3f}" if "warm" in r["solver"] or "eigen" in r["solver"] else
                    (f"{ms:.1f}" if "cold" in r["solver"] else f"{ms:.0f}"), f"{r['e_max']:.1e}"]))
    last = rows[-1]
    print(f"\n{last['samples']} samples per trace; min of {REPEAT} runs; reference: analytic, automatic mode count "
          f"({last['ref_modes']} modes for {last['case']}).")

if __name__ == "__main__":
    main()
