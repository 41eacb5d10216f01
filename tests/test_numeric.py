"""compare/numeric.py on its own: element correctness, convergence orders, physical limits.

Every reference here is computed independently of the FE code (closed forms, roots solved here).
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from beam_roots import cantilever_wavenumbers

from icsi_pipette.compare import numeric
from icsi_pipette.errors import PipetteError
from icsi_pipette.models import casefile
from icsi_pipette.models.params import Case


def _case(**scaled) -> Case:
    tables = {"scaled": {"lambda": 0.47, "tip": "free", **{k: v for k, v in scaled.items() if k not in ("excitation", "output")}},
              "excitation": scaled.get("excitation", {"kind": "decaying_sine"}),
              "output": scaled.get("output", {"periods": 6.0, "samples": 3001})}
    return casefile.from_dict(tables)


def test_shape_function_derivatives_match_finite_differences():
    # a wrong sign in one Hermite slope only shows with a follower/geometric term: check all
    h, p = 0.3, 9
    xi = np.linspace(-0.9, 0.9, 7)
    d = 1e-6
    v, dv, ddv = numeric.shape_functions(xi, h, p)
    vp, _, _ = numeric.shape_functions(xi + d, h, p)
    vm, _, _ = numeric.shape_functions(xi - d, h, p)
    np.testing.assert_allclose(dv, (vp - vm) / (2 * d) * 2 / h, atol=1e-7)
    _, dvp, _ = numeric.shape_functions(xi + d, h, p)
    _, dvm, _ = numeric.shape_functions(xi - d, h, p)
    np.testing.assert_allclose(ddv, (dvp - dvm) / (2 * d) * 2 / h, atol=1e-5)
    # nodal meaning of the first four: w1, w1', w2, w2' (slopes in x); bubbles vanish with slope
    v, dv, _ = numeric.shape_functions(np.array([-1.0, 1.0]), h, p)
    np.testing.assert_allclose(v[:4], [[1, 0], [0, 0], [0, 1], [0, 0]], atol=1e-15)
    np.testing.assert_allclose(dv[:4], [[0, 0], [1, 0], [0, 0], [0, 1]], atol=1e-13)
    np.testing.assert_allclose(v[4:], 0, atol=1e-15)
    np.testing.assert_allclose(dv[4:], 0, atol=1e-12)


def test_cubic_element_matrices_are_the_textbook_ones():
    h = 0.37
    m, kb, kg = numeric.element_matrices(h, 3)
    m_ref = h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h**2, 13 * h, -3 * h**2],
                                [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h**2, -22 * h, 4 * h**2]])
    kb_ref = np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h**2, -6 * h, 2 * h**2],
                       [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h**2, -6 * h, 4 * h**2]]) / h**3
    kg_ref = np.array([[36, 3 * h, -36, 3 * h], [3 * h, 4 * h**2, -3 * h, -h**2],
                       [-36, -3 * h, 36, -3 * h], [3 * h, -h**2, -3 * h, 4 * h**2]]) / (30 * h)
    for a, b in ((m, m_ref), (kb, kb_ref), (kg, kg_ref)):
        np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-13 * np.abs(b).max())


def test_cubic_hermite_frequencies_converge_at_order_four():
    c = _case(kappa=0.0)
    exact = np.sqrt(c.groups.lam) * cantilever_wavenumbers(3) ** 2
    errs = []
    for ne in (4, 8, 16):
        om = np.array([m.omega for m in numeric.modes(c, count=3, elements=ne, degree=3)])
        errs.append(om / exact - 1)
    errs = np.array(errs)
    assert np.all(errs > 0)  # Rayleigh-Ritz: conforming elements bound the frequencies from above
    order = np.log2(errs[1] / errs[2])
    # theory: omega error ~ h^(2(p-1)) = h^4 for cubics; 16 elements are in the asymptotic range
    assert np.all((order > 3.8) & (order < 4.2)), order


def test_high_order_elements_converge_exponentially():
    c = _case(kappa=0.0)
    exact = np.sqrt(c.groups.lam) * cantilever_wavenumbers(8) ** 2
    e8 = np.abs([m.omega for m in numeric.modes(c, count=8, elements=4, degree=8)] / exact - 1)
    e16 = np.abs([m.omega for m in numeric.modes(c, count=8, elements=4, degree=16)] / exact - 1)
    assert e8.max() > 1e-6  # degree 8 on 4 elements does not resolve mode 8 ...
    assert e16.max() < 1e-10  # ... degree 16 does, to round-off of the generalized eigenproblem


def _slow_step(**scaled) -> Case:
    # tanh(0.5 t) over 40 periods with kappa = 10: every mode decays as exp(-5 t) and b' ~ 2 e^{-40}
    return _case(kappa=10.0, step_rate=0.5, excitation={"kind": "tanh_step"},
                 output={"periods": 40.0, "samples": 401}, **scaled)


def test_static_limit_free_tip_is_rigid_translation():
    tr = numeric.trace(_slow_step(), elements=4, degree=8)
    assert abs(tr.w_star[-1] - 1.0) < 1e-9  # round-off only: the static shape is exactly w = 1


def test_static_limit_spring_tip_matches_hand_solution():
    phi = 32.6
    tr = numeric.trace(_slow_step(tip="spring", phi=phi), elements=4, degree=8)
    # lam w'''' = 0, w(0)=1, w'(0)=0, w''(1)=0, w'''(1)=phi w(1): w = 1 - 3c x^2 + c x^3 with
    # c (6 + 2 phi) = phi, so w(1) = 1 - 2c = 3 / (3 + phi). A cubic is in the FE space: exact.
    assert abs(tr.w_star[-1] - 3.0 / (3.0 + phi)) < 1e-9


def test_static_limit_with_follower_load_matches_hand_solution():
    lam, zeta, phi = 0.47, 3.0, 32.6
    tr = numeric.trace(_slow_step(tip="spring", phi=phi, zeta=zeta), elements=4, degree=16, station=1.0)
    mid = numeric.trace(_slow_step(tip="spring", phi=phi, zeta=zeta), elements=4, degree=16, station=0.55)
    # lam w'''' + zeta w'' = 0: w = A cos ax + B sin ax + C x + D, a^2 = zeta/lam; the four BCs:
    # w(0) = 1, w'(0) = 0, w''(1) = 0, w'''(1) = phi w(1)  (follower: no zeta w' in the shear)
    a = np.sqrt(zeta / lam)
    ca, sa = np.cos(a), np.sin(a)
    bc = np.array([[1, 0, 0, 1], [0, a, 1, 0], [-a * a * ca, -a * a * sa, 0, 0],
                   [a**3 * sa - phi * ca, -a**3 * ca - phi * sa, -phi, -phi]])
    A, B, C, D = np.linalg.solve(bc, [1, 0, 0, 0])
    f = lambda x: A * np.cos(a * x) + B * np.sin(a * x) + C * x + D
    # not a polynomial: degree 16 on 4 elements approximates cos/sin to ~1e-12
    assert abs(tr.w_star[-1] - f(1.0)) < 1e-8
    assert abs(mid.w_star[-1] - f(0.55)) < 1e-8


def test_pinned_tip_does_not_move():
    c = _case(tip="pinned", zeta=2.0, kappa=5.59)
    tip = numeric.trace(c, elements=4, degree=12)
    near = numeric.trace(c, elements=4, degree=12, station=0.9)
    assert np.max(np.abs(tip.w_star)) == 0.0  # the DOF is removed, not penalised
    assert np.max(np.abs(near.w_star)) > 0.05  # ... while the span does move


def test_exact_and_polynomial_time_integrators_agree():
    # decaying sine: the augmented-expm path is exact; the general path's error is measured here
    c = casefile.load("fig5_mercury")
    w_exact, _ = numeric.solve(c, np.array([1.0]), elements=4, degree=16, integrator="exact")
    w_poly, _ = numeric.solve(c, np.array([1.0]), elements=4, degree=16, integrator="polynomial")
    # degree-7 forcing on dt* = 0.002: interpolation error ~ (2 pi dt)^8 / 8! ~ 1e-18, so round-off
    assert np.max(np.abs(w_exact - w_poly)) < 1e-9 * np.max(np.abs(w_exact))


def test_sampled_base_matches_its_closed_form():
    # a sampled copy of the decaying sine switched on at t0 and off (held) at t1, both inside a
    # time step (dt* = 0.002): the velocity jumps there are applied by splitting the step
    c = casefile.load("fig4_mercury")
    t0, t1 = 0.501, 4.2493
    ts = np.linspace(t0, t1, 7497)
    ws = np.exp(-c.base.eta * (ts - t0)) * np.sin(2 * np.pi * (ts - t0))
    ws[0] = 0.0
    sampled = c.replace(base=dataclasses.replace(c.base, kind="sampled", t_samples=tuple(ts), w_samples=tuple(ws)))
    t = sampled.time_grid()
    w_s = numeric.trace(sampled, elements=4, degree=20).w_star
    assert np.all(w_s[t < t0] == 0.0)
    # reference: time invariance, the closed-form sine started at 0 on a grid of dt/2, so that
    # t - t0 = 0.001 (2 j + 1) are its odd samples (exact-in-time path)
    late = c.replace(periods=6.0 - t0, samples=5500)
    w_ref = numeric.trace(late, elements=4, degree=20).w_star[1::2]
    on = t > t0
    w_on, w_ref = w_s[on], w_ref[: on.sum()]
    before_t1 = t[on] < t1
    # what differs is the base itself: the natural cubic spline (h = 5e-4) misses b'' = -4 pi eta
    # at t0 (error ~ h |b''| in velocity over the end intervals), ~1e-5 of the response
    err = np.max(np.abs(w_on[before_t1] - w_ref[before_t1])) / np.max(np.abs(w_ref))
    assert err < 1e-4, err
    # after t1 the base is held: the response differs from the continuing sine
    assert np.max(np.abs(w_on[~before_t1] - w_ref[~before_t1])) > 1e-2


def test_default_resolution_is_converged_on_the_hardest_case():
    # fig4_mercury: no damping, lam = 0.47, impulsive start. Error ~ unresolved mode tail; the
    # default must sit within 2e-5 of the peak of a ~2x finer solution (docs/NUMERIC.md)
    c = casefile.load("fig4_mercury").replace(samples=1201)
    w = numeric.trace(c).w_star
    fine = numeric.trace(c, elements=12, degree=36).w_star
    assert np.max(np.abs(w - fine)) < 2e-5 * np.max(np.abs(fine))


def test_cubic_trace_converges_slowly_because_of_the_impulsive_start():
    # the impulsive start excites modes with tip amplitude ~ k_n^-3: cubic-element phase errors
    # ~ t (k h)^4 omega leave an error ~ h^(4/3) (docs/NUMERIC.md); it must still fall steadily
    c = casefile.load("fig4_mercury").replace(samples=1201)
    w = {ne: numeric.trace(c, elements=ne, degree=3).w_star for ne in (16, 32, 64)}
    d1 = np.max(np.abs(w[16] - w[32]))
    d2 = np.max(np.abs(w[32] - w[64]))
    assert 1.0 < np.log2(d1 / d2) < 2.5


def test_flutter_names_zeta():
    c = casefile.load("fig6_empty")
    g = c.groups
    ok = c.replace(groups=dataclasses.replace(g, zeta=30 * g.lam))  # flutter at 37.18 lam (phi = 32.6)
    assert numeric.modes(ok, count=3)[0].omega > 0
    beyond = c.replace(groups=dataclasses.replace(g, zeta=40 * g.lam))
    with pytest.raises(PipetteError, match="zeta"):
        numeric.modes(beyond, count=3)
    undamped = beyond.replace(groups=dataclasses.replace(beyond.groups, kappa=0.0))
    with pytest.raises(PipetteError, match="zeta"):
        numeric.trace(undamped)


@pytest.mark.parametrize("kw, field", [({"elements": 0}, "elements 0"), ({"degree": 2}, "degree 2")])
def test_bad_resolution_names_the_field(kw, field):
    with pytest.raises(PipetteError, match=field):  # not silently replaced by the default
        numeric.trace(_case(), **kw)
