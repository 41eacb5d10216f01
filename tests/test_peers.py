"""Peer rod simulators (bench/peers): physical checks against the exact cantilever (< 60 s).

PyElastica is optional: its tests skip with the reason when it is not installed.
"""

from __future__ import annotations

import math
import pathlib
import sys

import mujoco
import numpy as np
import pytest

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[1] / "bench"))

from peers import elastica, flexcomp  # noqa: E402

from icsi_pipette.compare import analytic  # noqa: E402
from icsi_pipette.compare.metrics import compare  # noqa: E402
from icsi_pipette.models import casefile  # noqa: E402

K1 = 1.8751040687119611
LAM = 5.384  # fig4_empty


def _rel_freq_error(elements: int, layout: str) -> float:
    w = flexcomp.natural_frequency(lam=LAM, elements=elements, layout=layout, periods=6, per_period=400)
    return w / (math.sqrt(LAM) * K1**2) - 1


def test_flexcomp_staggered_frequency_converges_at_second_order():
    # Measured +0.53 % (N = 10), +0.13 % (N = 20): the cell-centred layout is O(N^-2), so the ratio
    # is ~4 (bounds 3..5 leave room for the zero-crossing estimate's ~1e-4 noise).
    e10, e20 = _rel_freq_error(10, "staggered"), _rel_freq_error(20, "staggered")
    assert abs(e20) < 3e-3
    assert 3.0 < e10 / e20 < 5.0


def test_flexcomp_plain_layout_is_first_order_low():
    # The obvious layout (vertex at the clamp, full mass at the tip) loses ~2/N: a clamp at -h/2
    # lengthens the tip by h/2 (-h/L) and the tip vertex carries h/2 too much (-h/L). Measured -9.2 %.
    e20 = _rel_freq_error(20, "plain")
    assert -0.12 < e20 < -0.07


def test_flexcomp_inertia_box_drag_is_c_per_length():
    # With viscosity 1 and inertiabox d = kappa h / (6 pi), each vertex feels -kappa h v (c = kappa in
    # model units): checked on the passive force of a lateral velocity at one vertex.
    kappa, n = 5.589, 10
    xml = flexcomp.model_xml(lam=0.4675, kappa=kappa, elements=n, timestep=1e-4)
    rod = flexcomp.Rod(xml, "staggered")
    m, d = rod.model, rod.data
    v = 0.3
    d.qvel[rod.lat_v[3]] = v
    mujoco.mj_forward(m, d)
    assert d.qfrc_passive[rod.lat_v[3]] == pytest.approx(-kappa * v / n, rel=1e-9)


def test_flexcomp_trace_converges_to_analytic():
    # fig4_empty, 2 periods, Euler at 0.95 of the explicit limit. The error is phase drift of the
    # O(N^-2) mode errors, so doubling N must cut e_max well below half; 1.55 % measured over 6
    # periods at N = 40, less over 2.
    c = casefile.load("fig4_empty").replace(periods=2.0, samples=1001)
    ref = analytic.trace(c)
    errs = []
    for n, dt in ((20, 5e-4), (40, 1.25e-4)):
        tr = flexcomp.simulate(c, elements=n, timestep=dt, integrator="Euler")
        assert tr.meta["tracking_error"] < 1e-3  # base follows b(t) within 1e-3 a0
        errs.append(compare(ref, tr)["e_max"])
    assert errs[1] < 0.5 * errs[0]
    assert errs[1] < 0.02


@pytest.mark.skipif(not elastica.available(), reason="pyelastica not installed (optional benchmark dependency)")
def test_elastica_staggered_clamp_beats_plain_and_converges():
    # fig4_mercury over half a period at 0.9 of the stable step: measured e_max 35 % (plain, N = 10),
    # 18 % (staggered, N = 10), 6.6 % (staggered, N = 20).
    c = casefile.load("fig4_mercury").replace(periods=0.5, samples=251)
    ref = analytic.trace(c)
    r = flexcomp.geometry(c)["gyration_radius"]

    def e(n: int, layout: str) -> float:
        dt = 0.9 * elastica.stable_timestep(lam=c.groups.lam, elements=n, radius=r)
        dt = 0.002 / 2 ** math.ceil(math.log2(0.002 / dt))
        tr = elastica.simulate(c, elements=n, timestep=dt, layout=layout)
        assert tr.meta["complete"] and np.all(np.isfinite(tr.w_star))
        return compare(ref, tr)["e_max"]

    plain10, stag10, stag20 = e(10, "plain"), e(10, "staggered"), e(20, "staggered")
    assert stag10 < 0.75 * plain10
    assert stag20 < 0.6 * stag10


def test_elastica_missing_is_reported_cleanly(monkeypatch):
    # Without pyelastica the peer raises one clear PipetteError, never an ImportError trace.
    from icsi_pipette.errors import PipetteError

    monkeypatch.setattr(elastica, "available", lambda: False)
    with pytest.raises(PipetteError, match="pyelastica is not installed"):
        elastica.simulate(casefile.load("fig4_empty"), elements=10, timestep=1e-5)
