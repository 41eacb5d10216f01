"""sim/calibration.py: the exact spectrum it targets, the calibrated chain's spectrum, the Euler
pre-warp, the drag sizing, and (linear replica, no MuJoCo run) the tip trace against the analytic one.

References are independent of the code under test: closed-form cantilever roots solved here, the
Hermite FE model of compare/numeric.py, the analytic trace of compare/analytic.py, MuJoCo's own mass
matrix for a 4-segment chain.
"""

from __future__ import annotations

import dataclasses
import math

import mujoco
import numpy as np
import pytest
import scipy.linalg as sla
from scipy.optimize import brentq

from icsi_pipette.compare import numeric
from icsi_pipette.errors import CaseError, PipetteError
from icsi_pipette.models import casefile, spectrum
from icsi_pipette.models.params import Case, Groups
from icsi_pipette.sim import calibration, chain_design, euler, replica

CASES = ["fig4_mercury", "fig5_mercury", "fig6_mercury", "fig4_empty", "fig5_empty", "fig6_empty"]


def _groups(name: str) -> Groups:
    return casefile.load(name).groups


def _cantilever_k(n: int) -> np.ndarray:
    f = lambda k: np.cos(k) + 1.0 / np.cosh(k)  # roots of 1 + cos k cosh k, no overflow
    return np.array([brentq(f, (i + 0.1) * np.pi, (i + 0.9) * np.pi) for i in range(n)])


def test_free_cantilever_spectrum_and_participation():
    g = _groups("fig4_mercury")
    om, p = spectrum.beam_modes(g, 30)
    k = _cantilever_k(30)
    np.testing.assert_allclose(om, np.sqrt(g.lam) * k**2, rtol=1e-11)  # root solves, both to ~1e-15
    # X_n = cosh - cos - sigma_n (sinh - sin): X_n(1) = 2 (-1)^(n+1), int X_n = 2 sigma_n / k_n,
    # int X_n^2 = 1, so P_n = Gamma_n X_n(1) = 4 (-1)^(n+1) sigma_n / k_n
    kk = k[:4]
    sigma = (np.sinh(kk) - np.sin(kk)) / (np.cosh(kk) + np.cos(kk))
    np.testing.assert_allclose(p[:4], 4 * (-1.0) ** np.arange(4) * sigma / kk, rtol=1e-7)  # residue by central difference ~1e-10


@pytest.mark.parametrize("name", ["fig6_mercury", "fig6_empty"])
def test_spring_follower_spectrum_matches_fe(name):
    g = _groups(name)
    d = numeric.assemble(g, 64)
    fe = np.sqrt(np.sort(sla.eigvals(d.stiffness, d.mass).real)[:4])
    # 64 cubic elements: O(h^4) error, measured 6e-7 at mode 4 (3.7e-6 at mode 6; 16x less with 128)
    np.testing.assert_allclose(spectrum.beam_modes(g, 4)[0], fe, rtol=1.5e-6)


def test_static_gain_and_flutter():
    g = dataclasses.replace(_groups("fig6_mercury"), zeta=0.0)
    assert spectrum.beam_static_gain(g) == pytest.approx(3 / (3 + g.phi), rel=1e-12)  # tip load F L^3 / 3EI
    # Beck's column (free tip, follower load): modes 1 and 2 merge at zeta = 20.05 EI/L^2
    beck = dataclasses.replace(_groups("fig4_mercury"), zeta=19.9 * 0.4676148702991508)
    assert len(spectrum.beam_modes(beck, 3)[0]) == 3
    with pytest.raises(PipetteError):
        spectrum.beam_modes(dataclasses.replace(beck, zeta=20.3 * beck.lam), 3)


def test_linear_chain_matches_mujoco_mass_matrix():
    g = _groups("fig4_mercury")
    c = calibration.calibrate(g, 4, 0.002)
    bodies, close = "", ""
    for i in range(4):
        h, m, ii, ia = c.length[i], c.mass[i], c.inertia[i], c.axial_inertia[i]
        pos = 0.0 if i == 0 else c.length[i - 1]
        bodies += (f'<body pos="{pos} 0 0"><joint type="hinge" axis="0 0 1" stiffness="{c.stiffness[i]}"/>'
                   f'<inertial pos="{h / 2} 0 0" mass="{m}" diaginertia="{ia} {ii} {ii}"/>')
        close += "</body>"
    model = mujoco.MjModel.from_xml_string(f"<mujoco><worldbody>{bodies}{close}</worldbody></mujoco>")
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    full = np.zeros((4, 4))
    mujoco.mj_fullM(model, data, full)
    ch = calibration.linear_chain(g, c.length, c.stiffness)
    np.testing.assert_allclose(full, ch.mass, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(model.jnt_stiffness, np.diag(ch.stiffness), rtol=1e-12)


@pytest.mark.parametrize("name", CASES)
def test_calibrated_frequencies_and_discrete_roots(name):
    g = _groups(name)
    dt = 0.002 if "mercury" in name else 5e-4  # what the builder picks for N = 12
    c = calibration.calibrate(g, 12, dt)
    m = int(calibration.MATCH_FRACTION[g.tip] * 12)
    assert c.matched == m and c.residual < 1e-9
    ch = calibration.linear_chain(g, c.length, c.stiffness)
    om, _ = calibration.chain_modes(ch)
    # the chain's continuous frequencies are the pre-warped targets (Newton to 1e-12)
    np.testing.assert_allclose(om[:m], euler.prewarp(c.target_omega, g.kappa, dt), rtol=1e-9)
    # and Euler's roots for them are exp(s dt) of the exact beam modes
    for w_model, w_beam in zip(om[:m], c.target_omega):
        root = np.sqrt(complex(g.kappa**2 / 4 - w_beam**2))  # real when overdamped (kappa > 2 omega)
        want = np.exp((-g.kappa / 2 + np.array([root, -root])) * dt)
        got = euler.euler_roots(w_model, c.kappa_model, dt)
        np.testing.assert_allclose(np.sort_complex(got), np.sort_complex(want), atol=1e-9)
    if g.tip == "spring":  # the quasi-static compliance is kept
        assert c.static_gain[1] == pytest.approx(c.static_gain[0], rel=1e-9)
    assert c.stable_timestep > dt


def test_continuous_calibration_beats_plain():
    g = _groups("fig4_mercury")
    om_beam = spectrum.beam_modes(g, 14)[0]
    plain = calibration.calibrate(g, 20, method="plain")
    om_plain, _ = calibration.chain_modes(calibration.linear_chain(g, plain.length, plain.stiffness))
    # the plain chain's clamp 2EI/h: mode 1 -0.11 % at N = 20 (PHYSICS-NOTES), mode 14 many %
    assert om_plain[0] / om_beam[0] - 1 == pytest.approx(-1.1e-3, abs=1e-4)
    assert abs(om_plain[13] / om_beam[13] - 1) > 0.02
    spec = calibration.calibrate(g, 20)
    om_spec, _ = calibration.chain_modes(calibration.linear_chain(g, spec.length, spec.stiffness))
    np.testing.assert_allclose(om_spec[:14], om_beam, rtol=1e-9)


def test_drag_sizing_matches_inertia_box_model():
    from icsi_pipette.models import pipette

    g = _groups("fig5_mercury")
    dt = 0.002
    c = calibration.calibrate(g, 10, dt)
    assert c.kappa_model == pytest.approx(-math.expm1(-g.kappa * dt) / dt)
    m, ilat, iax = c.mass, c.inertia, c.axial_inertia
    # the viscosity the builder writes into the compiled model, not its formula
    case = casefile.load("fig5_mercury").replace({"mujoco.segments": 10, "mujoco.timestep_star": dt})
    des = chain_design.design(case)
    assert des.calibration.kappa_model == c.kappa_model and des.timestep == dt
    mu = pipette.build(case, des).compile().opt.viscosity
    # MuJoCo's inertia box: side_i = sqrt(6 (I_j + I_k - I_i) / m); Stokes d = mean side
    d = (np.sqrt(6 * (2 * ilat - iax) / m) + 2 * np.sqrt(6 * iax / m)) / 3
    np.testing.assert_allclose(3 * np.pi * mu * d, c.kappa_model * m, rtol=1e-4)  # u to 5 digits
    np.testing.assert_allclose(np.pi * mu * d**3, c.kappa_model * ilat, rtol=3e-4)


def test_linear_replica_trace_meets_goal():
    # the default chain (N = 12, dt = 0.002) on the hardest case: measured 0.36 % (plain chain: 37 %)
    from icsi_pipette.compare import analytic

    cs = casefile.load("fig4_mercury")
    ref = analytic.trace(cs)
    c = calibration.calibrate(cs.groups, 12, 0.002)
    tip = replica.euler_tip(c, cs.groups, cs.base, ref.t_star)
    e_max = np.abs(tip - ref.w_star).max() / np.abs(ref.w_star).max()
    assert e_max < 0.01
    plain = calibration.calibrate(cs.groups, 12, 0.002, method="plain")
    e_plain = np.abs(replica.euler_tip(plain, cs.groups, cs.base, ref.t_star) - ref.w_star).max() / np.abs(ref.w_star).max()
    assert e_plain > 0.2


def test_input_checks():
    g = _groups("fig4_mercury")
    with pytest.raises(CaseError, match="segments"):
        calibration.calibrate(g, 1)
    with pytest.raises(CaseError, match="method"):
        calibration.calibrate(g, 8, method="magic")
    with pytest.raises(CaseError, match="timestep"):
        calibration.calibrate(g, 8, -1.0)
    with pytest.raises(CaseError, match="modes"):
        calibration.calibrate(g, 8, modes=9)


# ------------------------------------------------------------------------------ timestep robustness
# The automatic dt of sim/chain_design.py for N = 16 (0.75 x the plain chain's Euler limit, snapped to
# the 0.002 output interval): 1e-3 for the mercury cases, 1/3000 for the empty ones.
_DT_AUTO_16 = {"fig4_mercury": 1e-3, "fig5_mercury": 1e-3, "fig6_mercury": 1e-3,
               "fig4_empty": 1 / 3000, "fig5_empty": 1 / 3000, "fig6_empty": 1 / 3000}


def _replica_error(cs, ref, dt: float, **kw) -> float:
    c = calibration.calibrate(cs.groups, 16, dt, **kw)
    tip = replica.euler_tip(c, cs.groups, cs.base, ref.t_star)
    return float(np.abs(tip - ref.w_star).max() / np.abs(ref.w_star).max())


@pytest.mark.parametrize("name", CASES)
def test_smaller_timestep_is_not_less_accurate(name):
    # A user-fixed dt below the automatic one must not cost accuracy. Slack 1e-3 (0.1 % of the
    # peak): as dt -> 0 the Euler chain tends to the continuous chain, whose error (measured 0.02 to
    # 0.06 % above the automatic dt's, docs/CALIBRATION.md) no calibration removes: at the automatic
    # dt Euler lifts the unmatched top modes towards the beam's. The drift this pins was 0.9 %
    # (fig6_empty: 0.13 % -> 1.04 % with the minimum-norm stiffness, the counter-check below).
    from icsi_pipette.compare import analytic

    cs = casefile.load(name)
    ref = analytic.trace(cs)
    dt = _DT_AUTO_16[name]
    e_auto, e_quarter = _replica_error(cs, ref, dt), _replica_error(cs, ref, dt / 4)
    assert e_quarter <= e_auto + 1e-3, (e_auto, e_quarter)
    assert e_auto < 0.005  # and the automatic dt keeps its accuracy (measured 0.015-0.40 %)
    if name == "fig6_empty":  # the counter-check: the old minimum-norm fix of the free directions
        assert _replica_error(cs, ref, dt / 4, fit="minimum_norm") > e_auto + 5e-3


def test_participation_jacobian_matches_finite_differences():
    g = _groups("fig6_mercury")  # spring tip with the follower load: the non-symmetric case
    h = np.full(10, 0.1)
    k = calibration.plain_stiffness(g, h) * np.exp(0.1 * np.random.default_rng(1).standard_normal(10))
    base = calibration.linear_chain(g, h, np.zeros(10))
    with_k = lambda kk: dataclasses.replace(base, stiffness=base.stiffness + np.diag(kk))
    p, dp = calibration.participation_jacobian(with_k(k), 6)
    np.testing.assert_allclose(p, calibration.chain_modes(with_k(k))[1][:6], rtol=1e-10)
    fd = np.empty_like(dp)
    for i in range(10):
        step = np.zeros(10)
        step[i] = 1e-4 * k[i]
        fd[:, i] = (calibration.participation_jacobian(with_k(k + step), 6)[0]
                    - calibration.participation_jacobian(with_k(k - step), 6)[0]) / (2 * step[i])
    # central differences at a relative step 1e-4: O(1e-8) truncation, measured 2e-8 of max |dP|
    np.testing.assert_allclose(fd, dp, atol=1e-6 * np.abs(dp).max())


# ------------------------------------------------------------------------------ stiff tip spring, heavy drag
def _fig6_variant(**groups) -> Case:
    cs = casefile.load("fig6_mercury").replace(physical=None)
    return cs.replace(groups=dataclasses.replace(cs.groups, **groups))


def test_stiff_tip_spring_raises_segments_and_meets_goal():
    # k_L = 38 N/m (phi = 32.6 x 38 / 0.45 = 2753): the tip barely moves (peak w* 0.033) and its
    # trace is the pinned reaction / phi, carried by many modes (P_n ~ H(0) up to k_n^3 ~ phi): the
    # exact first 11 modes plus the static remainder already miss by 7.8 %, so N = 16 (m = 11) cannot
    # do (measured 6.8 %). The automatic N = 36 (m = 25): measured 1.16 % replica and MuJoCo; the
    # tolerance is the 2 % goal of the default fidelity.
    from icsi_pipette.compare import analytic
    cs = _fig6_variant(phi=32.6 * 38 / 0.45)
    n = chain_design.segments_for(cs)
    assert n == calibration.stiff_spring_segments(cs.groups) == 36
    assert chain_design.segments_for(casefile.load("fig6_mercury")) == chain_design.SEGMENTS["default"]  # phi 33: unchanged
    ref = analytic.trace(cs)
    e_auto = _replica_error_n(cs, ref, n)
    assert e_auto < 0.02, e_auto
    assert _replica_error_n(cs, ref, 16) > 0.05  # the defect this pins (measured 6.8 %)


def _fig7_point(sweep_name: str, index: int) -> Case:
    from icsi_pipette.sim import sweep

    return sweep.load(sweep_name).points[index].case


def _mujoco_error(c: Case, **kwargs) -> float:
    from icsi_pipette.compare import analytic
    from icsi_pipette.compare.metrics import compare
    from icsi_pipette.sim import run

    return compare(analytic.trace(c), run.trace(c, progress=False, **kwargs))["e_max"]


def test_participation_fit_moves_off_the_minimum_norm_start_at_a_stiff_spring():
    # Fig. 7(a), mercury, k_L 37.9 N/m (phi 2747, N 36, m 25): the fit's projections reach only the
    # eigenvalues' round-off (1e-12..3e-11); a Newton that insists on 1e-12 rejects every step and the
    # fit ends where it starts (measured: weighted P residual 6.19e-3 both). Stopping at the round-off
    # floor the fit gets 4.87e-3 with the frequencies still exact; 10 % is half the measured gain.
    c = _fig7_point("fig7a", 57)
    d = chain_design.design(c)
    res = {}
    for fit in ("minimum_norm", "participation"):
        ch = calibration.calibrate(c.groups, d.segments, d.timestep, fit=fit)
        w = calibration.fit_weight(ch.target_omega, c.groups.kappa)
        res[fit] = np.linalg.norm(w * (ch.participation_chain - ch.participation_beam))
        target = euler.prewarp(ch.target_omega, c.groups.kappa, d.timestep)
        np.testing.assert_allclose(ch.model_omega, target, rtol=1e-9)
        # `residual` is the constraint error of the stiffness returned (after the fit), not of its
        # start: measured equal to the frequencies' own error within 6e-24 (both ~3e-12)
        g_beam, g_chain = ch.static_gain
        own = max(np.abs(np.log(ch.model_omega / target)).max(), abs(g_chain - g_beam) / abs(g_beam))
        assert abs(ch.residual - own) <= 1e-14, (ch.residual, own)
    assert ch.matched == 25
    assert res["participation"] < 0.9 * res["minimum_norm"], res


def test_free_segments_where_the_output_interval_sets_dt():
    # fig7c, mercury, L = 2.4 mm: the slow modes let N = 16 step at the output interval (dt* = 0.002),
    # so N = 24 costs no extra steps; measured e_max 2.80 % at N = 16, 1.14 % at the automatic N = 24
    c = _fig7_point("fig7c", 59)
    n = chain_design.segments_for(c)
    assert n == 24 and chain_design.timestep_for(c, n) == pytest.approx(chain_design.output_interval(c), rel=1e-12)
    assert chain_design.timestep_for(c, chain_design.SEGMENTS["default"]) == pytest.approx(chain_design.output_interval(c),
                                                                                      rel=1e-12)
    assert _mujoco_error(c) < 0.015
    assert _mujoco_error(c, segments=16) > 0.02  # the defect this pins


def test_drag_step_rule_at_heavy_damping():
    # fig7b, fluorinert, c = 1 kg/(m s) (kappa = 1076): the explicit drag's error grows ~ (kappa dt)^2..3;
    # the stability-only dt (1.82e-4, kappa dt 0.20) measured 4.1 %, the rule's kappa dt <= 0.07 0.60 %
    import dataclasses as dc

    c = _fig7_point("fig7b", 39)
    dt = chain_design.design(c).timestep
    assert c.groups.kappa * dt <= chain_design.DRAG_STEP * (1 + 1e-12)
    assert _mujoco_error(c) < 0.01
    old = c.replace(mujoco=dc.replace(c.mujoco, timestep_star=1.0 / 5500))  # the old automatic dt
    assert _mujoco_error(old) > 0.03  # the defect this pins


def test_heavy_drag_participation_weights():
    # kappa x 40 (223): modes 1-3 overdamped, the tip quasi-statically driven; with the static gain held
    # the tip error is sum dP_n (G_n - 1) b, and |G_n - 1| at the drive is ~1 for modes 1-3 while the
    # ringing weight omega_1 / omega_n alone gave modes 2, 3 only 0.41, 0.16 (measured 2.7 % at N = 16).
    # With the forced-response weight: measured 1.25 % (MuJoCo 0.40 %); tolerance the 2 % goal.
    from icsi_pipette.compare import analytic

    g6 = _groups("fig6_mercury")
    om = spectrum.beam_modes(g6, 11)[0]
    np.testing.assert_array_equal(calibration.fit_weight(om, g6.kappa), om[0] / om)  # light drag: ringing weight only
    cs = _fig6_variant(kappa=40 * g6.kappa)
    w = calibration.fit_weight(spectrum.beam_modes(cs.groups, 11)[0], cs.groups.kappa)
    assert w[1] > 0.9 and w[2] > 0.5
    assert _replica_error_n(cs, analytic.trace(cs), 16) < 0.02


def _replica_error_n(cs, ref, n: int) -> float:
    c = calibration.calibrate(cs.groups, n, chain_design.design(cs, segments=n).timestep)
    tip = replica.euler_tip(c, cs.groups, cs.base, ref.t_star)
    return float(np.abs(tip - ref.w_star).max() / np.abs(ref.w_star).max())
