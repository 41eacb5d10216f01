"""Data for the paper's figures (Figs. 3-8): assembled here from the solvers; drawn by renders/plots.py.

Each `figN()` returns plain named arrays (no matplotlib here). Traces come from the analytic
solution (compare/analytic.py) with the MuJoCo chain (sim/run.py, default fidelity) overlaid where
the paper shows traces; the Fig. 7/8 sweeps use the bundled sweep files (models/sweeps) solved
analytically (fast), with SWEEP_MODES modes per point.

Cases are the bundled physical ones (models/cases/figN_*.toml). Readings taken (docs/PHYSICS.md):
Fig. 3's tau0 = 100 per unit t*; a0 = 12 um everywhere (Fig. 7's caption says 1.2 um: F_s is
linear in a0, so the caption's value would scale every Fig. 7 force by 1/10).
"""

from __future__ import annotations

import dataclasses
import functools
import time
from typing import Any

import numpy as np

from icsi_pipette.compare import analytic, eigen
from icsi_pipette.compare.metrics import compare
from icsi_pipette.models import casefile, units
from icsi_pipette.sim import run, sweep

FIG4_INSTANTS = (1.0, 1.125, 1.25, 1.375, 1.5, 1.625, 1.75)  # Fig. 4(a-b): "t* = 1 to 1.75", the 2nd cycle
FIG6_INSTANTS = (0.25, 0.5, 0.75, 1.0, 1.25, 1.5)  # Fig. 6(a): "transient deflections at different instants"
STATIONS = np.linspace(0.0, 1.0, 41)
SWEEP_POINTS = 12  # per fill and sweep (the bundled sweep files hold 20; every other-ish point is kept)
SWEEP_MODES = 40  # modes per sweep point: peaks agree with the adaptive count to 1e-5 (measured, fig7c)
SPECTRUM_MODES = 8
FILLS = ("empty", "fluorinert", "mercury")


@functools.lru_cache(maxsize=None)
def load(name: str):
    return casefile.load(name)


def vacuum(c):
    """The same case without fluid damping (kappa = 0)."""
    return c.replace(groups=dataclasses.replace(c.groups, kappa=0.0), name=c.name + "_vacuum")


@functools.lru_cache(maxsize=None)
def analytic_trace(name: str):
    return analytic.trace(load(name))


@functools.lru_cache(maxsize=None)
def mujoco_trace(name: str):
    return run.trace(load(name), progress=False)


def traces(names: tuple[str, ...], *, mujoco: bool) -> dict[str, dict[str, Any]]:
    """{case: {"t", "analytic" (S,), "mujoco" (S,) or None, "e_max"}} tip traces w*(1, t*)."""
    out = {}
    for n in names:
        a = analytic_trace(n)
        row = {"t": a.t_star, "analytic": a.w_star, "base": a.base_star, "mujoco": None, "e_max": None}
        if mujoco:
            m = mujoco_trace(n)
            row |= {"mujoco": m.w_star, "e_max": compare(a, m)["e_max"], "segments": m.meta.get("segments")}
        out[n] = row
    return out


@functools.lru_cache(maxsize=None)
def _profiles(name: str) -> np.ndarray:
    return analytic.profiles(load(name), STATIONS)


def profiles(name: str, instants: tuple[float, ...]) -> dict[str, np.ndarray]:
    """Beam shapes w*(x*, t_k): {"x" (P,), "t" (K,), "w" (K, P)} at the grid times nearest `instants`."""
    c = load(name)
    t = c.time_grid()
    idx = [int(np.argmin(np.abs(t - ti))) for ti in instants]
    return {"x": STATIONS, "t": t[idx], "w": _profiles(name)[idx]}


def spectrum(c) -> dict[str, np.ndarray]:
    """Per-mode amplitude of the tip response (units of a0) and omega_n / omega_1 (analytic)."""
    return analytic.spectrum(c, count=SPECTRUM_MODES)


def fig3(*, mujoco: bool) -> dict[str, Any]:
    """Tanh step in liquid: tip traces, per-mode spectra in liquid and vacuum (amplitudes in a0),
    w1_m [m] (the empty tip's first-mode amplitude in vacuum) and a0_m [m]."""
    names = ("fig3_empty", "fig3_mercury")
    spec = {n: {"liquid": spectrum(load(n)), "vacuum": spectrum(vacuum(load(n)))} for n in names}
    c = load("fig3_empty")
    w1 = float(units.metres(c, spec["fig3_empty"]["vacuum"]["amplitude"][0]))  # the paper's w1 (~17.4 um)
    return {"traces": traces(names, mujoco=mujoco), "spectra": spec, "w1_m": w1, "a0_m": c.physical.amplitude}


def fig4(*, mujoco: bool) -> dict[str, Any]:
    """No fluid: beam shapes over the 2nd cycle, tip traces and per-mode spectra (units of a0)."""
    names = ("fig4_empty", "fig4_mercury")
    return {"profiles": {n: profiles(n, FIG4_INSTANTS) for n in names}, "traces": traces(names, mujoco=mujoco),
            "spectra": {n: spectrum(load(n)) for n in names}}


def fig5(*, mujoco: bool) -> dict[str, Any]:
    """In liquid: beam shapes over the 2nd cycle, tip traces and the first four analytic modes."""

    names = ("fig5_empty", "fig5_mercury")
    return {"profiles": {n: profiles(n, FIG4_INSTANTS) for n in names}, "traces": traces(names, mujoco=mujoco),
            "modes": {n: eigen.modes(load(n), count=4) for n in names}}


def fig6(*, mujoco: bool) -> dict[str, Any]:
    """On the oolemma: beam shapes, and per case the shear force {"t" (S,) t*, "t_s" (S,) [s],
    "analytic" (S,) [N], "mujoco" (S,) [N] or None}."""
    names = ("fig6_empty", "fig6_mercury")
    shear = {}
    for n in names:
        c = load(n)
        s = analytic.shear_force(c)
        row = {"t": s["t_star"], "t_s": units.seconds(c, s["t_star"]), "analytic": s["force"], "mujoco": None}
        if mujoco:
            row["mujoco"] = units.spring_force(c, mujoco_trace(n).w_star)
        shear[n] = row
    return {"profiles": {n: profiles(n, FIG6_INSTANTS) for n in names}, "shear": shear}


def _sweep_curves(name: str) -> dict[str, Any]:
    """One bundled sweep solved analytically: {"x_name", fill: {"x", "F" (N), "forcing" (N)}, "marker"}."""
    s = sweep.load(name)
    xcol = s.plot.x
    by_fill: dict[str, list] = {f: [] for f in FILLS}
    for p in s.points:
        if p.case is not None:
            by_fill[p.values["fill.material"]].append(p)
    out: dict[str, Any] = {"x_name": xcol, "logx": s.plot.logx, "logy": s.plot.logy, "split": s.plot.split}
    for fill, pts in by_fill.items():
        keep = np.unique(np.linspace(0, len(pts) - 1, min(SWEEP_POINTS, len(pts))).round().astype(int))
        xs, fs, forcing, tmax = [], [], [], []
        for i in keep:
            c = pts[i].case
            tr = analytic.trace(c, count=SWEEP_MODES)
            xs.append(float(pts[i].values[xcol]))
            fs.append(float(units.spring_force(c, np.max(np.abs(tr.w_star)))))
            forcing.append(float(units.spring_force(c, np.max(np.abs(c.base(c.time_grid()))))))
            tmax.append(float(tr.meta.get("truncation_error", np.nan)))
        out[fill] = {"x": np.array(xs), "F": np.array(fs), "forcing": np.array(forcing),
                     "truncation_error": float(np.nanmax(tmax))}
    return out


@functools.lru_cache(maxsize=None)
def sweep_curves(name: str) -> dict[str, Any]:
    return _sweep_curves(name)


def fig6_markers() -> dict[str, float]:
    """F_s,max [N] of the Fig. 6 cases (the squares of Fig. 7)."""
    return {n: float(units.spring_force(load(n), np.max(np.abs(analytic_trace(n).w_star))))
            for n in ("fig6_empty", "fig6_mercury")}


def fig7() -> dict[str, Any]:
    """Panels a-c (sweep curves), the Fig. 6 markers' F_s,max [N] and, per panel, their x value in
    the panel's swept quantity (k_L [N/m], c [kg/(m s)], L [m])."""
    markers = fig6_markers()
    at = {"a": lambda p: p.stiffness, "b": lambda p: p.damping, "c": lambda p: p.length}
    return {"a": sweep_curves("fig7a"), "b": sweep_curves("fig7b"), "c": sweep_curves("fig7c"),
            "markers": markers, "marker_x": {k: {n: f(load(n).physical) for n in markers} for k, f in at.items()}}


def fig8() -> dict[str, Any]:
    """F_s,max [N] against indentation depth per fill (the fig8 sweep)."""
    return {"curves": sweep_curves("fig8")}


FIGURES = ("fig3", "fig4", "fig5", "fig6", "fig7", "fig8")
PANELS = {"fig3": "abc", "fig4": "abcde", "fig5": "abc", "fig6": "ab", "fig7": "abc", "fig8": ""}


def expected_files(only: list[str] | None = None) -> list[str]:
    """The PNG names `write_all` produces (fig3a.png ... fig8.png)."""
    return [f"{f}{p}.png" for f in (only or FIGURES) for p in (PANELS[f] or [""])]


def write_all(out: str, *, mujoco: bool = True, only: list[str] | None = None,
              progress: bool | None = None) -> dict[str, Any]:
    """`pipette figures`: every figure's PNG(s) into OUT; returns {files, wall_s per figure}.
    progress: a bar over the figures (None: on a terminal only; icsi_pipette/progress.py)."""
    with np.errstate(over="ignore"):  # tanh_step's 1/cosh^2 overflows harmlessly to 0 at large t
        return _write_all(out, mujoco=mujoco, only=only, progress=progress)


def _write_all(out: str, *, mujoco: bool, only: list[str] | None, progress: bool | None) -> dict[str, Any]:
    import pathlib

    import icsi_pipette.progress
    from icsi_pipette.errors import PipetteError
    from icsi_pipette.renders import plots

    chosen = list(only) if only else list(FIGURES)
    bad = [f for f in chosen if f not in FIGURES]
    if bad:
        raise PipetteError(f"--only {bad[0]}: unknown figure (accepted: {', '.join(FIGURES)})")
    folder = pathlib.Path(out)
    folder.mkdir(parents=True, exist_ok=True)
    files, wall = [], {}
    with icsi_pipette.progress.bar(len(chosen), "figures", progress=progress, unit="fig") as bar:
        for name in chosen:
            bar.set_postfix_str(name)
            t0 = time.perf_counter()
            fn = globals()[name]
            data = fn(mujoco=mujoco) if name in ("fig3", "fig4", "fig5", "fig6") else fn()
            files += [str(p) for p in getattr(plots, name)(data, folder)]
            wall[name] = round(time.perf_counter() - t0, 2)
            bar.update()
    return {"out": str(folder), "files": files, "wall_s": wall, "mujoco": mujoco}
