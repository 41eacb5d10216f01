"""Simulating the MuJoCo pipette (sim/run.py): drive, drag, pinned tip, errors, modes, paper traces.

Sized for CI (< ~2 min on a loaded 2-core machine): coarse N where a test is about the drive or a
constraint, default N only where the claim is about the default fidelity.
"""

from __future__ import annotations

import dataclasses
import functools

import mujoco
import numpy as np
import pytest
from mujoco import rollout

from icsi_pipette.compare import analytic, eigen, metrics
from icsi_pipette.errors import SimulationError
from icsi_pipette.models import casefile, pipette
from icsi_pipette.models.params import Case
from icsi_pipette.sim import chain_design, physics, run


def _scaled(scaled: dict, *, excitation: dict | None = None, periods: float = 2.0, samples: int = 1001,
            mujoco_table: dict | None = None, base_dir=None, name: str = "t") -> Case:
    data = {"scaled": scaled, "output": {"periods": periods, "samples": samples}}
    if excitation:
        data["excitation"] = excitation
    if mujoco_table:
        data["mujoco"] = mujoco_table
    return casefile.from_dict(data, name=name, base_dir=base_dir)


@functools.cache
def _analytic(name: str):
    return analytic.trace(casefile.load(name))


# ------------------------------------------------------------------------------ drive
def _sampled_case(tmp_path) -> Case:
    t = np.linspace(0, 2.0, 41)
    w = np.sin(np.pi * t) ** 2 * np.cos(3 * t)  # starts at rest at the origin
    (tmp_path / "base.csv").write_text("t_star,w_star\n" + "\n".join(f"{a:.6f},{b:.9f}" for a, b in zip(t, w)))
    return _scaled({"lambda": 0.47, "kappa": 5.6}, excitation={"kind": "sampled", "file": "base.csv"},
                   base_dir=tmp_path, mujoco_table={"segments": 6})


@pytest.mark.parametrize("kind", ["decaying_sine", "tanh_step", "smooth_onset", "sampled"])
def test_drive_realises_the_base_history(kind, tmp_path):
    seg = {"segments": 6}
    c = {
        "decaying_sine": lambda: _scaled({"lambda": 0.47, "eta": 0.17}, mujoco_table=seg),
        "tanh_step": lambda: _scaled({"lambda": 5.38, "kappa": 64.4, "step_rate": 100.0},
                                     excitation={"kind": "tanh_step"}, mujoco_table=seg),
        "smooth_onset": lambda: _scaled({"lambda": 0.47, "kappa": 5.6, "onset_time": 0.3},
                                        excitation={"onset": "smooth"}, mujoco_table=seg),
        "sampled": lambda: _sampled_case(tmp_path),
    }[kind]()
    tr = run.trace(c)
    # the contract: realised base within 1e-3 a0 of the case's history, and reported
    assert tr.meta["tracking_error"] < 1e-3
    assert np.max(np.abs(tr.base_star - c.base(tr.t_star))) < 1e-3
    assert np.max(np.abs(tr.w_star - tr.base_star)) > 1e-2  # the tip did respond


def test_a_given_model_runs_from_rest_every_time():
    # simulate(ph=...) twice on one loaded model: the second run starts at rest too (identical traces)
    c = _scaled({"lambda": 0.47, "kappa": 5.6}, periods=0.3, samples=31, mujoco_table={"segments": 6})
    ph = physics.load_case(c)
    first, second = run.simulate(c, ph=ph).w_star, run.simulate(c, ph=ph).w_star
    np.testing.assert_array_equal(first, second)


def test_tip_station_matches_the_engine_sensor():
    c = _scaled({"lambda": 0.47, "kappa": 5.6}, periods=0.3, samples=31, mujoco_table={"segments": 6})
    ph = physics.load_case(c)
    model = ph.model.ptr
    r = run.simulate(c, ph=ph, stations=(0.0, 1.0))
    np.testing.assert_allclose(r.w_star[:, 0], r.base_star, atol=1e-12)  # x* = 0 is the holder
    # the last output state through mj_forward: the tip_pos sensor is the same lateral position
    data = mujoco.MjData(model)
    mujoco.mj_resetData(model, data)
    ctrl = np.zeros((1, int(round(0.3 / model.opt.timestep)), model.nu))
    from icsi_pipette.sim import drive

    ctrl[0, :, model.actuator("drive").id] = drive.controls(c.base, timestep=model.opt.timestep, steps=ctrl.shape[1],
                                                            amplitude=r.meta["model_amplitude"], servo_omega=pipette.SERVO_OMEGA)
    state0 = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(model, data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    states, _ = rollout.rollout(model, data, state0, ctrl)
    mujoco.mj_setState(model, data, states[0, -1], mujoco.mjtState.mjSTATE_FULLPHYSICS)
    mujoco.mj_forward(model, data)
    y_tip = data.sensor("tip_pos").data[1] / r.meta["model_amplitude"]
    assert y_tip == pytest.approx(r.w_star[-1, 1], rel=1e-9)


# ------------------------------------------------------------------------------ drag
def _decay(kappa: float) -> tuple[float, float]:
    """Free decay of the linearised chain's mode 1 (holder held): (damping ratio, omega) measured
    by a two-term linear prediction y_{n+1} = a y_n + b y_{n-1} fitted to the tip history."""
    c = _scaled({"lambda": 0.47, "kappa": kappa}, periods=8.0, mujoco_table={"segments": 12})
    ph = run.locked_model(c)
    model = ph.model.ptr
    a_q, _ = ph.linearise()
    lam, vec = np.linalg.eig(a_q)
    shape = np.real(vec[:, np.argmax(np.real(lam))])  # mode 1: the least negative -omega^2
    data = mujoco.MjData(model)
    state0 = np.empty(mujoco.mj_stateSize(model, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    data.qpos[:] = 1e-4 * shape / np.abs(shape).max()
    mujoco.mj_getState(model, data, state0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    steps = int(8.0 / model.opt.timestep)
    _, sens = rollout.rollout(model, data, state0, nstep=steps)
    y = sens[0, :, 1]  # tip_pos y (sensor of the state before each step)
    a_mat = np.column_stack([y[1:-1], y[:-2]])
    (p, q), *_ = np.linalg.lstsq(a_mat, y[2:], rcond=None)
    z = np.roots([1.0, -p, -q])[0]
    s = np.log(z) / model.opt.timestep
    return float(-s.real / abs(s)), float(abs(s))


def test_drag_alone_gives_the_modal_damping_ratio():
    # Distributed drag c on absolute velocity damps every mode with zeta_n = c / (2 rhoA omega_n)
    # (mass-proportional). Tolerance 0.5 % (the plain N = 12 chain's omega_1 is 0.3 % low; the
    # calibrated one matches it, measured 4e-8); the decay itself is exact (Euler-corrected drag).
    kappa = 1.0
    omega_exact = eigen.modes(_scaled({"lambda": 0.47, "kappa": kappa}), count=1)[0].omega
    ratio, omega = _decay(kappa)
    assert ratio == pytest.approx(kappa / (2 * omega_exact), rel=5e-3)
    assert omega == pytest.approx(omega_exact, rel=5e-3)
    undamped, _ = _decay(0.0)
    assert abs(undamped) < 1e-6  # no other dissipation in the chain


# ------------------------------------------------------------------------------ tips
def test_pinned_tip_does_not_move():
    c = _scaled({"lambda": 5.38, "kappa": 64.4, "eta": 0.17, "tip": "pinned"}, mujoco_table={"segments": 10})
    r = run.simulate(c, stations=(0.5, 1.0))
    mid, tip = np.abs(r.w_star).max(axis=0)
    assert mid > 0.3  # the span moves ...
    assert tip < 1e-5 * mid  # ... the pin holds (soft constraint, solref = 2 dt)


@pytest.mark.parametrize("tip", ["free", "spring", "pinned"])
def test_first_three_frequencies_at_default_segments(tip):
    # issue 3: linearised MuJoCo frequencies within 0.5 % of the analytic ones at the default N
    # (measured ~1e-10 with the spectrum calibration: the Euler-equivalent modes are matched exactly)
    extra = {"free": {}, "spring": {"phi": 32.6, "zeta": 1.2}, "pinned": {"zeta": 1.2}}[tip]
    c = _scaled({"lambda": 5.38, "kappa": 64.4, "tip": tip, **extra})
    exact = [m.omega for m in eigen.modes(c, count=3)]
    got = [m.omega for m in run.modes(c, count=3)]
    np.testing.assert_allclose(got, exact, rtol=5e-3)


# ------------------------------------------------------------------------------ errors
def test_instability_is_a_simulation_error_not_garbage(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo appends its warning to ./MUJOCO_LOG.TXT
    c = casefile.load("fig4_mercury")
    ph = physics.load_case(c, segments=8)
    ph.model.ptr.opt.timestep *= 10  # far beyond 2 / omega_max, bypassing the builder's check
    with pytest.raises(SimulationError, match="unstable"):
        run.simulate(c, ph=ph)


# ------------------------------------------------------------------------------ paper traces
# Default fidelity (N = 16, calibrated, linear kinematics): measured e_max 0.024 / 0.17 / 0.045 / 0.20 /
# 0.16 / 0.40 % (bench/RESULTS.md section 9); bounds 2-2.5x that (the contract is 2 %).
PAPER = [
    ("fig4_empty", 0.0006),
    ("fig4_mercury", 0.004),
    ("fig5_empty", 0.001),
    ("fig5_mercury", 0.005),
    ("fig6_empty", 0.004),
    ("fig6_mercury", 0.010),
]


@pytest.mark.parametrize("name,bound", PAPER)
def test_paper_case_tracks_the_analytic_trace(name, bound):
    ref = _analytic(name)
    tr = run.trace(casefile.load(name))
    res = metrics.compare(ref, tr)
    assert tr.meta["kinematics"] == "linear" and res["e_max"] < bound, res
    assert tr.meta["tracking_error"] < 1e-3


@pytest.mark.parametrize("name", ["fig4_mercury", "fig6_mercury"])
def test_high_fidelity_meets_half_a_percent(name):
    # high = N 32 + linear kinematics: measured 0.05 % (fig4_mercury), 0.07 % (fig6_mercury)
    c = casefile.load(name)
    tr = run.trace(c.replace(mujoco=dataclasses.replace(c.mujoco, fidelity="high")))
    assert tr.meta["kinematics"] == "linear" and tr.meta["segments"] == chain_design.SEGMENTS["high"]
    assert metrics.compare(_analytic(name), tr)["e_max"] < 5e-3


def test_linear_kinematics_removes_the_large_rotation_error():
    # The true a0/L adds the chain's large-rotation effects (amplitude^2: x3 amplitude -> ~x9
    # difference); with linear kinematics the same chain converges to the linear PDE.
    c = casefile.load("fig4_mercury")
    ref = _analytic("fig4_mercury")
    geo = metrics.compare(ref, run.trace(c, segments=24, linear=False))["e_max"]
    lin = metrics.compare(ref, run.trace(c, segments=24, linear=True))["e_max"]
    assert lin < 0.3 * geo  # measured 0.09 % vs 0.75 %


def test_cli_compare_prints_metrics_and_writes_the_overlay(tmp_path, capsys):
    import json

    from icsi_pipette import cli

    png = tmp_path / "overlay.png"
    assert cli.main(["compare", "fig5_mercury", "--out", str(png)]) == 0
    report = json.loads(capsys.readouterr().out)
    mj, fe = report["mujoco"], report["numeric"]
    for key in ("e_max", "rms", "peak_diff", "lag_star", "tracking_error", "segments", "timestep_star", "steps",
                "wall_s"):
        assert key in mj
    assert mj["e_max"] < 0.005 and mj["segments"] == chain_design.SEGMENTS["default"]
    assert fe["e_max"] < 1e-3  # the finite-element solution holds 0.1 % on every bundled case
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_fixed_smaller_timestep_is_not_less_accurate():
    # docs/MUJOCO.md 6.0: fig6_empty at the default N was 0.13 % at the automatic dt but 1.03 % at
    # dt/4 (minimum-norm stiffness); the participation fit keeps dt/4 within the Euler effect of
    # test_calibration.py's replica check (slack 0.1 % of the peak, measured +0.03 %).
    c = casefile.load("fig6_empty")
    ref = _analytic("fig6_empty")
    auto = run.trace(c)
    dt = auto.meta["timestep_star"]
    small = run.trace(c.replace(mujoco=dataclasses.replace(c.mujoco, timestep_star=dt / 4)))
    assert small.meta["timestep_star"] == pytest.approx(dt / 4)
    e_auto, e_small = metrics.compare(ref, auto)["e_max"], metrics.compare(ref, small)["e_max"]
    assert e_small <= e_auto + 1e-3, (e_auto, e_small)


def _pinned_smooth(periods: float = 2.0) -> Case:
    # the physical empty pipette in liquid (fig5_empty) pressed on a pinned membrane, smooth onset
    # (onset_time 50 us = 0.3 periods): analytic.py's reaction series converges only then
    import tomllib

    data = tomllib.loads((casefile.bundled_dir() / "fig5_empty.toml").read_text())
    data.pop("case")
    data["membrane"] = {"contact": "pinned"}
    data["excitation"].update(onset="smooth", onset_time=5e-5)
    data["output"] = {"periods": periods, "samples": 1001}
    return casefile.from_dict(data, name="pinned_smooth")


def test_pinned_shear_force_matches_the_analytic_reaction():
    c = _pinned_smooth()
    ref = analytic.shear_force(c)
    got = run.shear_force(c)
    assert got["unit"] == ref["unit"] == "N"
    np.testing.assert_allclose(got["t_star"], ref["t_star"])
    peak = np.abs(ref["force"]).max()
    assert ref["meta"]["series_change_half_modes"] < 1e-3  # the reference itself has converged
    # Tolerance 2 % of the peak: the pinned chain matches frequencies, not the reaction's modal
    # weights; measured 0.89 % at N = 16 (a scaled twin: 0.36 % at N = 32), sign and phase included.
    assert np.abs(got["force"] - ref["force"]).max() < 0.02 * peak
    # scaled units: the same groups without SI data give the force in EI a0 / L^3, the N values
    # divided by EI a0 / L^3 (same model: the nominal a0/L of group-only cases is fig5's 12 um / 1.1 mm)
    g = c.groups
    scaled = _scaled({"lambda": g.lam, "kappa": g.kappa, "eta": g.eta, "tip": "pinned", "onset_time": 0.3},
                     excitation={"onset": "smooth"})
    assert scaled.groups == g
    got_scaled = run.shear_force(scaled)
    assert got_scaled["unit"] == analytic.shear_force(scaled)["unit"] == "EI a0/L^3"
    p = c.physical
    np.testing.assert_allclose(got_scaled["force"] * p.bending_stiffness * p.amplitude / p.length**3, got["force"],
                               rtol=1e-9, atol=1e-9 * peak)
