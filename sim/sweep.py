"""Parameter sweeps: one sweep file -> one validated `Case` per point -> one CSV row per point.

A sweep file (TOML, docs/SWEEPS.md) names a base case and the case-file paths it varies:

    [sweep]
    base = "fig6_mercury"                 # bundled case name, or a path (relative to this file)
    mode = "product"                      # how the [vary] axes combine: product | zip
    methods = ["analytic", "mujoco"]      # the first is the reference for e_max

    [vary.membrane.stiffness]             # any case-file path
    start = 0.01
    stop = 100.0
    num = 20
    spacing = "log"

    [vary.fill]
    material = ["empty", "fluorinert", "mercury"]   # a list of values

Every point's case mapping (base, then [set], then the point's values) goes through
`case.from_dict`, so a point is validated exactly like a case file. Points are keyed by a hash
of their whole case content (plus methods and station): a journal of finished rows lets an
interrupted sweep resume without recomputing them, whichever executor ran them.

Executors: serial, processes on one machine (`workers`), Dask distributed (`scheduler`). Each
point is computed by the same pure function `evaluate`, so the numbers in a row do not depend on
the executor (only the wall_s_* columns do).
"""

from __future__ import annotations

import copy
import csv
import dataclasses
import hashlib
import importlib
import inspect
import itertools
import json
import math
import os
import pathlib
import sys
import time
from typing import Any, Callable, Iterable, Iterator, Sequence

import numpy as np

from icsi_pipette.errors import CaseError, PipetteError
from icsi_pipette.models import casefile
from icsi_pipette.models.casefile import _Table
from icsi_pipette.models.params import Case, planar_only
from icsi_pipette.models import units
from icsi_pipette.results import Trace
from icsi_pipette.io import atomic_write

MODES = ("product", "zip")
SPACINGS = ("linear", "log")
INVALID = ("error", "record")
PARAM = "param"  # [vary.param.X]: a label column only (not a case field), e.g. Fig. 8's depth
AXIS_KEYS = ("values", "start", "stop", "num", "spacing", "group")
ROW_VERSION = 1  # part of every point's key: bump when a row's meaning changes
MAX_POINTS = 100_000

# the registry's methods a sweep offers (sim/solvers.py; not "holder"); a sweep may also give "module:function"
TRACE = ("analytic", "numeric", "mujoco")
# scalar meta entries copied into the row when a method reports them: (row suffix, meta keys)
META_COLUMNS = (("segments", ("segments", "N")), ("dt_star", ("timestep_star", "dt_star")),
                ("tracking_error", ("tracking_error",)))


# ------------------------------------------------------------------------------- the file
@dataclasses.dataclass(frozen=True)
class Axis:
    """One varied parameter: a case-file path (or param.NAME), its values, its zip group."""

    path: str
    values: tuple[Any, ...]
    group: str

    @property
    def column(self) -> str:
        return self.path

    @property
    def is_label(self) -> bool:
        return self.path.split(".")[0] == PARAM

    @property
    def numeric(self) -> bool:
        return all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in self.values)


@dataclasses.dataclass(frozen=True)
class PlotSpec:
    x: str  # an axis path
    y: str  # F_s_max_N | peak_w_star | peak_w_m | e_max
    logx: bool
    logy: bool
    split: bool  # one panel per series (Fig. 8: "different scales for different tips")


@dataclasses.dataclass(frozen=True)
class Point:
    """index: position in the sweep; values: axis path -> value; key: hash of the content;
    case: the validated case (None when invalid); error: the validation message."""

    index: int
    values: dict[str, Any]
    key: str
    case: Case | None
    error: str = ""


@dataclasses.dataclass(frozen=True)
class Sweep:
    name: str
    description: str
    base: pathlib.Path
    axes: tuple[Axis, ...]
    methods: tuple[str, ...]
    station: float
    invalid: str
    plot: PlotSpec
    points: tuple[Point, ...]
    source: str

    @property
    def physical(self) -> bool:
        return any(p.case is not None and p.case.is_physical for p in self.points)

    def columns(self) -> list[str]:
        """The CSV header, in order (fixed before any point runs)."""
        cols = ["index", "key", *[a.column for a in self.axes], "status",
                "lambda", "zeta", "kappa", "eta", "phi", "tip"]
        if self.physical:
            cols += ["axial_force_N", "F_s_max_N", "F_forcing_N"]
        for m in self.methods:
            lab = method_label(m)
            cols += [f"peak_w_star_{lab}"]
            if self.physical:
                cols += [f"peak_w_m_{lab}", f"F_s_max_N_{lab}"]
            if m != self.methods[0]:
                cols += [f"e_max_{lab}"]
            if m == "mujoco":
                cols += [f"{suffix}_{lab}" for suffix, _ in META_COLUMNS]
            cols += [f"wall_s_{lab}"]
        if "analytic" in self.methods and any(p.case is not None and p.case.profile is not None for p in self.points):
            cols += ["analytic_solved_by"]  # profiled points: the FEM stands in for the analytic column
        return cols


def bundled_sweeps() -> list[str]:
    return casefile.bundled_cases("sweeps")


def load(spec: str | os.PathLike) -> Sweep:
    """Read and validate a sweep file (path or bundled name), every point included."""
    path = casefile.resolve(spec, "sweeps", "sweep")
    return from_dict(casefile.read_toml(path), where=str(path), name=path.stem, base_dir=path.parent)


def from_dict(data: dict[str, Any], *, where: str = "<sweep>", name: str = "sweep",
              base_dir: pathlib.Path | None = None) -> Sweep:
    """Validate a sweep given as a parsed TOML mapping (relative paths are taken from base_dir)."""
    for key in data:
        if key not in ("sweep", "set", "vary", "plot"):
            raise CaseError(f"{where}: [{key}]: unknown table (accepted: sweep, set, vary, plot)")
    s = _Table("sweep", data.get("sweep", {}), where)
    name = s.string("name") or name
    description = s.string("description") or ""
    base_spec = s.string("base")
    if base_spec is None:
        raise CaseError(f"{where}: sweep.base: missing (a bundled case name or a case file path)")
    base = _resolve_base(base_spec, base_dir, where)
    mode = s.choice("mode", MODES, "product")
    methods = _methods(s, where)
    station = s.number("station", 1.0, lo=0.0, hi=1.0)
    invalid = s.choice("invalid", INVALID, "error")
    unset = _string_list(s, "unset", where)
    s.done()

    if "set" in data and not isinstance(data["set"], dict):
        raise CaseError(f"{where}: [set] must be a table (a partial case file)")
    if "vary" not in data or not isinstance(data["vary"], dict) or not data["vary"]:
        raise CaseError(f"{where}: [vary]: missing (at least one varied parameter, e.g. [vary.membrane.stiffness])")
    axes = _axes(data["vary"], mode, where)
    groups = _groups(axes, where)
    n_points = math.prod(len(g[0].values) for g in groups)
    if n_points > MAX_POINTS:
        raise CaseError(f"{where}: [vary]: {n_points} points (accepted: <= {MAX_POINTS})")

    try:
        base_data = casefile.read_toml(base)
    except CaseError as e:
        raise CaseError(f"{where}: sweep.base: {' '.join(str(e).split())}") from None
    base_data.pop("case", None)  # name and description do not change a result
    for path in unset:
        _unset(base_data, path, f"{where}: sweep.unset: {path}")
    _merge(base_data, data.get("set", {}))
    plot = _plot(data.get("plot", {}), axes, where)

    points = []
    for index, combo in enumerate(itertools.product(*[range(len(g[0].values)) for g in groups])):
        values = {a.path: a.values[i] for g, i in zip(groups, combo) for a in g}
        point_data = copy.deepcopy(base_data)
        for path, v in values.items():
            if path.split(".")[0] != PARAM:
                _assign(point_data, path, v, f"{where}: vary.{path}")
        label = ", ".join(f"{k}={_fmt(v)}" for k, v in values.items())
        key = point_key(point_data, values, methods, station, base.parent)
        try:
            c = casefile.from_dict(point_data, where=f"{where} point {index} ({label})",
                                   name=f"{name}_{index:04d}", base_dir=base.parent)
            points.append(Point(index, values, key, c))
        except CaseError as e:
            if invalid == "error":
                raise
            points.append(Point(index, values, key, None, str(e)))
    return Sweep(name=name, description=description, base=base, axes=axes, methods=methods,
                 station=station, invalid=invalid, plot=plot, points=tuple(points), source=where)


def _resolve_base(spec: str, base_dir: pathlib.Path | None, where: str) -> pathlib.Path:
    if base_dir is not None and (base_dir / spec).is_file():
        return base_dir / spec
    try:
        return casefile.resolve(spec)
    except CaseError:
        raise CaseError(f"{where}: sweep.base: {spec!r} is no case file or bundled case "
                        f"(bundled: {', '.join(casefile.bundled_cases())})") from None


def _methods(s: _Table, where: str) -> tuple[str, ...]:
    methods = _string_list(s, "methods", where) or ["analytic", "mujoco"]
    for m in methods:
        if m not in TRACE and ":" not in m:
            raise CaseError(f"{where}: sweep.methods: {m!r} is not one of {', '.join(TRACE)} (or module:function)")
    if len(set(methods)) != len(methods):
        raise CaseError(f"{where}: sweep.methods: a method is listed twice")
    return tuple(methods)


def _string_list(s: _Table, key: str, where: str) -> list[str]:
    s.used.add(key)
    v = s.data.get(key, [])
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise CaseError(f"{where}: sweep.{key}: must be a list of strings, got {v!r}")
    return list(v)


def _axes(vary: dict[str, Any], mode: str, where: str) -> tuple[Axis, ...]:
    """Walk [vary] down to its leaves: a list (values) or a table with values / start-stop-num."""
    out: list[Axis] = []

    def walk(node: Any, path: str) -> None:
        if isinstance(node, list):
            out.append(_axis(path, {"values": node}, mode, where))
        elif isinstance(node, dict) and (set(node) & set(AXIS_KEYS)):
            nested = [k for k, v in node.items() if k not in AXIS_KEYS]
            if nested:
                raise CaseError(f"{where}: vary.{path}.{nested[0]}: unknown key (accepted: {', '.join(AXIS_KEYS)})")
            out.append(_axis(path, node, mode, where))
        elif isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{path}.{k}" if path else k)
        else:
            raise CaseError(f"{where}: vary.{path}: must be a list of values or a table "
                            f"(values, or start/stop/num/spacing), got {node!r}")

    walk(vary, "")
    return tuple(out)


def _axis(path: str, node: dict[str, Any], mode: str, where: str) -> Axis:
    t = _Table(f"vary.{path}", node, where)
    group = t.string("group") or ("zip" if mode == "zip" else path)
    if t.has("values"):
        t.used.add("values")
        values = node["values"]
        ranged = [k for k in ("start", "stop", "num", "spacing") if k in node]
        if ranged:
            raise CaseError(f"{where}: vary.{path}.{ranged[0]}: give values or start/stop/num, not both")
        if not isinstance(values, list) or not values:
            raise CaseError(f"{where}: vary.{path}.values: must be a non-empty list")
        for v in values:
            if isinstance(v, (dict, list)) or (isinstance(v, float) and not math.isfinite(v)):
                raise CaseError(f"{where}: vary.{path}.values: {v!r} is not a finite number, string or boolean")
        t.done()
        return Axis(path, tuple(values), group)
    spacing = t.choice("spacing", SPACINGS, "linear")
    lo = 0.0 if spacing == "log" else None
    start = t.number("start", required=True, lo=lo, lo_open=spacing == "log")
    stop = t.number("stop", required=True, lo=lo, lo_open=spacing == "log")
    num = t.integer("num", None, lo=1, hi=MAX_POINTS)
    if num is None:
        raise CaseError(f"{where}: vary.{path}.num: missing (required with start/stop; accepted: 1 to {MAX_POINTS})")
    t.done()
    if num == 1:
        values = np.array([start])
    elif spacing == "log":
        values = np.geomspace(start, stop, num)
        values[0], values[-1] = start, stop  # the end points exactly as written
    else:
        values = np.linspace(start, stop, num)
    return Axis(path, tuple(float(v) for v in values), group)


def _groups(axes: tuple[Axis, ...], where: str) -> list[list[Axis]]:
    """Axes in one group are zipped (equal lengths); groups combine as a product, in order."""
    groups: dict[str, list[Axis]] = {}
    for a in axes:
        groups.setdefault(a.group, []).append(a)
    for g, members in groups.items():
        n = len(members[0].values)
        for a in members[1:]:
            if len(a.values) != n:
                raise CaseError(f"{where}: vary.{a.path}: {len(a.values)} values, but {members[0].path} "
                                f"in the same zip group {g!r} has {n} (zipped parameters need equal lengths)")
    return list(groups.values())


def _plot(node: Any, axes: tuple[Axis, ...], where: str) -> PlotSpec:
    t = _Table("plot", node, where)
    numeric = [a.path for a in axes if a.numeric]
    x = t.string("x") or (numeric[0] if numeric else axes[0].path)
    if x not in [a.path for a in axes]:
        raise CaseError(f"{where}: plot.x: {x!r} is not a varied parameter (varied: {', '.join(a.path for a in axes)})")
    y = t.choice("y", ("F_s_max_N", "peak_w_star", "peak_w_m", "e_max"), "F_s_max_N")
    logx, logy, split = (_flag(t, k) for k in ("logx", "logy", "split"))
    t.done()
    return PlotSpec(x=x, y=y, logx=logx, logy=logy, split=split)


def _flag(t: _Table, key: str) -> bool:
    t.used.add(key)
    v = t.data.get(key, False)
    if not isinstance(v, bool):
        raise CaseError(f"{t.where}: {t.name}.{key}: must be true or false, got {v!r}")
    return v


def _assign(data: dict[str, Any], path: str, value: Any, where: str) -> None:
    *tables, key = path.split(".")
    node = data
    for i, t in enumerate(tables):
        node = node.setdefault(t, {})
        if not isinstance(node, dict):
            raise CaseError(f"{where}: {'.'.join(tables[:i + 1])} is a value in the base case, not a table")
    if isinstance(node.get(key), dict):
        raise CaseError(f"{where}: is a table in the base case; vary one of its keys")
    node[key] = value


def _unset(data: dict[str, Any], path: str, where: str) -> None:
    *tables, key = path.split(".")
    node = data
    for t in tables:
        node = node.get(t) if isinstance(node, dict) else None
    if not isinstance(node, dict) or key not in node:
        raise CaseError(f"{where}: not in the base case")
    del node[key]


def _merge(into: dict[str, Any], over: dict[str, Any]) -> None:
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = copy.deepcopy(v)


def _fmt(v: Any) -> str:
    return f"{v:.6g}" if isinstance(v, float) else str(v)


def point_key(data: dict[str, Any], values: dict[str, Any], methods: tuple[str, ...], station: float,
              base_dir: pathlib.Path) -> str:
    """Hash of everything a row depends on: the full case mapping, a sampled base's file content,
    the label values, methods, station and the row version."""
    blob: dict[str, Any] = {"v": ROW_VERSION, "case": data, "labels": {k: v for k, v in values.items()
                            if k.split(".")[0] == PARAM}, "methods": list(methods), "station": station}
    file = data.get("excitation", {}).get("file") if isinstance(data.get("excitation"), dict) else None
    if isinstance(file, str):
        try:
            blob["file"] = hashlib.sha256((base_dir / file).read_bytes()).hexdigest()
        except OSError:
            blob["file"] = file  # the case parser reports the missing file
    text = json.dumps(blob, sort_keys=True, separators=(",", ":"), default=repr)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def method_label(method: str) -> str:
    """The method's suffix in column names: its registry name, or "module:function" made an identifier."""
    return method if method in TRACE else "".join(c if c.isalnum() else "_" for c in method)


# ---------------------------------------------------------------------------- one point
def _solver(method: str) -> Callable[..., Trace]:
    """solver(case, station=, progress=) -> Trace: a registry method (sim/solvers.py) or "module:function"."""
    if method in TRACE:
        from icsi_pipette.sim import solvers

        return lambda c, *, station, progress: solvers.trace(c, method, station=station, progress=progress)
    module, name = method.split(":")
    return getattr(importlib.import_module(module), name)


def _one_line(e: BaseException) -> str:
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
            errors.append(f"{m}: {_one_line(e)}")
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
                    errors.append(f"e_max {m}: {_one_line(e)}")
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


# ----------------------------------------------------------------------------- executors
def _serial(tasks: list[dict[str, Any]], workers: int, scheduler: str | None) -> Iterator[dict[str, Any]]:
    for t in tasks:
        yield evaluate(t)


def _failed_row(task: dict[str, Any], e: BaseException) -> dict[str, Any]:
    return {"index": task["index"], "key": task["key"], **task["values"], "status": f"failed: worker: {_one_line(e)}"}


def _processes(tasks: list[dict[str, Any]], workers: int, scheduler: str | None) -> Iterator[dict[str, Any]]:
    import concurrent.futures as cf
    import multiprocessing as mp

    # spawn: no forked copy of a parent's MuJoCo/GL or BLAS thread state; one BLAS thread per
    # worker (set before the children import numpy), since the workers already fill the cores.
    saved = {k: os.environ.get(k) for k in _THREAD_VARS}
    os.environ.update({k: "1" for k in _THREAD_VARS})
    ex = cf.ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"))
    try:
        try:
            futures = {ex.submit(evaluate, t): t for t in tasks}
        finally:  # the children are started: restore the parent's environment
            for k, v in saved.items():
                os.environ.pop(k) if v is None else os.environ.__setitem__(k, v)
        for f in cf.as_completed(futures):
            try:
                yield f.result()
            except Exception as e:  # the worker died (BrokenProcessPool, unpicklable result...)
                yield _failed_row(futures[f], e)
    finally:
        ex.shutdown(wait=True, cancel_futures=True)


# the BLAS/OpenMP thread-count variables: one thread per worker process (rows must not depend on the executor)
_THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _dask(tasks: list[dict[str, Any]], workers: int, scheduler: str | None) -> Iterator[dict[str, Any]]:
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise PipetteError("--scheduler needs Dask: pip install 'icsi-pipette[dask]'") from None
    try:
        client = Client(scheduler, timeout="20s")
    except (OSError, TimeoutError) as e:
        raise PipetteError(f"--scheduler {scheduler}: cannot connect: {_one_line(e)}") from None
    futures = []
    try:
        # keys from the point hashes: a point already held by a long-lived cluster is not rerun
        futures = client.map(evaluate, tasks, key=[f"sweep-point-{t['key']}" for t in tasks], pure=False)
        by_key = {f.key: t for f, t in zip(futures, tasks)}
        for f in as_completed(futures):
            try:
                yield f.result()
            except Exception as e:  # a worker lost, or the task failed to unpickle
                yield _failed_row(by_key[f.key], e)
    finally:
        client.cancel(futures)
        client.close()


# ---------------------------------------------------------------------------------- run
@dataclasses.dataclass
class Result:
    """rows: one per point, in index order; computed/reused: points run now / taken from the journal."""

    sweep: str
    rows: list[dict[str, Any]]
    csv: pathlib.Path
    plot: pathlib.Path | None
    journal: pathlib.Path
    computed: int
    reused: int
    failed: int
    wall_s: float
    executor: str
    complete: bool

    def summary(self) -> dict[str, Any]:
        return {"sweep": self.sweep, "points": len(self.rows), "computed": self.computed, "reused": self.reused,
                "failed": self.failed, "complete": self.complete, "executor": self.executor,
                "wall_s": round(self.wall_s, 3), "csv": str(self.csv), "plot": str(self.plot) if self.plot else None}


def read_journal(path: pathlib.Path) -> dict[str, dict[str, Any]]:
    """key -> row from a journal of JSON lines; a torn last line (a crash mid-write) is skipped."""
    rows: dict[str, dict[str, Any]] = {}
    if not path.is_file():
        return rows
    for line in path.read_text().splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and "key" in row:
            rows[row["key"]] = row
    return rows


def _append(fd: int, row: dict[str, Any]) -> None:
    # one write of a whole line on an O_APPEND descriptor, then fsync: a row is in or out
    os.write(fd, (json.dumps(row, separators=(",", ":")) + "\n").encode())
    os.fsync(fd)


def run(sweep: Sweep, *, out_dir: str | os.PathLike, workers: int = 1, scheduler: str | None = None,
        progress: bool = True, retry_failed: bool = False, plot: bool = True) -> Result:
    """Run every point not yet in the journal; write `<name>.csv` and `<name>.png` atomically.

    workers > 1: a process pool on this machine; scheduler: a Dask scheduler address
    (tcp://host:port). On an interrupt the finished rows are kept (journal and a partial CSV).
    """
    return run_many([sweep], out_dirs=[out_dir], workers=workers, scheduler=scheduler, progress=progress,
                    retry_failed=retry_failed, plot=plot)[0]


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


@dataclasses.dataclass
class _Job:
    """One sweep's side of a run: its files, finished rows and the tasks still to compute."""

    sweep: Sweep
    csv: pathlib.Path
    png: pathlib.Path
    journal: pathlib.Path
    rows: dict[int, dict[str, Any]]
    tasks: list[dict[str, Any]]
    reused: int
    computed: int = 0
    fd: int = -1


def _prepare(sweep: Sweep, out_dir: str | os.PathLike, retry_failed: bool) -> _Job:
    for pt in sweep.points:  # rows carry in-plane peaks and shear only
        if pt.case is not None:
            planar_only(pt.case, f"sweep {sweep.name}")
    out = pathlib.Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    journal = out / f"{sweep.name}.journal.jsonl"
    done = read_journal(journal)
    rows: dict[int, dict[str, Any]] = {}
    tasks = []
    for pt in sweep.points:
        old = done.get(pt.key)
        if pt.case is None:
            rows[pt.index] = {"index": pt.index, "key": pt.key, **pt.values, "status": f"failed: invalid: {pt.error}"}
        elif old is not None and not (retry_failed and old.get("status") != "ok"):
            rows[pt.index] = {**old, "index": pt.index, **pt.values}
        else:
            tasks.append({"index": pt.index, "key": pt.key, "values": pt.values, "case": pt.case,
                          "methods": sweep.methods, "station": sweep.station})
    reused = len(rows) - sum(1 for p in sweep.points if p.case is None)
    return _Job(sweep=sweep, csv=out / f"{sweep.name}.csv", png=out / f"{sweep.name}.png", journal=journal,
                rows=rows, tasks=tasks, reused=reused)


def _open_journal(path: pathlib.Path) -> int:
    fd = os.open(path, os.O_RDWR | os.O_APPEND | os.O_CREAT, 0o644)
    size = os.fstat(fd).st_size
    if size and os.pread(fd, 1, size - 1) != b"\n":
        os.write(fd, b"\n")  # end a torn last line, so the next row starts on its own line
    return fd


def _finish(job: _Job, plot: bool, wall_s: float, executor: str) -> Result:
    ordered = [job.rows[i] for i in sorted(job.rows)]
    write_csv(job.csv, job.sweep.columns(), ordered)
    made_plot = None
    if plot and any(r.get("status") == "ok" for r in ordered):
        try:
            from icsi_pipette.renders import sweep_plot

            sweep_plot.plot(job.sweep, ordered, job.png)
            made_plot = job.png
        except Exception as e:  # the CSV is the result; a plot failure is reported, not fatal
            print(f"pipette: warning: plot not written: {_one_line(e)}", file=sys.stderr)
    failed = sum(1 for r in ordered if r.get("status") != "ok")
    return Result(sweep=job.sweep.name, rows=ordered, csv=job.csv, plot=made_plot, journal=job.journal,
                  computed=job.computed, reused=job.reused, failed=failed, wall_s=wall_s, executor=executor,
                  complete=len(job.rows) == len(job.sweep.points))


def run_many(sweeps: Sequence[Sweep], *, out_dirs: Sequence[str | os.PathLike], workers: int = 1,
             scheduler: str | None = None, progress: bool = True, retry_failed: bool = False,
             plot: bool = True) -> list[Result]:
    """Run several sweeps on one executor (one pool for all their points); one Result per sweep.

    out_dirs: one folder per sweep (the same folder for several is fine; names must then differ).
    A point shared by two sweeps (same key: same case, methods, station) is computed once. Parallel
    executors get the points longest first (cost_estimate), so no worker idles behind the last
    stiff-spring point; the rows do not depend on the order. Each Result's wall_s is the whole run's.
    """
    if workers < 1:
        raise PipetteError(f"--workers {workers}: must be >= 1")
    if scheduler is not None and workers > 1:
        raise PipetteError("--workers and --scheduler: give one (the Dask cluster has its own workers)")
    if len(out_dirs) != len(sweeps):
        raise PipetteError(f"out_dirs: {len(out_dirs)} folders for {len(sweeps)} sweeps (accepted: one per sweep)")
    places = [(pathlib.Path(d).resolve(), s.name) for d, s in zip(out_dirs, sweeps)]
    if len(set(places)) != len(places):
        dup = next(p for p in places if places.count(p) > 1)
        raise PipetteError(f"sweep {dup[1]!r} twice in {dup[0]} (accepted: distinct sweep names per folder)")
    t_start = time.perf_counter()
    jobs = [_prepare(s, d, retry_failed) for s, d in zip(sweeps, out_dirs)]
    wanted: dict[str, list[tuple[_Job, dict[str, Any]]]] = {}
    for job in jobs:
        for t in job.tasks:
            wanted.setdefault(t["key"], []).append((job, t))
    unique = [v[0][1] for v in wanted.values()]
    parallel = scheduler is not None or workers > 1
    if parallel:
        unique.sort(key=cost_estimate, reverse=True)
    executor, name = ((_dask, "dask") if scheduler else (_processes, f"processes({workers})") if parallel
                      else (_serial, "serial"))
    from tqdm import tqdm

    label = jobs[0].sweep.name if len(jobs) == 1 else f"{len(jobs)} sweeps"
    bar = tqdm(total=sum(len(j.sweep.points) for j in jobs), initial=sum(len(j.rows) for j in jobs), desc=label,
               unit="pt", file=sys.stderr, disable=not progress, dynamic_ncols=True)
    try:
        for job in jobs:
            job.fd = _open_journal(job.journal)
        if unique:
            for row in executor(unique, workers, scheduler):
                first = wanted[row["key"]][0][1]
                for job, t in wanted[row["key"]]:  # the same numbers under each sweep's own labels
                    r = {k: v for k, v in row.items() if k not in first["values"]}
                    r = {**r, "index": t["index"], **t["values"]}
                    _append(job.fd, r)
                    job.rows[t["index"]] = r
                    job.computed += 1
                    bar.update(1)
    finally:
        for job in jobs:
            if job.fd >= 0:
                os.close(job.fd)
        bar.close()
        wall = time.perf_counter() - t_start
        results = [_finish(job, plot, wall, name) for job in jobs]
    return results


def _cell(v: Any) -> str:
    if v is None:
        return ""
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, float):
        return repr(v)  # shortest round-trip form: equal numbers print equal
    return str(v)


def write_csv(path: pathlib.Path, columns: list[str], rows: Iterable[dict[str, Any]]) -> None:
    """One row per point under a fixed header; missing values are empty cells. Atomic."""
    def write(tmp: str) -> None:
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(columns)
            for r in rows:
                w.writerow([_cell(r.get(c)) for c in columns])

    atomic_write(path, write)


def read_csv(path: str | os.PathLike) -> list[dict[str, str]]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))
