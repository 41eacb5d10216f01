"""Peers on the project's cantilever problem at matched accuracy (issue 6).

MuJoCo 4's own 1D `flexcomp` rod and PyElastica's Cosserat rod (optional: skipped with a note when
pyelastica is not installed) run the paper's free-tip cases with the decaying-sine base and the
impulsive start; each trace is scored with compare/metrics.py against the analytic trace
(compare/analytic.py; compare/numeric.py if that is unavailable). The ladder covers resolution
(elements) and time step; the frontier is the least wall time that reaches e_max <= 2 % and
<= 0.5 %, or "not reached" within the ladder and the per-run budget.

    .venv/bin/python bench/bench_peers.py            # full ladder (~15-25 min on one core)
    .venv/bin/python bench/bench_peers.py --quick    # a few seconds: one small run per peer
    .venv/bin/python bench/bench_peers.py --cases fig4_empty --peers flexcomp

`run(quick) -> list[dict]` returns the rows for the top-level benchmark; `frontier(rows)` and
`table(rows)` format them. docs/PEERS.md discusses the numbers.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import pathlib
import sys
import time
from typing import Any, Callable

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))

from peers import elastica, flexcomp  # noqa: E402

from icsi_pipette.compare.metrics import compare  # noqa: E402
from icsi_pipette.models import casefile  # noqa: E402
from icsi_pipette.models.params import Case  # noqa: E402
from icsi_pipette.results import Trace  # noqa: E402

CASES = ("fig4_empty", "fig4_mercury", "fig5_empty", "fig5_mercury")
PEERS = ("flexcomp", "elastica")
TARGETS = (0.02, 0.005)
BUDGET_S = 120.0


def reference(case: Case) -> tuple[Trace, str]:
    """The analytic trace at the tip, or the independent numerical one if analytic fails."""
    try:
        from icsi_pipette.compare import analytic

        return analytic.trace(case, station=1.0), "analytic"
    except Exception as e:  # noqa: BLE001 - fall back, and say so in the rows
        from icsi_pipette.compare import numeric

        return numeric.trace(case, station=1.0), f"numeric ({type(e).__name__})"


def divided_step(dt_max: float, spacing: float) -> float:
    """The largest spacing / 2^k not above dt_max (steps land on the output grid)."""
    k = max(0, math.ceil(math.log2(spacing / dt_max) - 1e-12))
    return spacing / 2**k


@dataclasses.dataclass(frozen=True)
class Run:
    """One ladder rung: peer, a variant label, elements, and how to pick dt from the case."""

    peer: str
    variant: str
    elements: int
    dt_rule: Callable[[Case], float]  # the largest admissible dt (divided_step rounds it down)
    options: dict[str, Any] = dataclasses.field(default_factory=dict)
    calibrate: bool = False
    only: tuple[str, ...] = ()  # restrict to these cases (empty: all)


def _fc_explicit(n: int, fraction: float = 0.95) -> Callable[[Case], float]:
    # Highest frequency of the lumped chain: the 4th difference's 16/h^4, w_max = 4 sqrt(lam) / h^2;
    # Euler (symplectic) is stable below 2 / w_max (measured: N = 40 runs at 0.93 of it).
    return lambda c: fraction * 2.0 / (4.0 * math.sqrt(c.groups.lam) * n**2)


def _fc_fixed(dt: float) -> Callable[[Case], float]:
    return lambda c: dt


def _el_stable(n: int, fraction: float = 0.9, radius_scale: float = 1.0) -> Callable[[Case], float]:
    def rule(c: Case) -> float:
        r = flexcomp.geometry(c)["gyration_radius"] * radius_scale
        return fraction * elastica.stable_timestep(lam=c.groups.lam, elements=n, radius=r)

    return rule


def plan(quick: bool) -> list[Run]:
    """The ladder. Full: flexcomp staggered/Euler over N, plain and calibrated variants, the
    `discrete` integrator at two dt; PyElastica staggered over N, plain, and a 3x thicker section."""
    if quick:
        return [Run("flexcomp", "staggered Euler", 20, _fc_explicit(20)),
                Run("elastica", "staggered", 10, _el_stable(10))]
    runs = [Run("flexcomp", "staggered Euler", n, _fc_explicit(n), {"integrator": "Euler"})
            for n in (10, 20, 30, 40, 60, 80)]
    runs += [Run("flexcomp", "staggered Euler", 120, _fc_explicit(120), {"integrator": "Euler"},
                 only=("fig4_mercury", "fig5_mercury"))]
    runs += [Run("flexcomp", "staggered Euler calibrated", n, _fc_explicit(n), {"integrator": "Euler"},
                 calibrate=True) for n in (20, 30, 40)]
    runs += [Run("flexcomp", "plain Euler", n, _fc_explicit(n), {"integrator": "Euler", "layout": "plain"})
             for n in (20, 80)]
    runs += [Run("flexcomp", "staggered discrete", 40, _fc_fixed(dt), {"integrator": "discrete"})
             for dt in (5e-4, 1.25e-4)]
    runs += [Run("elastica", "staggered", n, _el_stable(n)) for n in (10, 20, 40)]
    runs += [Run("elastica", "plain", 20, _el_stable(20), {"layout": "plain"})]
    runs += [Run("elastica", "staggered r x3", n, _el_stable(n, radius_scale=3.0), {"radius_scale": 3.0})
             for n in (20, 40, 80)]
    return runs


def _execute(r: Run, c: Case, budget_s: float) -> dict[str, Any]:
    spacing = float(c.time_grid()[1] - c.time_grid()[0])
    dt = divided_step(r.dt_rule(c), spacing)
    setup = 0.0
    opts = dict(r.options)
    if r.calibrate:
        t0 = time.perf_counter()
        opts["stiffness_scale"] = flexcomp.calibrated_scale(lam=c.groups.lam, elements=r.elements)
        setup = time.perf_counter() - t0
        # Stiffer E raises w_max by sqrt(scale): keep dt admissible.
        dt = divided_step(r.dt_rule(c) / math.sqrt(opts["stiffness_scale"]), spacing)
    sim = flexcomp.simulate if r.peer == "flexcomp" else elastica.simulate
    tr = sim(c, elements=r.elements, timestep=dt, budget_s=budget_s, **opts)
    ref, ref_name = reference(c)
    complete = bool(tr.meta["complete"])
    e_max = compare(ref, tr)["e_max"] if complete else float("nan")
    return {"peer": r.peer, "case": c.name, "variant": r.variant, "elements": r.elements, "dt": dt,
            "steps": int(tr.meta["steps"]), "wall_s": float(tr.meta["wall_s"]) + setup,
            "cpu_s": float(tr.meta["cpu_s"]) + setup, "setup_s": setup,
            "e_max": e_max, "complete": complete, "periods": c.periods, "reference": ref_name,
            "tracking_error": tr.meta.get("tracking_error"), "stiffness_scale": opts.get("stiffness_scale")}


def run(quick: bool = False, *, cases: tuple[str, ...] | None = None, peers: tuple[str, ...] = PEERS,
        budget_s: float = BUDGET_S, log: Callable[[str], None] | None = None, runs: list[Run] | None = None,
        shorten: bool | None = None, repeat_short_s: float = 0.0) -> list[dict]:
    """Run the ladder and return one row per run (peer, case, variant, elements, dt, steps, wall_s,
    e_max, complete, ...). quick: one small run per peer on shortened cases (a few seconds).
    runs: a ladder other than plan(quick) (bench/run_all.py's shorter one); shorten: the quick
    mode's short window (default: quick). repeat_short_s: a run shorter than this (wall) is
    repeated twice and its least wall and CPU time kept (timer noise). PyElastica rows are skipped with a `note` row when it is
    not installed."""
    rows: list[dict] = []
    cases = cases or (("fig4_empty",) if quick else CASES)
    if "elastica" in peers and not elastica.available():
        rows.append({"peer": "elastica", "case": "-", "variant": "not installed", "note":
                     "pyelastica is not installed: pip install pyelastica==1.0.0 (optional)"})
        peers = tuple(p for p in peers if p != "elastica")
    for name in cases:
        c = casefile.load(name)
        for r in runs if runs is not None else plan(quick):
            if r.peer not in peers or (r.only and name not in r.only):
                continue
            cc = c
            if quick if shorten is None else shorten:  # a short window keeps the quick mode to seconds
                periods = 1.0 if r.peer == "flexcomp" else 0.25
                cc = c.replace(periods=periods, samples=int(round(periods * 500)) + 1)
            row = _execute(r, cc, budget_s)
            row["repeats"] = 1
            if row["wall_s"] < repeat_short_s:
                for _ in range(2):
                    again = _execute(r, cc, budget_s)
                    row["wall_s"], row["cpu_s"] = min(row["wall_s"], again["wall_s"]), min(row["cpu_s"], again["cpu_s"])
                row["repeats"] = 3
            rows.append(row)
            if log:
                log(_format_row(row))
    return rows


def frontier(rows: list[dict], targets: tuple[float, ...] = TARGETS, *, key: str = "cpu_s") -> list[dict]:
    """Per peer and case: the least time (`key`: cpu_s, the single-threaded run's CPU time, which
    is its wall time on an idle core; or wall_s) among complete runs with e_max <= target, the run
    that achieved it, and the best e_max seen (to say by how much a peer misses)."""
    out = []
    keys = sorted({(r["peer"], r["case"]) for r in rows if "e_max" in r})
    for peer, case in keys:
        mine = [r for r in rows if r.get("peer") == peer and r.get("case") == case and r.get("complete")]
        entry: dict[str, Any] = {"peer": peer, "case": case,
                                 "best_e_max": min((r["e_max"] for r in mine), default=float("nan"))}
        for tgt in targets:
            ok = [r for r in mine if r["e_max"] <= tgt]
            best = min(ok, key=lambda r: r[key]) if ok else None
            entry[f"time_{tgt:g}"] = best[key] if best else None
            entry[f"run_{tgt:g}"] = f"{best['variant']} N={best['elements']} dt={best['dt']:.3g}" if best else None
        out.append(entry)
    return out


def _format_row(r: dict) -> str:
    if "note" in r:
        return f"{r['peer']:<9} {r['note']}"
    e = f"{100 * r['e_max']:8.3f}" if r["complete"] else "  budget"
    return (f"{r['peer']:<9} {r['case']:<13} {r['variant']:<27} {r['elements']:>4} {r['dt']:>10.3g} "
            f"{r['steps']:>9} {r['wall_s']:>8.2f} {r['cpu_s']:>8.2f} {e}")


def table(rows: list[dict]) -> str:
    head = (f"{'peer':<9} {'case':<13} {'variant':<27} {'N':>4} {'dt*':>10} {'steps':>9} {'wall s':>8} "
            f"{'cpu s':>8} {'e_max %':>8}")
    lines = [head, "-" * len(head)] + [_format_row(r) for r in rows]
    lines += ["", f"{'peer':<9} {'case':<13} {'best e_max %':>12}  {'cpu to 2 %':>12}  {'cpu to 0.5 %':>13}  run"]
    for f in frontier(rows):
        w2, w05 = f["time_0.02"], f["time_0.005"]
        lines.append(f"{f['peer']:<9} {f['case']:<13} {100 * f['best_e_max']:12.3f}  "
                     f"{(f'{w2:.2f} s' if w2 is not None else 'not reached'):>12}  "
                     f"{(f'{w05:.2f} s' if w05 is not None else 'not reached'):>13}  "
                     f"{f['run_0.005'] or f['run_0.02'] or ''}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="one small run per peer (seconds)")
    p.add_argument("--cases", nargs="+", choices=CASES, help="subset of the paper cases")
    p.add_argument("--peers", nargs="+", choices=PEERS, default=list(PEERS))
    p.add_argument("--budget", type=float, default=BUDGET_S, help="CPU-time cap per run, s")
    p.add_argument("--json", type=pathlib.Path, help="also write the rows as JSON")
    a = p.parse_args(argv)
    print(f"mujoco {flexcomp.mujoco.__version__}; pyelastica {elastica.version() or 'not installed'}", flush=True)
    rows = run(a.quick, cases=tuple(a.cases) if a.cases else None, peers=tuple(a.peers), budget_s=a.budget,
               log=lambda s: print(s, flush=True))
    print()
    print(table(rows))
    if a.json:
        import json

        a.json.write_text(json.dumps(rows, indent=1, default=float))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
