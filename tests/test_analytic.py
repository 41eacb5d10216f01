"""The analytic (eigenfunction) solution: each test compares with an independent computation or a
physical fact; tolerances are justified where they are set."""

import dataclasses
import math

import numpy as np
import pytest
from beam_roots import cantilever_wavenumbers, clamped_pinned_wavenumbers
from scipy.optimize import brentq

from icsi_pipette.compare import analytic, eigen
from icsi_pipette.errors import PipetteError
from icsi_pipette.models import casefile
from icsi_pipette.models.params import Case, Groups


def _groups(**kw) -> Groups:
    base = dict(lam=1.0, zeta=0.0, kappa=0.0, eta=0.0, phi=0.0, tip="free")
    return Groups(**(base | kw))


def _scaled(periods=6.0, samples=3001, excitation=None, **groups) -> Case:
    g = {"lambda": 1.0, "zeta": 0.0, "kappa": 0.0, "eta": 0.0, "tip": "free"}
    g |= {("lambda" if k == "lam" else k): v for k, v in groups.items()}
    data = {"scaled": g, "output": {"periods": periods, "samples": samples}}
    if excitation:
        data["excitation"] = excitation
    return casefile.from_dict(data)


K_FREE = cantilever_wavenumbers(60)
K_PINNED = clamped_pinned_wavenumbers(60)


# ------------------------------------------------------------------------------ eigenvalues
@pytest.mark.parametrize("tip, k", [("free", K_FREE), ("pinned", K_PINNED)])
@pytest.mark.parametrize("lam", [1e-3, 5.38, 1e3])
def test_frequencies_match_characteristic_equations(tip, k, lam):
    # both sides are converged to ~1e-14 in k; 1e-6 (the brief's bound) leaves room for round-off
    omega = eigen.eigen(_groups(lam=lam, tip=tip), 60).omega
    assert np.max(np.abs(omega / (math.sqrt(lam) * k**2) - 1)) < 1e-6


def test_spring_tip_limits_approach_free_and_pinned():
    free, pinned = eigen.eigen(_groups(), 8).omega, eigen.eigen(_groups(tip="pinned"), 8).omega
    soft = eigen.eigen(_groups(tip="spring", phi=1e-6), 8).omega
    # a soft spring shifts omega^2 by ~phi X(1)^2 / (2 omega) (first order): ~1e-6 relative
    assert np.max(np.abs(soft / free - 1)) < 1e-5
    errs = [np.abs(eigen.eigen(_groups(tip="spring", phi=p), 4).omega / pinned[:4] - 1) for p in (1e5, 1e6)]
    # a stiff spring approaches the pinned tip as 1/phi: tenfold stiffer, tenfold closer
    assert np.all(errs[1] < 2e-3) and np.all(errs[0] / errs[1] == pytest.approx(10.0, rel=0.1))


@pytest.mark.parametrize("fill, expected", [("empty", (8.155, 51.11, 143.1)), ("mercury", (2.410, 15.11, 42.30))])
def test_paper_fig5_frequencies(fill, expected):
    # the notes print 4 significant digits: 1e-3 relative
    omega = [m.omega for m in eigen.modes(casefile.load(f"fig5_{fill}_scaled"), count=3)]
    assert omega == pytest.approx(expected, rel=1e-3)


def test_damping_ratio_and_states():
    ms = eigen.modes(casefile.load("fig5_empty_scaled"), count=3)
    assert [m.state for m in ms] == ["overdamped", "underdamped", "underdamped"]  # paper, Fig. 5 caption
    assert ms[0].damping_ratio == pytest.approx(64.4 / (2 * ms[0].omega), rel=1e-14)


def test_beck_column_flutter_and_pinned_buckling():
    # Beck's column (free tip, follower load): flutter at zeta/lam = 20.05 (literature, 4 digits)
    assert eigen.critical_load(_groups()) == pytest.approx(20.05, rel=5e-4)
    # clamped-pinned buckling: alpha = 4.4934 (tan a = a), zeta/lam = 20.19
    assert eigen.critical_load(_groups(tip="pinned")) == pytest.approx(4.493409457909064**2, rel=1e-5)
    assert eigen.eigen(_groups(zeta=19.0), 10).omega[0] > 0  # 0.95 of the flutter load still solves
    with pytest.raises(PipetteError, match=r"zeta = 21.0 is at or beyond the flutter load zeta_c = 20.0509536"):
        eigen.eigen(_groups(zeta=21.0), 10)


def test_follower_load_frequencies_match_shooting():
    # independent: integrate X'''' = (omega^2 X - zeta X'')/lam from the clamp (no basis, no adjoint)
    from scipy.integrate import solve_ivp

    g = _groups(lam=5.38, zeta=1.204, phi=32.6, tip="spring")

    def det(om):
        rhs = lambda x, y: np.concatenate([y[2:8], (om**2 * y[:2] - g.zeta * y[4:6]) / g.lam])  # noqa: E731
        y = solve_ivp(rhs, (0, 1), [0, 0, 0, 0, 1, 0, 0, 1], rtol=1e-12, atol=1e-14, method="DOP853").y[:, -1]
        r1, r2 = y[4:6], y[6:8] - g.phi * y[0:2]
        return r1[0] * r2[1] - r1[1] * r2[0]

    om = eigen.eigen(g, 2).omega
    ref = [brentq(det, w * 0.98, w * 1.02, xtol=1e-12) for w in om]
    assert om == pytest.approx(ref, rel=1e-9)  # shooting converged to ~1e-11


# ------------------------------------------------------------------------------ adjoint
def test_biorthogonality_with_follower_load():
    e = eigen.eigen(_groups(lam=5.38, zeta=1.204, phi=32.6, tip="spring"), 60)
    assert e.biorthogonality < 1e-10  # quadrature and null vectors at round-off
    xq, wq = eigen._gauss(float(e.a[-1]))
    X = e.shapes(xq)
    gram = (X * wq) @ X.T
    # the direct modes themselves are not orthogonal: the paper's projection mixes them
    assert np.max(np.abs(gram - np.diag(np.diag(gram)))) > 1e-3


def test_adjoint_boundary_conditions():
    g = _groups(lam=2.0, zeta=3.0, phi=10.0, tip="spring")
    e = eigen.eigen(g, 6)
    y = {k: e.shapes(np.array([0.0, 1.0]), derivative=k, adjoint=True) for k in range(4)}
    a2, scale = g.zeta / g.lam, e.a**3
    assert np.max(np.abs(y[0][:, 0]) + np.abs(y[1][:, 0] / e.a)) < 1e-10
    assert np.max(np.abs(y[2][:, 1] + a2 * y[0][:, 1]) / e.a**2) < 1e-10
    assert np.max(np.abs(y[3][:, 1] + a2 * y[1][:, 1] - g.phi * y[0][:, 1]) / scale) < 1e-10


def _harmonic_shape(g: Groups, om: float, x: np.ndarray) -> np.ndarray:
    """Steady shape W(x) for w(0,t) = e^{i om t} (complex): a direct 4x4 solve in exponentials."""
    c = -om**2 + 1j * g.kappa * om
    disc = np.sqrt(g.zeta**2 - 4 * g.lam * c + 0j)
    s = np.sqrt(np.array([(-g.zeta + disc) / (2 * g.lam), (-g.zeta - disc) / (2 * g.lam)]))
    s = np.concatenate([s, -s])
    row = lambda x, k: s**k * np.exp(s * x)  # noqa: E731
    A = np.array([row(0, 0), row(0, 1), row(1, 2), row(1, 3) - g.phi * row(1, 0)])
    return np.exp(np.outer(x, s)) @ np.linalg.solve(A, np.array([1, 0, 0, 0], complex))


def _harmonic_tip(g: Groups, om: float) -> complex:
    """Steady response W(1) to w(0,t) = e^{i om t}."""
    return complex(_harmonic_shape(g, om, np.array([1.0]))[0])


def test_adjoint_expansion_matches_direct_harmonic_solution_paper_projection_does_not():
    c = _scaled(lam=1.0, zeta=5.0, kappa=6.0, phi=32.6, tip="spring")
    t = c.time_grid()
    late = t >= 5.0  # transients ~ exp(-kappa t / 2) = 3e-7 by t = 5
    ref = np.imag(_harmonic_tip(c.groups, 2 * math.pi) * np.exp(2j * math.pi * t))
    err = {p: np.max(np.abs(analytic.trace(c, projection=p).w_star - ref)[late]) / np.max(np.abs(ref))
           for p in eigen.PROJECTIONS}
    assert err["adjoint"] < 2e-5  # truncation 1e-4 bound (measured 3e-7) + transient 3e-7
    assert err["paper"] > 0.03  # measured 6.5 %


# ------------------------------------------------------------------------------ static shape
@pytest.mark.parametrize("tip, phi", [("free", 0.0), ("spring", 32.6), ("pinned", 0.0)])
@pytest.mark.parametrize("zeta", [0.0, 1e-9, 1.204, 12.0])
def test_steady_shape_satisfies_its_bcs(tip, phi, zeta):
    g = _groups(lam=5.38, zeta=zeta, phi=phi, tip=tip)
    f = lambda x, k: eigen.steady_shape(g, np.array([x]), derivative=k)[0]  # noqa: E731
    tipres = {"free": f(1, 3), "spring": f(1, 3) - phi * f(1, 0), "pinned": f(1, 0)}[tip]
    assert max(abs(f(0, 0) - 1), abs(f(0, 1)), abs(f(1, 2)), abs(tipres)) < 1e-12
    x = np.linspace(0, 1, 7)
    ode = g.lam * eigen.steady_shape(g, x, derivative=3)  # lam f''' + zeta f' is constant (= shear)
    ode = ode + g.zeta * eigen.steady_shape(g, x, derivative=1)
    assert np.ptp(ode) < 1e-11 * max(1.0, np.max(np.abs(ode)))


def test_steady_shape_matches_paper_eq20():
    g = _groups(lam=5.38, zeta=1.204, phi=32.6, tip="spring")
    al, phi = math.sqrt(g.zeta / g.lam), g.phi
    A1 = phi * math.tan(al) / (al**3 * (math.tan(al) * math.sin(al) + math.cos(al)) - phi * (al - math.tan(al)))
    A2 = -A1 / math.tan(al)
    x = np.linspace(0, 1, 11)
    paper = A1 * np.cos(al * x) + A2 * np.sin(al * x) - al * A2 * x + 1 - A1
    assert np.max(np.abs(eigen.steady_shape(g, x) - paper)) < 1e-12


# ------------------------------------------------------------------------------ step response
def test_step_response_initial_and_final_state():
    g = _groups(lam=0.47, zeta=0.07, kappa=5.59, phi=32.6, tip="spring")
    x = np.array([0.3, 0.6, 1.0])
    # u(x, 0) = f - sum gamma X: the expansion of f converges like 1/N at interior points
    e40, e160 = (np.max(np.abs(analytic.step_response(g, x, [0.0], count=n))) for n in (40, 160))
    assert e160 < e40 / 2.5 and e160 < 0.02
    late = analytic.step_response(g, x, [20.0], count=40)[0]  # exp(-kappa 20 / 2) = 5e-25
    assert np.max(np.abs(late - eigen.steady_shape(g, x))) < 1e-12


def test_critical_damping_is_continuous():
    g = _groups(lam=5.38)
    w1 = eigen.eigen(g, 60).omega[0]
    c = _scaled(lam=5.38, eta=0.17)
    tr = [analytic.trace(c.replace(groups=dataclasses.replace(c.groups, kappa=2 * w1 * (1 + s))), count=60).w_star
          for s in (-1e-6, 0.0, 1e-6)]
    # the traces depend smoothly on kappa: a 1e-6 change moves them by ~1e-6 relative, no jump at beta = 0
    assert np.max(np.abs(tr[0] - tr[1])) < 1e-6 and np.max(np.abs(tr[2] - tr[1])) < 1e-6


# ------------------------------------------------------------------------------ time paths
@pytest.mark.parametrize("name", ["fig5_mercury_scaled", "fig6_empty_scaled"])
def test_convolution_path_matches_closed_form(name):
    c = casefile.load(name)
    a = analytic.trace(c, count=60)
    b = analytic.trace(c, count=60, time_method="convolution")
    peak = np.max(np.abs(a.w_star))
    assert np.max(np.abs(a.w_star - b.w_star)) < 1e-5 * peak  # measured ~1e-10
    assert b.meta["convolution_error"] < 1e-5


def test_truncation_estimate_bounds_the_error():
    c = casefile.load("fig5_mercury_scaled")
    tr, ref = analytic.trace(c), analytic.trace(c, count=400)
    assert tr.meta["truncation_error"] < 1e-4 and tr.meta["modes"] >= 60
    err = np.max(np.abs(tr.w_star - ref.w_star)) / np.max(np.abs(ref.w_star))
    assert err < tr.meta["truncation_error"]  # the estimate is an upper bound (measured 7x)


def test_pinned_tip_does_not_move_but_its_interior_does():
    c = _scaled(lam=5.38, kappa=64.4, eta=0.17, tip="pinned")
    assert np.max(np.abs(analytic.trace(c, count=60).w_star)) < 1e-13  # X_n(1) = f(1) = 0
    mid = analytic.trace(c, station=0.5, count=60)
    assert mid.meta["time_method"] == "closed_form" and np.max(np.abs(mid.w_star)) > 0.1


def test_vacuum_undamped_response_is_particular_plus_free_modes():
    # kappa = eta = 0, b = sin(2 pi t): w = W(x) sin(2 pi t) + h, h a free vibration with h(x,0) = 0,
    # h_t(x,0) = -2 pi W(x), so h(1,t) = -2 pi sum c_n X_n(1) sin(omega_n t)/omega_n with c_n the
    # expansion of the directly solved W. Identity for the same 60 modes: round-off (1e-9).
    c = _scaled(lam=5.38, periods=6.0, samples=3001)
    g, t = c.groups, c.time_grid()
    e = eigen.eigen(g, 60)
    xq, wq = eigen._gauss(float(e.a[-1]))
    cw = (e.shapes(xq, adjoint=True) @ (wq * _harmonic_shape(g, 2 * math.pi, xq).real)) / e.norm_xy
    free = np.sin(np.outer(t, e.omega)) @ (-2 * math.pi * cw * e.shapes(np.ones(1))[:, 0] / e.omega)
    forced = _harmonic_shape(g, 2 * math.pi, np.ones(1))[0].real * np.sin(2 * math.pi * t)
    resid = analytic.trace(c, count=60).w_star - forced
    assert np.max(np.abs(resid - free)) < 1e-9 * np.max(np.abs(resid))
    # and without the modal projection: a least-squares fit of the first (unaliased) frequencies
    coef, *_ = np.linalg.lstsq(np.sin(np.outer(t, e.omega[:8])), resid, rcond=None)
    assert coef[0] == pytest.approx(-2 * math.pi * cw[0] * e.shapes(np.ones(1))[0, 0] / e.omega[0], rel=1e-5)


# ------------------------------------------------------------------------------ spectra, force
def test_spectrum_and_first_mode_amplitude():
    s = analytic.step_spectrum(_groups(lam=5.38), count=5)
    # clamped-free participation of mode 1 at the tip: X_1(1) int X_1 / int X_1^2 = 1.5660
    assert s["amplitude"][0] == pytest.approx(1.5660, abs=1e-4)
    sp = analytic.spectrum(casefile.load("fig4_empty_scaled"), count=5)
    # free tip, no axial load: omega_n / omega_1 = (k_n / k_1)^2 (independent roots, ~1e-14)
    assert sp["ratio"] == pytest.approx((K_FREE[:5] / K_FREE[0]) ** 2, rel=1e-9)
    assert np.all(np.diff(sp["omega"]) > 0)
    assert sp["amplitude"][0] > 4 * sp["amplitude"][1]  # mode 1 near the forcing (Fig. 4d)


def test_shear_force_units_and_errors():
    sc = analytic.shear_force(casefile.load("fig6_empty_scaled"))
    assert sc["unit"] == "k_L a0"
    ph = analytic.shear_force(casefile.load("fig6_empty"))
    p = casefile.load("fig6_empty").physical
    assert ph["unit"] == "N"
    tr = analytic.trace(casefile.load("fig6_empty"))
    # F_s = k_L a0 w*(1, t) (paper); forces ~1e-6 N, so 1e-18 N is round-off
    assert np.allclose(ph["force"], p.stiffness * p.amplitude * tr.w_star, rtol=0, atol=1e-18)
    with pytest.raises(PipetteError, match="tip = free"):
        analytic.shear_force(casefile.load("fig5_empty_scaled"))


@pytest.mark.parametrize("station", [-0.1, 1.5, float("nan")])
def test_bad_station(station):
    with pytest.raises(PipetteError, match="station"):
        analytic.trace(casefile.load("fig5_empty_scaled"), station=station)


@pytest.mark.parametrize("field", ["zeta", "kappa", "phi"])
@pytest.mark.parametrize("value", [-1.0, float("nan")])
def test_bad_group_names_the_field(field, value):
    with pytest.raises(PipetteError, match=rf"^{field} = .*accepted: finite and >= 0"):
        eigen.eigen(_groups(**{field: value}), 4)


@pytest.mark.parametrize("tip, zeta", [("free", 0.0), ("free", 1.0), ("spring", 1.204), ("pinned", 0.5), ("spring", 0.0)])
def test_closed_form_norms_and_projections_match_quadrature(tip, zeta):
    """eigen's Gram-matrix norms and boundary-term projections of f against direct Gauss
    quadrature of the same modes (the one place the integrals are formed), 400 modes."""
    g = _groups(lam=5.38, zeta=zeta, phi=7244.0 if tip == "spring" else 0.0, tip=tip)
    e = eigen.eigen(g, 400)
    xq, wq = eigen._gauss(float(e.a[-1]))
    X, Y = e.shapes(xq), e.shapes(xq, adjoint=True)
    f = eigen.steady_shape(g, xq)
    assert (X**2) @ wq == pytest.approx(1.0, abs=1e-12)
    assert (Y**2) @ wq == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(np.sum(X * Y * wq, axis=1), e.norm_xy, rtol=0, atol=1e-12)
    scale = np.abs(e.gamma).max()
    np.testing.assert_allclose((Y @ (wq * f)) / e.norm_xy, e.gamma, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(X @ (wq * f), e.gamma_paper, rtol=0, atol=1e-12 * scale)


def test_gram_near_zero_b():
    """The basis Gram matrix where b = sqrt(a^2 - zeta/lam) -> 0 (series branch) and above it."""
    a = np.array([2.0, 2.0, 2.0, 2.0, 3.5, 40.0])
    b = np.array([0.0, 1e-7, 0.0999, 0.1001, 2.0, 39.0])
    xq, wq = eigen._gauss(float(a.max()))
    parts = np.array(eigen._basis_parts(a, b, xq, 0))
    np.testing.assert_allclose(eigen._gram(a, b), np.einsum("imp,jmp,p->mij", parts, parts, wq), rtol=0, atol=1e-14)


def test_end_values_are_the_basis_at_the_ends():
    """The root search's end-point rows (written out for speed) equal _basis_parts at x = 0 and 1,
    for small and large wavenumbers, b from 0 (series branch) to ~a."""
    a = np.array([1.9, 2.0, 3.0, 7.5, 60.0, 1200.0])
    b = np.array([1.9, 0.0, 5e-5, 7.0, 59.0, 1199.0])
    d0, d1 = eigen._end_values(a, b)
    # _basis_parts forms cos(a x + k pi / 2): rounding the phase costs ~eps a (1.0e-13 at a = 1200)
    tol = 4 * np.finfo(float).eps * np.maximum(a, 1.0)[:, None]
    for k in range(4):
        ref = np.stack(eigen._basis_parts(a, b, np.array([0.0, 1.0]), k), axis=-1)
        scale = np.abs(ref).max(axis=(1, 2))[:, None]
        assert np.all(np.abs(d0[k] - ref[:, 0, :]) / scale <= tol)
        assert np.all(np.abs(d1[k] - ref[:, 1, :]) / scale <= tol)
