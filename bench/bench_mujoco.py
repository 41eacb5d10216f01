"""MuJoCo pipette benchmark and convergence study: prints markdown tables (docs/MUJOCO.md).

    .venv/bin/python bench/bench_mujoco.py                 # paper cases, default and high fidelity
    .venv/bin/python bench/bench_mujoco.py --convergence   # modes 1-3 and tip trace vs N and dt
    .venv/bin/python bench/bench_mujoco.py --designed      # large axial load, soft spring, other geometry

Wall times are of `sim.run.trace` (model build + rollout + output), one process, one thread; the
analytic reference (compare/analytic.py) is computed once per case and not timed.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from icsi_pipette.compare import analytic, metrics
from icsi_pipette.models import case, pipette
from icsi_pipette.models.case import MujocoSettings
from icsi_pipette.sim import run

PAPER = ["fig4_empty", "fig4_mercury", "fig5_empty", "fig5_mercury", "fig6_empty", "fig6_mercury"]


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _run(c: case.Case, ref, *, segments=None, timestep=None, repeat: int = 1, linear=None) -> dict:
    if segments is not None or timestep is not None:
        c = c.replace(mujoco=dataclasses.replace(c.mujoco, segments=segments or c.mujoco.segments,
                                                 timestep_star=timestep))
    best, tr = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        tr = run.trace(c, progress=False, linear=linear)
        best = min(best, time.perf_counter() - t0)
    res = metrics.compare(ref, tr)
    return {"N": tr.meta["segments"], "dt": tr.meta["timestep_star"], "steps": tr.meta["steps"], "wall": best,
            "e_max": res["e_max"], "rms": res["rms"], "lag": res["lag_star"], "track": tr.meta["tracking_error"],
            "calibration": tr.meta.get("calibration", ""), "kinematics": tr.meta.get("kinematics", "")}


def paper(repeat: int) -> None:
    print(_row(["case", "fidelity", "calibration", "N", "dt*", "steps", "wall [s]", "e_max", "rms", "tracking [a0]"]))
    print(_row(["---"] * 10))
    for name in PAPER:
        c = case.load(name)
        ref = analytic.trace(c)
        for fid in ("default", "high"):
            cc = c.replace(mujoco=dataclasses.replace(c.mujoco, fidelity=fid))
            r = _run(cc, ref, repeat=repeat)
            print(_row([name, fid, r["calibration"], r["N"], f"{r['dt']:.3g}", r["steps"], f"{r['wall']:.2f}",
                        f"{r['e_max']:.2%}", f"{r['rms']:.2%}", f"{r['track']:.1e}"]), flush=True)


def _order(ns, errs) -> list[str]:
    out = [""]
    for i in range(1, len(ns)):
        e0, e1 = abs(errs[i - 1]), abs(errs[i])
        out.append(f"{math.log(e0 / e1) / math.log(ns[i] / ns[i - 1]):.2f}" if e0 > 0 and e1 > 0 else "-")
    return out


def convergence(ns: list[int]) -> None:
    print("Modes 1-3: relative error of the linearised MuJoCo chain against compare/analytic.py\n")
    variants = {
        "free": {"lambda": 5.384},
        "spring": {"lambda": 5.384, "tip": "spring", "phi": 32.6, "zeta": 1.204},
        "pinned": {"lambda": 5.384, "tip": "pinned", "zeta": 1.204},
    }
    print(_row(["tip", "N", "mode 1", "order", "mode 2", "order", "mode 3", "order"]))
    print(_row(["---"] * 8))
    for tip, sc in variants.items():
        c = case.from_dict({"scaled": sc}, name=tip)
        exact = np.array([m.omega for m in analytic.modes(c, count=3)])
        errs = []
        for n in ns:
            got = np.array([m.omega for m in run.modes(c, count=3, segments=n)])
            errs.append(got / exact - 1)
        errs = np.array(errs)
        orders = [_order(ns, errs[:, k]) for k in range(3)]
        for i, n in enumerate(ns):
            print(_row([tip, n] + sum(([f"{errs[i, k]:+.3e}", orders[k][i]] for k in range(3)), [])))
    print("\nTip trace e_max against N (automatic dt) and against dt (N fixed), both kinematics\n")
    print(_row(["case", "N", "dt*", "steps", "wall [s]", "e_max geometric", "order", "e_max linear", "order"]))
    print(_row(["---"] * 9))
    for name in ("fig4_mercury", "fig5_mercury", "fig6_empty"):
        c = case.load(name)
        ref = analytic.trace(c)
        geo = [_run(c, ref, segments=n, linear=False) for n in ns]
        lin = [_run(c, ref, segments=n, linear=True) for n in ns]
        og, ol = _order(ns, [r["e_max"] for r in geo]), _order(ns, [r["e_max"] for r in lin])
        for r, q, a, b in zip(geo, lin, og, ol):
            print(_row([name, r["N"], f"{r['dt']:.3g}", r["steps"], f"{r['wall']:.2f}", f"{r['e_max']:.3%}", a,
                        f"{q['e_max']:.3%}", b]), flush=True)
        n0 = pipette.segments_for(c)
        dt0 = pipette.timestep_for(c, n0)
        for div in (2, 4):
            r = _run(c, ref, segments=n0, timestep=dt0 / div, linear=False)
            q = _run(c, ref, segments=n0, timestep=dt0 / div, linear=True)
            print(_row([name, r["N"], f"{r['dt']:.3g} (dt_auto/{div})", r["steps"], f"{r['wall']:.2f}",
                        f"{r['e_max']:.3%}", "", f"{q['e_max']:.3%}", ""]), flush=True)


def designed() -> None:
    """Cases beyond the paper: a large follower load, a soft membrane spring, another geometry."""
    base = {"kind": "decaying_sine"}
    cases = [
        case.from_dict({"scaled": {"lambda": 5.384, "kappa": 64.35, "eta": 0.1667, "tip": "spring", "phi": 32.6,
                                   "zeta": 40.0}, "excitation": base}, name="large_axial_load"),
        case.from_dict({"scaled": {"lambda": 0.4676, "kappa": 5.589, "eta": 0.1667, "tip": "spring", "phi": 0.5}},
                       name="soft_spring"),
        case.from_dict({"pipette": {"length": 0.6e-3, "outer_diameter": 14e-6, "inner_diameter": 10e-6,
                                    "youngs_modulus": 63.4e9}, "fill": {"material": "fluorinert"},
                        "medium": {"damping": 0.01},
                        "excitation": {"amplitude": 5e-6, "frequency": 8000.0, "decay_rate": 500.0}},
                       name="short_thick_fluorinert"),
    ]
    print(_row(["case", "lambda", "zeta", "kappa", "phi", "N", "dt*", "steps", "wall [s]", "e_max"]))
    print(_row(["---"] * 10))
    for c in cases:
        ref = analytic.trace(c)
        r = _run(c, ref)
        g = c.groups
        print(_row([c.name, f"{g.lam:.4g}", f"{g.zeta:.4g}", f"{g.kappa:.4g}", f"{g.phi:.4g}", r["N"],
                    f"{r['dt']:.3g}", r["steps"], f"{r['wall']:.2f}", f"{r['e_max']:.2%}"]), flush=True)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--convergence", action="store_true")
    p.add_argument("--designed", action="store_true")
    p.add_argument("--segments", default="10,20,40,80", help="N list for --convergence")
    p.add_argument("--repeat", type=int, default=1, help="best-of wall time")
    p.add_argument("--plain", action="store_true", help="use the plain chain (EI/h, clamp 2 EI/h), not the calibration")
    a = p.parse_args()
    if a.plain:
        pipette.calibration = lambda groups, segments, timestep: pipette.plain_calibration(groups, segments)
    if a.convergence:
        convergence([int(x) for x in a.segments.split(",")])
    elif a.designed:
        designed()
    else:
        paper(a.repeat)


if __name__ == "__main__":
    main()
