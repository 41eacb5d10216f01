"""Study of the tilt variant (docs/variants/tilt.md): `pipette study tilt --out DIR [--quick]`.

Baselines: fig6_empty / fig6_mercury (the paper's spring tip on the oolemma with its follower load,
in liquid). Sweep the membrane tilt alpha at azimuth beta = 45 deg for a few k_N / k_L with the
principal-axis analytic reference (compare/tilt.py); tip orbits (y vs z) of one tilted case and of an
eccentric base orbit (r = 0.2, psi = 90 deg, smooth onset), MuJoCo's 3D chain overlaid.
"""

from __future__ import annotations

import math
import pathlib
import time
from typing import Any

import numpy as np

from icsi_pipette.compare import analytic, tilt
from icsi_pipette.models import casefile
from icsi_pipette.models.params import Case

FILLS = ("empty", "mercury")
ALPHAS = (0.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0)
RATIOS = (1.0, 2.0, 5.0)  # k_N / k_L
AZIMUTH = 45.0
ORBIT_ALPHA = 30.0  # the tilted orbit: alpha [deg] at AZIMUTH with k_N = ORBIT_RATIO k_L
ORBIT_RATIO = 5.0
ECCENTRIC = {"out_of_plane": 0.2, "out_of_plane_phase_deg": 90.0, "onset": "smooth"}
ONSET_PERIODS = 0.5  # smooth onset time in forcing periods (eccentric orbit)
QUICK_OUTPUT = {"periods": 2.0, "samples": 1001}  # --quick: a third of the run, the same output step


def _tilted(fill: str, alpha: float, ratio: float, output: dict | None) -> Case:
    base = f"fig6_{fill}"
    k_l = casefile.load(base).physical.stiffness
    return tilt.variant(base, membrane={"tilt_deg": alpha, "tilt_azimuth_deg": AZIMUTH, "normal_stiffness": ratio * k_l},
                        output=output)


def _metrics(c: Case) -> dict[str, float]:
    r = tilt.solve(c, np.ones(1))
    wy, wz = r["w_y"][:, 0], r["w_z"][:, 0]
    dy, dz = wy - r["static_y"][0], wz - r["static_z"][0]
    f = tilt.shear_force(c, wy, wz)
    fs = tilt.shear_force(c, r["static_y"], r["static_z"])
    return {"peak_w_y": float(np.max(np.abs(wy))), "peak_w_z": float(np.max(np.abs(wz))),
            "peak_dynamic_w_y": float(np.max(np.abs(dy))), "dynamic_ratio_z_y": float(np.max(np.abs(dz)) / np.max(np.abs(dy))),
            "static_tip": float(r["meta"]["static_tip"]), "peak_F_N": float(np.max(f["magnitude"])),
            "peak_F_y_N": float(np.max(np.abs(f["y"]))), "peak_F_z_N": float(np.max(np.abs(f["z"]))),
            "static_F_N": float(fs["magnitude"][0]), "dead_load_N": float(f["dead_load"])}


def _orbit(c: Case) -> dict[str, Any]:
    from icsi_pipette.sim import run  # MuJoCo loads only here

    r = tilt.solve(c, np.ones(1))
    t0 = time.perf_counter()
    mj = run.simulate(c, stations=(1.0,), linear=True, progress=False)
    wall = time.perf_counter() - t0
    peak = float(max(np.max(np.abs(r["w_y"])), np.max(np.abs(r["w_z"]))))
    e_max = float(max(np.max(np.abs(mj.w_star[:, 0] - r["w_y"][:, 0])),
                      np.max(np.abs(mj.w_z_star[:, 0] - r["w_z"][:, 0]))) / peak)
    return {"t": r["t_star"], "ref_y": r["w_y"][:, 0], "ref_z": r["w_z"][:, 0], "mj_y": mj.w_star[:, 0],
            "mj_z": mj.w_z_star[:, 0], "base_y": r["base_y"], "base_z": r["base_z"], "e_max": e_max,
            "segments": mj.meta["segments"], "wall_s": wall}


def compute(*, quick: bool = False) -> dict[str, Any]:
    t0 = time.perf_counter()
    fills = FILLS[:1] if quick else FILLS
    alphas = (0.0, 60.0) if quick else ALPHAS
    ratios = (5.0,) if quick else RATIOS
    output = QUICK_OUTPUT if quick else None
    sweep = {f: {q: [_metrics(_tilted(f, a, q, output)) for a in alphas] for q in ratios} for f in fills}
    baseline = {}
    orbits = {}
    for f in fills:
        c = tilt.variant(f"fig6_{f}", output=output)  # no tilt keys: the planar fig6 case
        peak = float(np.max(np.abs(analytic.trace(c).w_star)))
        baseline[f] = {"peak_w_y": peak, "peak_F_N": float(c.physical.stiffness * c.physical.amplitude * peak)}
        f0 = c.physical.frequency
        orbits[f"{f}_tilted"] = _orbit(_tilted(f, ORBIT_ALPHA, ORBIT_RATIO, output))
        orbits[f"{f}_eccentric"] = _orbit(tilt.variant(f"fig6_{f}", output=output,
                                                       excitation={**ECCENTRIC, "onset_time": ONSET_PERIODS / f0}))
    return {"alphas": alphas, "ratios": ratios, "fills": fills, "sweep": sweep, "baseline": baseline,
            "orbits": orbits, "wall_s": time.perf_counter() - t0}


def summary(data: dict[str, Any]) -> dict[str, Any]:
    return {"alphas_deg": list(data["alphas"]), "azimuth_deg": AZIMUTH, "normal_ratios": list(data["ratios"]),
            "baseline": data["baseline"], "sweep": data["sweep"],
            "orbits": {k: {"e_max_mujoco_vs_reference": v["e_max"], "segments": v["segments"],
                           "mujoco_wall_s": v["wall_s"], "peak_w_y": float(np.max(np.abs(v["ref_y"]))),
                           "peak_w_z": float(np.max(np.abs(v["ref_z"])))} for k, v in data["orbits"].items()},
            "wall_s": data["wall_s"]}


def plot(data: dict[str, Any], path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from icsi_pipette.io import atomic_write

    fills, alphas = data["fills"], np.array(data["alphas"])
    fig, ax = plt.subplots(2, 3, figsize=(11, 6.5))
    styles = {"empty": "-", "mercury": "--"}
    for f in fills:
        for q in data["ratios"]:
            rows = data["sweep"][f][q]
            lab = f"{f}, k_N/k_L = {q:g}"
            ax[0, 0].plot(alphas, [r["dynamic_ratio_z_y"] for r in rows], styles[f], marker="o", ms=3, label=lab)
            ax[0, 1].plot(alphas, [r["peak_dynamic_w_y"] for r in rows], styles[f], marker="o", ms=3, label=lab)
            ax[0, 2].plot(alphas, [r["peak_F_N"] * 1e6 for r in rows], styles[f], marker="o", ms=3, label=lab)
        rows = data["sweep"][f][data["ratios"][-1]]
        ax[0, 2].plot(alphas, [r["static_F_N"] * 1e6 for r in rows], styles[f], color="k", lw=1,
                      label=f"{f}: static part (k_N/k_L = {data['ratios'][-1]:g})")
        ax[0, 1].axhline(data["baseline"][f]["peak_w_y"], color="grey", ls=styles[f], lw=0.8)
        ax[0, 2].axhline(data["baseline"][f]["peak_F_N"] * 1e6, color="grey", ls=styles[f], lw=0.8)
    for a, title, ylabel in ((ax[0, 0], "out-of-plane / in-plane tip amplitude", "max|dw_z(1)| / max|dw_y(1)|"),
                             (ax[0, 1], "in-plane tip amplitude (grey: planar)", "max|dw_y(1)| / a0"),
                             (ax[0, 2], "peak |K u(1)| (black: static, grey: planar)", "shear force [uN]")):
        a.set_title(title, fontsize=9)
        a.set_ylabel(ylabel)
        a.set_xlabel(f"membrane tilt alpha [deg], beta = {AZIMUTH:g} deg")
        a.grid(alpha=0.3)
    ax[0, 0].text(0.02, 0.97, "dw = w - static offset", transform=ax[0, 0].transAxes, fontsize=7, va="top")
    ax[0, 0].legend(fontsize=7)
    ax[0, 2].legend(fontsize=6)
    f = fills[0]
    for k, (key, title) in enumerate(((f"{f}_tilted", f"fig6_{f}: alpha {ORBIT_ALPHA:g}, beta {AZIMUTH:g}, "
                                                      f"k_N = {ORBIT_RATIO:g} k_L"),
                                      (f"{f}_eccentric", f"fig6_{f}: base orbit r 0.2, psi 90 deg (smooth)"))):
        o = data["orbits"][key]
        a = ax[1, k]
        a.plot(o["ref_y"], o["ref_z"], "k-", lw=1.2, label="principal-axis reference")
        a.plot(o["mj_y"], o["mj_z"], "r:", lw=1.2, label=f"MuJoCo 3D chain N={o['segments']} (e_max {o['e_max']:.2%})")
        if k == 1:
            a.plot(o["base_y"], o["base_z"], color="0.6", lw=0.8, label="shoulder orbit")
        a.set_xlabel("w_y(1) / a0")
        a.set_ylabel("w_z(1) / a0")
        a.set_title(title, fontsize=9)
        a.set_aspect("equal", adjustable="datalim")
        a.legend(fontsize=7)
        a.grid(alpha=0.3)
    o = data["orbits"][f"{f}_tilted"]
    a = ax[1, 2]
    a.plot(o["t"], o["ref_y"], "k-", lw=1, label="w_y reference")
    a.plot(o["t"], o["mj_y"], "r:", lw=1.2, label="w_y MuJoCo")
    a.plot(o["t"], o["ref_z"], "b-", lw=1, label="w_z reference")
    a.plot(o["t"], o["mj_z"], "m:", lw=1.2, label="w_z MuJoCo")
    a.set_xlabel("t* = f0 t")
    a.set_ylabel("tip deflection / a0")
    a.set_title("tilted case: tip traces", fontsize=9)
    a.legend(fontsize=7)
    a.grid(alpha=0.3)
    fig.tight_layout()
    import io

    from PIL import Image

    buf = io.BytesIO()
    fig.savefig(buf, dpi=100, format="png")
    plt.close(fig)
    img = Image.open(buf).convert("RGB").quantize(colors=64)  # a palette PNG: the committed figure stays < 150 kB
    atomic_write(path, lambda tmp: img.save(tmp, format="PNG", optimize=True))


def run(out_dir: pathlib.Path, *, quick: bool = False) -> dict[str, Any]:
    """Compute, write out_dir/variant_tilt.png, return the summary (JSON-able)."""
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    data = compute(quick=quick)
    png = out / "variant_tilt.png"
    plot(data, png)
    return {**summary(data), "figures": [str(png)], "quick": quick}
