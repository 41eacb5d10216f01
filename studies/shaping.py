"""The input-shaper study (`pipette study shaping`): ZV, ZVD and EI shapers of the piezo's axial pulse
for the holder's lateral mode, in MuJoCo with the holder and the pipette coupled (sim/holder.py).

For the mercury tip on the membrane (fig6_mercury: spring + follower load, liquid) and free in liquid
(fig5_mercury), with the documented holder defaults (M_h = 1e-5 kg, f_h = f0, eps_h = eps, 10 us
half-sine pulse, docs/HOLDER.md): the tip's peak lateral deflection relative to the shoulder, the peak
membrane shear F_s,max = k_L a0 max|w*(1)| (spring tip), and the residual RMS of the tip over the last
2 of the 6 periods, each against the unshaped pulse; at the nominal holder frequency and with the shaper
designed for f_h (1 + e), e = -20 %..+20 %, on the plant at f_h (the robustness curve). The shaper's
cost: its duration and the delay of the axial stroke's centroid. Figures: renders/design_plots.py.
"""

from __future__ import annotations

import functools
import math
import pathlib
from typing import Any

import numpy as np

from icsi_pipette.models import casefile, shaping, units
from icsi_pipette.renders import design_plots
from icsi_pipette.sim import holder

CASES = ("fig6_mercury", "fig5_mercury")
KINDS = ("zv", "zvd", "ei")
RESIDUAL_PERIODS = 2.0


def _metrics(case, tr) -> dict:
    t, w, b = tr.t_star, tr.w_star, tr.base_star
    last = t >= t[-1] - RESIDUAL_PERIODS - 1e-12
    out = {"peak_relative_m": float(units.metres(case, np.max(np.abs(w - b)))),
           "peak_tip_m": float(units.metres(case, np.max(np.abs(w)))),
           "residual_rms_m": float(units.metres(case, math.sqrt(float(np.mean(w[last] ** 2))))),
           "shoulder_residual_rms_m": float(units.metres(case, math.sqrt(float(np.mean(b[last] ** 2)))))}
    if case.groups.tip == "spring":
        out["shear_force_n"] = float(np.max(np.abs(units.spring_force(case, w))))
    return out


def _train(pulse, shaper, timestep: float, steps: int, start: int) -> np.ndarray:
    return shaping.train_steps(pulse, shaper, timestep=timestep, steps=steps, start=start)


def robustness(case_name: str, errors, kinds=KINDS) -> dict[str, Any]:
    """Rows {shaper, frequency_error, metrics, ratios to the unshaped run, predicted V, stroke cost}."""
    case = holder.with_default_holder(casefile.load(case_name))
    h = case.holder
    wn, zeta = shaping.damping_ratio(2 * math.pi * h.frequency_star, h.decay_star)
    base = _metrics(case, holder.trace(case))
    rows = [{"shaper": "none", "frequency_error": 0.0, **base, "predicted_residual": 1.0, "duration_us": 0.0,
             "centroid_delay_us": 0.0}]
    for kind in kinds:
        for e in errors:
            sh = shaping.for_holder(kind, h, frequency_error=float(e))
            tr = holder.trace(case, pulse_train=functools.partial(_train, case.pulse, sh))
            m = _metrics(case, tr)
            row = {"shaper": kind, "frequency_error": float(e), **m,
                   "predicted_residual": shaping.residual_of(sh, wn, zeta),
                   "duration_us": float(units.seconds(case, sh.duration)) * 1e6,
                   "centroid_delay_us": float(units.seconds(case, sh.centroid)) * 1e6}
            for k in m:
                row[f"{k}_ratio"] = m[k] / base[k] if base[k] else None
            rows.append(row)
    return {"case": case_name, "holder": {"frequency_hz": float(units.hertz(case, 2 * math.pi * h.frequency_star)),
                                          "mass_kg": h.mass_kg, "damping_ratio": zeta,
                                          "pulse": f"{case.pulse.shape}, {units.seconds(case, case.pulse.width_star) * 1e6:.3g} us"},
            "unshaped": base, "rows": rows}


def run(out_dir: str | pathlib.Path, *, quick: bool = False, progress: bool | None = None) -> dict[str, Any]:
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    errors = (-0.2, -0.1, 0.0, 0.1, 0.2) if quick else tuple(np.round(np.arange(-0.2, 0.2001, 0.05), 3))
    summary: dict[str, Any] = {"errors": [float(e) for e in errors], "cases": {}}
    labels = {"peak_relative_m_ratio": "peak |w - b| / unshaped", "shear_force_n_ratio": "F_s,max / unshaped",
              "residual_rms_m_ratio": "residual RMS / unshaped", "shoulder_residual_rms_m_ratio":
              "shoulder residual RMS / unshaped"}
    for name in CASES:
        res = robustness(name, errors)
        keys = ("peak_relative_m_ratio", "shear_force_n_ratio", "residual_rms_m_ratio") if name == "fig6_mercury" \
            else ("peak_relative_m_ratio", "residual_rms_m_ratio", "shoulder_residual_rms_m_ratio")
        png = out / f"shaping_{name}.png"
        design_plots.robustness(png, [r for r in res["rows"] if r["shaper"] != "none"], keys=keys, labels=labels,
                                title=f"{name}: shaped 10 us half-sine on the holder (MuJoCo, holder + pipette coupled)")
        nominal = {r["shaper"]: {k: r[k] for k in r if k.endswith("_ratio") or k in ("duration_us", "centroid_delay_us",
                                                                                     "predicted_residual")}
                   for r in res["rows"] if r["shaper"] != "none" and r["frequency_error"] == 0.0}
        summary["cases"][name] = {**res, "nominal": nominal, "figure": str(png)}
    (out / "shaping.md").write_text(markdown(summary))
    return summary


def markdown(summary: dict[str, Any]) -> str:
    """The study's tables (generated; docs/studies/mercury-free.md quotes them)."""
    lines = ["# Shaper study: generated tables (`pipette study shaping`)", ""]
    for name, c in summary["cases"].items():
        h, u = c["holder"], c["unshaped"]
        lines += [f"## {name}", "",
                  f"Holder {h['frequency_hz']:.0f} Hz, zeta = {h['damping_ratio']:.4f}, M_h = {h['mass_kg']:g} kg, "
                  f"pulse {h['pulse']}. Unshaped: peak |w - b| = {u['peak_relative_m'] * 1e6:.3f} um, residual RMS "
                  f"= {u['residual_rms_m'] * 1e6:.3f} um" + (f", F_s,max = {u['shear_force_n'] * 1e6:.3f} uN"
                                                            if "shear_force_n" in u else "") + ".", "",
                  "| shaper | e | V predicted | shoulder RMS ratio | peak deflection (rel. to base) ratio | residual RMS ratio |"
                  + (" F_s,max ratio |" if "shear_force_n" in u else "") + " duration [us] | centroid delay [us] |",
                  "| --- " * (8 + ("shear_force_n" in u)) + "|"]
        for r in c["rows"]:
            if r["shaper"] == "none":
                continue
            cells = [r["shaper"].upper(), f"{round(100 * r['frequency_error']) or 0:+d} %", f"{r['predicted_residual']:.4f}",
                     f"{r['shoulder_residual_rms_m_ratio']:.4f}", f"{r['peak_relative_m_ratio']:.3f}",
                     f"{r['residual_rms_m_ratio']:.4f}"]
            if "shear_force_n" in u:
                cells.append(f"{r['shear_force_n_ratio']:.3f}")
            cells += [f"{r['duration_us']:.1f}", f"{r['centroid_delay_us']:.1f}"]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
