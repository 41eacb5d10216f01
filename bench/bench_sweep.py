"""Sweep throughput: points per second, serial vs a process pool, on this machine (docs/SWEEPS.md).

    .venv/bin/python bench/bench_sweep.py                       # the whole Fig. 7 set, 180 points
    .venv/bin/python bench/bench_sweep.py --every 4             # every 4th point of each sweep
    .venv/bin/python bench/bench_sweep.py --workers 2 --methods analytic

Every run starts from an empty output folder (nothing reused from a journal). One BLAS thread per
process, as `pipette sweep` uses. The goal (issue 5): Fig. 7's 3 x 3 x 20 = 180 points with
analytic + MuJoCo at default fidelity in under 60 s on 2 cores.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import dataclasses  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

from icsi_pipette.sim import sweep  # noqa: E402

GOAL_S, GOAL_POINTS = 60.0, 180


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _subset(s: sweep.Sweep, every: int, methods: tuple[str, ...] | None) -> sweep.Sweep:
    pts = s.points[::every]
    if methods:
        pts = tuple(dataclasses.replace(p, key=f"{p.key}-{'-'.join(methods)}") for p in pts)
    return dataclasses.replace(s, points=tuple(pts), methods=methods or s.methods)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweeps", nargs="+", default=["fig7a", "fig7b", "fig7c"])
    ap.add_argument("--workers", nargs="+", type=int, default=[1, 2], help="1 = serial")
    ap.add_argument("--every", type=int, default=1, help="run every k-th point of each sweep")
    ap.add_argument("--methods", nargs="+", help="override the sweeps' methods (e.g. analytic)")
    args = ap.parse_args()
    sweeps = [_subset(sweep.load(n), args.every, tuple(args.methods) if args.methods else None) for n in args.sweeps]
    n = sum(len(s.points) for s in sweeps)
    methods = sorted({m for s in sweeps for m in s.methods})
    print(f"sweeps: {', '.join(args.sweeps)} ({n} points, every {args.every}); methods: {', '.join(methods)}; "
          f"cores: {os.cpu_count()}; load average at start: {os.getloadavg()[0]:.2f}\n")
    print(_row(["executor", "points", "failed", "wall [s]", "points/s",
                *[f"mean {m} [s/pt]" for m in methods], f"projected {GOAL_POINTS} pts [s]", f"goal < {GOAL_S:g} s"]))
    print(_row(["---"] * (7 + len(methods))))
    for w in args.workers:
        t0 = time.perf_counter()
        rows, failed = [], 0
        with tempfile.TemporaryDirectory() as tmp:
            for s in sweeps:
                res = sweep.run(s, out_dir=tmp, workers=w, progress=False, plot=False)
                rows += res.rows
                failed += res.failed
        wall = time.perf_counter() - t0
        per = [sum(float(r.get(f"wall_s_{m}") or 0) for r in rows) / max(len(rows), 1) for m in methods]
        projected = wall * GOAL_POINTS / n
        print(_row(["serial" if w == 1 else f"processes({w})", n, failed, f"{wall:.1f}", f"{n / wall:.2f}",
                    *[f"{p:.2f}" for p in per], f"{projected:.0f}", "yes" if projected < GOAL_S else "no"]), flush=True)
    print(f"\nload average at end: {os.getloadavg()[0]:.2f} (other jobs on the machine inflate the wall times)")


if __name__ == "__main__":
    main()
