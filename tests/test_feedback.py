"""Active damping (studies/shaping.py `feedback`): velocity feedback on the holder through the
dm_control environment (sim/environment.py, control = "holder"), on a short fig6_mercury."""

import functools
import math

import numpy as np
import pytest
from scipy.integrate import quad

from icsi_pipette.models import casefile
from icsi_pipette.studies import shaping as study

# 3 periods: the residual window (the last 2 periods) is t* = 1..3, after the 10 us pulse (t* = 0.06)
SHORT = {"output.periods": 3.0, "output.samples": 1501}
GAIN = 0.02  # small: no saturation (|g v| <= 0.02 x 2 pi a0 f0 << 1), the holder stays a linear oscillator


@functools.cache
def _rows():
    case = casefile.with_changes("fig6_mercury", SHORT)
    res = study.feedback("fig6_mercury_short", gains=(0.0, GAIN), errors=(0.0,), case=case)
    return case, {(r["control"], r["gain"]): r for r in res["rows"]}


def test_gain_zero_reproduces_the_unshaped_holder_run():
    """The environment's null action is sim/holder.py's run: gain 0 gives the unshaped row's metrics
    (to round-off: the same model, controls and mj_step arithmetic), without any holder force."""
    _, rows = _rows()
    zero, none = rows[("velocity", 0.0)], rows[("none", 0.0)]
    for k in ("peak_relative_m", "peak_tip_m", "residual_rms_m", "shoulder_residual_rms_m", "shear_force_n"):
        assert zero[k] == pytest.approx(none[k], rel=1e-9, abs=0.0)
        assert zero[f"{k}_ratio"] == pytest.approx(1.0, rel=1e-9)
    assert zero["peak_holder_force_n"] == 0.0 and zero["saturated_fraction"] == 0.0


def test_positive_gain_damps_the_holder_as_an_added_damper():
    """action = -g v* (v* in a0 f0, force in k_h a0) adds a damper g k_h (t* units) to the holder's mode
    M_h y'' + c_h y' + k_h y = 0: its decay rate grows from eps_h by D = g k_h / (2 M_h) = g w_n^2 / 2.
    Both runs start from the same pulse impulse (its 10 us are short against the decay), so the
    shoulder's RMS over t* = 1..3 falls by sqrt(int e^{-2 (eps + D) t} sin^2 / int e^{-2 eps t} sin^2)
    (0.496 at g = 0.02). Tolerance 5 %: the control's one-step hold (a phase lag w dt = 0.013 rad),
    the pipette's reaction (rhoA L / M_h ~ 1e-4) and the damped-frequency shift (zeta ~ 0.09)."""
    case, rows = _rows()
    fb, none = rows[("velocity", GAIN)], rows[("none", 0.0)]
    h = study.holder.with_default_holder(case).holder
    eps, wn2 = h.decay_star, (2 * math.pi * h.frequency_star) ** 2 + h.decay_star ** 2
    extra = GAIN * wn2 / 2

    def energy(a):
        return quad(lambda t: math.exp(-2 * a * t) * math.sin(2 * math.pi * h.frequency_star * t) ** 2, 1.0, 3.0,
                    limit=200)[0]

    predicted = math.sqrt(energy(eps + extra) / energy(eps))
    ratio = fb["shoulder_residual_rms_m"] / none["shoulder_residual_rms_m"]
    assert 0.4 < predicted < 0.6
    assert ratio == pytest.approx(predicted, rel=0.05)
    assert ratio < 1.0 and fb["residual_rms_m"] < none["residual_rms_m"]  # the tip's ringing follows
    assert 0.0 < fb["peak_holder_force_n"] and fb["saturated_fraction"] == 0.0


def test_membrane_force_observation_is_the_spring_shear():
    """F_s,max from the tip_deflection observation (k_L a0 max|w*(1)|) is the SI observation's."""
    case = casefile.with_changes("fig6_mercury", SHORT)
    fb = study.velocity_feedback(study.holder.with_default_holder(case), GAIN)
    from icsi_pipette.models import units

    np.testing.assert_allclose(fb["membrane_force_n"], units.spring_force(case, fb["w_star"]), rtol=1e-12, atol=0)
