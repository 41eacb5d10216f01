"""The compiled drag against MuJoCo's inertia-box drag: microseconds per mj_step (docs/MUJOCO.md section 3).

    .venv/bin/python bench/bench_drag.py [--steps 20000] [--repeat 3]

For chains of several N (the Fig. 7(a) points whose automatic design gives them), the same model
built three ways: inertia-box drag, the plugin, and no drag at all (the floor). Min of `repeat`
runs of `steps` steps from the same moving state, interleaved, so the host's load hits all alike.
"""

from __future__ import annotations

import argparse
import time

import mujoco

from icsi_pipette.sim import chain_design, physics, plugin, sweep


def _us_per_step(model: mujoco.MjModel, steps: int) -> float:
    data = mujoco.MjData(model)
    data.qvel[:] = 1e-3
    t0 = time.perf_counter()
    mujoco.mj_step(model, data, steps)
    return 1e6 * (time.perf_counter() - t0) / steps


def run(*, steps: int = 20000, repeat: int = 3, points: tuple[int, ...] = (0, 15, 17, 19)) -> list[dict]:
    """One row per Fig. 7(a) point: N, k_L and us/step for box, plugin and no drag (min of repeat)."""
    if not plugin.available():
        raise SystemExit(f"bench_drag: the compiled drag is unavailable: {plugin.status()}")
    pts = sweep.load("fig7a").points
    rows = []
    for index in points:
        c = pts[index].case
        des = chain_design.design(c)
        models = {"box": physics.load(c, des, native=False).model.ptr,
                  "plugin": physics.load(c, des, native=True).model.ptr,
                  "none": physics.load(c, des, native=False).model.ptr}
        models["none"].opt.viscosity = 0.0
        t = {k: [] for k in models}
        for _ in range(repeat):
            for k, m in models.items():
                t[k].append(_us_per_step(m, steps))
        rows.append({"segments": des.segments, "k_L": pts[index].values["membrane.stiffness"],
                     **{k: min(v) for k, v in t.items()}})
    return rows


def table(rows: list[dict]) -> str:
    out = ["| N | point | inertia-box [us/step] | plugin [us/step] | no drag [us/step] | plugin / box |",
           "| --- | --- | --- | --- | --- | --- |"]
    out += [f"| {r['segments']} | fig7a k_L = {r['k_L']:.3g} N/m | {r['box']:.1f} | {r['plugin']:.1f} | "
            f"{r['none']:.1f} | {r['plugin'] / r['box']:.2f} |" for r in rows]
    return "\n".join(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    print(table(run(steps=args.steps, repeat=args.repeat)))


if __name__ == "__main__":
    main()
