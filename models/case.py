"""Case files: one frozen `Case` is the single source of truth for every solver.

A case is a TOML file in SI units, given either physically ([pipette], [fill], [medium],
[membrane], [excitation]) or directly by the paper's dimensionless groups ([scaled]).
Everything downstream reads `Case.groups` and `Case.base` (scaled, t* = f0 t, w* = w / a0);
physical quantities are only used to convert results back to SI (`Case.physical`).
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import tomllib
from importlib import resources
from typing import Any, Callable

import numpy as np

from icsi_pipette.errors import CaseError, PipetteError
from icsi_pipette.models.materials import FILL_NAMES, FILLS, GLASS

TIPS = ("free", "spring", "pinned")
KINDS = ("decaying_sine", "tanh_step", "sampled")
ONSETS = ("impulsive", "smooth")
FIDELITIES = ("default", "high")


# ----------------------------------------------------------------------------- groups
@dataclasses.dataclass(frozen=True)
class Groups:
    """The paper's dimensionless groups (eq. 10 with f0 used as a plain frequency).

    lam = EI/(f0^2 L^4 rhoA), zeta = T/(f0^2 L^2 rhoA), kappa = c/(f0 rhoA),
    eta = eps/f0, phi = k_L L^3/EI, psi = k_L/(mu_L f0) (reported only: the solvers use the
    paper's spring limit, eq. 12). tip selects the boundary condition at x* = 1.
    """

    lam: float
    zeta: float
    kappa: float
    eta: float
    phi: float
    tip: str
    psi: float | None = None

    def as_dict(self) -> dict[str, Any]:
        out = {"lambda": self.lam, "zeta": self.zeta, "kappa": self.kappa, "eta": self.eta,
               "phi": self.phi, "tip": self.tip}
        if self.psi is not None:
            out["psi"] = self.psi
        return out


@dataclasses.dataclass(frozen=True)
class BaseMotion:
    """Scaled base history w*(0, t*) = S(t*) g(t*), with g the kind's shape.

    decaying_sine: g = exp(-eta t) sin(2 pi t); tanh_step: g = tanh(step_rate t);
    sampled: g = cubic interpolation of (t_samples, w_samples), 0 before the first sample and
    held after the last. S = 1 (impulsive) or 1 - exp(-(t/onset_time)^2) (smooth).
    """

    kind: str
    eta: float = 0.0
    step_rate: float = 0.0
    onset: str = "impulsive"
    onset_time: float = 0.0
    t_samples: tuple[float, ...] = ()
    w_samples: tuple[float, ...] = ()
    phase: float = 0.0  # decaying_sine only: sin(2 pi t + phase); the tilt variant's out-of-plane base

    def __call__(self, t: np.ndarray | float) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        return self._shape(t) * self._onset(t)

    def _shape(self, t: np.ndarray) -> np.ndarray:
        if self.kind == "decaying_sine":
            return np.where(t >= 0, np.exp(-self.eta * t) * np.sin(2 * np.pi * t + self.phase), 0.0)
        if self.kind == "tanh_step":
            return np.where(t >= 0, np.tanh(self.step_rate * t), 0.0)
        return self._interpolant()(t)

    def _onset(self, t: np.ndarray) -> np.ndarray:
        if self.onset == "impulsive":
            return np.ones_like(t)
        return np.where(t >= 0, -np.expm1(-((t / self.onset_time) ** 2)), 0.0)

    def _interpolant(self) -> Callable[[np.ndarray], np.ndarray]:
        from scipy.interpolate import CubicSpline

        ts, ws = np.asarray(self.t_samples), np.asarray(self.w_samples)
        spline = CubicSpline(ts, ws, bc_type="natural")
        return lambda t: np.where(t < ts[0], 0.0, np.where(t > ts[-1], ws[-1], spline(np.clip(t, ts[0], ts[-1]))))

    def velocity(self, t: np.ndarray | float) -> np.ndarray:
        """dw*(0,t*)/dt* (one-sided from the right at t = 0)."""
        t = np.asarray(t, dtype=float)
        g, s = self._shape(t), self._onset(t)
        if self.kind == "decaying_sine":
            wt = 2 * np.pi * t + self.phase
            dg = np.exp(-self.eta * t) * (2 * np.pi * np.cos(wt) - self.eta * np.sin(wt))
        elif self.kind == "tanh_step":
            dg = self.step_rate * (1 - np.tanh(self.step_rate * t) ** 2)  # no cosh overflow
        else:
            dg = self._interpolant_derivative()(t)
        ds = np.zeros_like(t) if self.onset == "impulsive" else 2 * t / self.onset_time**2 * np.exp(-((t / self.onset_time) ** 2))
        return np.where(t >= 0, dg * s + g * ds, 0.0)

    def _interpolant_derivative(self) -> Callable[[np.ndarray], np.ndarray]:
        from scipy.interpolate import CubicSpline

        ts = np.asarray(self.t_samples)
        d = CubicSpline(ts, np.asarray(self.w_samples), bc_type="natural").derivative()
        return lambda t: np.where((t < ts[0]) | (t > ts[-1]), 0.0, d(np.clip(t, ts[0], ts[-1])))

    def acceleration(self, t: np.ndarray | float) -> np.ndarray:
        """d^2 w*(0,t*)/dt*^2 for t* > 0 (the impulsive start's jump is in `initial_velocity`)."""
        t = np.asarray(t, dtype=float)
        g, s = self._shape(t), self._onset(t)
        if self.kind == "decaying_sine":
            e, w = np.exp(-self.eta * t), 2 * np.pi
            wt = w * t + self.phase
            dg = e * (w * np.cos(wt) - self.eta * np.sin(wt))
            ddg = e * ((self.eta**2 - w**2) * np.sin(wt) - 2 * self.eta * w * np.cos(wt))
        elif self.kind == "tanh_step":
            th = np.tanh(self.step_rate * t)
            dg = self.step_rate * (1 - th**2)
            ddg = -2 * self.step_rate**2 * th * (1 - th**2)
        else:
            from scipy.interpolate import CubicSpline

            ts = np.asarray(self.t_samples)
            sp = CubicSpline(ts, np.asarray(self.w_samples), bc_type="natural")
            inside = (t >= ts[0]) & (t <= ts[-1])
            tc = np.clip(t, ts[0], ts[-1])
            dg = np.where(inside, sp.derivative()(tc), 0.0)
            ddg = np.where(inside, sp.derivative(2)(tc), 0.0)
        if self.onset == "impulsive":
            return np.where(t >= 0, ddg, 0.0)
        u = (t / self.onset_time) ** 2
        ds = 2 * t / self.onset_time**2 * np.exp(-u)
        dds = (2 / self.onset_time**2) * (1 - 2 * u) * np.exp(-u)
        return np.where(t >= 0, ddg * s + 2 * dg * ds + g * dds, 0.0)

    @property
    def initial_velocity(self) -> float:
        """The base velocity jump at t* = 0+ that an impulsive start imposes on a beam at rest."""
        return float(self.velocity(0.0))


# ---------------------------------------------------------------------------- physical
@dataclasses.dataclass(frozen=True)
class Physical:
    """SI parameters of a physically given case (the values after defaults and overrides)."""

    length: float  # m
    outer_diameter: float  # m
    inner_diameter: float  # m
    youngs_modulus: float  # Pa
    glass_density: float  # kg/m^3
    fill_material: str
    fill_density: float  # kg/m^3
    fill_source: str
    damping: float  # c, kg/(m s)
    contact: str
    stiffness: float  # k_L, N/m
    axial_force: float  # T, N (compressive, follower)
    membrane_viscosity: float | None  # mu_L, N s/m
    amplitude: float  # a0, m
    frequency: float  # f0, Hz
    decay_rate: float  # eps, 1/s
    step_rate: float  # tau0, 1/s
    onset_time: float  # s

    @property
    def area_glass(self) -> float:
        return math.pi * (self.outer_diameter**2 - self.inner_diameter**2) / 4

    @property
    def area_bore(self) -> float:
        return math.pi * self.inner_diameter**2 / 4

    @property
    def second_moment(self) -> float:
        return math.pi * (self.outer_diameter**4 - self.inner_diameter**4) / 64

    @property
    def bending_stiffness(self) -> float:
        """EI [N m^2]."""
        return self.youngs_modulus * self.second_moment

    @property
    def mass_per_length(self) -> float:
        """rhoA [kg/m]: glass wall plus the fill in the bore."""
        return self.glass_density * self.area_glass + self.fill_density * self.area_bore

    def groups(self) -> Groups:
        ei, rho_a, f0, ell = self.bending_stiffness, self.mass_per_length, self.frequency, self.length
        psi = None
        if self.membrane_viscosity is not None and self.contact == "spring":
            psi = self.stiffness / (self.membrane_viscosity * f0)
        return Groups(
            lam=ei / (f0**2 * ell**4 * rho_a),
            zeta=self.axial_force / (f0**2 * ell**2 * rho_a),
            kappa=self.damping / (f0 * rho_a),
            eta=self.decay_rate / f0,
            phi=self.stiffness * ell**3 / ei if self.contact == "spring" else 0.0,
            tip=self.contact,
            psi=psi,
        )


DRAG_LAWS = ("linear", "nonlinear")


@dataclasses.dataclass(frozen=True)
class Drag:
    """medium.drag = "nonlinear": the quasi-steady drag of eqs. (13)-(14) per unit length,

        F_D(U) = rho D U|U| / 2 + 5 rho D Re^(-2/3) U|U| = C2 U|U| + C43 |U|^(1/3) U,

    Re = rho |U| D / mu, so C2 = rho D / 2 and C43 = 5 rho^(1/3) D^(1/3) mu^(2/3) (SI). Scaled with
    U = a0 f0 w*_t and forces per rhoA a0 f0^2 (docs/variants/drag.md):
    f(v) = quadratic_star v|v| + power_star |v|^(1/3) v, the load term added to w*_tt.
    """

    density: float  # rho [kg/m^3]
    viscosity: float  # mu [Pa s]
    diameter: float  # D [m]
    quadratic_star: float  # C2 a0 / rhoA
    power_star: float  # C43 a0^(1/3) f0^(-2/3) / rhoA

    @property
    def quadratic(self) -> float:
        """C2 = rho D / 2 [kg/m^2]."""
        return self.density * self.diameter / 2

    @property
    def power(self) -> float:
        """C43 = 5 rho^(1/3) D^(1/3) mu^(2/3) [SI: N s^(4/3) m^(-7/3)]."""
        return 5.0 * (self.density * self.diameter) ** (1 / 3) * self.viscosity ** (2 / 3)

    def force(self, u):
        """F_D(U) [N/m] at the lateral velocity U [m/s] (same shape)."""
        u = np.asarray(u, dtype=float)
        a = np.abs(u)
        return self.quadratic * u * a + self.power * np.cbrt(a) * u

    def scaled(self, v) -> tuple[np.ndarray, np.ndarray]:
        """(f(v), df/dv) of the scaled law at scaled velocities v = w*_t (same shape)."""
        v = np.asarray(v, dtype=float)
        a = np.abs(v)
        c = np.cbrt(a)
        return (self.quadratic_star * v * a + self.power_star * c * v,
                2 * self.quadratic_star * a + (4 / 3) * self.power_star * c)

    def equivalent_c(self, u0: float) -> float:
        """The linear c [kg/(m s)] dissipating the same energy per cycle as F_D at U = U0 sin(w t)
        (harmonic balance): (8 / (3 pi)) C2 U0 + (2 G(5/3) / (sqrt(pi) G(13/6))) C43 U0^(1/3)."""
        g = 2 * math.gamma(5 / 3) / (math.sqrt(math.pi) * math.gamma(13 / 6))
        return 8 / (3 * math.pi) * self.quadratic * u0 + g * self.power * u0 ** (1 / 3)


@dataclasses.dataclass(frozen=True)
class Profile:
    """Non-uniform section along the tip (variant "profile", docs/variants/profile.md).

    Diameters vary linearly from the shoulder (x* = 0) to the free end (x* = 1); the fill occupies
    x* in [0, column], the rest holds `remainder_ratio` (0: nothing, as "empty"). Lengths are in
    units of the shoulder's outer diameter, densities in units of the glass's. The groups stay
    those of the shoulder section: e(x) = EI(x)/EI(0), m(x) = rhoA(x)/rhoA(0), g(x) = c(x)/c(0).
    c is kept uniform, g = 1: the paper's c is an empirical per-length constant and the Stokes drag
    of a slender cylinder depends on its diameter only logarithmically.
    """

    shoulder_inner: float  # Di(0)/Do(0)
    tip_outer: float  # Do(1)/Do(0)
    tip_inner: float  # Di(1)/Do(0)
    column: float  # x_f = L_f / L in (0, 1]
    fill_ratio: float  # rho_fill / rho_glass
    remainder_ratio: float = 0.0  # rho beyond the column / rho_glass

    def outer(self, x):
        return 1.0 + (self.tip_outer - 1.0) * np.asarray(x, dtype=float)

    def inner(self, x):
        return self.shoulder_inner + (self.tip_inner - self.shoulder_inner) * np.asarray(x, dtype=float)

    def e(self, x):
        """EI(x)/EI(0) (a quartic in x)."""
        do, di = self.outer(x), self.inner(x)
        return (do**4 - di**4) / (1.0 - self.shoulder_inner**4)

    def m(self, x):
        """rhoA(x)/rhoA(0) (quadratic on each side of the column end)."""
        x = np.asarray(x, dtype=float)
        do, di = self.outer(x), self.inner(x)
        rho = np.where(x <= self.column, self.fill_ratio, self.remainder_ratio)
        return (do**2 - di**2 + rho * di**2) / (1.0 - self.shoulder_inner**2 + self.fill_ratio * self.shoulder_inner**2)

    def g(self, x):
        """c(x)/c(0) = 1 (uniform drag, see the class docstring)."""
        return np.ones_like(np.asarray(x, dtype=float))

    def nodes(self, count: int) -> np.ndarray:
        """count + 1 element/segment ends: uniform, except that the column end x_f (where m jumps)
        is one: round(count x_f) (at least 1) on [0, x_f], the rest (at least 1) on [x_f, 1]."""
        if not self.breaks:
            return np.linspace(0.0, 1.0, count + 1)
        xf = self.breaks[0]
        n1 = min(max(1, round(count * xf)), count - 1)
        return np.concatenate([np.linspace(0.0, xf, n1 + 1), np.linspace(xf, 1.0, count - n1 + 1)[1:]])

    @property
    def breaks(self) -> tuple[float, ...]:
        """Interior points where m(x) jumps (the column end): FE nodes and chain joints go there."""
        return (self.column,) if self.column < 1.0 and self.fill_ratio != self.remainder_ratio else ()

    def as_dict(self) -> dict[str, float]:
        return {"tip_outer_ratio": self.tip_outer, "tip_inner_ratio": self.tip_inner / self.shoulder_inner
                if self.shoulder_inner else 0.0, "column_fraction": self.column,
                "e_tip": float(self.e(1.0)), "m_tip": float(self.m(1.0)),
                "mass_total": float(_integral(self.m, self.breaks)), "drag": "uniform c (g = 1)"}


def _integral(f: Callable[[np.ndarray], np.ndarray], breaks: tuple[float, ...]) -> float:
    """int_0^1 f for f polynomial of degree <= 7 between `breaks` (Gauss-Legendre, exact)."""
    xg, wg = np.polynomial.legendre.leggauss(4)
    edges = (0.0, *breaks, 1.0)
    return float(sum(((b - a) / 2 * wg) @ f(a + (b - a) * (xg + 1) / 2) for a, b in zip(edges[:-1], edges[1:])))


@dataclasses.dataclass(frozen=True)
class MujocoSettings:
    """The [mujoco] table: discretisation of the MuJoCo chain (issue 3 gives the meaning)."""

    segments: int | None = None  # N hinged capsules; None = the fidelity's default
    timestep_star: float | None = None  # dt in units of 1/f0; None = automatic
    fidelity: str = "default"


@dataclasses.dataclass(frozen=True)
class Tilt:
    """The 3D variant (docs/variants/tilt.md): out-of-plane base motion and a tilted membrane.

    Pipette axis x, drive along y, z out of the drive plane. Base: b_y = b(t) (the case's base),
    b_z = out_of_plane S(t) e^{-eta t} sin(2 pi t + phase). Membrane: normal at angle `tilt` [rad]
    to the pipette axis, tilted towards e = (cos azimuth, sin azimuth) in (y, z); lateral tip
    stiffness K = k_L (I + (normal_ratio - 1) sin^2(tilt) e e^T), normal_ratio = k_N / k_L.
    lateral_load = T sin(tilt) L^3 / (EI a0): the dead load the membrane's normal force puts on the
    tip along +e, as a scaled static gain (a free cantilever's tip would move lateral_load / 3).
    """

    out_of_plane: float = 0.0
    phase: float = 0.0
    tilt: float = 0.0
    azimuth: float = 0.0
    normal_ratio: float = 1.0
    lateral_load: float = 0.0

    @property
    def direction(self) -> np.ndarray:
        """e (2,): the first principal direction in (y, z); the second is (-e_z, e_y)."""
        return np.array([math.cos(self.azimuth), math.sin(self.azimuth)])

    def principal_phi(self, phi: float) -> tuple[float, float]:
        """(phi along e, phi across e): k_L cos^2 + k_N sin^2 and k_L, each in units of EI/L^3."""
        s2 = math.sin(self.tilt) ** 2
        return phi * (1.0 + (self.normal_ratio - 1.0) * s2), phi


@dataclasses.dataclass(frozen=True)
class Case:
    """A whole experiment. `groups` and `base` are what the solvers read."""

    name: str
    groups: Groups
    base: BaseMotion
    periods: float  # t*_end
    samples: int
    physical: Physical | None = None
    mujoco: MujocoSettings = MujocoSettings()
    source: str = ""
    holder: "Holder | None" = None  # [holder]: the holder's lateral mode (models/holder.py); None = prescribed base
    pulse: "Pulse | None" = None  # [pulse]: the piezo's axial pulse driving it (set whenever holder is)
    profile: Profile | None = None  # tapered tip / partial fill column; None = the paper's uniform beam
    tilt: Tilt | None = None  # out-of-plane / tilted-membrane keys (3D); None = the paper's planar case
    drag: Drag | None = None  # medium.drag = "nonlinear" (eqs. 13-15); None = the paper's linear c

    @property
    def is_physical(self) -> bool:
        return self.physical is not None

    def time_grid(self) -> np.ndarray:
        """Output times t* (samples,), from 0 to periods inclusive."""
        return np.linspace(0.0, self.periods, self.samples)

    def replace(self, **changes: Any) -> "Case":
        return dataclasses.replace(self, **changes)


# ----------------------------------------------------------------------------- reading
class _Table:
    """Typed, range-checked access to one TOML table; remembers which keys were read."""

    def __init__(self, name: str, data: Any, where: str):
        if not isinstance(data, dict):
            raise CaseError(f"{where}: [{name}] must be a table")
        self.name, self.data, self.where, self.used = name, data, where, set()

    def _fail(self, key: str, msg: str) -> CaseError:
        return CaseError(f"{self.where}: {self.name}.{key}: {msg}")

    def has(self, key: str) -> bool:
        return key in self.data

    def number(self, key: str, default: float | None = None, *, lo: float | None = None,
               lo_open: bool = False, hi: float | None = None, required: bool = False) -> float | None:
        self.used.add(key)
        if key not in self.data:
            if required:
                raise self._fail(key, f"missing (required; {_range_text(lo, lo_open, hi)})")
            return default
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise self._fail(key, f"must be a number, got {v!r}")
        v = float(v)
        if not math.isfinite(v):
            raise self._fail(key, f"must be finite, got {v}")
        if (lo is not None and (v < lo or (lo_open and v == lo))) or (hi is not None and v > hi):
            raise self._fail(key, f"{v:g} is out of range ({_range_text(lo, lo_open, hi)})")
        return v

    def integer(self, key: str, default: int | None, *, lo: int, hi: int) -> int | None:
        self.used.add(key)
        if key not in self.data:
            return default
        v = self.data[key]
        if isinstance(v, bool) or not isinstance(v, int):
            raise self._fail(key, f"must be a whole number, got {v!r}")
        if not lo <= v <= hi:
            raise self._fail(key, f"{v} is out of range ({lo} to {hi})")
        return v

    def choice(self, key: str, options: tuple[str, ...], default: str | None = None) -> str:
        self.used.add(key)
        v = self.data.get(key, default)
        if v is None:
            raise self._fail(key, f"missing (one of {', '.join(options)})")
        if v not in options:
            raise self._fail(key, f"{v!r} is not one of {', '.join(options)}")
        return v

    def string(self, key: str) -> str | None:
        self.used.add(key)
        v = self.data.get(key)
        if v is not None and not isinstance(v, str):
            raise self._fail(key, f"must be a string, got {v!r}")
        return v

    def sub(self, key: str) -> "_Table | None":
        self.used.add(key)
        return _Table(f"{self.name}.{key}", self.data[key], self.where) if key in self.data else None

    def done(self) -> None:
        extra = sorted(set(self.data) - self.used)
        if extra:
            raise self._fail(extra[0], "unknown key")


def _range_text(lo: float | None, lo_open: bool, hi: float | None) -> str:
    parts = []
    if lo is not None:
        parts.append(f"{'>' if lo_open else '>='} {lo:g}")
    if hi is not None:
        parts.append(f"<= {hi:g}")
    return "accepted: " + (" and ".join(parts) if parts else "any finite number")


_PHYSICAL_TABLES = ("pipette", "fill", "medium", "membrane", "excitation")
_ALL_TABLES = ("case", *_PHYSICAL_TABLES, "scaled", "output", "mujoco", "holder", "pulse")


def bundled_dir(folder: str = "cases") -> pathlib.Path:
    """A folder of TOML files shipped with the package (models/cases, models/sweeps)."""
    return pathlib.Path(str(resources.files("icsi_pipette.models") / folder))


def bundled_cases(folder: str = "cases") -> list[str]:
    return sorted(p.stem for p in bundled_dir(folder).glob("*.toml"))


def resolve(spec: str | pathlib.Path, folder: str = "cases", what: str = "case") -> pathlib.Path:
    """A path, or the name of a bundled file (`fig5_mercury`) in models/<folder>."""
    p = pathlib.Path(spec)
    if p.is_file():
        return p
    q = bundled_dir(folder) / f"{spec}.toml"
    if q.is_file():
        return q
    raise CaseError(f"{spec}: no such {what} file or bundled {what} (bundled: {', '.join(bundled_cases(folder))})")


def read_toml(path: pathlib.Path) -> dict[str, Any]:
    """Parse a TOML file; a syntax or read error is one CaseError line naming the file."""
    try:
        return tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as e:
        raise CaseError(f"{path}: not valid TOML: {e}") from None
    except (OSError, UnicodeDecodeError) as e:
        raise CaseError(f"{path}: cannot read: {e}") from None


def load(spec: str | pathlib.Path) -> Case:
    """Read and validate a case file (path or bundled name)."""
    path = resolve(spec)
    return from_dict(read_toml(path), where=str(path), name=path.stem, base_dir=path.parent)


def from_dict(data: dict[str, Any], *, where: str = "<case>", name: str = "case",
              base_dir: pathlib.Path | None = None) -> Case:
    """Validate a case given as a parsed TOML mapping."""
    for key in data:
        if key not in _ALL_TABLES:
            raise CaseError(f"{where}: [{key}]: unknown table (accepted: {', '.join(_ALL_TABLES)})")
    meta = _Table("case", data.get("case", {}), where)
    name = meta.string("name") or name
    meta.string("description")
    meta.done()

    physical_given = [t for t in _PHYSICAL_TABLES if t in data]
    drag = None
    if "scaled" in data:
        extra = [t for t in physical_given if t != "excitation"]
        if isinstance(data.get("medium"), dict) and data["medium"].get("drag", "linear") != "linear":
            raise CaseError(f"{where}: medium.drag: a [scaled] case cannot use drag = nonlinear "
                            "(the law needs a0, f0 and D in SI: give the physical tables)")
        if extra:
            raise CaseError(f"{where}: [{extra[0]}]: give either [scaled] or the physical tables, not both")
        groups, base, physical = _read_scaled(data, where, base_dir)
        profile = None
        tilt = _read_tilt(data, where, groups, base, None)
    else:
        if "pipette" not in data:
            raise CaseError(f"{where}: [pipette]: missing (or give the groups in [scaled])")
        physical, profile, drag = _read_physical(data, where)
        groups = physical.groups()
        base = _read_base_physical(data, physical, where, base_dir)
        tilt = _read_tilt(data, where, groups, base, physical)
        if tilt is not None and tilt.tilt:  # the follower part of the normal force: zeta uses T cos(alpha)
            groups = dataclasses.replace(groups, zeta=groups.zeta * math.cos(tilt.tilt))
        if drag is not None and (profile is not None or tilt is not None):
            raise CaseError(f"{where}: medium.drag = nonlinear: not supported together with a "
                            f"{'profiled section' if profile is not None else '3D case (out_of_plane / tilt)'}; "
                            "give one variant at a time")
        if tilt is not None and profile is not None:
            raise CaseError(f"{where}: membrane.tilt_deg / excitation.out_of_plane: not supported together with a "
                            "profiled section (pipette.tip_*_diameter, fill.column_length); give one variant at a time")

    out = _Table("output", data.get("output", {}), where)
    periods = out.number("periods", 6.0, lo=0.0, lo_open=True, hi=1e4)
    samples = out.integer("samples", 3001, lo=2, hi=10_000_000)
    out.done()

    mj = _Table("mujoco", data.get("mujoco", {}), where)
    segments = mj.integer("segments", None, lo=2, hi=2000)
    fidelity = mj.choice("fidelity", FIDELITIES, "default")
    dt_s = mj.number("timestep", None, lo=0.0, lo_open=True)
    dt_star = mj.number("timestep_star", None, lo=0.0, lo_open=True)
    if dt_s is not None and dt_star is not None:
        raise CaseError(f"{where}: mujoco.timestep: give timestep [s] or timestep_star [1/f0], not both")
    if dt_s is not None:
        if physical is None:
            raise CaseError(f"{where}: mujoco.timestep: a scaled case has no seconds; use timestep_star [1/f0]")
        dt_star = dt_s * physical.frequency
    mj.done()
    holder = pulse = None
    if drag is not None and ("holder" in data or "pulse" in data):
        raise CaseError(f"{where}: medium.drag = nonlinear: not supported together with [holder]/[pulse] "
                        "(the holder run has no drag hook; use the prescribed base)")
    if "holder" in data or "pulse" in data:
        if tilt is not None:
            raise CaseError(f"{where}: [holder]: not supported together with the 3D keys (out_of_plane / tilt): "
                            "the holder drives the base in y only")
        holder, pulse = _read_holder_pulse(data, groups, physical, where)
    return Case(name=name, groups=groups, base=base, periods=periods, samples=samples, physical=physical,
                mujoco=MujocoSettings(segments=segments, timestep_star=dt_star, fidelity=fidelity), source=where,
                holder=holder, pulse=pulse, profile=profile, tilt=tilt, drag=drag)


def _read_physical(data: dict[str, Any], where: str) -> tuple[Physical, Profile | None, Drag | None]:
    p = _Table("pipette", data["pipette"], where)
    length = p.number("length", required=True, lo=0.0, lo_open=True)
    do = p.number("outer_diameter", required=True, lo=0.0, lo_open=True)
    di = p.number("inner_diameter", required=True, lo=0.0)
    if di >= do:
        raise CaseError(f"{where}: pipette.inner_diameter: {di:g} must be smaller than outer_diameter {do:g}")
    if do >= length:
        raise CaseError(f"{where}: pipette.outer_diameter: {do:g} must be smaller than length {length:g} (a slender beam)")
    e_mod = p.number("youngs_modulus", required=True, lo=0.0, lo_open=True)
    rho_g = p.number("density", GLASS.density, lo=0.0, lo_open=True)
    do_tip = p.number("tip_outer_diameter", None, lo=0.0, lo_open=True)
    if do_tip is not None and do_tip >= length:
        raise p._fail("tip_outer_diameter", f"{do_tip:g} must be smaller than length {length:g} (a slender beam)")
    di_tip = p.number("tip_inner_diameter", None, lo=0.0)
    if (do_tip is not None or di_tip is not None) and (di_tip if di_tip is not None else di) >= (do_tip or do):
        raise p._fail("tip_inner_diameter", f"{di_tip if di_tip is not None else di:g} must be smaller than "
                                            f"tip_outer_diameter {do_tip or do:g} (accepted: 0 <= Di_tip < Do_tip)")
    p.done()

    f = _Table("fill", data.get("fill", {}), where)
    material = f.choice("material", FILL_NAMES, "empty")
    if material == "custom":
        rho_f = f.number("density", required=True, lo=0.0)
        src = f.string("source") or "custom (case file)"
    else:
        rho_f = f.number("density", FILLS[material].density, lo=0.0)
        src = FILLS[material].source if not f.has("density") else "overridden in case file"
        f.string("source")
    for key in ("column_length", "remainder_density"):
        if material == "empty" and f.has(key):
            raise f._fail(key, "meaningless for material = empty (no fill column)")
    l_f = f.number("column_length", None, lo=0.0, lo_open=True, hi=length)
    rho_r = f.number("remainder_density", None, lo=0.0)
    f.done()

    m = _Table("medium", data.get("medium", {}), where)
    law = m.choice("drag", DRAG_LAWS, "linear")
    c = m.number("damping", 0.0, lo=0.0)
    drag_si = None
    if law == "nonlinear":
        if c:
            raise m._fail("damping", f"{c:g}: not used with drag = nonlinear (the drag law replaces c; leave it out or 0)")
        drag_si = (m.number("fluid_density", 1000.0, lo=0.0, lo_open=True, hi=1e5),
                   m.number("fluid_viscosity", 1e-3, lo=0.0, lo_open=True, hi=1e3),
                   m.number("drag_diameter", None, lo=0.0, lo_open=True, hi=1e-2))
    else:
        for key in ("fluid_density", "fluid_viscosity", "drag_diameter"):
            if m.has(key):
                raise m._fail(key, "only with drag = \"nonlinear\" (the linear law uses damping = c)")
    m.done()

    mb = _Table("membrane", data.get("membrane", {}), where)
    contact = mb.choice("contact", TIPS, "free")
    k = mb.number("stiffness", None, lo=0.0, lo_open=True)
    if contact == "spring" and k is None:
        raise CaseError(f"{where}: membrane.stiffness: missing (required for contact = spring; accepted: > 0 N/m)")
    t_ax = mb.number("axial_force", None, lo=0.0)
    mu = mb.number("viscosity", None, lo=0.0, lo_open=True)
    ind = mb.sub("indentation")
    if ind is not None:
        if t_ax is not None:
            raise CaseError(f"{where}: membrane.axial_force: give axial_force or [membrane.indentation], not both")
        t_ax = indentation_force(ind)
    mb.used.update(TILT_MEMBRANE_KEYS)
    mb.done()
    if contact == "free" and t_ax:
        raise CaseError(f"{where}: membrane.axial_force: needs contact = spring or pinned (a free tip carries no load)")

    x = _Table("excitation", data.get("excitation", {}), where)
    kind = x.choice("kind", KINDS, "decaying_sine")
    a0 = x.number("amplitude", required=True, lo=0.0, lo_open=True)
    f0 = x.number("frequency", required=True, lo=0.0, lo_open=True)
    eps = x.number("decay_rate", 0.0, lo=0.0)
    tau0 = x.number("step_rate", None, lo=0.0, lo_open=True)
    if kind == "tanh_step" and tau0 is None:
        raise CaseError(f"{where}: excitation.step_rate: missing (required for kind = tanh_step; accepted: > 0 1/s)")
    onset = x.choice("onset", ONSETS, "impulsive")
    t_on = x.number("onset_time", None, lo=0.0, lo_open=True)
    if onset == "smooth" and t_on is None:
        raise CaseError(f"{where}: excitation.onset_time: missing (required for onset = smooth; accepted: > 0 s)")
    x.string("file")
    x.used.update(TILT_EXCITATION_KEYS)
    x.done()
    profile = None
    if any(v is not None for v in (do_tip, di_tip, l_f, rho_r)):
        profile = Profile(shoulder_inner=di / do, tip_outer=(do_tip or do) / do,
                          tip_inner=(di_tip if di_tip is not None else di) / do,
                          column=1.0 if l_f is None else l_f / length, fill_ratio=rho_f / rho_g,
                          remainder_ratio=(rho_r or 0.0) / rho_g)
    physical = Physical(length=length, outer_diameter=do, inner_diameter=di, youngs_modulus=e_mod,
                    glass_density=rho_g, fill_material=material, fill_density=rho_f, fill_source=src,
                    damping=c, contact=contact, stiffness=k if contact == "spring" else 0.0,
                    axial_force=t_ax or 0.0, membrane_viscosity=mu, amplitude=a0, frequency=f0,
                    decay_rate=eps, step_rate=tau0 or 0.0, onset_time=t_on or 0.0)
    if drag_si is None:
        return physical, profile, None
    rho, mu, d = drag_si
    d = do if d is None else d
    rho_a = physical.mass_per_length
    drag = Drag(density=rho, viscosity=mu, diameter=d, quadratic_star=0.0, power_star=0.0)
    return physical, profile, dataclasses.replace(drag, quadratic_star=drag.quadratic * a0 / rho_a,
                                         power_star=drag.power * a0 ** (1 / 3) * f0 ** (-2 / 3) / rho_a)


def indentation_force(t: _Table) -> float:
    """Axial force of eq. (2): T = 2 pi r sigma cos(theta), sigma = k_D (S2 - S1)/S0.

    S0 = 4 pi R^2 (undeformed oocyte), S1 = 2 pi R h (spherical cap), S2 = pi r d (cone).
    projection = "sin" uses sin(theta) instead (the reading that gives 10.7 uN at 65 %).
    compression = "slack" gives T = 0 where S2 < S1 (else an error): shallow indentations
    interpolated linearly in depth (the Fig. 8 sweep) have a cone smaller than the cap.
    """
    radius = t.number("oocyte_radius", required=True, lo=0.0, lo_open=True)
    k_d = t.number("dilation_modulus", required=True, lo=0.0)
    r = t.number("fold_radius", required=True, lo=0.0)
    d = t.number("cone_slant", required=True, lo=0.0)
    h = t.number("cap_height", required=True, lo=0.0)
    theta = math.radians(t.number("angle_deg", required=True, lo=0.0, hi=90.0))
    proj = t.choice("projection", ("cos", "sin"), "cos")
    compression = t.choice("compression", ("error", "slack"), "error")
    t.done()
    sigma = k_d * (math.pi * r * d - 2 * math.pi * radius * h) / (4 * math.pi * radius**2)
    if sigma < 0 and compression == "slack":  # a membrane carries no compression: it goes slack, T = 0
        return 0.0
    if sigma < 0:
        raise CaseError(f"{t.where}: {t.name}: the cone area pi r d is smaller than the cap 2 pi R h (membrane in compression)")
    return 2 * math.pi * r * sigma * (math.cos(theta) if proj == "cos" else math.sin(theta))


def _read_scaled(data: dict[str, Any], where: str, base_dir: pathlib.Path | None) -> tuple[Groups, BaseMotion, None]:
    s = _Table("scaled", data["scaled"], where)
    tip = s.choice("tip", TIPS, "free")
    g = Groups(
        lam=s.number("lambda", required=True, lo=0.0, lo_open=True),
        zeta=s.number("zeta", 0.0, lo=0.0),
        kappa=s.number("kappa", 0.0, lo=0.0),
        eta=s.number("eta", 0.0, lo=0.0),
        phi=s.number("phi", 0.0, lo=0.0),
        tip=tip,
        psi=s.number("psi", None, lo=0.0, lo_open=True),
    )
    if tip == "spring" and g.phi == 0.0:
        raise CaseError(f"{where}: scaled.phi: must be > 0 for tip = spring (or use tip = free)")
    if tip == "free" and (g.phi or g.zeta):
        raise CaseError(f"{where}: scaled.{'phi' if g.phi else 'zeta'}: needs tip = spring or pinned (a free tip carries no load)")
    if tip == "pinned" and g.phi:
        raise CaseError(f"{where}: scaled.phi: not used with tip = pinned (leave it out)")
    step_rate = s.number("step_rate", None, lo=0.0, lo_open=True)
    onset_time = s.number("onset_time", None, lo=0.0, lo_open=True)
    s.done()
    x = _Table("excitation", data.get("excitation", {}), where)
    kind = x.choice("kind", KINDS, "decaying_sine")
    onset = x.choice("onset", ONSETS, "impulsive")
    file = x.string("file")
    x.used.update(TILT_EXCITATION_KEYS)
    x.done()
    if kind == "tanh_step" and step_rate is None:
        raise CaseError(f"{where}: scaled.step_rate: missing (required for kind = tanh_step; accepted: > 0, tau0/f0)")
    if onset == "smooth" and onset_time is None:
        raise CaseError(f"{where}: scaled.onset_time: missing (required for onset = smooth; accepted: > 0, f0 t_on)")
    ts, ws = _read_samples(file, kind, where, base_dir, scale_t=1.0, scale_w=1.0, columns=("t_star", "w_star"))
    base = BaseMotion(kind=kind, eta=g.eta, step_rate=step_rate or 0.0, onset=onset,
                      onset_time=onset_time or 0.0, t_samples=ts, w_samples=ws)
    return g, base, None


def _read_base_physical(data: dict[str, Any], p: Physical, where: str, base_dir: pathlib.Path | None) -> BaseMotion:
    x = data.get("excitation", {})
    kind, onset = x.get("kind", "decaying_sine"), x.get("onset", "impulsive")
    ts, ws = _read_samples(x.get("file"), kind, where, base_dir, scale_t=p.frequency, scale_w=1.0 / p.amplitude,
                           columns=("t_s", "base_m"))
    return BaseMotion(kind=kind, eta=p.decay_rate / p.frequency, step_rate=p.step_rate / p.frequency,
                      onset=onset, onset_time=p.onset_time * p.frequency, t_samples=ts, w_samples=ws)


def _read_samples(file: str | None, kind: str, where: str, base_dir: pathlib.Path | None, *,
                  scale_t: float, scale_w: float, columns: tuple[str, str]) -> tuple[tuple, tuple]:
    """A sampled base history: a CSV with a header naming `columns` (SI for physical cases)."""
    if kind != "sampled":
        if file is not None:
            raise CaseError(f"{where}: excitation.file: only with kind = sampled")
        return (), ()
    if file is None:
        raise CaseError(f"{where}: excitation.file: missing (required for kind = sampled: a CSV with columns {', '.join(columns)})")
    path = (base_dir or pathlib.Path.cwd()) / file
    try:
        arr = np.genfromtxt(path, delimiter=",", names=True)
    except (OSError, ValueError) as e:
        raise CaseError(f"{where}: excitation.file: cannot read {path}: {e}") from None
    if arr.dtype.names is None or not set(columns) <= set(arr.dtype.names):
        raise CaseError(f"{where}: excitation.file: {path} needs the columns {', '.join(columns)}")
    t, w = np.atleast_1d(arr[columns[0]]) * scale_t, np.atleast_1d(arr[columns[1]]) * scale_w
    if len(t) < 4 or not (np.all(np.isfinite(t)) and np.all(np.isfinite(w))) or np.any(np.diff(t) <= 0):
        raise CaseError(f"{where}: excitation.file: {path} needs at least 4 finite rows with increasing time")
    if t[0] < 0 or abs(w[0]) > 1e-12 * max(1.0, np.abs(w).max()):
        raise CaseError(f"{where}: excitation.file: the base must start at rest at the origin (t >= 0, first value 0)")
    return tuple(t.tolist()), tuple(w.tolist())


# ======================================================================= holder and pulse (additive)
# [holder] and [pulse] replace the prescribed base by the holder's lateral mode driven by the piezo's
# axial pulse (models/holder.py, docs/HOLDER.md). Stored scaled: mass in rhoA L, time in 1/f0.
PULSE_SHAPES = ("rectangular", "half_sine", "gaussian")
HOLDER_MASS_KG = 1.0e-5  # default modal mass of the holder's lateral mode (docs/HOLDER.md)
HOLDER_MASS_RATIO = 1.0e4  # its default for group-only cases (no kg): M_h / (rhoA L)
HOLDER_COUPLING = 0.05  # default misalignment: lateral force = e x axial force
PULSE_WIDTH_S = 10e-6  # default pulse width [s]; group-only cases: f0 x width = 0.06
PULSE_REPETITION_HZ = 2.0  # the piezo's pulse train (paper)


@dataclasses.dataclass(frozen=True)
class Holder:
    """The holder's lateral mode in model units (mass rhoA L, time 1/f0).

    mass_ratio = M_h / (rhoA L); frequency_star = f_h / f0 (the DAMPED frequency: what a shoulder
    measurement shows); decay_star = eps_h / f0; coupling e = lateral / axial force.
    """

    mass_ratio: float
    frequency_star: float
    decay_star: float
    coupling: float
    mass_kg: float | None = None

    @property
    def stiffness_star(self) -> float:
        """k_h = M_h ((2 pi f_h)^2 + eps_h^2): damped frequency f_h at decay eps_h (model units)."""
        return self.mass_ratio * ((2 * math.pi * self.frequency_star) ** 2 + self.decay_star**2)

    @property
    def damping_star(self) -> float:
        """c_h = 2 M_h eps_h (model units)."""
        return 2.0 * self.mass_ratio * self.decay_star


@dataclasses.dataclass(frozen=True)
class Pulse:
    """One axial pulse of the train, scaled: width_star = f0 x width (0 = ideal impulse), starting at t* = 0.

    Exactly one of amplitude_star (target post-pulse shoulder amplitude / a0 with a negligible
    pipette) and peak_force_star (peak axial force in rhoA L^2 f0^2) is set.
    """

    shape: str
    width_star: float
    repetition_star: float  # f_rep / f0
    amplitude_star: float | None = None
    peak_force_star: float | None = None
    peak_force_n: float | None = None  # the SI value given, if any


def _read_holder_pulse(data: dict[str, Any], g: Groups, p: Physical | None, where: str) -> tuple[Holder, Pulse]:
    h = _Table("holder", data.get("holder", {}), where)
    rho_l = p.mass_per_length * p.length if p is not None else None
    f0 = p.frequency if p is not None else None

    def si_only(t: _Table, key: str, alt: str) -> None:
        if p is None and t.has(key):
            raise t._fail(key, f"a group-only case has no SI units; use {alt}")

    for key, alt in (("mass", "mass_ratio"), ("frequency", "frequency_star"), ("decay_rate", "decay_star"),
                     ("stiffness", "frequency_star"), ("damping", "decay_star")):
        si_only(h, key, alt)
    if h.has("mass") and h.has("mass_ratio"):
        raise h._fail("mass", "give mass [kg] or mass_ratio [M_h / (rhoA L)], not both")
    mass_kg = h.number("mass", None, lo=0.0, lo_open=True)
    ratio = h.number("mass_ratio", None, lo=1e-3, hi=1e12)
    if mass_kg is not None:
        ratio = mass_kg / rho_l
    elif ratio is None:
        ratio = HOLDER_MASS_KG / rho_l if p is not None else HOLDER_MASS_RATIO
    if not 1e-3 <= ratio <= 1e12:
        raise h._fail("mass", f"{mass_kg:g} kg is {ratio:.3g} tip masses (accepted: 1e-3 to 1e12 x rhoA L = {rho_l:.3g} kg)")
    m_si = ratio * rho_l if p is not None else None

    for a, b in (("frequency", "stiffness"), ("frequency_star", "stiffness"), ("frequency", "frequency_star"),
                 ("decay_rate", "damping"), ("decay_star", "damping"), ("decay_rate", "decay_star")):
        if h.has(a) and h.has(b):
            raise h._fail(a, f"give {a} or {b}, not both")
    eps_si = h.number("decay_rate", None, lo=0.0)
    c_si = h.number("damping", None, lo=0.0)
    decay = h.number("decay_star", None, lo=0.0, hi=1e3)
    if eps_si is not None:
        decay = eps_si / f0
    elif c_si is not None:
        decay = c_si / (2 * m_si) / f0
    elif decay is None:
        decay = g.eta
    f_si = h.number("frequency", None, lo=0.0, lo_open=True)
    k_si = h.number("stiffness", None, lo=0.0, lo_open=True)
    freq = h.number("frequency_star", None, lo=0.0, lo_open=True, hi=1e3)
    if f_si is not None:
        freq = f_si / f0
    elif k_si is not None:
        w2 = k_si / m_si / (2 * math.pi * f0) ** 2 - (decay / (2 * math.pi)) ** 2
        if w2 <= 0:
            raise h._fail("stiffness", f"{k_si:g} N/m is overdamped with this mass and damping (accepted: > "
                                       f"{m_si * (decay * f0) ** 2:.4g} N/m, an oscillating holder)")
        freq = math.sqrt(w2)
    elif freq is None:
        freq = 1.0
    coupling = h.number("coupling", HOLDER_COUPLING, lo=0.0, lo_open=True, hi=1.0)
    h.done()
    holder = Holder(mass_ratio=ratio, frequency_star=freq, decay_star=decay, coupling=coupling, mass_kg=m_si)

    u = _Table("pulse", data.get("pulse", {}), where)
    for key, alt in (("width", "width_star"), ("peak_force", "amplitude_star"), ("amplitude", "amplitude_star"),
                     ("repetition", "repetition_star")):
        si_only(u, key, alt)
        if u.has(key) and u.has(alt) and alt != "amplitude_star":
            raise u._fail(key, f"give {key} or {alt}, not both")
    shape = u.choice("shape", PULSE_SHAPES, "half_sine")
    rep_si = u.number("repetition", None, lo=0.0, lo_open=True, hi=1e6)
    rep = u.number("repetition_star", None, lo=0.0, lo_open=True, hi=1.0)
    if rep_si is not None:
        rep = rep_si / f0
    elif rep is None:
        rep = PULSE_REPETITION_HZ / (f0 or 6000.0)
    w_si = u.number("width", None, lo=0.0)
    width = u.number("width_star", None, lo=0.0)
    if w_si is not None:
        width = w_si * f0
    elif width is None:
        width = PULSE_WIDTH_S * (f0 or 6000.0)
    if width * rep >= 1.0:
        raise u._fail("width", f"the pulse (f0 x width = {width:g}) must be shorter than the repetition period "
                               f"(accepted: < {1 / rep:g} in units of 1/f0)")
    given = [k for k in ("peak_force", "amplitude", "amplitude_star") if u.has(k)]
    if len(given) > 1:
        raise u._fail(given[0], f"give one of peak_force [N] or amplitude (target), not {' and '.join(given)}")
    f_peak = u.number("peak_force", None, lo=0.0, lo_open=True)
    a_si = u.number("amplitude", None, lo=0.0, lo_open=True)
    a_star = u.number("amplitude_star", None, lo=0.0, lo_open=True, hi=1e3)
    u.done()
    peak_star = None
    if f_peak is not None:
        if width == 0.0:
            raise u._fail("peak_force", "an ideal impulse (width = 0) has no finite peak force; give amplitude instead")
        peak_star = f_peak / (rho_l * p.length * f0**2)
    elif a_si is not None:
        a_star = a_si / p.amplitude
    elif a_star is None:
        a_star = 1.0
    pulse = Pulse(shape=shape, width_star=width, repetition_star=rep, amplitude_star=None if peak_star else a_star,
                  peak_force_star=peak_star, peak_force_n=f_peak)
    return holder, pulse


# ======================================================================= tilt (3D, additive)
def planar_only(case: Case, what: str) -> None:
    """Refuse a 3D case (Case.tilt) in a solver entry point that only knows the planar problem."""
    if case.tilt is not None:
        raise PipetteError(f"{what}: {case.name} is a 3D case (out_of_plane / tilt keys), not supported here; "
                           "use `pipette trace` (analytic, numeric, mujoco) or compare/tilt.py")


TILT_MEMBRANE_KEYS = ("tilt_deg", "tilt_azimuth_deg", "normal_stiffness")
TILT_EXCITATION_KEYS = ("out_of_plane", "out_of_plane_phase_deg")


def _read_tilt(data: dict[str, Any], where: str, g: Groups, base: BaseMotion, p: Physical | None) -> Tilt | None:
    """Tilt from [excitation] out_of_plane* and [membrane] tilt_* / normal_stiffness; None when none is given."""
    xd, md = data.get("excitation", {}), data.get("membrane", {})
    if not any(k in xd for k in TILT_EXCITATION_KEYS) and not any(k in md for k in TILT_MEMBRANE_KEYS):
        return None
    x = _Table("excitation", xd, where)
    r = x.number("out_of_plane", 0.0, lo=0.0, hi=10.0)
    psi = x.number("out_of_plane_phase_deg", 0.0, lo=-180.0, hi=180.0)
    if r and base.kind != "decaying_sine":
        raise x._fail("out_of_plane", f"needs kind = decaying_sine (the out-of-plane base is a phase-shifted "
                                      f"decaying sine), got {base.kind}")
    if r and psi and base.onset != "smooth":
        raise x._fail("out_of_plane_phase_deg", "a phase-shifted base with an impulsive onset jumps in position "
                                                "at t = 0; set onset = \"smooth\" (or use 0)")
    alpha = beta = 0.0
    ratio, load = 1.0, 0.0
    if any(k in md for k in TILT_MEMBRANE_KEYS):
        m = _Table("membrane", md, where)  # only physical cases have [membrane]
        if p.contact != "spring":
            raise m._fail(next(k for k in TILT_MEMBRANE_KEYS if k in md), f"needs contact = spring, got {p.contact} "
                          "(a pinned tip is held in every lateral direction: a tilt cannot couple y and z)")
        alpha_deg = m.number("tilt_deg", 0.0, lo=0.0)
        if alpha_deg >= 90.0:
            raise m._fail("tilt_deg", f"{alpha_deg:g} is out of range (accepted: >= 0 and < 90)")
        if alpha_deg and not m.has("tilt_azimuth_deg"):
            raise m._fail("tilt_azimuth_deg", "missing (required for tilt_deg > 0: 0 = tilted in the drive plane, "
                                              "90 = out of it; accepted: -180 to 180)")
        beta_deg = m.number("tilt_azimuth_deg", 0.0, lo=-180.0, hi=180.0)
        k_n = m.number("normal_stiffness", p.stiffness, lo=0.0, lo_open=True)
        alpha, beta, ratio = math.radians(alpha_deg), math.radians(beta_deg), k_n / p.stiffness
        load = p.axial_force * math.sin(alpha) * p.length**3 / (p.bending_stiffness * p.amplitude)
    return Tilt(out_of_plane=r, phase=math.radians(psi), tilt=alpha, azimuth=beta, normal_ratio=ratio,
                lateral_load=load)
