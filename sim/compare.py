"""`pipette compare`: the three solutions of one case (analytic, finite-element, MuJoCo) and how
far the other two are from the analytic one."""

from __future__ import annotations

import os
import time
from typing import Any, Sequence

from icsi_pipette.compare import metrics
from icsi_pipette.models.case import Case, planar_only

METHODS = ("numeric", "mujoco")


def compare_case(case: Case, *, station: float = 1.0, segments: int | None = None,
                 out: str | os.PathLike | None = None, methods: Sequence[str] = METHODS) -> dict[str, Any]:
    """e_max, rms, peak and lag differences against compare/analytic.py (compare/numeric.py for a
    profiled section or nonlinear drag, which analytic refuses) for each of `methods`,
    with each run's wall time (and for MuJoCo N, dt, steps, tracking error); an overlay PNG at
    `out` if given."""
    planar_only(case, "compare (3D: pipette study tilt)")
    from icsi_pipette.compare import analytic, numeric
    from icsi_pipette.sim import run

    solvers = {"numeric": lambda: numeric.trace(case, station=station),
               "mujoco": lambda: run.trace(case, station=station, segments=segments)}
    t0 = time.perf_counter()
    if not analytic.solves(case):  # a profiled section or nonlinear drag: the FEM is the reference
        ref = numeric.trace(case, station=station)
        methods = [m for m in methods if m != "numeric"]
        report: dict[str, Any] = {"case": case.name, "station": station, "reference": "numeric",
                                  "numeric": {"wall_s": time.perf_counter() - t0, "dofs": ref.meta.get("dofs")}}
    else:
        ref = analytic.trace(case, station=station)
        report = {"case": case.name, "station": station, "reference": "analytic",
                  "analytic": {"wall_s": time.perf_counter() - t0, "modes": ref.meta["modes"]}}
    traces = []
    for name in methods:
        t0 = time.perf_counter()
        tr = solvers[name]()
        entry = {**metrics.compare(ref, tr), "wall_s": time.perf_counter() - t0}
        if name == "mujoco":
            entry |= {k: tr.meta.get(k) for k in ("segments", "timestep_star", "steps", "tracking_error",
                                                    "calibration", "kinematics", "drag")}
        report[name] = entry
        traces.append(tr)
    if out is not None:
        from icsi_pipette.sim import plot

        mj = report.get("mujoco")
        title = case.name + (f": MuJoCo e_max = {mj['e_max']:.3%}, N = {mj['segments']}" if mj else "")
        plot.overlay(ref, traces, out, title=title)
        report["plot"] = str(out)
    return report
