"""Study of the nonlinear drag of eqs. (13)-(15) against the paper's linear c (docs/variants/drag.md).

`run(out_dir, quick=False)` computes, writes variant_drag_traces.png, variant_drag_amplitude.png and
variant_drag_mujoco.png into out_dir and returns the measured numbers:
- fig5_* (free tip) and fig6_* (spring tip + follower load) in liquid: linear c = 0.025 vs the
  nonlinear law with D = 15 um (eq. 15) and D = 10 um (the tip): peak, late amplitude, F_s;
- max|w*(1)| vs a0 (1 to 20 um): flat for the linear model, not for the nonlinear one;
- the equivalent linear c: by fitting (the c whose linear tip trace is closest to the nonlinear
  one) and by harmonic balance (Drag.equivalent_c) at the tip's and the base's peak velocity;
- MuJoCo (default fidelity) vs the FE reference on fig5_empty_nonlinear_drag, with e_max.
"""

from __future__ import annotations

import dataclasses
import pathlib
from typing import Any

import numpy as np

from icsi_pipette.compare import metrics, nonlinear, numeric
from icsi_pipette.models import casefile
from icsi_pipette.models.params import Case
from icsi_pipette.io import atomic_write

CASES = ("fig5_empty", "fig5_mercury", "fig6_empty", "fig6_mercury")
DIAMETERS = {"D = 15 um (eq. 15)": 15e-6, "D = 10 um (tip)": 10e-6}
AMPLITUDES = (1e-6, 2e-6, 5e-6, 12e-6, 20e-6)
PAPER_C = 0.025


def drag_case(name: str, *, diameter: float | None, amplitude: float | None = None,
              periods: float | None = None, samples: int | None = None) -> Case:
    """Bundled case `name` with medium.drag = nonlinear (diameter None: linear, as bundled), a0 and
    the output grid optionally replaced."""
    path = casefile.resolve(name)
    data = casefile.read_toml(path)
    if diameter is not None:
        data["medium"] = {"drag": "nonlinear", "drag_diameter": diameter}
    if amplitude is not None:
        data["excitation"]["amplitude"] = amplitude
    out = data.setdefault("output", {})
    if periods is not None:
        out["periods"] = periods
    if samples is not None:
        out["samples"] = samples
    return casefile.from_dict(data, where=str(path), name=name + ("_nonlinear" if diameter else ""))


def _peak(tr) -> float:
    return float(np.max(np.abs(tr.w_star)))


def _late(tr) -> float:
    """max|w*(1)| over the last period: the decay."""
    return float(np.max(np.abs(tr.w_star[tr.t_star >= tr.t_star[-1] - 1.0])))


def fitted_c(c: Case, target) -> tuple[float, float]:
    """The linear c [kg/(m s)] whose numeric tip trace is closest (rms) to `target` (a Trace on c's
    grid; c a linear case), and that fit's e_max. Peak matching is ambiguous: the spring tip's peak
    is not monotonic in c (fig6_empty: 0.32 at c = 1e-4, 0.15 at 0.01, 0.33 at 0.1)."""
    from scipy.optimize import minimize_scalar

    rho_a, f0 = c.physical.mass_per_length, c.physical.frequency

    def linear(log_c: float):
        return numeric.trace(c.replace(groups=dataclasses.replace(c.groups, kappa=10**log_c / (f0 * rho_a))))

    res = minimize_scalar(lambda lc: float(np.mean((linear(lc).w_star - target.w_star) ** 2)),
                          bounds=(-3.5, -0.5), method="bounded", options={"xatol": 1e-3})
    return float(10**res.x), metrics.compare(target, linear(res.x))["e_max"]


def run(out_dir: pathlib.Path, *, quick: bool = False) -> dict[str, Any]:
    out_dir = pathlib.Path(out_dir)
    grid = {"periods": 2.0, "samples": 201} if quick else {}
    res = {"elements": 4, "degree": 8} if quick else {}  # quick: a coarser FE space (smoke test)
    names = CASES[::2] if quick else CASES
    diameters = dict(list(DIAMETERS.items())[:1]) if quick else DIAMETERS
    summary: dict[str, Any] = {"quick": quick, "paper_c": PAPER_C, "cases": {}}
    traces: dict[str, dict[str, Any]] = {}
    for name in names:
        lin_case = drag_case(name, diameter=None, **grid)
        lin = numeric.trace(lin_case)
        entry: dict[str, Any] = {"linear": {"peak": _peak(lin), "late": _late(lin)}}
        traces[name] = {"linear c = 0.025": lin}
        for label, dia in diameters.items():
            c = drag_case(name, diameter=dia, **grid)
            tr = nonlinear.trace(c, **res)
            traces[name][label] = tr
            p = c.physical
            u_tip = float(np.max(np.abs(np.gradient(tr.w_star, tr.t_star)))) * p.amplitude * p.frequency
            e = {"peak": _peak(tr), "late": _late(tr), "wall_s": tr.meta["wall_time_s"],
                 "tip_velocity_m_s": u_tip, "c_harmonic_tip": c.drag.equivalent_c(u_tip),
                 "c_harmonic_base": c.drag.equivalent_c(2 * np.pi * p.amplitude * p.frequency)}
            if not quick:
                e["c_fitted"], e["c_fitted_e_max"] = fitted_c(lin_case, tr)
            if c.groups.tip == "spring":
                e["shear_max_N"] = p.stiffness * p.amplitude * e["peak"]
                entry["linear"]["shear_max_N"] = p.stiffness * p.amplitude * entry["linear"]["peak"]
            entry[label] = e
        summary["cases"][name] = entry

    # amplitude dependence (eq. 15's D): linear is flat by construction, measured anyway
    amps = AMPLITUDES[::2] if quick else AMPLITUDES
    fills = ("fig5_empty",) if quick else ("fig5_empty", "fig5_mercury")
    amp_rows: dict[str, Any] = {}
    for name in fills:
        rows = []
        for a0 in amps:
            lin = _peak(numeric.trace(drag_case(name, diameter=None, amplitude=a0, **grid)))
            c = drag_case(name, diameter=15e-6, amplitude=a0, **grid)
            tr = nonlinear.trace(c, **res)
            row = {"a0_m": a0, "linear_peak": lin, "nonlinear_peak": _peak(tr)}
            if not quick:
                row["c_fitted"] = fitted_c(drag_case(name, diameter=None, amplitude=a0), tr)[0]
            rows.append(row)
        amp_rows[name] = rows
    summary["amplitude"] = amp_rows

    # the reference's linear limit: the drag law f = kappa v reproduces numeric.trace
    base = drag_case("fig5_empty", diameter=None, **grid)
    k = base.groups.kappa
    lin_law = nonlinear.trace(base.replace(groups=dataclasses.replace(base.groups, kappa=0.0)),
                              law=lambda v: (k * v, np.full_like(v, k)), c_lin=0.5 * k, **res)
    summary["linear_law_e_max"] = metrics.compare(numeric.trace(base), lin_law)["e_max"]

    # MuJoCo vs the FE reference
    from icsi_pipette.sim import run as mj_run

    mj_case = casefile.load("fig5_empty_nonlinear_drag")
    if quick:
        mj_case = mj_case.replace(periods=1.0, samples=201)
    ref = nonlinear.trace(mj_case, **res)
    mj = mj_run.trace(mj_case)
    summary["mujoco"] = {"case": mj_case.name, "e_max": metrics.compare(ref, mj)["e_max"],
                         "segments": mj.meta["segments"], "steps": mj.meta["steps"], "wall_s": mj.meta["wall_s"],
                         "kinematics": mj.meta["kinematics"]}
    summary["figures"] = _plot(out_dir, traces, amp_rows, ref, mj, summary)
    return summary


def _plot(out_dir: pathlib.Path, traces, amp_rows, ref, mj, summary) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def save(fig, name: str) -> str:
        path = out_dir / name
        atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=80, format="png"))
        plt.close(fig)
        return str(path)

    files = []
    fig, axes = plt.subplots(len(traces) // 2, 2, figsize=(10, 3.2 * (len(traces) // 2)), squeeze=False)
    for ax, (name, trs) in zip(axes.flat, traces.items()):
        for (label, tr), style in zip(trs.items(), ("--", "-", ":")):
            ax.plot(tr.t_star, tr.w_star, style, lw=1.0, label=label)
        ax.set_title(name, fontsize=10)
        ax.set_xlabel("t* = f0 t")
        ax.set_ylabel("w*(1, t*)")
        ax.grid(alpha=0.3)
    axes.flat[0].legend(fontsize=8)
    fig.tight_layout()
    files.append(save(fig, "variant_drag_traces.png"))

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.6))
    for name, rows in amp_rows.items():
        a0 = np.array([r["a0_m"] for r in rows]) * 1e6
        a1.plot(a0, [r["linear_peak"] for r in rows], "--o", ms=3, label=f"{name}: linear c = 0.025")
        a1.plot(a0, [r["nonlinear_peak"] for r in rows], "-s", ms=3, label=f"{name}: eq. (15)")
        if "c_fitted" in rows[0]:
            a2.plot(a0, [r["c_fitted"] for r in rows], "-s", ms=3, label=name)
    a1.set_xscale("log")
    a1.set_xlabel("a0 [um]")
    a1.set_ylabel("max |w*(1, t*)| = max|w| / a0")
    a1.legend(fontsize=7)
    a1.grid(alpha=0.3)
    a2.axhline(PAPER_C, color="k", lw=0.8, ls=":", label="paper c = 0.025")
    a2.set_xscale("log")
    a2.set_xlabel("a0 [um]")
    a2.set_ylabel("best-fit linear c [kg/(m s)]")
    a2.legend(fontsize=7)
    a2.grid(alpha=0.3)
    fig.tight_layout()
    files.append(save(fig, "variant_drag_amplitude.png"))

    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.plot(ref.t_star, ref.w_star, "-", lw=1.2, label="FE reference (compare/nonlinear.py)")
    ax.plot(mj.t_star, mj.w_star, "--", lw=1.0, label=f"MuJoCo N = {mj.meta['segments']} ({mj.meta['kinematics']})")
    ax.set_title(f"{summary['mujoco']['case']}: e_max = {summary['mujoco']['e_max']:.3%}", fontsize=10)
    ax.set_xlabel("t* = f0 t")
    ax.set_ylabel("w*(1, t*)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    files.append(save(fig, "variant_drag_mujoco.png"))
    return files
