"""Where the animation's motion comes from: the simulated joint history of the pipette model.

`joint_history(case, t_star)` runs the case's MuJoCo model (sim/run.py qpos_history) and returns
every joint's value at the frame times, with the pipette spec the scene attaches;
`holder_joint_history` the same through the holder's dynamics (sim/holder.py qpos_history). The physics is not changed for display (magnification
happens in renders/video.py).
"""

from __future__ import annotations

from typing import Callable

import mujoco
import numpy as np

from icsi_pipette.errors import PipetteError
from icsi_pipette.models import pipette
from icsi_pipette.models.params import Case, planar_only
from icsi_pipette.sim import holder, run


def simulate_qpos(case: Case, *, segments: int | None = None
                  ) -> tuple[mujoco.MjSpec, np.ndarray, np.ndarray, list[str], list[int]]:
    """Roll the case's model out over its periods.

    Returns (the pipette spec of the design with the inertia-box drag (models/pipette.py build),
    t (S+1,) model time = t*, qpos (S+1, nq), joint names (J,), qpos addresses (J,)).
    """
    planar_only(case, "render")
    if case.drag is not None:
        raise PipetteError(f"render: {case.name}: nonlinear drag is not rendered; use pipette trace --method mujoco")
    des, t, qpos, joints = run.qpos_history(case, segments=segments)
    return pipette.build(case, des), t, qpos, list(joints), list(joints.values())


def joint_history(case: Case, t_star: np.ndarray, *, segments: int | None = None
                  ) -> tuple[dict[str, np.ndarray], mujoco.MjSpec]:
    """({joint name: (T,)} at the frame times t_star (T,), linear interpolation between steps;
    the pipette spec of the simulated design, with the inertia-box drag the scene attaches)."""
    spec, t, q, names, adr = simulate_qpos(case, segments=segments)
    return _at(t_star, t, q, dict(zip(names, adr))), spec


def holder_joint_history(case: Case, t_star: np.ndarray, *, segments: int | None = None,
                         pulse_train: Callable[[float, int, int], np.ndarray] | None = None
                         ) -> tuple[dict[str, np.ndarray], mujoco.MjSpec]:
    """As `joint_history`, driven through the holder by the case's pulse (or `pulse_train`, e.g. an
    input-shaped train: sim/holder.py simulate) instead of the prescribed base."""
    des, t, q, joints = holder.qpos_history(case, segments=segments, pulse_train=pulse_train)
    return _at(t_star, t, q, joints), pipette.build(holder.with_default_holder(case), des)


def _at(t_star: np.ndarray, t: np.ndarray, q: np.ndarray, joints: dict[str, int]) -> dict[str, np.ndarray]:
    """{joint name: (T,)} at t_star (T,) from every step's qpos (S+1, nq) at t (S+1,)."""
    t_star = np.clip(np.asarray(t_star, float), t[0], t[-1])
    return {n: np.interp(t_star, t, q[:, a]) for n, a in joints.items()}
