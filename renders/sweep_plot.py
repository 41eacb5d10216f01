"""The plot of a sweep: the swept quantity against one varied parameter, one line per method and
per series (a series = one combination of the parameters not zipped with x, e.g. the fill)."""

from __future__ import annotations

import pathlib
from typing import Any

from icsi_pipette.renders import canvas

LABELS = {
    "F_s_max_N": "max shear force $F_{s,max}$ [uN]",
    "peak_w_star": "peak tip deflection $\\max|w^*(1,t)|$",
    "peak_w_m": "peak tip deflection [um]",
    "e_max": "$e_{max}$ against the reference method",
}
UNITS = {"membrane.stiffness": "N/m", "medium.damping": "kg/(m s)", "pipette.length": "m",
         "membrane.axial_force": "N", "param.depth": "of the oocyte diameter", "excitation.amplitude": "m",
         "excitation.frequency": "Hz", "excitation.decay_rate": "1/s"}
SCALE = {"F_s_max_N": 1e6, "peak_w_m": 1e6, "peak_w_star": 1.0, "e_max": 1.0}


def _number(v: Any) -> float | None:
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def plot(sweep, rows: list[dict[str, Any]], path: str | pathlib.Path) -> None:
    """Write a PNG of `sweep.plot.y` against `sweep.plot.x` (rows: the sweep's result rows)."""
    from icsi_pipette.sim.sweep_spec import method_label

    plt = canvas.pyplot()

    spec = sweep.plot
    y = spec.y if (sweep.physical or spec.y in ("peak_w_star", "e_max")) else "peak_w_star"
    x_axis = next(a for a in sweep.axes if a.path == spec.x)
    others = [a for a in sweep.axes if a.group != x_axis.group and not a.is_label]
    categorical = not x_axis.numeric
    position = {v: i for i, v in enumerate(x_axis.values)}

    series: dict[tuple, list[dict[str, Any]]] = {}
    for r in rows:
        series.setdefault(tuple(r.get(a.path) for a in others), []).append(r)
    methods = list(sweep.methods[1:] if y == "e_max" else sweep.methods)
    n_panels = len(series) if spec.split else 1
    fig, axes = plt.subplots(n_panels, 1, figsize=(6.4, 2.0 + 2.6 * n_panels), squeeze=False, sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    drawn: list = []
    for k, (values, rs) in enumerate(series.items()):
        ax = axes[k if spec.split else 0][0]
        color = colors[k % len(colors)]
        name = ", ".join(f"{a.path.split('.')[-1]}={v}" for a, v in zip(others, values))
        rs = sorted(rs, key=lambda r: position.get(r.get(spec.x), 0))
        xs = [position[r[spec.x]] if categorical else _number(r.get(spec.x)) for r in rs]
        for j, m in enumerate(methods):
            col = f"{y}_{method_label(m)}"
            pts = [(x, _number(r.get(col))) for x, r in zip(xs, rs) if r.get("status") == "ok" or _number(r.get(col)) is not None]
            pts = [(x, v * SCALE[y]) for x, v in pts if x is not None and v is not None]
            if not pts:
                continue
            label = f"{m}" + (f" ({name})" if name else "")
            style = dict(color=color, lw=1.6, label=label) if j == 0 else dict(
                color=color, lw=0.8, ls="--", marker="o", ms=4, mfc="none", label=label)
            ax.plot(*zip(*pts), **style)
        if y == "F_s_max_N":  # the forcing rarely depends on the series: drawn once per distinct line
            pts = [(x, _number(r.get("F_forcing_N"))) for x, r in zip(xs, rs)]
            pts = [(x, v * SCALE[y]) for x, v in pts if x is not None and v is not None]
            if pts and (spec.split or pts not in drawn):
                label = "forcing $k_L a_0 \\max|b|$" + (f" ({name})" if drawn and not spec.split else "")
                drawn.append(pts)
                ax.plot(*zip(*pts), color="0.4", lw=0.9, ls=":", label=label)
    for (ax,) in axes:
        ax.set_ylabel(LABELS[y])
        if spec.logx and not categorical:
            ax.set_xscale("log")
        if spec.logy:
            ax.set_yscale("log")
        ax.grid(True, alpha=0.3)
        if ax.get_legend_handles_labels()[0]:  # a one-series sweep has nothing to label
            ax.legend(fontsize=7)
    axes[-1][0].set_xlabel(f"{spec.x} [{UNITS[spec.x]}]" if spec.x in UNITS else spec.x)
    if categorical:
        axes[-1][0].set_xticks(range(len(x_axis.values)), [str(v) for v in x_axis.values])
    axes[0][0].set_title(sweep.description or sweep.name, fontsize=9)
    canvas.save(fig, path, dpi=120, tight=True)
