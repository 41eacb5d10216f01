"""A tiny stand-in for the pipette model (tests only): the names of MUJOCO.md, odd axes on purpose.

The chain runs along +z with the slider along +x, so the scene's axis detection is exercised.
"""

from __future__ import annotations

import mujoco
import numpy as np


def standin_spec(segments: int = 6, radius: float = 0.0045) -> mujoco.MjSpec:
    spec = mujoco.MjSpec()
    spec.option.gravity = [0, 0, 0]
    holder = spec.worldbody.add_body(name="holder")
    holder.add_joint(name="base_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
    holder.add_geom(name="holder_geom", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.05, 0.05, 0.05], mass=100)
    parent, h = holder, 1.0 / segments
    for i in range(segments):
        b = parent.add_body(name=f"seg_{i}", pos=[0, 0, 0 if i == 0 else h])
        b.add_joint(name=f"hinge_{i}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0], stiffness=1.0)
        b.add_geom(name=f"seg_{i}_geom", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, 0, 0, h],
                   size=[radius, 0, 0], mass=h, contype=0, conaffinity=0)
        parent = b
    parent.add_site(name="tip", pos=[0, 0, h])
    spec.add_actuator(name="drive", target="base_slide", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    return spec


def standin_history(segments: int, t_star: np.ndarray, *, amplitude: float = 0.011) -> dict[str, np.ndarray]:
    """A plausible planar motion (base sine + first cantilever mode), {joint name: (T,)}.

    Sign: +hinge about +y turns +z toward +x, i.e. toward +base_slide.
    """
    x = (np.arange(segments) + 0.5) / segments
    k = 1.8751
    slope = k * (np.sinh(k * x) + np.sin(k * x) - 0.734 * (np.cosh(k * x) - np.cos(k * x)))  # X1'(x)
    rel = np.diff(np.concatenate([[0.0], slope / np.abs(slope).max()]))
    base = amplitude * np.sin(2 * np.pi * t_star)
    mode = 2 * amplitude * np.sin(2 * np.pi * t_star - 0.8)
    out = {"base_slide": base}
    for i in range(segments):
        out[f"hinge_{i}"] = mode * rel[i]
    return out
