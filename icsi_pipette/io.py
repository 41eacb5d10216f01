"""File output that never leaves half a file: atomic writes, CSV and NPZ columns, JSON and text."""

from __future__ import annotations

import json
import os
import pathlib
import tempfile
from typing import Any, Callable

import numpy as np

from icsi_pipette.errors import SimulationError


def atomic_write(path: str | os.PathLike, write: Callable[[str], None]) -> None:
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


def write_text(path: str | os.PathLike, text: str) -> None:
    """A text file, atomically."""
    atomic_write(path, lambda tmp: pathlib.Path(tmp).write_text(text))


def write_json(path: str | os.PathLike, data: Any) -> None:
    """JSON (indented, numpy scalars as floats), atomically."""
    write_text(path, json.dumps(data, indent=2, default=float) + "\n")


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
    """CSV (meta as '# key: value' lines) or, for a .npz path, one array per column plus `meta` (JSON).
    SimulationError, nothing written, for a column with NaN or Inf (it would look like a result)."""
    bad = [k for k, v in columns.items() if not np.all(np.isfinite(np.asarray(v, dtype=float)))]
    if bad:
        raise SimulationError(f"{path}: non-finite {bad[0]} values (accepted: finite values; not written)")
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
