"""The result every solver returns, and its SI output columns (converted by models/units.py)."""

from __future__ import annotations

import dataclasses
import json
import os
import pathlib
import tempfile
from typing import Any

import numpy as np

from icsi_pipette.models import units
from icsi_pipette.models.case import Case


@dataclasses.dataclass(frozen=True)
class Trace:
    """Lateral deflection at one station x* along the tip.

    t_star: (S,) times t* = f0 t; w_star: (S,) w(x*, t*) / a0; base_star: (S,) w*(0, t*) as
    the solver realised it; meta: method-specific numbers (modes used, N, dt, tracking error...).
    """

    method: str
    station: float
    t_star: np.ndarray
    w_star: np.ndarray
    base_star: np.ndarray
    meta: dict[str, Any] = dataclasses.field(default_factory=dict)
    w_z_star: np.ndarray | None = None  # 3D cases (Case.tilt): out-of-plane deflection; w_star stays in-plane (y)

    def columns(self, case: Case) -> dict[str, np.ndarray]:
        """Named output columns: t_star, w_star, base_star, and for physical cases t_s, base_m, w_m;
        3D cases add w_z_star (and w_z_m)."""
        cols = {"t_star": self.t_star, "w_star": self.w_star, "base_star": self.base_star}
        if self.w_z_star is not None:
            cols["w_z_star"] = self.w_z_star
        if case.physical is not None:
            cols |= {"t_s": units.seconds(case, self.t_star), "base_m": units.metres(case, self.base_star),
                     "w_m": units.metres(case, self.w_star)}
            if self.w_z_star is not None:
                cols["w_z_m"] = units.metres(case, self.w_z_star)
        return cols


def atomic_write(path: str | os.PathLike, write) -> None:
    """Write through a temporary file in the target folder, then rename: never half a file."""
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=path.suffix)
    os.close(fd)
    try:
        write(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the usual mode
        os.replace(tmp, path)
    except BaseException:
        pathlib.Path(tmp).unlink(missing_ok=True)
        raise


def write_csv(path: str | os.PathLike, columns: dict[str, np.ndarray], comments: dict[str, Any] | None = None) -> None:
    """Columns of equal length to CSV with a header row; `comments` go first as '# key: value' lines."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names])

    def write(tmp: str) -> None:
        with open(tmp, "w") as fh:
            for k, v in (comments or {}).items():
                fh.write(f"# {k}: {json.dumps(v, default=float) if not isinstance(v, str) else v}\n")
            fh.write(",".join(names) + "\n")
            np.savetxt(fh, data, delimiter=",", fmt="%.10e")

    atomic_write(path, write)


def write_columns(path: str | os.PathLike, columns: dict[str, np.ndarray], meta: dict[str, Any] | None = None) -> None:
    """CSV (meta as '# key: value' lines) or, for a .npz path, one array per column plus `meta` (JSON)."""
    if pathlib.Path(path).suffix.lower() != ".npz":
        return write_csv(path, columns, comments=meta)
    arrays = {k: np.asarray(v, dtype=float) for k, v in columns.items()}
    arrays["meta"] = np.array(json.dumps(meta or {}, default=float))

    def write(tmp: str) -> None:
        with open(tmp, "wb") as fh:  # a file object: np.savez would append .npz to a name
            np.savez(fh, **arrays)

    atomic_write(path, write)


def read_csv(path: str | os.PathLike) -> dict[str, np.ndarray]:
    """Columns of a CSV written by write_csv (its '# key: value' lines skipped)."""
    lines = [ln for ln in pathlib.Path(path).read_text().splitlines() if not ln.startswith("#")]
    names = lines[0].split(",")
    data = np.loadtxt(lines[1:], delimiter=",", ndmin=2)
    return {n: data[:, i] for i, n in enumerate(names)}


@dataclasses.dataclass(frozen=True)
class Mode:
    """One natural mode: omega in rad per unit t*, damping ratio kappa / (2 omega)."""

    n: int
    omega: float
    damping_ratio: float

    @property
    def state(self) -> str:
        if abs(self.damping_ratio - 1.0) < 1e-9:  # kappa = 2 omega set on purpose, up to round-off
            return "critical"
        return "underdamped" if self.damping_ratio < 1.0 else "overdamped"

    def as_dict(self) -> dict[str, Any]:
        return {"n": self.n, "omega_star": self.omega, "damping_ratio": self.damping_ratio, "damping": self.state}
