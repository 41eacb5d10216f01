"""`pipette compare`: the three solutions of one case (analytic, finite-element, MuJoCo) and how
far the other two are from the reference (sim/solvers.py `reference_method`)."""

from __future__ import annotations

import time
from typing import Any, Sequence

from icsi_pipette.compare import metrics
from icsi_pipette.models.params import Case, planar_only
from icsi_pipette.results import Comparison
from icsi_pipette.sim import solvers

METHODS = ("numeric", "mujoco")
MUJOCO_META = ("segments", "timestep_star", "steps", "tracking_error", "calibration", "kinematics", "drag")


def compare_case(case: Case, *, station: float = 1.0, segments: int | None = None,
                 methods: Sequence[str] = METHODS) -> Comparison:
    """e_max, rms, peak and lag differences against the reference (compare/analytic.py; the
    finite elements for a profiled section or nonlinear drag, which analytic refuses) for each of
    `methods`, with each run's wall time (and for MuJoCo N, dt, steps, tracking error)."""
    planar_only(case, "compare (3D: pipette study tilt)")
    ref_method = solvers.reference_method(case)
    t0 = time.perf_counter()
    ref = solvers.trace(case, ref_method, station=station)
    report: dict[str, Any] = {"case": case.name, "station": station, "reference": ref_method}
    if ref_method == "numeric":
        methods = [m for m in methods if m != "numeric"]
        report["numeric"] = {"wall_s": time.perf_counter() - t0, "dofs": ref.meta.get("dofs")}
    else:
        report["analytic"] = {"wall_s": time.perf_counter() - t0, "modes": ref.meta["modes"]}
    traces = {}
    for name in methods:
        t0 = time.perf_counter()
        tr = solvers.trace(case, name, station=station, segments=segments)
        entry = {**metrics.compare(ref, tr), "wall_s": time.perf_counter() - t0}
        if name == "mujoco":
            entry |= {k: tr.meta.get(k) for k in MUJOCO_META}
        report[name] = entry
        traces[name] = tr
    return Comparison(report=report, reference=ref, traces=traces)
