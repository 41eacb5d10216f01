"""Figures of `pipette design` and of the shaper study: plain data in (lists, dicts), PNGs out."""

from __future__ import annotations

import numpy as np

from icsi_pipette.renders import canvas


def history(path, scenarios: dict[str, list[float]], *, penalty: float) -> str:
    """Objective of every evaluation (dots; infeasible ones left out) and the best so far, per scenario."""
    plt = canvas.pyplot()
    fig, axes = plt.subplots(1, len(scenarios), figsize=(4.2 * len(scenarios), 3.2), squeeze=False)
    for ax, (name, h) in zip(axes[0], scenarios.items()):
        h = np.asarray(h, float)
        ok = h < penalty
        n = np.arange(1, len(h) + 1)
        ax.semilogy(n[ok], np.maximum(h[ok], 1e-6), ".", ms=3, alpha=0.5, label="evaluated")
        best = np.minimum.accumulate(np.where(ok, h, np.inf))
        ax.semilogy(n, np.maximum(best, 1e-6), "-", lw=1.5, label="best so far")
        ax.set_xlabel("evaluation")
        ax.set_ylabel("objective")
        ax.set_title(name)
        ax.legend(fontsize=7)
    return canvas.save(fig, path, dpi=110, tight=True)


def tip_traces(path, curves: list[dict], *, title: str) -> str:
    """Tip deflection w(L, t) [um] against t [ms]: one curve per dict {label, t_ms, w_um, style?}."""
    plt = canvas.pyplot()
    fig, ax = plt.subplots(figsize=(7.0, 3.4))
    for c in curves:
        ax.plot(c["t_ms"], c["w_um"], c.get("style", "-"), lw=c.get("lw", 1.2), label=c["label"])
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("tip deflection w(L, t) [um]")
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return canvas.save(fig, path, dpi=110, tight=True)


def robustness(path, rows: list[dict], *, keys: tuple[str, ...], labels: dict[str, str], title: str) -> str:
    """The shaper study's robustness curves: metric / unshaped against the frequency error, per shaper."""
    plt = canvas.pyplot()
    fig, axes = plt.subplots(1, len(keys), figsize=(4.0 * len(keys), 3.3), squeeze=False)
    kinds = sorted({r["shaper"] for r in rows if r["shaper"] != "none"}, key=["zv", "zvd", "ei"].index)
    for ax, key in zip(axes[0], keys):
        for k in kinds:
            sel = sorted((r for r in rows if r["shaper"] == k), key=lambda r: r["frequency_error"])
            ax.plot([100 * r["frequency_error"] for r in sel], [r[key] for r in sel], "o-", ms=3, label=k.upper())
        ax.axhline(1.0, color="0.5", lw=0.8, ls="--", label="unshaped")
        ax.set_xlabel("design error e [%] (shaper for f_h (1 + e))")
        ax.set_ylabel(labels[key])
        ax.set_yscale("log")
        ax.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    return canvas.save(fig, path, dpi=110, tight=True)


def front(path, evaluated: list, points: list, mujoco: list, baselines: dict[str, list], *, labels: list[str],
          title: str) -> str:
    """A two-objective Pareto front: every feasible evaluated design (grey), the non-dominated ones (the
    front, joined in order), their MuJoCo values where re-simulated (crosses) and the baselines (the
    reference fills on the base pipette, unshaped: stars, named). Coordinates: the objectives' terms."""
    plt = canvas.pyplot()
    fig, ax = plt.subplots(figsize=(5.6, 4.2))
    ev = np.asarray(evaluated, float).reshape(-1, 2)
    ax.plot(ev[:, 0], ev[:, 1], ".", color="0.7", ms=3, label=f"evaluated ({len(ev)})")
    pts = np.asarray(points, float).reshape(-1, 2)
    ax.plot(pts[:, 0], pts[:, 1], "o-", color="C3", ms=4, lw=1.0, label=f"front ({len(pts)})")
    mj = np.asarray([m for m in mujoco if m is not None], float).reshape(-1, 2)
    if len(mj):
        ax.plot(mj[:, 0], mj[:, 1], "x", color="k", ms=5, label=f"front in MuJoCo + holder ({len(mj)})")
    for i, (name, (f1, f2)) in enumerate(baselines.items()):
        ax.plot([f1], [f2], "*", ms=11, color=f"C{i % 3}", label=f"{name} (baseline)")
        ax.annotate(name, (f1, f2), textcoords="offset points", xytext=(5, 4), fontsize=7)
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    return canvas.save(fig, path, dpi=110, tight=True)


def feedback(path, traces: dict[str, tuple], rows: list[dict], *, title: str) -> str:
    """The active-damping comparison: left, the tip deflection relative to the shoulder [um] against t [ms]
    per run (label -> (t_ms, d_um)); right, the residual RMS / the unshaped run on the same holder against
    the holder's frequency error, for the ZVD (designed for the nominal f_h) and each feedback gain."""
    plt = canvas.pyplot()
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.0, 3.6), gridspec_kw={"width_ratios": [1.6, 1.0]})
    for label, (t, d) in traces.items():
        ax.plot(t, d, "-", lw=1.6 if label == "unshaped" else 1.0, label=label)
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("w(L) - b [um]")
    ax.legend(fontsize=7)
    series = [("zvd", None, "ZVD (nominal f_h)")] + [("velocity", g, f"velocity g = {g:g}") for g in
                                                       sorted({r["gain"] for r in rows if r["control"] == "velocity"})]
    for i, (control, g, label) in enumerate(series):  # colours as on the left (C0 there: the unshaped run)
        sel = sorted((r for r in rows if r["control"] == control and (g is None or r["gain"] == g)),
                     key=lambda r: r["plant_error"])
        bx.plot([100 * r["plant_error"] for r in sel], [max(r["residual_rms_m_ratio"], 1e-12) for r in sel], "o-",
                ms=3, color=f"C{i + 1}", label=label)
    bx.axhline(1.0, color="0.5", lw=0.8, ls="--", label="unshaped")
    bx.set_yscale("log")
    bx.set_xlabel("holder frequency error [%] (plant f_h (1 + e))")
    bx.set_ylabel("tip residual RMS / unshaped")
    bx.legend(fontsize=7)
    fig.suptitle(title, fontsize=9)
    return canvas.save(fig, path, dpi=110, tight=True)
