"""The compiled drag (models/drag_plugin.c): the same force as the inertia-box drag, the same traces,
a portable export, and a clean fallback. Its speed is in bench/bench_drag.py, not here."""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys

import mujoco
import numpy as np
import pytest

from icsi_pipette.errors import SimulationError
from icsi_pipette.models import casefile, pipette
from icsi_pipette.sim import chain_design, physics, plugin, run

needs_plugin = pytest.mark.skipif(not plugin.available(), reason=f"no compiled drag: {plugin.status()}")


def _bent(model: mujoco.MjModel) -> mujoco.MjData:
    rng = np.random.default_rng(3)
    data = mujoco.MjData(model)
    data.qpos[:] = 0.05 * rng.standard_normal(model.nq)
    data.qvel[:] = rng.standard_normal(model.nv)
    mujoco.mj_forward(model, data)
    return data


def _holder_drag(model: mujoco.MjModel) -> float:
    return 3 * np.pi * model.opt.viscosity * np.sqrt(6 * pipette.HOLDER_INERTIA / pipette.HOLDER_MASS)


@needs_plugin
@pytest.mark.parametrize("name", ["fig6_mercury", "fig5_empty"])
def test_native_drag_is_the_inertia_box_force(name):
    # At a bent, moving state: the plugin's passive force minus the hinge springs equals the
    # inertia-box fluid force without the holder's own (drive-cancelled) share, to rounding.
    c = casefile.load(name)
    des = chain_design.design(c, segments=12)
    box, nat = (physics.load(c, des, native=n).model.ptr for n in (False, True))
    assert nat.nplugin == 1 and nat.opt.viscosity == 0.0 and box.nplugin == 0
    d_box, d_nat = _bent(box), _bent(nat)
    fluid = d_box.qfrc_fluid.copy()
    b = box.joint("base_slide").dofadr[0]
    fluid[b] += _holder_drag(box) * d_box.qvel[b]
    plugin_force = d_nat.qfrc_passive - d_nat.qfrc_spring - d_nat.qfrc_damper
    np.testing.assert_allclose(plugin_force, fluid, rtol=1e-10, atol=1e-12 * np.abs(fluid).max())


@needs_plugin
@pytest.mark.parametrize("name, tip", [("fig6_mercury", None), ("fig5_empty", "pinned")])
def test_native_and_inertia_box_traces_agree(name, tip, monkeypatch):
    # the whole run (spring + follower load; a pinned tip with its excluded anchor), 2 periods
    import dataclasses

    c = casefile.load(name)
    if tip:
        c = c.replace(groups=dataclasses.replace(c.groups, tip=tip))
    c = c.replace(periods=2.0, samples=1001)
    load = physics.load
    traces = {}
    for native in (False, True):
        monkeypatch.setattr(physics, "load", lambda *a, n=native, **k: load(*a, **{**k, "native": n}))
        traces[native] = run.trace(c, progress=False, station=0.5 if tip else 1.0)
    assert traces[False].meta["drag"] == "inertia-box" and traces[True].meta["drag"] == "native"
    a, b = np.asarray(traces[False].w_star), np.asarray(traces[True].w_star)
    # pinned: the inertia-box model also drags the fictitious membrane anchor (axial slide, mass 0.01),
    # which the plugin leaves out: measured 2.7e-6 of the peak at station 0.5; else rounding (~1e-13)
    assert np.abs(a - b).max() <= (2e-5 if tip else 1e-9) * np.abs(a).max()


def test_export_and_scene_carry_no_plugin(tmp_path):
    # the exported MJCF loads in any MuJoCo: the inertia-box drag, no <extension>; the render scene
    # (which attaches the pipette into scene.xml) likewise keeps the box drag
    from icsi_pipette.models import scene

    c = casefile.load("fig6_mercury")
    des = chain_design.design(c, segments=6)
    xml = pipette.export_mjcf(c, des, tmp_path / "m.xml")
    assert "icsi_pipette.drag" not in xml and "viscosity" in xml
    assert mujoco.MjModel.from_xml_string(xml).nplugin == 0
    spec, _ = scene.build_scene_spec(c, pipette.build(c, des), width=64, height=64)
    model = spec.compile()
    assert model.nplugin == 0 and model.opt.viscosity > 0


def test_a_profiled_chain_keeps_the_inertia_box_drag():
    from tests.test_variant_profile import make

    c = make("fig5_mercury", fill__column_length=0.5e-3)
    des = chain_design.design(c, segments=8)
    assert not pipette.compiled_drag(c, des, pipette.build(c, des))
    with pytest.raises(SimulationError, match="native drag: .*the chain's drag is not proportional to its mass"):
        physics.load(c, des, native=True)
    assert physics.load(c, des).model.ptr.nplugin == 0


def test_build_reports_a_missing_or_failing_compiler(tmp_path):
    with pytest.raises(OSError, match="no C compiler"):
        plugin.build(tmp_path, compiler="no-such-cc-here")
    with pytest.raises(OSError, match="false failed"):
        plugin.build(tmp_path, compiler="false")
    assert list(tmp_path.iterdir()) == []  # nothing half-written


@needs_plugin
def test_build_is_cached_per_source_and_compiler(tmp_path):
    first = plugin.build(tmp_path)
    stamp = first.stat().st_mtime_ns
    assert plugin.build(tmp_path) == first and first.stat().st_mtime_ns == stamp
    assert [p.name for p in tmp_path.iterdir()] == [first.name]


def test_disabled_by_environment_falls_back_to_the_inertia_box():
    code = ("from icsi_pipette.models import casefile; from icsi_pipette.sim import physics, plugin;"
            "m = physics.load_case(casefile.load('fig6_mercury'), segments=6).model.ptr;"
            "print(plugin.status(), m.nplugin, m.opt.viscosity > 0)")
    env = {**os.environ, "ICSI_PIPETTE_NATIVE": "0"}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True,
                         cwd=pathlib.Path(__file__).parents[1])
    assert out.stdout.split() == ["inertia-box", "(ICSI_PIPETTE_NATIVE=0)", "0", "True"]


@needs_plugin
def test_plugin_refuses_a_bad_exclusion():
    c = casefile.load("fig6_mercury")
    des = chain_design.design(c, segments=4)
    spec = pipette.build(c, des)
    assert pipette.compiled_drag(c, des, spec)
    spec.plugin("fluid_drag").config = {"kappa": "1.0", "exclude": "seg_1"}  # not a root body
    with pytest.raises(ValueError, match="'exclude' names a body that is not a root body"):
        spec.compile()
    spec.plugin("fluid_drag").config = {"kappa": "-1", "exclude": "holder"}
    with pytest.raises(ValueError, match="config 'kappa' must be a number >= 0"):
        spec.compile()
