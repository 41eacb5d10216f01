"""The compiled drag: models/drag_plugin.c built once per machine and loaded into this process.

MuJoCo's inertia-box fluid model computes one body Jacobian per segment (O(N^2) per step; its share
of a step: bench/RESULTS.md section 8). The pipette's drag is proportional to its mass (segment mass h,
inertia h^3/12, drag c h and c h^3/12; docs/MUJOCO.md section 3), so it equals kappa times the
chain's momentum M qvel, which the plugin takes from the factorised mass matrix MuJoCo already has.
Same force to rounding (tests/test_drag_plugin.py), fewer operations.

The library is compiled on first use with the C compiler (`CC`, default `cc`) against the headers
and library inside the installed mujoco wheel, into a per-user cache keyed by the source, the
mujoco version and the compiler (ICSI_PIPETTE_CACHE, else $XDG_CACHE_HOME/icsi-pipette, else
~/.cache/icsi-pipette), written atomically. Without a compiler, or with ICSI_PIPETTE_NATIVE=0, the
models keep the inertia-box drag (the same numbers, slower); `status()` says which and why.
sim/physics.py asks `available()` when it loads a model; the spec edit is models/pipette.py's.
"""

from __future__ import annotations

import hashlib
import os
import pathlib
import shlex
import subprocess
import sys
import tempfile
from importlib import resources

import mujoco

from icsi_pipette.models import pipette

SOURCE = pathlib.Path(str(resources.files("icsi_pipette.models") / "drag_plugin.c"))
_state: dict[str, str | bool] = {}


def cache_dir() -> pathlib.Path:
    env = os.environ.get("ICSI_PIPETTE_CACHE")
    if env:
        return pathlib.Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "icsi-pipette"


def _mujoco_library() -> pathlib.Path:
    root = pathlib.Path(mujoco.__file__).parent
    libs = sorted(root.glob("libmujoco.so*")) + sorted(root.glob("libmujoco*.dylib"))
    if not libs:
        raise OSError(f"no libmujoco in {root}")
    return libs[0]


def build(directory: pathlib.Path | None = None, *, compiler: str | None = None) -> pathlib.Path:
    """Compile the plugin (if this source, mujoco and compiler have not been built yet) and return
    the library's path. Raises OSError with the compiler's first error line on failure."""
    cc = shlex.split(compiler or os.environ.get("CC") or "cc")
    lib = _mujoco_library()
    include = pathlib.Path(mujoco.__file__).parent / "include"
    flags = ["-O2", "-std=c99", "-dynamiclib" if sys.platform == "darwin" else "-shared", "-fPIC", f"-I{include}"]
    link = [str(lib), f"-Wl,-rpath,{lib.parent}"]  # after the source: linkers drop unused earlier libraries
    key = hashlib.sha256(SOURCE.read_bytes() + " ".join([*cc, *flags, *link, mujoco.__version__]).encode()).hexdigest()[:16]
    directory = pathlib.Path(directory) if directory is not None else cache_dir()
    target = directory / f"icsi_pipette_drag-{key}.so"
    if target.exists():
        return target
    directory.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=target.name + ".", dir=directory)
    os.close(fd)
    try:
        run = subprocess.run([*cc, *flags, "-o", tmp, str(SOURCE), *link], capture_output=True, text=True)
        if run.returncode:
            lines = [ln for ln in (run.stderr or run.stdout).splitlines() if ln.strip()]
            raise OSError(f"{cc[0]} failed: {lines[0] if lines else f'exit {run.returncode}'}")
        os.replace(tmp, target)  # atomic: concurrent builders each write their own temp file
    except FileNotFoundError as e:
        raise OSError(f"no C compiler ({cc[0]}): {e.strerror}") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return target


def available() -> bool:
    """True once the plugin is registered in this process (built and loaded on the first call)."""
    if "ok" not in _state:
        _state.update(ok=False, why="")
        if os.environ.get("ICSI_PIPETTE_NATIVE", "1") == "0":
            _state["why"] = "ICSI_PIPETTE_NATIVE=0"
        else:
            try:
                mujoco.mj_loadPluginLibrary(str(build()))
                _probe()
                _state["ok"] = True
            except Exception as e:  # no compiler, no headers, a load error: fall back, say why
                _state["why"] = " ".join(str(e).split())
    return bool(_state["ok"])


def status() -> str:
    """'native' or 'inertia-box (why)': what the planar pipette models use in this process."""
    return "native" if available() else f"inertia-box ({_state['why']})"


def _probe() -> None:
    """Compile and step a one-body model with the plugin (raises if the library did not register)."""
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="b", mass=1.0, inertia=[1.0, 1.0, 1.0])
    body.add_joint(type=mujoco.mjtJoint.mjJNT_SLIDE)
    pipette.add_plugin(spec, kappa=2.0, exclude=())
    model = spec.compile()
    data = mujoco.MjData(model)
    data.qvel[0] = 1.0
    mujoco.mj_forward(model, data)
    if abs(data.qfrc_passive[0] + 2.0) > 1e-12:
        raise OSError(f"the plugin's drag is {data.qfrc_passive[0]!r}, expected -2")
