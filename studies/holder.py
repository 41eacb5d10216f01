"""The holder study (docs/HOLDER.md): figures docs/img/holder_*.png and a JSON summary.

    python -m icsi_pipette.studies.holder --out docs/img      # or: pipette holder-study

(1) negligible pipette: the shoulder is the decaying sine; (2) the prescribed-base assumption
against the holder-to-tip mass ratio, with the tip's first resonance away from and at f0;
(3) the pulse's width and shape. Numbers come from sim/holder.py (MuJoCo, linear kinematics so
the holder effect is not mixed with the chain's geometric nonlinearity).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import pathlib
import time
import tomllib

import numpy as np

from icsi_pipette.models import casefile
from icsi_pipette.models.params import Case, Pulse
from icsi_pipette.sim import holder as sim_holder

RATIOS = tuple(float(10**k) for k in np.arange(1.0, 6.01, 0.5))  # 1e1 .. 1e6
WIDTHS = (0.0, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9, 1.1, 1.3, 1.6, 2.0)  # holder periods (f_h = f0)
SHAPES = ("rectangular", "half_sine", "gaussian")
K1 = 1.8751040687119611  # first cantilever wavenumber: omega_1 = sqrt(lam) K1^2


def resonant(c: Case) -> Case:
    """c with lam tuned so that the free tip's first mode sits at f0 (omega_1* = 2 pi)."""
    lam = (2 * math.pi / K1**2) ** 2
    return c.replace(groups=dataclasses.replace(c.groups, lam=lam), name=f"{c.name}_resonant")


DEFAULT_PULSE_CASES = ("fig4_empty", "fig4_mercury", "fig5_empty", "fig5_mercury", "fig6_empty", "fig6_mercury")


def with_defaults(name: str) -> Case:
    """The bundled physical case with empty [holder] and [pulse] tables: the documented defaults."""
    path = casefile.resolve(name)
    data = tomllib.loads(path.read_text()) | {"holder": {}, "pulse": {}}
    return casefile.from_dict(data, where=str(path), name=name, base_dir=path.parent)


def study_cases() -> list[Case]:
    m4, m5 = casefile.load("fig4_mercury"), casefile.load("fig5_mercury")
    return [m5, m4, casefile.load("fig5_empty"), casefile.load("fig4_empty"), resonant(m5), resonant(m4)]


def compute(*, ratios=RATIOS, widths=WIDTHS, shapes=SHAPES) -> dict:
    """All the study's numbers and the traces the figures draw (plain lists/arrays)."""
    t0 = time.perf_counter()
    m5 = casefile.load("fig5_mercury")
    out: dict = {"cases": {}, "traces": {}}
    # (1) negligible pipette, ideal impulse and the default pulse (half-sine, f0 x 10 us)
    shoulder = {}
    for label, c in (("impulse", sim_holder.with_holder(m5, mass_ratio=1e8)),
                     ("half_sine_10us", sim_holder.with_holder(m5, mass_ratio=1e8, shape="half_sine", width_star=0.06))):
        r = sim_holder.simulate(c, linear=True)
        fit = sim_holder.fit_decaying_sine(r.t_star, r.base_star, t_from=c.pulse.width_star + 0.05)
        shoulder[label] = {"fit": fit, "t_star": r.t_star, "base_star": r.base_star, "t0": r.design.t0}
    out["shoulder"] = shoulder
    # (2) mass ratio, resonance
    for c in study_cases():
        rows = sim_holder.mass_ratio_study(c, ratios)
        s = complex(-c.groups.eta, 2 * math.pi)
        m_app = sim_holder.apparent_mass(c, s)
        load = (s * s + c.groups.kappa * s) * m_app / (s * s)
        big = [r for r in rows if math.isfinite(r["mass_ratio"]) and 1e3 <= r["mass_ratio"] <= 1e4]
        out["cases"][c.name] = {
            "lam": c.groups.lam, "kappa": c.groups.kappa, "omega_1": math.sqrt(c.groups.lam) * K1**2,
            "apparent_mass_re": m_app.real, "apparent_mass_im": m_app.imag, "reaction_load_abs": abs(load),
            "rows": rows, "ratio_below_1pct": sim_holder.threshold_ratio(rows),
            "ratio_below_1pct_vs_analytic": sim_holder.threshold_ratio(rows, key="e_max_analytic"),
            "e_max_times_ratio": float(np.median([r["e_max_prescribed"] * r["mass_ratio"] for r in big])),
        }
    for c in (m5, resonant(m5)):
        tr = {}
        for mu in (10.0, 100.0, 1000.0):
            t = sim_holder.trace(sim_holder.with_holder(c, mass_ratio=mu), linear=True)
            tr[f"{mu:g}"] = {"w_star": t.w_star, "base_star": t.base_star}
        from icsi_pipette.compare import analytic

        a = analytic.trace(c)
        tr["prescribed"] = {"w_star": a.w_star, "base_star": a.base_star}
        out["traces"][c.name] = {"t_star": a.t_star, **tr}
    # (3) pulse width and shape, same lateral impulse; the physical defaults against the impulsive start
    out["pulse"] = sim_holder.pulse_study(m5, widths, shapes=shapes)
    out["default_pulse"] = [sim_holder.finite_pulse_study(with_defaults(n)) for n in DEFAULT_PULSE_CASES]
    out["wall_s"] = time.perf_counter() - t0
    return out


def summary(data: dict) -> dict:
    """The JSON-able numbers (no traces)."""
    return {
        "shoulder": {k: {"fit": v["fit"], "t0_design": v["t0"]} for k, v in data["shoulder"].items()},
        "cases": data["cases"], "pulse": data["pulse"], "default_pulse": data["default_pulse"],
        "wall_s": data["wall_s"],
    }


def _save(fig, path: str | pathlib.Path) -> None:
    from icsi_pipette.io import atomic_write

    import matplotlib.pyplot as plt

    atomic_write(path, lambda tmp: fig.savefig(tmp, dpi=110, format="png"))
    plt.close(fig)


def plot(data: dict, out_dir: str | pathlib.Path) -> list[str]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    files = []

    fig, ax = plt.subplots(2, 1, figsize=(7, 5), sharex=True, gridspec_kw={"height_ratios": [3, 1]})
    m5 = casefile.load("fig5_mercury")
    for label, v in data["shoulder"].items():
        t = v["t_star"]
        ideal = m5.base(t - v["t0"]) * (t >= v["t0"])
        ax[0].plot(t, v["base_star"], label=f"holder, {label.replace('_', ' ')}")
        ax[1].semilogy(t[t > 0.1], np.abs(v["base_star"] - ideal)[t > 0.1] + 1e-16, label=label)
    ax[0].plot(t, m5.base(t), "k:", lw=1, label="paper: e^{-eta t} sin 2 pi t")
    ax[0].set_ylabel("shoulder w*(0,t) = y_h / a0")
    ax[0].legend(fontsize=8)
    ax[1].set_ylabel("|y - ideal(t - t0)|")
    ax[1].set_xlabel("t* = f0 t")
    fig.suptitle("Holder with a negligible pipette (M_h = 1e8 rhoA L)")
    fig.tight_layout()
    files.append(str(out / "holder_shoulder.png"))
    _save(fig, files[-1])

    fig, ax = plt.subplots(figsize=(7, 4.5))
    for name, v in data["cases"].items():
        rows = [r for r in v["rows"] if math.isfinite(r["mass_ratio"])]
        mu = [r["mass_ratio"] for r in rows]
        (line,) = ax.loglog(mu, [r["e_max_prescribed"] for r in rows], "o-", ms=3,
                            label=f"{name} (omega_1 = {v['omega_1']:.2f})")
        ax.loglog(mu, [r["e_max_analytic"] for r in rows], "--", color=line.get_color(), lw=0.8)
    ax.axhline(0.01, color="k", lw=0.8)
    ax.set_xlabel("holder-to-tip mass ratio M_h / (rhoA L)")
    ax.set_ylabel("tip e_max vs prescribed base")
    ax.set_title("solid: vs the prescribed-base MuJoCo chain; dashed: vs compare/analytic.py", fontsize=9)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    files.append(str(out / "holder_mass_ratio.png"))
    _save(fig, files[-1])

    fig, axs = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
    for ax, (name, v) in zip(axs, data["traces"].items()):
        t = v["t_star"]
        ax.plot(t, v["prescribed"]["w_star"], "k", lw=1.5, label="prescribed base (analytic)")
        for key in ("1000", "100", "10"):
            ax.plot(t, v[key]["w_star"], lw=1, label=f"holder, M_h/rhoA L = {key}")
        ax.set_ylabel("tip w*(1, t)")
        ax.set_title(name, fontsize=9)
        ax.legend(fontsize=7)
    axs[-1].set_xlabel("t* = f0 t")
    fig.tight_layout()
    files.append(str(out / "holder_traces.png"))
    _save(fig, files[-1])

    fig, ax = plt.subplots(2, 1, figsize=(7, 5.5), sharex=True)
    from icsi_pipette.models import holder as holder_mod

    s = complex(-m5.groups.eta, 2 * math.pi)
    fine = np.linspace(0.0, max(WIDTHS), 401)

    def centred(phase, w):  # arg F relative to the pulse centre (w / 2): ~0 or pi for symmetric pulses
        return np.angle(np.exp(1j * (np.asarray(phase) + math.pi * np.asarray(w))))

    for shape in SHAPES:
        rows = [r for r in data["pulse"] if r["shape"] == shape]
        w = np.array([r["width_periods"] for r in rows])
        f = np.array([holder_mod.spectral_factor(Pulse(shape=shape, width_star=x, repetition_star=1e-3,
                                                             amplitude_star=1.0), s) for x in fine])
        (line,) = ax[0].plot(w, [r["gain"] for r in rows], "o", ms=4, label=f"{shape} (MuJoCo)")
        ax[0].plot(fine, np.abs(f), "-", color=line.get_color(), lw=1)
        ax[1].plot(w, centred([r["phase"] for r in rows], w), "o", ms=4, color=line.get_color())
        ax[1].plot(fine, centred(np.angle(f), fine), "-", color=line.get_color(), lw=1)
    ax[0].set_ylabel("|F|: amplitude / ideal impulse's")
    ax[0].legend(fontsize=8)
    ax[0].set_title("same lateral impulse; lines: F(s) = int p e^{-st} / int p", fontsize=9)
    ax[1].set_ylabel("arg F + w tau / 2 [rad]")
    ax[1].set_xlabel("pulse width / holder period")
    fig.tight_layout()
    files.append(str(out / "holder_pulse.png"))
    _save(fig, files[-1])
    return files


def write(out_dir: str | pathlib.Path, *, summary_path: str | pathlib.Path | None = None) -> dict:
    """Compute, plot into out_dir, and write the JSON summary (default out_dir/holder_summary.json)."""
    from icsi_pipette.io import atomic_write

    data = compute()
    files = plot(data, out_dir)
    summ = summary(data) | {"figures": files}
    path = pathlib.Path(summary_path) if summary_path else pathlib.Path(out_dir) / "holder_summary.json"

    def dump(tmp: str) -> None:
        with open(tmp, "w") as fh:
            json.dump(summ, fh, indent=1, default=lambda x: None if x is None else float(x))

    atomic_write(path, dump)
    return {"figures": files, "summary": str(path), "wall_s": data["wall_s"],
            "ratio_below_1pct": {k: v["ratio_below_1pct"] for k, v in data["cases"].items()}}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="docs/img")
    ap.add_argument("--summary", default=None)
    args = ap.parse_args(argv)
    print(json.dumps(write(args.out, summary_path=args.summary), indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
