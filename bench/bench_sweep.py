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
import resource  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402

import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from mujoco import rollout  # noqa: E402

from icsi_pipette.sim import physics, sweep  # noqa: E402

GOAL_S, GOAL_POINTS = 60.0, 180


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _steal() -> tuple[int, int]:
    """(steal, total) jiffies of all CPUs from /proc/stat ((0, 0) where there is none): the share of
    time the hypervisor ran other guests on our cores, which inflates every wall time."""
    try:
        with open("/proc/stat") as fh:
            f = [int(v) for v in fh.readline().split()[1:]]
    except (OSError, ValueError):
        return 0, 0
    return (f[7] if len(f) > 7 else 0), sum(f[:8])


def _cpu_s() -> float:
    """User + system CPU seconds of this process and its reaped children (the pool's workers)."""
    return sum(getattr(resource.getrusage(who), k) for who in (resource.RUSAGE_SELF, resource.RUSAGE_CHILDREN)
               for k in ("ru_utime", "ru_stime"))


def reference_step_us(*, repeats: int = 3, steps: int = 5000) -> float:
    """us per MuJoCo step of one fixed model (fig7a's first point: the N = 16 chain with the default
    drag), min of `repeats` rollouts: the host's speed at that moment, so that walls measured in
    different hours can be compared (it has varied 2x on this VM)."""
    m = physics.load_case(sweep.load("fig7a").points[0].case).model.ptr
    d = mujoco.MjData(m)
    state = np.empty((1, mujoco.mj_stateSize(m, physics.STATE)))
    mujoco.mj_getState(m, d, state[0], physics.STATE)
    ctrl = np.zeros((1, steps, m.nu))
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        rollout.rollout(m, d, state, ctrl, nstep=steps)
        best = min(best, time.perf_counter() - t0)
    return best / steps * 1e6


def _subset(s: sweep.Sweep, every: int, methods: tuple[str, ...] | None) -> sweep.Sweep:
    pts = s.points[::every]
    if methods:
        pts = tuple(dataclasses.replace(p, key=f"{p.key}-{'-'.join(methods)}") for p in pts)
    return dataclasses.replace(s, points=tuple(pts), methods=methods or s.methods)


def run(quick: bool = False, *, sweeps: tuple[str, ...] = ("fig7a", "fig7b", "fig7c"), workers: tuple[int, ...] = (1, 2),
        every: int | None = None, methods: tuple[str, ...] | None = None) -> list[dict]:
    """One row per executor: points, failed, wall_s, points_per_s, mean per-point solver times,
    the load average at its start and end. every: run every k-th point of each sweep (default 1,
    quick 20 = 9 points)."""
    every = every or (20 if quick else 1)
    subs = [_subset(sweep.load(n), every, methods) for n in sweeps]
    n = sum(len(s.points) for s in subs)
    used = sorted({m for s in subs for m in s.methods})
    out = []
    for w in workers:
        ref_us = reference_step_us()
        load0 = os.getloadavg()[0]
        steal0, cpu0 = _steal(), _cpu_s()
        t0 = time.perf_counter()
        rows, failed = [], 0
        with tempfile.TemporaryDirectory() as tmp:
            # one executor for all sweeps, longest points first (what `pipette sweep fig7a fig7b fig7c` does)
            for res in sweep.run_many(subs, out_dirs=[tmp] * len(subs), workers=w, progress=False, plot=None):
                rows += res.rows
                failed += res.failed
        wall = time.perf_counter() - t0
        steal1, cpu = _steal(), _cpu_s() - cpu0
        steal = (steal1[0] - steal0[0]) / max(steal1[1] - steal0[1], 1)
        per = {m: sum(float(r.get(f"wall_s_{m}") or 0) for r in rows) / max(len(rows), 1) for m in used}
        out.append({"executor": "serial" if w == 1 else f"processes({w})", "workers": w, "sweeps": ",".join(sweeps),
                    "every": every, "points": n, "failed": failed, "wall_s": wall, "points_per_s": n / wall,
                    "per_point_s": per, "projected_180_s": wall * GOAL_POINTS / n, "load_start": load0,
                    "load_end": os.getloadavg()[0], "cpu_s": cpu, "steal": steal, "ref_step_us": ref_us})
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sweeps", nargs="+", default=["fig7a", "fig7b", "fig7c"])
    ap.add_argument("--workers", nargs="+", type=int, default=[1, 2], help="1 = serial")
    ap.add_argument("--every", type=int, default=1, help="run every k-th point of each sweep")
    ap.add_argument("--methods", nargs="+", help="override the sweeps' methods (e.g. analytic)")
    args = ap.parse_args()
    methods = tuple(args.methods) if args.methods else None
    subs = [_subset(sweep.load(n), args.every, methods) for n in args.sweeps]
    n = sum(len(s.points) for s in subs)
    used = sorted({m for s in subs for m in s.methods})
    print(f"sweeps: {', '.join(args.sweeps)} ({n} points, every {args.every}); methods: {', '.join(used)}; "
          f"cores: {os.cpu_count()}; load average at start: {os.getloadavg()[0]:.2f}\n")
    print(_row(["executor", "points", "failed", "wall [s]", "CPU [s]", "steal", "N = 16 step [us]", "points/s",
                *[f"mean {m} [s/pt]" for m in used], f"projected {GOAL_POINTS} pts [s]", f"goal < {GOAL_S:g} s"]))
    print(_row(["---"] * (10 + len(used))))
    for w in args.workers:
        r = run(sweeps=tuple(args.sweeps), workers=(w,), every=args.every, methods=methods)[0]
        print(_row([r["executor"], r["points"], r["failed"], f"{r['wall_s']:.1f}", f"{r['cpu_s']:.1f}",
                    f"{r['steal']:.0%}", f"{r['ref_step_us']:.1f}", f"{r['points_per_s']:.2f}",
                    *[f"{r['per_point_s'][m]:.2f}" for m in used], f"{r['projected_180_s']:.0f}",
                    "yes" if r["projected_180_s"] < GOAL_S else "no"]), flush=True)
    print(f"\nload average at end: {os.getloadavg()[0]:.2f}. CPU: user + system seconds of all processes; "
          "steal: the share of the cores' time the hypervisor gave other guests (it inflates the walls); "
          "N = 16 step: one MuJoCo step of fig7a's first point, measured alone before the run (the host's speed)")

if __name__ == "__main__":
    main()
