"""The MuJoCo pipette model (models/pipette.py): engine facts it relies on, names, export, errors.

Fast: no long simulation here (tests/test_mujoco_sim.py runs the chain).
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest

from icsi_pipette.errors import CaseError
from icsi_pipette.models import casefile, chain, pipette, units
from icsi_pipette.models.params import Case
from icsi_pipette.sim import chain_design, euler, physics


def _variant(name: str, **groups) -> Case:
    c = casefile.load(name)
    return c.replace(groups=dataclasses.replace(c.groups, **groups))


def _bent(model: mujoco.MjModel, seed: int = 0) -> mujoco.MjData:
    """A generic bent, moving state (finite angles, so nothing holds only to first order)."""
    rng = np.random.default_rng(seed)
    data = mujoco.MjData(model)
    data.qpos[:] = 0.05 * rng.standard_normal(model.nq)
    data.qvel[:] = rng.standard_normal(model.nv)
    mujoco.mj_forward(model, data)
    return data


def test_inertia_box_viscous_model_is_what_the_drag_calibration_assumes():
    # One free body, off-centre COM: MuJoCo's viscous force is -3 pi mu d v_com and torque
    # -pi mu d^3 omega, d the mean side of the inertia box sqrt(6 (I_j + I_k - I_i) / m).
    m, ilat, iax, mu = 0.1, 0.1 * 0.1**2 / 12, 3e-5, 0.37
    xml = f"""<mujoco><option viscosity="{mu}" density="0" gravity="0 0 0"/><worldbody>
      <body><freejoint/><inertial pos="0.3 0 0" mass="{m}" diaginertia="{iax} {ilat} {ilat}"/></body>
      </worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    data.qvel[:] = [0.2, -0.5, 0.7, 0.3, -1.1, 2.0]
    mujoco.mj_forward(model, data)
    box = [math.sqrt(6 * (2 * ilat - iax) / m), math.sqrt(6 * iax / m), math.sqrt(6 * iax / m)]
    d = sum(box) / 3
    w, r = data.qvel[3:], np.array([0.3, 0, 0])
    f = -3 * math.pi * mu * d * (data.qvel[:3] + np.cross(w, r))
    tau = -math.pi * mu * d**3 * w + np.cross(r, f)
    np.testing.assert_allclose(data.qfrc_fluid, np.r_[f, tau], rtol=1e-12, atol=1e-15)


def test_axial_inertia_gives_the_requested_drag_diameter():
    for m, i, d in ((0.05, 0.05**3 / 12, 0.025), (0.1, 0.1 * 0.07**2 / 12, 0.03), (1.0, 1.0 / 12, 0.6)):
        iax = chain.axial_inertia_for(m, i, d)
        box = [math.sqrt(6 * (2 * i - iax) / m), math.sqrt(6 * iax / m), math.sqrt(6 * iax / m)]
        assert sum(box) / 3 == pytest.approx(d, rel=1e-12)


@pytest.fixture
def plain(monkeypatch):
    """The plain chain (uniform segments), whatever calibration module is installed."""
    monkeypatch.setattr(chain_design, "chain_calibration", lambda groups, segments, timestep:
                        chain_design.plain_calibration(groups, segments))


@pytest.mark.parametrize("name", ["fig5_empty", "fig6_mercury"])
def test_drag_is_c_times_the_chain_mass_matrix(name, plain):
    # Distributed drag c on absolute velocity = c x (the chain's own mass matrix) for rigid
    # uniform segments, at any configuration; the holder's tiny drag is cancelled by the drive bias.
    model = physics.load_case(casefile.load(name), segments=8, native=False).model.ptr  # the inertia-box drag
    data = _bent(model)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    b = model.joint("base_slide").dofadr[0]
    chain = full.copy()
    chain[b, b] -= pipette.HOLDER_MASS
    c_model = 1.5 * math.pi * model.opt.viscosity  # mu = 2 c / (3 pi)
    holder = 3 * math.pi * model.opt.viscosity * math.sqrt(6 * pipette.HOLDER_INERTIA / pipette.HOLDER_MASS)
    expected = -c_model * chain @ data.qvel
    expected[b] -= holder * data.qvel[b]
    np.testing.assert_allclose(data.qfrc_fluid, expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    # c_model is kappa up to Euler's correction (1 - c dt = exp(-kappa dt))
    kappa, dt = casefile.load(name).groups.kappa, model.opt.timestep
    assert 1 - c_model * dt == pytest.approx(math.exp(-kappa * dt), rel=1e-12)


@pytest.mark.parametrize("name", ["fig4_mercury", "fig6_empty"])
def test_linear_chain_matrices_are_the_engines(name):
    # chain_matrices (used for the stable dt) against mj_fullM and the engine's stiffness, holder held.
    from icsi_pipette.sim import run

    c = casefile.load(name)
    ph = run.locked_model(c, segments=10)
    model = ph.model.ptr
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((model.nv, model.nv))
    mujoco.mj_fullM(model, data, full)
    a_q, _ = ph.linearise()
    dt = model.opt.timestep
    mass, stiff, _ = chain.chain_matrices(chain_design.chain_calibration(c.groups, 10, dt), c.groups)
    np.testing.assert_allclose(full, mass, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(-full @ a_q, stiff, rtol=1e-5, atol=1e-6 * np.abs(stiff).max())


def test_every_element_is_named():
    for name, extra in (("fig4_empty", ()), ("fig6_empty", ("membrane_spring", "axial_load")),):
        model = physics.load_case(casefile.load(name), segments=5).model.ptr
        assert model.body("holder") and model.joint("base_slide") and model.actuator("drive")
        assert model.site("tip") and model.sensor("tip_pos") and model.sensor("base_pos")
        for i in range(5):
            assert model.body(f"seg_{i}") and model.joint(f"hinge_{i}") and model.geom(f"seg_{i}_geom")
        for e in extra:
            assert model.actuator(e)
    pinned = physics.load_case(_variant("fig5_empty", tip="pinned"), segments=5).model.ptr
    assert pinned.equality("membrane_pin") and pinned.body("membrane_anchor")


def test_group_only_case_keeps_groups_with_nominal_geometry(plain):
    c = casefile.load("fig5_mercury_scaled")
    u = units.units(c)
    assert u.nominal and u.amplitude == pytest.approx(12e-6 / 1.1e-3)
    model = physics.load_case(c, segments=6, native=False).model.ptr
    # tip mass 1, EI = lam (segment hinges EI/h, clamp 2 EI/h), drag c = kappa (to the Euler correction)
    assert model.body_mass[1:].sum() - pipette.HOLDER_MASS == pytest.approx(1.0)
    assert model.joint("hinge_3").stiffness[0] == pytest.approx(c.groups.lam * 6)
    assert model.joint("hinge_0").stiffness[0] == pytest.approx(c.groups.lam * 12)
    assert 1.5 * math.pi * model.opt.viscosity == pytest.approx(c.groups.kappa, rel=0.01)


def test_builder_carries_the_calibration_into_the_model():
    c = casefile.load("fig6_mercury")
    des = chain_design.design(c, segments=9)
    model = physics.load_case(c, design=des).model.ptr
    cal = des.calibration
    for i in range(9):
        assert model.body(f"seg_{i}").mass[0] == pytest.approx(cal.mass[i], rel=1e-12)
        assert model.body(f"seg_{i}").ipos[0] == pytest.approx(cal.com[i], rel=1e-12)
        assert model.body(f"seg_{i}").inertia[1] == pytest.approx(cal.inertia[i], rel=1e-12)
        assert model.joint(f"hinge_{i}").stiffness[0] == pytest.approx(cal.stiffness[i], rel=1e-12)
    assert model.site("tip").pos[0] == pytest.approx(cal.length[-1])
    assert model.opt.timestep == des.timestep < des.stable_limit


def test_membrane_spring_is_lateral_and_load_follows_the_tip():
    c = casefile.load("fig6_empty")
    model = physics.load_case(c, segments=6).model.ptr
    data = _bent(model, seed=3)
    jacp = np.zeros((3, model.nv))
    site = model.site("tip").id
    mujoco.mj_jacSite(model, data, jacp, None, site)
    y_tip = data.site_xpos[site][1]
    spring = model.actuator("membrane_spring").id
    load = model.actuator("axial_load").id
    moment = np.zeros((model.nu, model.nv))
    mujoco.mju_sparse2dense(moment, data.actuator_moment, data.moment_rownnz, data.moment_rowadr, data.moment_colind)
    k = c.groups.lam * c.groups.phi
    np.testing.assert_allclose(moment[spring] * data.actuator_force[spring], jacp.T @ [0, -k * y_tip, 0],
                               rtol=1e-9, atol=1e-12)
    tangent = data.site_xmat[site].reshape(3, 3)[:, 0]
    np.testing.assert_allclose(moment[load] * data.actuator_force[load], jacp.T @ (-c.groups.zeta * tangent),
                               rtol=1e-9, atol=1e-12)


def test_export_mjcf_reloads_with_the_named_elements(tmp_path):
    from icsi_pipette import cli

    out = tmp_path / "model.xml"
    assert cli.main(["export-mjcf", "fig6_mercury", "--out", str(out), "--segments", "7"]) == 0
    model = mujoco.MjModel.from_xml_path(str(out))
    built = physics.load_case(casefile.load("fig6_mercury"), segments=7).model.ptr
    assert model.nq == built.nq and model.nu == built.nu
    for name in ("drive", "membrane_spring", "axial_load"):
        assert model.actuator(name)
    assert model.site("tip") and model.joint("hinge_6") and model.sensor("tip_pos")
    assert model.opt.timestep == pytest.approx(built.opt.timestep, rel=1e-5)  # XML keeps 6 digits


def test_segments_below_two_are_rejected_with_the_field_name():
    with pytest.raises(CaseError, match=r"mujoco\.segments: 1 is out of range \(2 to 2000\)"):
        casefile.from_dict({"scaled": {"lambda": 1.0}, "mujoco": {"segments": 1}})
    with pytest.raises(CaseError, match="mujoco.segments"):
        c = casefile.load("fig4_empty")
        pipette.build(c, chain_design.design(c, segments=1))


def test_timestep_above_the_stable_limit_is_rejected():
    c = casefile.from_dict({"scaled": {"lambda": 5.0}, "mujoco": {"segments": 10, "timestep_star": 0.01}}, name="x")
    with pytest.raises(CaseError, match=r"mujoco\.timestep_star: 0\.01 is above the stable limit"):
        pipette.build(c, chain_design.design(c))
    ok = c.replace(mujoco=dataclasses.replace(c.mujoco, timestep_star=None))
    auto = physics.load_case(ok).model.ptr.opt.timestep
    limit = euler.stable_timestep(chain_design.highest_frequency(chain_design.plain_calibration(ok.groups, 10), ok.groups),
                                  0.0)
    assert auto <= chain_design.STABILITY_MARGIN * limit * (1 + 1e-12)


def test_dm_control_physics_reads_the_model_by_name():
    # dm_control suite style: results read by name, never by index
    from dm_control import mujoco as dm_mujoco

    c = casefile.load("fig6_empty")
    ph = dm_mujoco.Physics.from_xml_string(pipette.build(c, chain_design.design(c, segments=5)).to_xml())
    ph.named.data.qpos["base_slide"] = 0.01
    ph.forward()
    assert ph.named.data.site_xpos["tip"][1] == pytest.approx(0.01)
    assert ph.named.data.sensordata["tip_pos"][1] == pytest.approx(0.01)
    assert ph.named.model.actuator_gainprm["drive"][0] == pipette.HOLDER_MASS
