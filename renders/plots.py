"""Matplotlib drawings of the paper's figures from studies/paper_figures.py's data (one PNG per panel).

Analytic curves are solid, MuJoCo overlays dashed (their e_max against the analytic trace is in
the legend). Axes follow the paper: x* = x / L, t* = f0 t, w* = w / a0.
"""

from __future__ import annotations

import pathlib
from typing import Any

import numpy as np

from icsi_pipette.renders import canvas

plt = canvas.pyplot()

COLORS = {"empty": "tab:blue", "mercury": "tab:red", "fluorinert": "tab:green"}
DPI = 110


def _fill(name: str) -> str:
    return "mercury" if "mercury" in name else "empty"


def _save(fig, folder: pathlib.Path, name: str) -> pathlib.Path:
    return pathlib.Path(canvas.save(fig, pathlib.Path(folder) / f"{name}.png", dpi=DPI, tight=True))


def _traces(ax, tr: dict[str, dict[str, Any]]) -> None:
    for name, row in tr.items():
        col = COLORS[_fill(name)]
        ax.plot(row["t"], row["analytic"], color=col, lw=1.4, label=f"{_fill(name)} (analytic)")
        if row.get("mujoco") is not None:
            ax.plot(row["t"], row["mujoco"], color="k", lw=0.9, ls="--", dashes=(3, 3),
                    label=f"{_fill(name)} MuJoCo N={row.get('segments')} (e_max {100 * row['e_max']:.2f} %)")
    first = next(iter(tr.values()))
    ax.plot(first["t"], first["base"], color="0.6", lw=0.8, ls=":", label="base w*(0, t)")
    ax.set_xlabel("t* = f0 t")
    ax.set_ylabel("w*(1, t*)  (tip, / a0)")
    ax.axhline(0, color="0.85", lw=0.6, zorder=0)
    ax.legend(fontsize=7, loc="best")


def _profiles(ax, p: dict[str, np.ndarray], title: str) -> None:
    cmap = plt.get_cmap("viridis")
    for k, (t, w) in enumerate(zip(p["t"], p["w"])):
        ax.plot(p["x"], w, color=cmap(k / max(len(p["t"]) - 1, 1)), lw=1.2, label=f"t* = {t:.3g}")
    ax.set_xlabel("x* = x / L")
    ax.set_ylabel("w* = w / a0")
    ax.set_title(title, fontsize=9)
    ax.axhline(0, color="0.85", lw=0.6, zorder=0)
    ax.legend(fontsize=7, ncol=2)


def _spectrum(ax, specs: dict[str, dict[str, np.ndarray]], scale: float, ylabel: str, title: str) -> None:
    width = 0.35 if len(specs) > 1 else 0.6
    for k, (label, s) in enumerate(specs.items()):
        ax.bar(s["n"] + (k - (len(specs) - 1) / 2) * width, s["amplitude"] * scale, width=width, label=label,
               color=("0.35" if label == "vacuum" else "tab:cyan") if len(specs) > 1 else "tab:purple")
    s = next(iter(specs.values()))
    ax.set_xticks(s["n"], [f"{n}\n{r:.3g}" for n, r in zip(s["n"], s["ratio"])], fontsize=7)
    ax.set_xlabel("mode n  /  omega_n / omega_1")
    ax.set_ylabel(ylabel)
    ax.set_yscale("log")
    ax.set_title(title, fontsize=9)
    if len(specs) > 1:
        ax.legend(fontsize=7)


def fig3(d: dict[str, Any], folder: pathlib.Path) -> list[pathlib.Path]:
    out = []
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    _traces(ax, d["traces"])
    ax.set_title("Fig. 3(a): tanh step at the base, tip in liquid", fontsize=9)
    out.append(_save(fig, folder, "fig3a"))
    scale = d["a0_m"] / d["w1_m"]  # amplitudes in units of w1 (the empty tip's first mode in vacuum)
    for panel, name in (("b", "fig3_empty"), ("c", "fig3_mercury")):
        fig, ax = plt.subplots(figsize=(5.2, 3.4))
        _spectrum(ax, d["spectra"][name], scale, f"amplitude / w1  (w1 = {d['w1_m'] * 1e6:.1f} um)",
                  f"Fig. 3({panel}): {_fill(name)} tip, step response by mode")
        out.append(_save(fig, folder, f"fig3{panel}"))
    return out


def fig4(d: dict[str, Any], folder: pathlib.Path, *, number: int = 4, where: str = "no fluid damping") -> list[pathlib.Path]:
    out = []
    for panel, name in (("a", f"fig{number}_empty"), ("b", f"fig{number}_mercury")):
        fig, ax = plt.subplots(figsize=(5.2, 3.4))
        _profiles(ax, d["profiles"][name], f"Fig. {number}({panel}): {_fill(name)} tip, {where}, 2nd cycle")
        out.append(_save(fig, folder, f"fig{number}{panel}"))
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    _traces(ax, d["traces"])
    ax.set_title(f"Fig. {number}(c): tip end, decaying 6 kHz base motion, {where}", fontsize=9)
    out.append(_save(fig, folder, f"fig{number}c"))
    for panel, name in (("d", f"fig{number}_empty"), ("e", f"fig{number}_mercury")):
        if "spectra" not in d:
            break
        fig, ax = plt.subplots(figsize=(5.2, 3.4))
        _spectrum(ax, {"": d["spectra"][name]}, 1.0, "mode amplitude at the tip / a0",
                  f"Fig. {number}({panel}): {_fill(name)} tip, response by mode")
        out.append(_save(fig, folder, f"fig{number}{panel}"))
    return out


def fig5(d: dict[str, Any], folder: pathlib.Path) -> list[pathlib.Path]:
    return fig4(d, folder, number=5, where="in liquid")


def fig6(d: dict[str, Any], folder: pathlib.Path) -> list[pathlib.Path]:
    out = []
    fig, axes = plt.subplots(1, 2, figsize=(9.0, 3.4), sharey=False)
    for ax, name in zip(axes, ("fig6_empty", "fig6_mercury")):
        _profiles(ax, d["profiles"][name], f"Fig. 6(a): {_fill(name)} tip on the oolemma")
    out.append(_save(fig, folder, "fig6a"))
    fig, ax = plt.subplots(figsize=(6.4, 3.6))
    for name, row in d["shear"].items():
        t_ms = row["t_s"] * 1e3
        ax.plot(t_ms, row["analytic"] * 1e6, color=COLORS[_fill(name)], lw=1.4, label=f"{_fill(name)} (analytic)")
        if row["mujoco"] is not None:
            ax.plot(t_ms, row["mujoco"] * 1e6, color="k", lw=0.9, ls="--", dashes=(3, 3), label=f"{_fill(name)} MuJoCo")
    ax.set_xlabel("t [ms]")
    ax.set_ylabel("shear force F_s = k_L a0 w*(1, t)  [uN]")
    ax.set_title("Fig. 6(b): shear force on the oolemma (in liquid)", fontsize=9)
    ax.axhline(0, color="0.85", lw=0.6, zorder=0)
    ax.legend(fontsize=7)
    out.append(_save(fig, folder, "fig6b"))
    return out


_XLABEL = {"membrane.stiffness": "membrane stiffness k_L [N/m]", "medium.damping": "medium damping c [kg/(m s)]",
           "pipette.length": "tip length L [mm]", "param.depth": "indentation depth / oocyte diameter"}


def _sweep(ax, curves: dict[str, Any], fills, *, markers: dict[str, float] | None = None, marker_x: dict | None = None):
    xname = curves["x_name"]
    xs = 1e3 if xname == "pipette.length" else 1.0
    for fill in fills:
        c = curves[fill]
        ax.plot(c["x"] * xs, c["F"] * 1e6, "-o", ms=3, color=COLORS[fill], label=fill)
    c = curves[fills[0]]  # the forcing k_L a0 max|b| does not depend on the fill
    ax.plot(c["x"] * xs, c["forcing"] * 1e6, ls="--", lw=0.8, color="0.3", label="forcing")
    if markers and marker_x is not None:
        for name, f in markers.items():
            ax.plot([marker_x[name] * xs], [f * 1e6], "s", ms=7, mfc="none", color=COLORS[_fill(name)])
    ax.set_xlabel(_XLABEL.get(xname, xname))
    ax.set_ylabel("F_s,max [uN]")
    if curves["logx"]:
        ax.set_xscale("log")
    if curves["logy"]:
        ax.set_yscale("log")


def fig7(d: dict[str, Any], folder: pathlib.Path) -> list[pathlib.Path]:
    out = []
    titles = {"a": "membrane elasticity", "b": "medium viscous damping", "c": "tip length"}
    for panel in "abc":
        fig, ax = plt.subplots(figsize=(5.4, 3.6))
        _sweep(ax, d[panel], ("empty", "fluorinert", "mercury"), markers=d["markers"],
               marker_x=d["marker_x"][panel])
        ax.set_title(f"Fig. 7({panel}): {titles[panel]} (a0 = 12 um; squares: Fig. 6 cases)", fontsize=8)
        ax.legend(fontsize=7)
        out.append(_save(fig, folder, f"fig7{panel}"))
    return out


def fig8(d: dict[str, Any], folder: pathlib.Path) -> list[pathlib.Path]:
    fig, axes = plt.subplots(1, 3, figsize=(11.0, 3.4))
    for ax, fill in zip(axes, ("empty", "fluorinert", "mercury")):
        c = d["curves"][fill]
        ax.plot(c["x"], c["F"] * 1e6, "-o", ms=3, color=COLORS[fill])
        ax.set_title(f"Fig. 8: {fill} tip", fontsize=9)
        ax.set_xlabel(_XLABEL["param.depth"])
        ax.set_ylabel("F_s,max [uN]")
        ax.ticklabel_format(axis="y", useOffset=False)
    return [_save(fig, folder, "fig8")]
