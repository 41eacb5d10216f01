"""`pipette compare`: the analytic and the MuJoCo trace of one case, and how far apart they are."""

from __future__ import annotations

import os
import time
from typing import Any

from icsi_pipette.compare import metrics
from icsi_pipette.models.case import Case
from icsi_pipette.sim import run


def compare_case(case: Case, *, station: float = 1.0, segments: int | None = None,
                 out: str | os.PathLike | None = None) -> dict[str, Any]:
    """e_max, rms, peak and lag differences of MuJoCo against compare/analytic.py, with the run's
    N, dt, steps, wall time and tracking error; an overlay PNG at `out` if given."""
    from icsi_pipette.compare import analytic

    t0 = time.perf_counter()
    ref = analytic.trace(case, station=station)
    t_ref = time.perf_counter() - t0
    mj = run.trace(case, station=station, segments=segments)
    res = metrics.compare(ref, mj)
    report = {"case": case.name, "station": station, "reference": "analytic", **res,
              "tracking_error": mj.meta["tracking_error"], "segments": mj.meta["segments"],
              "timestep_star": mj.meta["timestep_star"], "steps": mj.meta["steps"],
              "calibration": mj.meta.get("calibration"), "wall_s": mj.meta["wall_s"], "reference_wall_s": t_ref}
    if out is not None:
        from icsi_pipette.sim import plot

        plot.overlay(ref, mj, out, title=f"{case.name}: e_max = {res['e_max']:.3%}, N = {mj.meta['segments']}, "
                                         f"dt* = {mj.meta['timestep_star']:.3g}")
        report["plot"] = str(out)
    return report
