"""Where the animation's motion comes from: the simulated joint history of the pipette model.

`joint_history(case, t_star)` runs the case's MuJoCo model (models/pipette.py) with the holder drive
of sim/drive.py through `mujoco.rollout` and returns every joint's value at the frame times.
It uses the same public pieces as sim/run.py (build_model, drive.controls, units); the physics is
not changed for display (magnification happens in renders/video.py).
"""

from __future__ import annotations

import math

import numpy as np


def simulate_qpos(case, *, segments: int | None = None) -> tuple[np.ndarray, np.ndarray, list[str], list[int]]:
    """Roll the case's model out over its periods.

    Returns (t (S+1,) model time = t*, qpos (S+1, nq), joint names (J,), qpos addresses (J,)).
    """
    import mujoco
    from mujoco import rollout

    from icsi_pipette.models import pipette, units
    from icsi_pipette.models.case import planar_only
    from icsi_pipette.sim import drive

    planar_only(case, "render")
    if case.drag is not None:
        from icsi_pipette.errors import PipetteError

        raise PipetteError(f"render: {case.name}: nonlinear drag is not rendered (the rollout here has no drag "
                           "hook); use pipette trace --method mujoco")

    model = pipette.build_model(case, segments=segments)
    data = mujoco.MjData(model)
    dt = float(model.opt.timestep)
    steps = int(math.ceil(case.periods / dt - 1e-9))
    _, servo = drive.drive_parameters(model)
    ctrl = np.zeros((1, steps, model.nu))
    ctrl[0, :, model.actuator("drive").id] = drive.controls(case.base, timestep=dt, steps=steps,
                                                            amplitude=units.units(case).amplitude,
                                                            servo_omega=servo)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    mujoco.mj_forward(model, data)
    x0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data, x0, spec)
    q0 = data.qpos.copy()  # before the rollout, which uses `data` as scratch
    state, _ = rollout.rollout(model, data, x0[None], ctrl, control_spec=mujoco.mjtState.mjSTATE_CTRL)
    # FULLPHYSICS = [time, qpos, qvel, ...] in mjtState order; the rollout's row k is the state after step k
    i_q = mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_TIME)
    q = np.vstack([q0[None], state[0, :, i_q:i_q + model.nq]])
    if not np.all(np.isfinite(q)):
        from icsi_pipette.errors import SimulationError

        raise SimulationError(f"{case.name}: the MuJoCo run diverged (non-finite joint values)")
    t = np.arange(steps + 1) * dt
    joints = [model.joint(j) for j in range(model.njnt)]
    return t, q, [j.name for j in joints], [int(j.qposadr[0]) for j in joints]


def joint_history(case, t_star: np.ndarray, *, segments: int | None = None) -> dict[str, np.ndarray]:
    """{joint name: (T,)} at the frame times t_star (T,), linear interpolation between steps."""
    t, q, names, adr = simulate_qpos(case, segments=segments)
    t_star = np.clip(np.asarray(t_star, float), t[0], t[-1])
    return {n: np.interp(t_star, t, q[:, a]) for n, a in zip(names, adr)}
