"""One sweep point: `evaluate(task) -> row`, the pure function every executor runs (sim/executors.py).

The numbers in a row depend only on the point's case (only the wall_s_* columns depend on the
executor); a solver failure is recorded in the row's status, never raised.
"""

from __future__ import annotations

import importlib
import inspect
import time
from typing import Any, Callable

import numpy as np

from icsi_pipette.errors import PipetteError
from icsi_pipette.models import units
from icsi_pipette.models.params import Case
from icsi_pipette.results import Trace
from icsi_pipette.sim.sweep_spec import META_COLUMNS, TRACE, method_label


def _solver(method: str) -> Callable[..., Trace]:
    """solver(case, station=, progress=) -> Trace: a registry method (sim/solvers.py) or "module:function"."""
    if method in TRACE:
        from icsi_pipette.sim import solvers

        return lambda c, *, station, progress: solvers.trace(c, method, station=station, progress=progress)
    module, name = method.split(":")
    return getattr(importlib.import_module(module), name)


def one_line(e: BaseException) -> str:
    msg = " ".join(str(e).split()) or type(e).__name__
    return msg if isinstance(e, PipetteError) else f"{type(e).__name__}: {msg}"


def evaluate(task: dict[str, Any]) -> dict[str, Any]:
    """Run one point: task = {index, key, values, case, methods, station}. Returns its row.

    Never raises for a solver failure (the row's status says "failed: method: reason"); the
    numbers depend only on the case, so any executor gives the same row (wall_s_* aside).
    """
    c: Case = task["case"]
    methods, station = task["methods"], task["station"]
    row: dict[str, Any] = {"index": task["index"], "key": task["key"], **task["values"]}
    g = c.groups
    row |= {"lambda": g.lam, "zeta": g.zeta, "kappa": g.kappa, "eta": g.eta, "phi": g.phi, "tip": g.tip}
    p = c.physical
    spring_tip = p is not None and p.contact == "spring" and station == 1.0
    if p is not None:
        row["axial_force_N"] = p.axial_force
        if spring_tip:  # the dashed "forcing" lines of Fig. 7: the spring following the base
            row["F_forcing_N"] = float(units.spring_force(c, np.max(np.abs(c.base(c.time_grid())))))
    traces: dict[str, Trace] = {}
    errors = []
    from icsi_pipette.sim import solvers

    for m in methods:
        lab = method_label(m)
        t0 = time.perf_counter()
        try:
            if m == "analytic" and solvers.reference_method(c) == "numeric":  # the FEM stands in (analytic refuses)
                row["analytic_solved_by"] = "numeric"
                solver = _solver("numeric")
            else:
                if m == "analytic":
                    row["analytic_solved_by"] = "analytic"
                solver = _solver(m)
            kwargs = {"progress": False} if "progress" in inspect.signature(solver).parameters else {}
            tr = solver(c, station=station, **kwargs)
            w = np.asarray(tr.w_star, dtype=float)
            if w.shape != c.time_grid().shape:
                raise PipetteError(f"w_star of shape {w.shape} (accepted: ({c.samples},), the case's time grid)")
            if not np.all(np.isfinite(w)):
                raise PipetteError("non-finite w_star (accepted: finite values)")
        except Exception as e:  # a failed point is recorded, not fatal
            errors.append(f"{m}: {one_line(e)}")
            continue
        finally:
            row[f"wall_s_{lab}"] = time.perf_counter() - t0
        traces[m] = tr
        peak = float(np.max(np.abs(w)))
        row[f"peak_w_star_{lab}"] = peak
        if p is not None:
            row[f"peak_w_m_{lab}"] = float(units.metres(c, peak))
            if spring_tip:
                row[f"F_s_max_N_{lab}"] = float(units.spring_force(c, peak))
        if m == "mujoco":
            for suffix, keys in META_COLUMNS:
                for k in keys:
                    if isinstance(tr.meta.get(k), (int, float)):
                        row[f"{suffix}_{lab}"] = tr.meta[k]
                        break
    ref = methods[0]
    if ref in traces:
        from icsi_pipette.compare.metrics import compare

        for m in methods[1:]:
            if m in traces:
                try:
                    row[f"e_max_{method_label(m)}"] = compare(traces[ref], traces[m])["e_max"]
                except Exception as e:
                    errors.append(f"e_max {m}: {one_line(e)}")
    if spring_tip:
        row["F_s_max_N"] = _shear_force_max(c, traces, methods)
    row["status"] = "ok" if not errors else "failed: " + "; ".join(errors)
    return row


def _shear_force_max(c: Case, traces: dict[str, Trace], methods: tuple[str, ...]) -> float | None:
    """F_s,max [N] = k_L a0 max|w*(1, t)| from the analytic trace when it ran, else the first method's.

    The same definition as analytic.shear_force for a spring tip (the paper's F_s = k_D a0 w*),
    taken from the trace already computed rather than solving the point twice.
    """
    for m in (["analytic"] if "analytic" in traces else []) + list(methods):
        if m in traces:
            return float(units.spring_force(c, np.max(np.abs(traces[m].w_star))))
    return None


def cost_estimate(task: dict[str, Any]) -> float:
    """A point's relative cost, for ordering only (longest first keeps both workers busy to the end):
    the MuJoCo chain's steps x N^2 (the automatic N and dt of sim/chain_design.py, from the plain chain),
    else the number of output samples. Never raises (0 when the estimate itself fails)."""
    c: Case = task["case"]
    try:
        if any(m == "mujoco" for m in task["methods"]) and c.tilt is None:
            from icsi_pipette.sim import chain_design

            n = chain_design.segments_for(c)
            return float(c.time_grid()[-1] / chain_design.timestep_for(c, n) * n * n)
        return float(c.samples)
    except Exception:  # an invalid point fails in evaluate, with its message
        return 0.0
