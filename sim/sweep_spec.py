"""Sweep files: one TOML file -> one validated `Case` per point (the schema, docs/SWEEPS.md).

A sweep file names a base case and the case-file paths it varies:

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
models/casefile.py `from_dict`, so a point is validated exactly like a case file. Points are
keyed by a hash of their whole case content (plus methods and station), which is what the
journal (sim/journal.py) resumes by.
"""

from __future__ import annotations

import copy
import dataclasses
import hashlib
import itertools
import json
import math
import os
import pathlib
from typing import Any

import numpy as np

from icsi_pipette.errors import CaseError
from icsi_pipette.models import casefile
from icsi_pipette.models.params import Case
from icsi_pipette.models.tables import Table, assign, read_toml, unset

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
    return from_dict(read_toml(path), where=str(path), name=path.stem, base_dir=path.parent)


def from_dict(data: dict[str, Any], *, where: str = "<sweep>", name: str = "sweep",
              base_dir: pathlib.Path | None = None) -> Sweep:
    """Validate a sweep given as a parsed TOML mapping (relative paths are taken from base_dir)."""
    for key in data:
        if key not in ("sweep", "set", "vary", "plot"):
            raise CaseError(f"{where}: [{key}]: unknown table (accepted: sweep, set, vary, plot)")
    s = Table("sweep", data.get("sweep", {}), where)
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
    unset_paths = _string_list(s, "unset", where)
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
        base_data = read_toml(base)
    except CaseError as e:
        raise CaseError(f"{where}: sweep.base: {' '.join(str(e).split())}") from None
    base_data.pop("case", None)  # name and description do not change a result
    for path in unset_paths:
        unset(base_data, path, f"{where}: sweep.unset: {path}")
    _merge(base_data, data.get("set", {}))
    plot = _plot(data.get("plot", {}), axes, where)

    points = []
    for index, combo in enumerate(itertools.product(*[range(len(g[0].values)) for g in groups])):
        values = {a.path: a.values[i] for g, i in zip(groups, combo) for a in g}
        point_data = copy.deepcopy(base_data)
        for path, v in values.items():
            if path.split(".")[0] != PARAM:
                assign(point_data, path, v, f"{where}: vary.{path}")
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


def _methods(s: Table, where: str) -> tuple[str, ...]:
    methods = _string_list(s, "methods", where) or ["analytic", "mujoco"]
    for m in methods:
        if m not in TRACE and ":" not in m:
            raise CaseError(f"{where}: sweep.methods: {m!r} is not one of {', '.join(TRACE)} (or module:function)")
    if len(set(methods)) != len(methods):
        raise CaseError(f"{where}: sweep.methods: a method is listed twice")
    return tuple(methods)


def _string_list(s: Table, key: str, where: str) -> list[str]:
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
    t = Table(f"vary.{path}", node, where)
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
    t = Table("plot", node, where)
    numeric = [a.path for a in axes if a.numeric]
    x = t.string("x") or (numeric[0] if numeric else axes[0].path)
    if x not in [a.path for a in axes]:
        raise CaseError(f"{where}: plot.x: {x!r} is not a varied parameter (varied: {', '.join(a.path for a in axes)})")
    y = t.choice("y", ("F_s_max_N", "peak_w_star", "peak_w_m", "e_max"), "F_s_max_N")
    logx, logy, split = (_flag(t, k) for k in ("logx", "logy", "split"))
    t.done()
    return PlotSpec(x=x, y=y, logx=logx, logy=logy, split=split)


def _flag(t: Table, key: str) -> bool:
    t.used.add(key)
    v = t.data.get(key, False)
    if not isinstance(v, bool):
        raise CaseError(f"{t.where}: {t.name}.{key}: must be true or false, got {v!r}")
    return v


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
