"""The input-shaper study (`pipette study shaping`): ZV, ZVD and EI shapers of the piezo's axial pulse
for the holder's lateral mode, in MuJoCo with the holder and the pipette coupled (sim/holder.py).

For the mercury tip on the membrane (fig6_mercury: spring + follower load, liquid) and free in liquid
(fig5_mercury), with the documented holder defaults (M_h = 1e-5 kg, f_h = f0, eps_h = eps, 10 us
half-sine pulse, docs/HOLDER.md): the tip's peak lateral deflection relative to the shoulder, the peak
membrane shear F_s,max = k_L a0 max|w*(1)| (spring tip), and the residual RMS of the tip over the last
2 of the 6 periods, each against the unshaped pulse; at the nominal holder frequency and with the shaper
designed for f_h (1 + e), e = -20 %..+20 %, on the plant at f_h (the robustness curve). The shaper's
cost: its duration and the delay of the axial stroke's centroid. Figures: renders/design_plots.py.

Active damping (issue 16's optional item; `feedback`): velocity feedback on the holder through the
dm_control environment (sim/environment.py, control = "holder"), action = clip(-g x base_velocity,
-1, 1) in units of k_h a0 (base_velocity in a0 f0), i.e. a damper of c = g k_h / f0 [N s/m] added to
the holder's lateral mode (damping ratio added ~ pi g), saturating at the action's bound k_h a0. On
the mercury and the empty tip on the membrane (fig6_mercury, fig6_empty), for the gains GAINS, next to
the unshaped pulse, the ZVD shaper designed for the nominal f_h, and mercury's unshaped run. The
feedback uses no frequency estimate, so both are also run on holders whose frequency is off by
PLANT_ERRORS: f_h (1 + e) at a fixed holder stiffness k_h (the holder's mass carries the error, so the
action's unit k_h a0, and with it the controller, is unchanged) and the same axial pulse (the nominal
peak force); ratios there are to the unshaped run on the same holder.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import types
from typing import Any

import numpy as np

from icsi_pipette.io import write_text
from icsi_pipette.models import casefile, shaping, units
from icsi_pipette.renders import design_plots
from icsi_pipette.sim import environment, holder, optimise
from icsi_pipette.sim import run as run_

CASES = ("fig6_mercury", "fig5_mercury")
KINDS = ("zv", "zvd", "ei")
RESIDUAL_PERIODS = 2.0
FEEDBACK_CASES = ("fig6_mercury", "fig6_empty")
GAINS = (0.1, 0.3, 1.0, 3.0)
QUICK_GAINS = (0.3,)
PLANT_ERRORS = (-0.2, 0.0, 0.2)


def _metrics(case, tr) -> dict:
    """sim/optimise.py `metrics` under the study's names (peak_deflection_m -> peak_relative_m), with
    the shoulder's residual RMS (the same window and formula applied to b) and F_s,max for a spring tip."""
    t, w, b = tr.t_star, tr.w_star, tr.base_star
    m = optimise.metrics(case, t, w, b, RESIDUAL_PERIODS)
    out = {"peak_relative_m": m["peak_deflection_m"], "peak_tip_m": m["peak_tip_m"],
           "residual_rms_m": m["residual_rms_m"],
           "shoulder_residual_rms_m": optimise.metrics(case, t, b, b, RESIDUAL_PERIODS)["residual_rms_m"]}
    if m["shear_force_n"] is not None:  # a spring tip
        out["shear_force_n"] = m["shear_force_n"]
    return out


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
            tr = holder.trace(case, pulse_train=shaping.pulse_train(case.pulse, sh))
            m = _metrics(case, tr)
            row = {"shaper": kind, "frequency_error": float(e), **m,
                   "predicted_residual": shaping.residual(sh.times, sh.amplitudes, wn, zeta),
                   "duration_us": float(units.seconds(case, sh.duration)) * 1e6,
                   "centroid_delay_us": float(units.seconds(case, sh.centroid)) * 1e6}
            for k in m:
                row[f"{k}_ratio"] = m[k] / base[k] if base[k] else None
            rows.append(row)
    return {"case": case_name, "holder": {"frequency_hz": float(units.hertz(case, 2 * math.pi * h.frequency_star)),
                                          "mass_kg": h.mass_kg, "damping_ratio": zeta,
                                          "pulse": f"{case.pulse.shape}, {units.seconds(case, case.pulse.width_star) * 1e6:.3g} us"},
            "unshaped": base, "rows": rows}

def plant(case, error: float):
    """The case on its (default) holder with the frequency off by `error`: f_h (1 + e) at the nominal
    holder stiffness k_h (M_h scaled by k_h / ((2 pi f_h (1 + e))^2 + eps_h^2), eps_h kept) and the nominal
    pulse's axial peak force (the same piezo pulse; the shoulder amplitude then scales ~ (1 + e))."""
    case = holder.with_default_holder(case)
    if error == 0.0:
        return case
    c_nom, _, des, _, _, scale = holder.load(case, segments=None, linear=run_.kinematics_linear(case, None))
    h = c_nom.holder
    f1 = h.frequency_star * (1.0 + error)
    ratio = h.stiffness_star / ((2 * math.pi * f1) ** 2 + h.decay_star ** 2) / h.mass_ratio
    h1 = dataclasses.replace(h, frequency_star=f1, mass_ratio=h.mass_ratio * ratio,
                             mass_kg=None if h.mass_kg is None else h.mass_kg * ratio)
    p1 = dataclasses.replace(c_nom.pulse, peak_force_star=des.peak_force / scale, peak_force_n=None)
    return c_nom.replace(holder=h1, pulse=p1)


def velocity_feedback(case, gain: float) -> dict[str, Any]:
    """One episode of sim/environment.py (control = "holder") with action = clip(-gain x base_velocity,
    -1, 1) from the current observation. Returns the trace (t_star, w_star, base_star: the observations
    tip_deflection and base_position), membrane_force_n (spring tip), the action history, the peak holder
    force [N] and the fraction of saturated steps."""
    env = environment.environment(case, control="holder")
    ts = env.reset()
    obs, actions = [ts.observation], []
    while not ts.last():
        a = float(np.clip(-gain * float(ts.observation["base_velocity"]), -1.0, 1.0))
        actions.append(a)
        ts = env.step(np.array([a]))
        obs.append(ts.observation)
    series = {k: np.array([float(o[k]) for o in obs]) for k in ("tip_deflection", "base_position", "base_velocity")}
    t = env.task.case.time_grid()[: len(obs)]
    act = np.array(actions)
    unit_n = env.task.force_unit_newtons
    out = {"t_star": t, "w_star": series["tip_deflection"], "base_star": series["base_position"],
           "base_velocity": series["base_velocity"], "actions": act,
           "peak_holder_force_n": float(np.max(np.abs(act)) * unit_n) if unit_n is not None and act.size else None,
           "saturated_fraction": float(np.mean(np.abs(act) >= 1.0)) if act.size else 0.0}
    if "membrane_force_n" in obs[0]:
        out["membrane_force_n"] = np.array([float(o["membrane_force_n"]) for o in obs])
    return out


def feedback(case_name: str, gains=GAINS, errors=PLANT_ERRORS, *, case=None, reference: dict | None = None,
             traces: dict | None = None) -> dict[str, Any]:
    """Rows {control: none | zvd | velocity, gain, plant_error, metrics, ratios to the unshaped run on the
    same holder (`_ratio`) and to `reference` (mercury's unshaped nominal metrics; `_vs_mercury`), peak
    holder force, saturated fraction}. case: the case itself (default casefile.load(case_name)).
    traces: if a dict, the nominal runs' (t_star, w - b) are put in it by label."""
    nominal = holder.with_default_holder(case if case is not None else casefile.load(case_name))
    zvd = shaping.for_holder("zvd", nominal.holder)  # designed for the nominal f_h
    rows = []
    for e in errors:
        c = plant(nominal, float(e))
        runs = [("none", 0.0, holder.trace(c)),
                ("zvd", 0.0, holder.trace(c, pulse_train=shaping.pulse_train(c.pulse, zvd)))]
        base = _metrics(c, runs[0][2])
        for control, g, tr in runs + [("velocity", float(g), None) for g in gains]:
            extra = {"peak_holder_force_n": 0.0, "saturated_fraction": 0.0}
            if tr is None:
                fb = velocity_feedback(c, g)
                tr = types.SimpleNamespace(t_star=fb["t_star"], w_star=fb["w_star"], base_star=fb["base_star"])
                extra = {"peak_holder_force_n": fb["peak_holder_force_n"], "saturated_fraction": fb["saturated_fraction"]}
            m = _metrics(c, tr)
            row = {"control": control, "gain": g, "plant_error": float(e), **m, **extra}
            for k in m:
                row[f"{k}_ratio"] = m[k] / base[k] if base[k] else None
                if reference is not None and reference.get(k):
                    row[f"{k}_vs_mercury"] = m[k] / reference[k]
            rows.append(row)
            if traces is not None and e == 0.0:
                label = "unshaped" if control == "none" else "ZVD" if control == "zvd" else f"velocity g = {g:g}"
                traces[label] = (np.asarray(tr.t_star), np.asarray(tr.w_star) - np.asarray(tr.base_star))
    h = nominal.holder
    return {"case": case_name, "gains": [float(g) for g in gains], "plant_errors": [float(e) for e in errors],
            "holder": {"frequency_hz": float(units.hertz(nominal, 2 * math.pi * h.frequency_star)),
                       "mass_kg": h.mass_kg, "stiffness_n_per_m": _stiffness_n_per_m(nominal)},
            "rows": rows}


def _stiffness_n_per_m(case) -> float | None:
    h = case.holder
    if case.physical is None or h.mass_kg is None:
        return None
    w = 2 * math.pi * h.frequency_star * case.physical.frequency
    return h.mass_kg * (w * w + (h.decay_star * case.physical.frequency) ** 2)


def _feedback_study(out: pathlib.Path, gains) -> dict[str, Any]:
    traces: dict[str, Any] = {}
    res: dict[str, Any] = {}
    mercury = None
    for name in FEEDBACK_CASES:
        r = feedback(name, gains, PLANT_ERRORS, reference=mercury, traces=traces if name == FEEDBACK_CASES[0] else None)
        if mercury is None:  # the first case is mercury's: its unshaped nominal run is the baseline
            mercury = {k: v for k, v in next(x for x in r["rows"] if x["control"] == "none" and x["plant_error"] == 0.0
                                             ).items() if k.endswith("_m") or k.endswith("_n")}
            for row in r["rows"]:
                for k in mercury:
                    if mercury[k]:
                        row[f"{k}_vs_mercury"] = row[k] / mercury[k]
        res[name] = r
    png = out / "shaping_feedback.png"
    a0_um = float(units.metres(holder.with_default_holder(casefile.load(FEEDBACK_CASES[0])), 1.0)) * 1e6
    t_ms = 1e3 / float(casefile.load(FEEDBACK_CASES[0]).physical.frequency)
    design_plots.feedback(png, {k: (t * t_ms, d * a0_um) for k, (t, d) in traces.items()}, res[FEEDBACK_CASES[0]]["rows"],
                          title="fig6_mercury: velocity feedback on the holder (dm_control environment) vs ZVD")
    return {"cases": res, "mercury": mercury, "figure": str(png)}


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
    summary["feedback"] = _feedback_study(out, QUICK_GAINS if quick else GAINS)
    write_text(out / "shaping.md", markdown(summary))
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
    if "feedback" in summary:
        lines += feedback_markdown(summary["feedback"])
    return "\n".join(lines)


def feedback_markdown(fb: dict[str, Any]) -> list[str]:
    """The active-damping tables: one per case, every holder frequency error."""
    m = fb["mercury"]
    lines = ["## Velocity feedback on the holder (dm_control environment, control = holder)", "",
             "Action = clip(-g x base_velocity, -1, 1) [k_h a0], base_velocity in a0 f0: a damper g k_h / f0 on the "
             "holder, saturating at k_h a0. ZVD: designed for the nominal f_h. Plant error e: the holder at f_h (1 + e) "
             "with the nominal stiffness k_h and the same axial pulse; ratios to the unshaped run on the same holder. "
             f"Mercury baseline (fig6_mercury, unshaped, nominal): peak deflection (rel. to base) = {m['peak_relative_m'] * 1e6:.3f} um, "
             f"F_s,max = {m['shear_force_n'] * 1e6:.3f} uN, residual RMS = {m['residual_rms_m'] * 1e6:.3f} um.", ""]
    for name, c in fb["cases"].items():
        h = c["holder"]
        lines += [f"### {name}", "", f"Holder {h['frequency_hz']:.0f} Hz, M_h = {h['mass_kg']:g} kg, "
                  f"k_h = {h['stiffness_n_per_m']:.4g} N/m; g = 1 is a damper of k_h / f0 = "
                  f"{h['stiffness_n_per_m'] / h['frequency_hz']:.4g} N s/m (f0 = f_h here).", "",
                  "| control | e | peak deflection (rel. to base) [um] | ratio | F_s,max [uN] | ratio | residual RMS [um] | ratio "
                  "| shoulder RMS ratio | / mercury: peak, F_s,max, residual | peak holder force [mN] | saturated |",
                  "| --- " * 12 + "|"]
        for r in c["rows"]:
            label = "unshaped" if r["control"] == "none" else "ZVD" if r["control"] == "zvd" else f"velocity g = {r['gain']:g}"
            vs = ", ".join(f"{r[k + '_vs_mercury']:.3g}" for k in ("peak_relative_m", "shear_force_n", "residual_rms_m"))
            lines.append("| " + " | ".join([
                label, f"{round(100 * r['plant_error']) or 0:+d} %", f"{r['peak_relative_m'] * 1e6:.3f}",
                f"{r['peak_relative_m_ratio']:.3f}", f"{r['shear_force_n'] * 1e6:.3f}", f"{r['shear_force_n_ratio']:.3f}",
                f"{r['residual_rms_m'] * 1e6:.3g}", f"{r['residual_rms_m_ratio']:.3g}", f"{r['shoulder_residual_rms_m_ratio']:.3g}",
                vs, f"{r['peak_holder_force_n'] * 1e3:.3g}", f"{100 * r['saturated_fraction']:.1f} %"]) + " |")
        lines.append("")
    return lines
