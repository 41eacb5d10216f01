"""Input shapers (models/shaping.py) against the closed form, with an independent exact integration
of the oscillator (matrix exponential between the impulses), and the shaped drive on the holder."""

import math

import numpy as np
import pytest
import scipy.linalg as sla

from icsi_pipette.models import shaping

W0 = 2 * math.pi  # the holder at f0, in t* units
ZETAS = (0.0, 0.0265165, 0.08)  # undamped, the default holder (eps = 1000/s at 6 kHz), more damped


def residual_amplitude(times, amps, omega, zeta, *, plant_omega=None):
    """Integrate x'' + 2 zeta w x' + w^2 x = sum A_i delta(t - t_i) exactly (expm of the state matrix
    between impulses, velocity jumps A_i at t_i); the amplitude after the last impulse, relative to the
    free response of one unit impulse at that time (sqrt(x^2 + ((v + zeta w x)/w_d)^2) vs 1/w_d)."""
    w = plant_omega or omega
    a = np.array([[0.0, 1.0], [-w * w, -2 * zeta * w]])
    state, t_prev = np.zeros(2), 0.0
    for ti, ai in zip(times, amps):
        state = sla.expm(a * (ti - t_prev)) @ state + np.array([0.0, ai])
        t_prev = ti
    wd = w * math.sqrt(1 - zeta**2)
    x, v = state
    return math.hypot(x, (v + zeta * w * x) / wd) * wd


@pytest.mark.parametrize("zeta", ZETAS)
def test_zv_closed_form_and_zero_residual(zeta):
    s = shaping.zv(W0, zeta)
    k = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    wd = W0 * math.sqrt(1 - zeta**2)
    assert s.times == pytest.approx((0.0, math.pi / wd), abs=1e-15)
    assert s.amplitudes == pytest.approx((1 / (1 + k), k / (1 + k)), abs=1e-15)
    assert residual_amplitude(s.times, s.amplitudes, W0, zeta) < 1e-13
    assert shaping.residual(s.times, s.amplitudes, W0, zeta) < 1e-13


@pytest.mark.parametrize("zeta", ZETAS)
def test_zvd_closed_form_zero_residual_and_zero_derivative(zeta):
    s = shaping.zvd(W0, zeta)
    k = math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    t_d = 2 * math.pi / (W0 * math.sqrt(1 - zeta**2))
    assert s.times == pytest.approx((0.0, t_d / 2, t_d), abs=1e-15)
    assert s.amplitudes == pytest.approx(np.array([1, 2 * k, k * k]) / (1 + k) ** 2, abs=1e-15)
    assert residual_amplitude(s.times, s.amplitudes, W0, zeta) < 1e-13
    # a double zero: V(w0 (1 +- h)) = O(h^2), so dV/dw -> 0 (the ZV's slope is ~pi/2 per unit dw/w)
    for h in (1e-3, 1e-4):
        v = [residual_amplitude(s.times, s.amplitudes, W0, zeta, plant_omega=W0 * (1 + sg * h)) for sg in (-1, 1)]
        # undamped, V = |(1 + e^{i pi (1 + h)}) / 2|^2 = sin^2(pi h / 2) <= (pi h / 2)^2; damping lowers it
        # (0.92 and 0.77 of that here); 1 % for the integration's round-off
        assert max(v) <= 1.01 * (math.pi * h / 2) ** 2
        zv = shaping.zv(W0, zeta)
        assert residual_amplitude(zv.times, zv.amplitudes, W0, zeta, plant_omega=W0 * (1 + h)) / h > 1.0


@pytest.mark.parametrize("zeta", ZETAS)
def test_ei_residual_equals_tolerance_with_zero_slope_and_two_zeros(zeta):
    s = shaping.ei(W0, zeta, 0.05)
    assert sum(s.amplitudes) == pytest.approx(1.0, abs=1e-14)
    assert residual_amplitude(s.times, s.amplitudes, W0, zeta) == pytest.approx(0.05, abs=1e-10)
    h = 1e-5
    v = [residual_amplitude(s.times, s.amplitudes, W0, zeta, plant_omega=W0 * (1 + sg * h)) for sg in (-1, 1)]
    assert abs(v[1] - v[0]) / (2 * h) < 1e-4  # dV/dw = 0 at the design frequency (a hump)
    grid = W0 * np.linspace(0.7, 1.3, 1201)
    vv = np.array([residual_amplitude(s.times, s.amplitudes, W0, zeta, plant_omega=w) for w in grid])
    lo, hi = vv[grid < W0].min(), vv[grid > W0].min()
    assert lo < 2e-3 and hi < 2e-3  # the two zeros either side (to the grid's resolution)
    if zeta == 0.0:
        assert s.amplitudes == pytest.approx((1.05 / 4, 0.95 / 2, 1.05 / 4), abs=1e-15)
    # the insensitivity: V <= 5 % over a wider band than the ZVD's
    zvd = shaping.zvd(W0, zeta)
    vz = np.array([residual_amplitude(zvd.times, zvd.amplitudes, W0, zeta, plant_omega=w) for w in grid])
    assert np.ptp(grid[vv <= 0.0501]) > 1.3 * np.ptp(grid[vz <= 0.05])


def test_cost_and_train_keep_the_impulse():
    from icsi_pipette.models.params import Pulse

    s = shaping.zvd(W0, 0.0265165)
    assert s.duration == pytest.approx(s.times[-1]) and s.centroid == pytest.approx(np.dot(s.times, s.amplitudes))
    p = Pulse(shape="half_sine", width_star=0.06, repetition_star=2 / 6000)
    dt = 1e-3
    steps = shaping.train_steps(p, s, timestep=dt, steps=1500)
    assert steps.sum() * dt == pytest.approx(2 * 0.06 / math.pi, rel=1e-12)  # the same axial impulse
    t = np.arange(0, 1.5, 1e-4)
    cont = shaping.train(p, s, t)
    assert np.trapezoid(cont, t) == pytest.approx(2 * 0.06 / math.pi, rel=1e-4)
    with pytest.raises(Exception, match="accepted"):
        shaping.design("zz", W0, 0.0)


def test_zv_on_the_holder_in_mujoco_cancels_the_shoulder_ringing():
    """The hook (sim/holder.py pulse_train): the heavy free holder shaped by ZV stops ringing after t2."""
    from icsi_pipette.models import casefile
    from icsi_pipette.sim import holder

    case = holder.with_holder(casefile.load("fig5_mercury"), mass_ratio=1e8).replace(periods=2.0, samples=1001)
    s = shaping.for_holder("zv", case.holder)
    tr = holder.trace(case, pulse_train=shaping.pulse_train(case.pulse, s))
    ref = holder.trace(case)
    late = tr.t_star > 0.6
    assert np.max(np.abs(tr.base_star[late])) < 2e-3 * np.max(np.abs(ref.base_star[late]))


def test_the_animation_plays_the_shaped_holder_run():
    """renders/source.py holder_joint_history (what the design video shows) is the holder run of
    sim/holder.py with the same pulse train, at the true amplitude: the shoulder's motion agrees
    with holder.trace sample for sample, and ZV stops its ringing in the animation too."""
    from icsi_pipette.models import casefile
    from icsi_pipette.renders import source
    from icsi_pipette.sim import holder

    case = holder.with_holder(casefile.load("fig5_mercury"), mass_ratio=1e8).replace(periods=2.0, samples=1001)
    train = shaping.pulse_train(case.pulse, shaping.for_holder("zv", case.holder))
    tr = holder.trace(case, pulse_train=train, linear=False)
    hist, spec = source.holder_joint_history(case, tr.t_star, pulse_train=train)
    assert {j.name for j in spec.joints} == set(hist)  # the scene can pose every joint of the spec
    # the same steps of the same model: equal to round-off (the output samples fall on steps)
    assert hist["base_slide"] / tr.meta["model_amplitude"] == pytest.approx(tr.base_star, abs=1e-12)
    late = tr.t_star > 0.6
    unshaped, _ = source.holder_joint_history(case, tr.t_star)
    assert np.max(np.abs(hist["base_slide"][late])) < 2e-3 * np.max(np.abs(unshaped["base_slide"][late]))


def test_custom_train_normalises_sorts_and_reproduces_zv():
    """The general train of `pipette design` (drive.shaper = custom): weights normalised to sum 1 (the
    axial impulse kept), impulses sorted by time; ZV's own times and weights give ZV's zero residual."""
    zeta = 0.0265165
    zv = shaping.zv(W0, zeta)
    s = shaping.custom(zv.times, [1.0, zv.amplitudes[1] / zv.amplitudes[0]])
    assert s.kind == "custom" and s.amplitudes == pytest.approx(zv.amplitudes, rel=1e-14)
    assert residual_amplitude(s.times, s.amplitudes, W0, zeta) < 1e-13
    s = shaping.custom([0.0, 0.9, 0.3], [2.0, 1.0, 1.0])
    assert s.times == (0.0, 0.3, 0.9) and s.amplitudes == pytest.approx((0.5, 0.25, 0.25)) and s.duration == 0.9
    for times, weights in (([0.0, -0.1], [1, 1]), ([0.1, 0.2], [1, 1]), ([0.0, 0.1], [1, -1]), ([0.0] * 5, [1] * 5),
                           ([0.0, 0.1], [1.0])):
        with pytest.raises(Exception, match="custom train"):
            shaping.custom(times, weights)
    with pytest.raises(Exception, match="custom"):
        shaping.design("custom", W0, zeta)
