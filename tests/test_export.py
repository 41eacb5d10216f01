"""The playable MJCF (`pipette export-mjcf`, models/pipette.py export_mjcf = build + playable).

The exported file is stepped with `mujoco` alone (no project code) as a viewer user would: reset to
keyframe `plucked` and let it ring, or set the `drive` control (the base position) and watch the
holder and the tip go there. And the export is build's model plus exactly those elements.
"""

from __future__ import annotations

import difflib
import math
import re
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pytest

from icsi_pipette.compare import eigen
from icsi_pipette.models import casefile, pipette, units
from icsi_pipette.sim import chain_design


def _export(tmp_path, name, **changes):
    c = casefile.load(name)
    if changes:
        c = c.replace(changes)
    des = chain_design.design(c)
    path = tmp_path / "model.xml"
    xml = pipette.export_mjcf(c, des, path)
    return c, des, path, xml


def _ringing_frequency(t: np.ndarray, y: np.ndarray) -> float:
    """Angular frequency from the linearly interpolated zero crossings of y(t) (S,): pi / half period."""
    s = np.signbit(y)
    i = np.nonzero(s[:-1] != s[1:])[0]
    tz = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    return math.pi * (len(tz) - 1) / (tz[-1] - tz[0])


# fig4: in air (kappa = 0); fig6_mercury: in liquid, spring tip and follower load, underdamped (zeta_1 0.40)
@pytest.mark.parametrize("name", ["fig4_empty", "fig4_mercury", "fig6_mercury"])
def test_plucked_keyframe_rings_at_the_analytic_first_mode(tmp_path, name):
    c, _, path, _ = _export(tmp_path, name)
    mode = eigen.modes(c, count=1)[0]
    assert mode.state == "underdamped"
    expected = math.sqrt(mode.omega**2 - c.groups.kappa**2 / 4)

    model = mujoco.MjModel.from_xml_path(str(path))  # mujoco alone from here on
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("plucked").id)
    mujoco.mj_forward(model, data)
    a0 = units.units(c).amplitude
    tip = model.site("tip").id
    y0 = data.site_xpos[tip, 1]
    if c.groups.tip == "free":
        assert y0 == pytest.approx(pipette.PLUCK_AMPLITUDE * a0, rel=1e-3)  # small-angle scaling, 6-digit XML
    assert 0 < y0 <= pipette.PLUCK_AMPLITUDE * a0 * (1 + 1e-3)
    assert data.qpos[model.joint("base_slide").qposadr[0]] == 0 and not data.qvel.any() and not data.ctrl.any()

    periods = 8
    steps = int(periods * 2 * math.pi / expected / model.opt.timestep)
    y = np.empty(steps)
    for n in range(steps):
        mujoco.mj_step(model, data)
        y[n] = data.site_xpos[tip, 1]
    t = model.opt.timestep * np.arange(1, steps + 1)
    measured = _ringing_frequency(t, y)
    # measured 5.3e-5 (fig4_empty), 5.5e-5 (fig4_mercury), 1.9e-5 (fig6_mercury): the pre-warped calibration
    assert measured == pytest.approx(expected, rel=5e-4)  # inside the 1 %
    assert np.abs(data.qpos[model.joint("base_slide").qposadr[0]]) < 1e-3 * a0  # the servo holds the holder at 0


def test_constant_control_moves_the_holder_and_the_tip_follows(tmp_path):
    # fig5_empty: in liquid, an overdamped first mode, so the free tip settles onto the new base position
    c, _, path, _ = _export(tmp_path, "fig5_empty")
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    a0 = units.units(c).amplitude
    drive = model.actuator("drive")
    assert drive.ctrlrange == pytest.approx([-pipette.EXPORT_CONTROL_RANGE * a0, pipette.EXPORT_CONTROL_RANGE * a0],
                                            rel=1e-5)
    assert model.actuator_ctrllimited[drive.id]
    target = 2.0 * a0
    data.ctrl[drive.id] = target
    slide = model.joint("base_slide").qposadr[0]
    tip = model.site("tip").id
    dt = model.opt.timestep
    mujoco.mj_step(model, data, nstep=round(1.0 / dt))  # 20 servo time constants
    assert data.qpos[slide] == pytest.approx(target, rel=1e-2)
    mujoco.mj_step(model, data, nstep=round(7.0 / dt))
    assert data.qpos[slide] == pytest.approx(target, rel=1e-3)
    assert data.site_xpos[tip, 1] == pytest.approx(target, rel=1e-2)
    # the control is clamped to its range, as the viewer's slider is
    data.ctrl[drive.id] = 10 * a0
    mujoco.mj_step(model, data, nstep=round(1.0 / dt))
    assert data.qpos[slide] == pytest.approx(pipette.EXPORT_CONTROL_RANGE * a0, rel=1e-2)


def test_export_is_build_plus_the_play_elements(tmp_path):
    c, des, path, xml = _export(tmp_path, "fig6_mercury")
    built_xml = pipette.build(c, des).to_xml()
    assert units.describe(c) in built_xml  # build itself is untouched: its comment is still the units
    ET.fromstring(xml)  # well-formed XML: the comment holds no double hyphen

    # line by line: only the comment, <size nkey>, the drive and the keyframe differ
    changed = [line.strip() for line in difflib.unified_diff(built_xml.splitlines(), xml.splitlines(), lineterm="", n=0)
               if line[:1] in "+-" and not line.startswith(("+++", "---"))]
    head = xml[:xml.index("-->")]
    for line in changed:
        body = line[1:].strip()
        assert (body in built_xml[:built_xml.index("-->") + 3] or body in head + "-->" or body.startswith("<size nkey")
                or 'name="drive"' in body or body in ("<keyframe>", "</keyframe>") or body.startswith('<key name="plucked"')
                or body == ""), line
    assert "launch_from_path('model.xml')" in head and "plucked" in head and "Control slider drive" in head

    built = mujoco.MjModel.from_xml_string(built_xml)
    model = mujoco.MjModel.from_xml_path(str(path))
    for field in ("body_mass", "body_inertia", "body_ipos", "body_pos", "jnt_stiffness", "jnt_axis", "geom_size",
                  "actuator_biasprm", "actuator_gear", "actuator_trnid", "site_pos"):
        np.testing.assert_array_equal(getattr(model, field), getattr(built, field), err_msg=field)
    assert (model.opt.timestep, model.opt.viscosity, model.opt.integrator) == \
           (built.opt.timestep, built.opt.viscosity, built.opt.integrator)
    assert model.nsensor == built.nsensor and model.neq == built.neq and built.nkey == 0 and model.nkey == 1
    drive = model.actuator("drive").id
    gain = model.actuator_gainprm.copy()
    assert gain[drive, 0] == pytest.approx(pipette.SERVO_OMEGA**2 * built.actuator_gainprm[drive, 0])
    gain[drive, 0] = built.actuator_gainprm[drive, 0]
    np.testing.assert_array_equal(gain, built.actuator_gainprm)
    others = [i for i in range(model.nu) if i != drive]
    assert not model.actuator_ctrllimited[others].any()


def test_a_pinned_tip_is_plucked_on_its_pin(tmp_path):
    c, _, path, _ = _export(tmp_path, "fig4_empty", **{"membrane.contact": "pinned"})
    model = mujoco.MjModel.from_xml_path(str(path))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key("plucked").id)
    mujoco.mj_forward(model, data)
    a0 = units.units(c).amplitude
    tip, pin = data.site("tip").xpos, data.site("membrane_site").xpos
    assert np.abs(tip - pin).max() < 1e-6  # on the pin to the XML's 6 digits (measured 2.6e-8)
    # the segment ends (body origins): the largest lateral deflection is PLUCK_AMPLITUDE a0 (small-angle scaling)
    ys = data.xpos[[model.body(f"seg_{i}").id for i in range(1, chain_design.design(c).segments)], 1]
    assert ys.max() == pytest.approx(pipette.PLUCK_AMPLITUDE * a0, rel=1e-2)


def test_a_3d_case_is_plucked_in_plane_1(tmp_path):
    from icsi_pipette.compare import tilt

    c = tilt.variant("fig6_empty", membrane={"tilt_deg": 30.0, "tilt_azimuth_deg": 45.0, "normal_stiffness": 2.25},
                     output={"periods": 2.0, "samples": 1001})
    xml = pipette.export_mjcf(c, chain_design.design_3d(c), tmp_path / "m.xml")
    model = mujoco.MjModel.from_xml_path(str(tmp_path / "m.xml"))
    qpos = model.key("plucked").qpos
    n = model.nbody - 2
    plane1 = [model.joint(f"hinge1_{i}").qposadr[0] for i in range(n)]
    assert np.abs(qpos[plane1]).max() > 0
    assert not np.delete(qpos, plane1).any()
    for name in ("drive", "drive_z"):
        assert model.actuator_ctrllimited[model.actuator(name).id]
    assert model.actuator("membrane_load").ctrlrange == pytest.approx([0, units.units(c).amplitude], rel=1e-5)
    assert re.search(r"first mode of plane 1", xml)
