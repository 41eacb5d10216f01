"""MuJoCo pipette benchmark and convergence study: prints markdown tables (docs/MUJOCO.md).

    .venv/bin/python bench/bench_mujoco.py                 # paper cases, default and high fidelity
    .venv/bin/python bench/bench_mujoco.py --convergence   # modes 1-3 and tip trace vs N and dt
    .venv/bin/python bench/bench_mujoco.py --designed      # large axial load, soft spring, other geometry
    .venv/bin/python bench/bench_mujoco.py --scan [--quick]  # N x {plain, calibrated}: the run_all.py table

`run(quick) -> rows` (the N x {plain, calibrated} scan) and `frontier(rows)` serve bench/run_all.py.

Wall times are of `sim.run.trace` (model build + rollout + output), one process, one thread; the
analytic reference (compare/analytic.py) is computed once per case and not timed.
"""

from __future__ import annotations

import argparse
import contextlib
import dataclasses
import math
import time

import numpy as np

import icsi_pipette.sim.run
from icsi_pipette.compare import analytic, eigen, metrics
from icsi_pipette.models import casefile, spectrum
from icsi_pipette.models.params import Case
from icsi_pipette.sim import chain_design

SCAN_CASES = ("fig4_empty", "fig4_mercury", "fig5_empty", "fig5_mercury")
SCAN_SEGMENTS = (6, 8, 10, 16, 24, 32, 48, 64, 80)
VARIANTS = ("plain", "calibrated")
LINEAR_SEGMENTS = (16, 24, 32)  # the calibrated chain with linear kinematics (the default), full scan
TARGETS = (0.02, 0.005)
SHORT_S = 0.5  # runs shorter than this are repeated (min of 3): timer noise and scheduling
SKIP_AFTER_S = 60.0  # a (case, variant) whose last run took longer stops its N ladder (full run < 15 min)
PAPER = ["fig4_empty", "fig4_mercury", "fig5_empty", "fig5_mercury", "fig6_empty", "fig6_mercury"]
FIDELITY_CASES = ("fig3_empty", "fig3_mercury", *PAPER, "indent65_empty")  # every paper case (section 9)


def _row(cells) -> str:
    return "| " + " | ".join(str(c) for c in cells) + " |"


def _run(c: Case, ref, *, segments=None, timestep=None, repeat: int = 1, linear=None) -> dict:
    if segments is not None or timestep is not None:
        c = c.replace(mujoco=dataclasses.replace(c.mujoco, segments=segments or c.mujoco.segments,
                                                 timestep_star=timestep))
    best, tr = math.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        tr = icsi_pipette.sim.run.trace(c, progress=False, linear=linear)
        best = min(best, time.perf_counter() - t0)
    res = metrics.compare(ref, tr)
    return {"N": tr.meta["segments"], "dt": tr.meta["timestep_star"], "steps": tr.meta["steps"], "wall": best,
            "e_max": res["e_max"], "rms": res["rms"], "lag": res["lag_star"], "track": tr.meta["tracking_error"],
            "calibration": tr.meta.get("calibration", ""), "kinematics": tr.meta.get("kinematics", "")}


@contextlib.contextmanager
def chain_variant(variant: str):
    """'calibrated': the default (spectrum calibration, sim/calibration.py); 'plain': uniform
    segments, hinges EI/h, clamp 2 EI/h. Swaps chain_design.chain_calibration for the duration (the
    design looks it up at call time), as --plain does."""
    if variant not in VARIANTS:
        raise ValueError(f"variant {variant!r}: one of {', '.join(VARIANTS)}")
    saved = chain_design.chain_calibration
    if variant == "plain":
        chain_design.chain_calibration = _plain
    try:
        yield
    finally:
        chain_design.chain_calibration = saved


def _plain(groups, segments, timestep):
    """chain_design.chain_calibration's signature, the plain chain."""
    return chain_design.plain_calibration(groups, segments)


def _clear_caches() -> None:
    """Cold runs: the calibration (and its exact beam targets) is recomputed and timed every time."""
    getattr(chain_design.chain_calibration, "cache_clear", lambda: None)()
    spectrum.beam_modes.cache_clear()


def point(c: Case, ref, *, segments: int, variant: str, repeat: int | None = None,
          linear: bool | None = None) -> dict:
    """One MuJoCo run of `c` with N = segments: wall (perf_counter) and CPU (process_time) of
    sim.run.trace including design, calibration and model build (caches cleared), min over repeats
    (repeat None: 1, or 3 when the first run is shorter than SHORT_S); e_max etc. against `ref`;
    the design's omega_max and stability limit 2/omega_max (with drag) and dt / limit. linear: the
    kinematics (None: the case's, linear unless it says geometric); linear rows are labelled '<variant> linear'."""
    cc = c.replace(mujoco=dataclasses.replace(c.mujoco, segments=segments))
    walls, cpus, tr = [], [], None
    with chain_variant(variant):
        n_rep = repeat or 1
        i = 0
        while i < n_rep:
            _clear_caches()
            t0, p0 = time.perf_counter(), time.process_time()
            tr = icsi_pipette.sim.run.trace(cc, progress=False, linear=linear)
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - p0)
            i += 1
            if repeat is None and i == 1 and walls[0] < SHORT_S:
                n_rep = 3
        des = chain_design.design(cc)
    res = metrics.compare(ref, tr)
    wall = min(walls)
    label = f"{variant} linear" if tr.meta.get("kinematics") == "linear" else variant
    return {"case": c.name, "variant": label, "N": tr.meta["segments"], "dt": tr.meta["timestep_star"],
            "steps": tr.meta["steps"], "periods": c.periods, "wall_s": wall, "cpu_s": min(cpus), "repeats": len(walls),
            "steps_per_s": tr.meta["steps"] / wall, "e_max": res["e_max"], "rms": res["rms"],
            "tracking": tr.meta["tracking_error"], "calibration": tr.meta.get("calibration", ""),
            "kinematics": tr.meta.get("kinematics", ""), "omega_max": des.omega_max,
            "stable_limit": des.stable_limit, "dt_over_limit": tr.meta["timestep_star"] / des.stable_limit}


def run(quick: bool = False, *, cases: tuple[str, ...] | None = None, segments: tuple[int, ...] | None = None,
        variants: tuple[str, ...] = VARIANTS, linear_segments: tuple[int, ...] | None = None, log=None) -> list[dict]:
    """The scan N x {plain, calibrated} per case with geometric kinematics (the true a0/L, as the
    peers run), then the calibrated chain with linear kinematics (the default: the linear PDE of
    the reference, without the large-rotation floor) at linear_segments. quick: fig5_mercury, N = 10, 16, 24 (linear: 16). A (case, variant) whose
    last run exceeded SKIP_AFTER_S gets a `skipped` row for the larger N."""
    rows: list[dict] = []
    cases = cases or (("fig5_mercury",) if quick else SCAN_CASES)
    segments = segments or ((10, 16, 24) if quick else SCAN_SEGMENTS)
    linear_segments = linear_segments if linear_segments is not None else ((16,) if quick else LINEAR_SEGMENTS)
    for name in cases:
        c = casefile.load(name)
        ref = analytic.trace(c)
        for variant in variants:
            last = 0.0
            for n in segments:
                if last > SKIP_AFTER_S:
                    rows.append({"case": name, "variant": variant, "N": n, "skipped": f"previous N took {last:.0f} s"})
                    continue
                r = point(c, ref, segments=n, variant=variant, linear=False)
                last = r["wall_s"]
                rows.append(r)
                if log:
                    log(_scan_line(r))
        for n in linear_segments:
            r = point(c, ref, segments=n, variant="calibrated", linear=True)
            rows.append(r)
            if log:
                log(_scan_line(r))
    return rows


def frontier(rows: list[dict], targets: tuple[float, ...] = TARGETS) -> list[dict]:
    """Per case and variant (and 'best' over the geometric-kinematics variants, the ones matched to
    the peers' true amplitude): the least wall time among runs with e_max <= target, with the
    run's N, and the best e_max seen."""
    out = []
    done = [r for r in rows if "e_max" in r]
    for name in dict.fromkeys(r["case"] for r in done):
        for variant in (*dict.fromkeys(r["variant"] for r in done if r["case"] == name), "best"):
            mine = [r for r in done if r["case"] == name and (r["variant"] == variant or (
                variant == "best" and r["kinematics"] != "linear"))]
            entry = {"case": name, "variant": variant, "best_e_max": min(r["e_max"] for r in mine)}
            for tgt in targets:
                ok = [r for r in mine if r["e_max"] <= tgt]
                best = min(ok, key=lambda r: r["wall_s"]) if ok else None
                entry[f"wall_{tgt:g}"] = best["wall_s"] if best else None
                entry[f"cpu_{tgt:g}"] = best["cpu_s"] if best else None
                entry[f"run_{tgt:g}"] = f"{best['variant']} N={best['N']}" if best else None
            out.append(entry)
    return out


def fidelity_rows(cases: tuple[str, ...] = FIDELITY_CASES, *, repeat: int = 3, log=None) -> list[dict]:
    """Per paper case and fidelity: the automatic design (N raised for the excitation's rate or a
    stiff spring; the case's kinematics, linear) against the base design of the same fidelity in the
    same process (N = chain_design.SEGMENTS[fidelity], geometric kinematics): N, steps, wall
    (caches cleared; the two interleaved, min of `repeat`), e_max against the analytic trace, and the
    cost ratio auto / base."""
    rows = []
    for name in cases:
        c = casefile.load(name)
        ref = analytic.trace(c)
        for fid in ("default", "high"):
            cf = c.replace(mujoco=dataclasses.replace(c.mujoco, fidelity=fid))
            runs = [(point(cf, ref, segments=None, variant="calibrated", repeat=1),
                     point(cf, ref, segments=chain_design.SEGMENTS[fid], variant="calibrated", repeat=1, linear=False))
                    for _ in range(repeat)]  # interleaved: the host's load drifts alike for both
            auto, base = (min((r[i] for r in runs), key=lambda r: r["wall_s"]) for i in (0, 1))
            rows.append({"case": name, "fidelity": fid, "auto": auto, "base": base,
                         "cost_ratio": auto["wall_s"] / base["wall_s"]})
            if log:
                log(f"{name:<15} {fid:<7} auto N={auto['N']} {auto['wall_s']:.3f}s e_max={auto['e_max']:.3%}  "
                    f"base N={base['N']} {base['wall_s']:.3f}s e_max={base['e_max']:.3%}")
    return rows


def _scan_line(r: dict) -> str:
    return (f"{r['case']:<13} {r['variant']:<17} N={r['N']:<3} dt={r['dt']:.3g} steps={r['steps']} "
            f"wall={r['wall_s']:.3f}s e_max={r['e_max']:.3%}")


def scan(quick: bool) -> None:
    rows = run(quick)
    print(_row(["case", "chain", "N", "dt*", "steps", "wall [s]", "steps/s", "e_max", "dt / limit"]))
    print(_row(["---"] * 9))
    for r in rows:
        if "skipped" in r:
            print(_row([r["case"], r["variant"], r["N"], "", "", "skipped", "", r["skipped"], ""]))
            continue
        print(_row([r["case"], r["variant"], r["N"], f"{r['dt']:.3g}", r["steps"], f"{r['wall_s']:.3f}",
                    f"{r['steps_per_s']:.3g}", f"{r['e_max']:.3%}", f"{r['dt_over_limit']:.3f}"]))


def paper(repeat: int) -> None:
    print(_row(["case", "fidelity", "calibration", "N", "dt*", "steps", "wall [s]", "e_max", "rms", "tracking [a0]"]))
    print(_row(["---"] * 10))
    for name in PAPER:
        c = casefile.load(name)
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
        c = casefile.from_dict({"scaled": sc}, name=tip)
        exact = np.array([m.omega for m in eigen.modes(c, count=3)])
        errs = []
        for n in ns:
            got = np.array([m.omega for m in icsi_pipette.sim.run.modes(c, count=3, segments=n)])
            errs.append(got / exact - 1)
        errs = np.array(errs)
        orders = [_order(ns, errs[:, k]) for k in range(3)]
        for i, n in enumerate(ns):
            print(_row([tip, n] + sum(([f"{errs[i, k]:+.3e}", orders[k][i]] for k in range(3)), [])))
    print("\nTip trace e_max against N (automatic dt) and against dt (N fixed), both kinematics\n")
    print(_row(["case", "N", "dt*", "steps", "wall [s]", "e_max geometric", "order", "e_max linear", "order"]))
    print(_row(["---"] * 9))
    for name in ("fig4_mercury", "fig5_mercury", "fig6_empty"):
        c = casefile.load(name)
        ref = analytic.trace(c)
        geo = [_run(c, ref, segments=n, linear=False) for n in ns]
        lin = [_run(c, ref, segments=n, linear=True) for n in ns]
        og, ol = _order(ns, [r["e_max"] for r in geo]), _order(ns, [r["e_max"] for r in lin])
        for r, q, a, b in zip(geo, lin, og, ol):
            print(_row([name, r["N"], f"{r['dt']:.3g}", r["steps"], f"{r['wall']:.2f}", f"{r['e_max']:.3%}", a,
                        f"{q['e_max']:.3%}", b]), flush=True)
        n0 = chain_design.segments_for(c)
        dt0 = chain_design.timestep_for(c, n0)
        for div in (2, 4):
            r = _run(c, ref, segments=n0, timestep=dt0 / div, linear=False)
            q = _run(c, ref, segments=n0, timestep=dt0 / div, linear=True)
            print(_row([name, r["N"], f"{r['dt']:.3g} (dt_auto/{div})", r["steps"], f"{r['wall']:.2f}",
                        f"{r['e_max']:.3%}", "", f"{q['e_max']:.3%}", ""]), flush=True)


def designed() -> None:
    """Cases beyond the paper: a large follower load, a soft membrane spring, another geometry."""
    base = {"kind": "decaying_sine"}
    cases = [
        casefile.from_dict({"scaled": {"lambda": 5.384, "kappa": 64.35, "eta": 0.1667, "tip": "spring", "phi": 32.6,
                                   "zeta": 40.0}, "excitation": base}, name="large_axial_load"),
        casefile.from_dict({"scaled": {"lambda": 0.4676, "kappa": 5.589, "eta": 0.1667, "tip": "spring", "phi": 0.5}},
                       name="soft_spring"),
        casefile.from_dict({"pipette": {"length": 0.6e-3, "outer_diameter": 14e-6, "inner_diameter": 10e-6,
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
    p.add_argument("--scan", action="store_true", help="N x {plain, calibrated} scan (bench/run_all.py's table)")
    p.add_argument("--quick", action="store_true", help="with --scan: fig5_mercury, N = 10, 16, 24")
    p.add_argument("--segments", default="10,20,40,80", help="N list for --convergence")
    p.add_argument("--repeat", type=int, default=1, help="best-of wall time")
    p.add_argument("--plain", action="store_true", help="use the plain chain (EI/h, clamp 2 EI/h), not the calibration")
    a = p.parse_args()
    if a.plain:
        chain_design.chain_calibration = _plain
    if a.scan:
        scan(a.quick)
    elif a.convergence:
        convergence([int(x) for x in a.segments.split(",")])
    elif a.designed:
        designed()
    else:
        paper(a.repeat)


if __name__ == "__main__":
    main()
