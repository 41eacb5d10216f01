"""The MuJoCo pipette: a heavy force-driven holder on a lateral slider carrying N hinged segments.

Built with MjSpec (the chain is a loop of N nested bodies, so a template would be code anyway; the
spec compiles directly, exports with `to_xml` and is what models/scene.py attaches). Units are
models/units.py's: tip length 1, mass per length 1, time 1/f0.

    worldbody
      body holder            slide joint base_slide (+y, lateral), mass HOLDER_MASS, actuator drive
        body seg_0           hinge_0 (+z) at the clamp, capsule seg_0_geom (visual only)
          body seg_1         hinge_1 ...
            ...  body seg_{N-1}, site tip at its distal end (local x = the tip tangent)
      site membrane_ref      (spring tip) world point at the tip's rest position
      body membrane_anchor   (pinned tip) axial slide membrane_axial, site membrane_site

    actuators  drive (holder servo, ctrl = acceleration-units reference, see sim/drive.py),
               membrane_spring (spring tip: site tip relative to membrane_ref along world y,
               force -k_L y), axial_load (zeta > 0: -zeta along the tip's local x: a follower load)
    equality   membrane_pin (pinned tip: connect tip <-> membrane_site; the anchor slides axially,
               so only the lateral and out-of-plane positions are held)
    sensors    tip_pos (framepos of tip), base_pos, base_vel

A 3D case (Case.tilt: out-of-plane base, tilted membrane) gets `_build_spec_3d` instead: two
hinges per segment along the membrane's principal axes, y and z drives (docs/variants/tilt.md).

The chain is straight along +x at qpos0; motion is in the x-y plane. Fluid damping c acts on the
absolute velocity through MuJoCo's inertia-box viscous model (density 0): each body gets the force
-3 pi mu d v_com and the torque -pi mu d^3 omega, d the mean side of its inertia box (checked in
tests/test_mujoco_model.py). A segment of length h under the drag c per unit length needs the force
c h and the torque c h^3 / 12: with mu = 2 c / (3 pi) that is d = h / 2 (= m / 2 for a uniform
segment, rhoA = 1); the axial inertia (which plain bending never feels) is chosen to give that d.
docs/MUJOCO.md derives it. Being c times the chain's mass matrix, the same force is also the
compiled passive-force plugin `fluid_drag` (models/drag_plugin.py: c x the momentum M qvel of all
bodies but the holder, from the factorised M; a step costs 0.56-0.86 of the inertia-box one,
bench/RESULTS.md), which the planar uniform chain uses where it builds (build_spec(native=...); the
exported MJCF keeps the inertia box). A profiled case (Case.profile) gets segments with the integrated mass, COM and inertia of its
section and hinges from its flexibility (docs/variants/profile.md).
"""

from __future__ import annotations

import dataclasses
import functools
import math

import mujoco
import numpy as np

from icsi_pipette.errors import CaseError, PipetteError
from icsi_pipette.models import drag_plugin
from icsi_pipette.models import units as units_mod
from icsi_pipette.models.case import Case, Groups, Profile, planar_only

SEGMENTS = {"default": 16, "high": 32}  # N per fidelity (docs/MUJOCO.md, section 6)
FREE_SEGMENTS_STEP = 4  # N grows in these steps while dt stays at the output interval (_auto_segments)
PROFILE_SEGMENTS = {"default": 32, "high": 64}  # profiled section: integrated (plain) chain (docs/variants/profile.md)
# kinematics per fidelity: "geometric" (true a0/L, the chain's large-rotation effects included) or
# "linear" (a0/L x units.LINEAR_SCALE: the linear PDE, the contract every other solver implements)
KINEMATICS = {"default": "geometric", "high": "linear"}
HOLDER_MASS = 1.0e4  # x the chain's mass: the chain's reaction barely disturbs the servo
HOLDER_INERTIA = 1.0e-6  # tiny: the holder's inertia box (d ~ 2e-5) gets ~no fluid drag
SERVO_OMEGA = 20.0  # rad per unit t*: critically damped holder servo on top of the feedforward
STABILITY_MARGIN = 0.75  # automatic dt = margin * (stable limit of semi-implicit Euler)
# automatic dt also keeps kappa dt <= DRAG_STEP: the explicit drag's error grows ~ (kappa dt)^2..3 (fig7b,
# empty tip, c = 1: e_max 6.8 % at kappa dt 0.26, 1.6 % at 0.1, 0.72 % at 0.07, 0.24 % at 0.05; docs/MUJOCO.md)
DRAG_STEP = 0.07
ANCHOR_MASS = 1.0e-2  # pinned tip: the axially sliding anchor of the connect constraint
INTEGRATOR = mujoco.mjtIntegrator.mjINT_EULER


@dataclasses.dataclass(frozen=True)
class ChainCalibration:
    """Per-segment lumped parameters in model units (N segments, N joints).

    length: (N,) segment lengths (sum 1); mass: (N,); com: (N,) COM distance from the proximal
    hinge; inertia: (N,) lateral inertia about the COM; stiffness: (N,) hinge_i stiffness.
    """

    length: np.ndarray
    mass: np.ndarray
    com: np.ndarray
    inertia: np.ndarray
    stiffness: np.ndarray
    source: str = "plain"


def plain_calibration(groups: Groups, segments: int, profile: Profile | None = None) -> ChainCalibration:
    """Uniform rigid segments; hinge stiffness EI/h, the clamp 2 EI/h (O(N^-2) frequencies).
    profile: segments with the section's integrated mass, COM and inertia, hinges from its flexibility."""
    if profile is not None:
        from icsi_pipette.models import calibration as spectral

        h, m, com, inertia = spectral.profiled_rods(profile, segments)
        return ChainCalibration(length=h, mass=m, com=com, inertia=inertia,
                                stiffness=spectral.profiled_stiffness(groups, profile, h), source="profiled plain")
    n = segments
    h = np.full(n, 1.0 / n)
    k = np.full(n, groups.lam / h[0])
    k[0] *= 2.0
    return ChainCalibration(length=h, mass=h.copy(), com=h / 2, inertia=h**3 / 12, stiffness=k)


@functools.lru_cache(maxsize=64)
def calibration(groups: Groups, segments: int, timestep: float, profile: Profile | None = None) -> ChainCalibration:
    """The chain's lumped parameters: the one place to switch calibrations.

    models/calibration.py (spectrum calibration, its own module) when present, else the plain one;
    a profiled section gets calibration.calibrate_profiled (integrated segments, FEM spectrum targets).
    Cached: a fit depends only on (groups, N, dt, profile), and modes/trace/compare ask for
    the same one.
    """
    if profile is not None:
        from icsi_pipette.models import calibration as spectral

        return _adopt(spectral.calibrate_profiled(groups, profile, segments, timestep))
    try:
        from icsi_pipette.models import calibration as spectral
    except ImportError:
        return plain_calibration(groups, segments)
    return _adopt(spectral.calibrate(groups, segments, timestep))


def _adopt(cal) -> ChainCalibration:
    """models/calibration.py's ChainCalibration -> this module's (fields read by name)."""
    def field(*names):
        for n in names:
            if getattr(cal, n, None) is not None:
                return np.asarray(getattr(cal, n), dtype=float)
        return None

    length = field("length", "lengths", "segment_length")
    mass = field("mass", "masses", "segment_mass")
    com = field("com", "com_offset", "segment_com")
    inertia = field("inertia", "inertias", "segment_inertia")
    stiffness = field("stiffness", "joint_stiffness")
    return ChainCalibration(length=length, mass=mass, com=length / 2 if com is None else com, inertia=inertia,
                            stiffness=stiffness, source=str(getattr(cal, "source", getattr(cal, "method", "spectral"))))


# ------------------------------------------------------------------------------ linear chain
def chain_matrices(cal: ChainCalibration, groups: Groups, *, damping: float = 0.0
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Linearised chain about the straight state, holder fixed, hinge coordinates q (N,).

    Returns (M, K, D), each (N, N): M q'' + D q' + K q = 0. K includes the tip spring and the
    follower load (non-symmetric); D is the in-engine drag with coefficient `damping` per unit
    length: force damping h v_com and torque damping h^3/12 omega per segment (= damping x M for
    uniform segments, see the module docstring).
    """
    n = len(cal.length)
    h, m, c, inertia = cal.length, cal.mass, cal.com, cal.inertia
    # y_com = A phi, phi = T q (absolute angles are cumulative hinge angles)
    a = np.tril(np.broadcast_to(h, (n, n)), -1) + np.diag(c)
    t = np.tril(np.ones((n, n)))
    m_phi = a.T @ (m[:, None] * a) + np.diag(inertia)
    k_phi = np.zeros((n, n))
    k_spring = units_mod.constants(groups).tip_spring
    if k_spring:
        k_phi += k_spring * np.outer(h, h)  # y_tip = h . phi
    if groups.zeta:
        # virtual work of -zeta (cos phi_N, sin phi_N) at the tip: Q_k = zeta h_k (phi_k - phi_N)
        k_phi -= groups.zeta * np.diag(h)
        k_phi[:, -1] += groups.zeta * h
    mass = t.T @ m_phi @ t
    stiff = np.diag(cal.stiffness) + t.T @ k_phi @ t
    if _mass_proportional(cal):
        return mass, stiff, damping * mass
    drag = t.T @ (a.T @ (h[:, None] * a) + np.diag(h**3 / 12)) @ t
    return mass, stiff, damping * drag


def _mass_proportional(cal: ChainCalibration) -> bool:
    """Uniform rods (mass h, inertia h^3/12, to rounding): the drag c h, c h^3/12 is c x the mass."""
    h = cal.length
    return bool(np.allclose(cal.mass, h, rtol=1e-12, atol=0) and np.allclose(cal.inertia, h**3 / 12, rtol=1e-12, atol=0))


def highest_frequency(cal: ChainCalibration, groups: Groups) -> float:
    """omega_max of the linearised chain (rad per unit t*)."""
    mass, stiff, _ = chain_matrices(cal, groups)
    lam = np.linalg.eigvals(np.linalg.solve(mass, stiff))
    return float(np.sqrt(np.max(np.abs(lam))))


def stable_limit(omega_max: float, damping: float) -> float:
    """Largest dt of semi-implicit Euler with explicit mass-proportional damping `damping`:
    the modal map z^2 - (2 - c dt - w^2 dt^2) z + (1 - c dt) is stable for w dt < sqrt(4 - 2 c dt)."""
    # solve w^2 dt^2 + 2 c dt - 4 = 0 for dt
    return float((-damping + math.sqrt(damping**2 + 4 * omega_max**2)) / omega_max**2)


def segments_for(case: Case, segments: int | None = None) -> int:
    """N: `segments`, else the case's mujoco.segments, else the fidelity's, raised for a stiff tip
    spring (calibration.stiff_spring_segments: the tip trace needs more matched modes) and where
    the output interval sets dt (more segments at no extra steps, up to the high fidelity's N)."""
    n = segments if segments is not None else (case.mujoco.segments or _auto_segments(case))
    if n < 2:
        raise CaseError(f"{case.source or case.name}: mujoco.segments: {n} is out of range (accepted: 2 to 2000)")
    return int(n)


def _stiff_spring_segments(groups: Groups) -> int:
    try:
        from icsi_pipette.models import calibration as spectral
    except ImportError:
        return 0
    return spectral.stiff_spring_segments(groups)


def _auto_segments(case: Case) -> int:
    if case.profile is not None:
        return PROFILE_SEGMENTS[case.mujoco.fidelity]
    n = max(SEGMENTS[case.mujoco.fidelity], _stiff_spring_segments(case.groups))
    # where the output interval, not stability, sets dt (long or heavy tips: slow modes), more
    # segments cost no extra steps: take them, up to the high fidelity's N (fig7c, mercury,
    # L = 2.4 mm: e_max 2.80 % at N 16, 1.63 % at 20, 1.14 % at 24; docs/MUJOCO.md section 6)
    out = output_interval(case)
    while (case.mujoco.timestep_star is None and n + FREE_SEGMENTS_STEP <= SEGMENTS["high"]
           and timestep_for(case, n + FREE_SEGMENTS_STEP) >= out * (1 - 1e-12)):
        n += FREE_SEGMENTS_STEP
    return n


def output_interval(case: Case) -> float:
    return case.periods / (case.samples - 1)


def timestep_for(case: Case, segments: int) -> float:
    """dt (units of 1/f0): the case's timestep_star, else STABILITY_MARGIN x the stable limit of
    the plain chain, at most DRAG_STEP / kappa, shortened so that it divides the output interval
    (no interpolation)."""
    g = case.groups
    if case.mujoco.timestep_star is not None:
        return float(case.mujoco.timestep_star)
    return _automatic_timestep(case, stable_limit(highest_frequency(plain_calibration(g, segments, case.profile), g),
                                                  g.kappa))


def _automatic_timestep(case: Case, limit: float) -> float:
    """STABILITY_MARGIN x the stable `limit`, at most DRAG_STEP / kappa, shortened to divide the
    output interval."""
    target = STABILITY_MARGIN * limit
    if case.groups.kappa * target > DRAG_STEP:
        target = DRAG_STEP / case.groups.kappa
    out = output_interval(case)
    return out / math.ceil(out / target)


def discrete_damping(kappa: float, dt: float) -> float:
    """Drag coefficient whose explicit Euler velocity update (1 - c dt) equals exp(-kappa dt)."""
    return float(-math.expm1(-kappa * dt) / dt)


def axial_inertia_for(mass: float, inertia: float, diameter: float) -> float:
    """Axial inertia making MuJoCo's inertia-box mean side equal `diameter` (lateral inertia given).

    Sides: a_x = sqrt(l^2 - 6 I_ax / m), a_y = a_z = sqrt(6 I_ax / m) with l^2 = 12 I / m; the mean
    (a_x + 2 a_y) / 3 = l (sqrt(1 - u^2) + 2 u) / 3 with u = a_y / l in [0, 2/sqrt(5)]: solved for u.
    """
    ell = math.sqrt(12 * inertia / mass)
    r = 3 * diameter / ell  # = sqrt(1 - u^2) + 2 u, increasing on [0, 2/sqrt5] from 1 to sqrt5
    if not 1.0 <= r <= math.sqrt(5.0):
        raise ValueError(f"drag diameter {diameter:g} not reachable for a segment of length {ell:g}")
    # sqrt(1 - u^2) = r - 2u  ->  5 u^2 - 4 r u + r^2 - 1 = 0, the smaller root
    u = (2 * r - math.sqrt(4 * r * r - 5 * (r * r - 1))) / 5
    return mass * (u * ell) ** 2 / 6


# ------------------------------------------------------------------------------ builder
@dataclasses.dataclass(frozen=True)
class Design:
    """What the builder decided for a case: N, dt, the calibration, and the stability numbers."""

    segments: int
    timestep: float  # units of 1/f0
    calibration: ChainCalibration
    omega_max: float  # highest frequency of the linearised (calibrated) chain
    stable_limit: float  # dt limit of semi-implicit Euler for it
    drag: float  # c in the engine, Euler-corrected (discrete_damping)


def design(case: Case, *, segments: int | None = None) -> Design:
    """N from the case or the fidelity, dt from the case or automatic, then the calibration.

    The automatic dt starts from the plain chain; a calibration that raises omega_max shortens it
    (and is redone at the new dt) until dt <= STABILITY_MARGIN x the calibrated chain's limit.
    """
    planar_only(case, "pipette.design (3D: design_3d)")
    g = case.groups
    n = segments_for(case, segments)
    dt = timestep_for(case, n)
    for _ in range(4):
        # the 3-argument call for uniform cases: the signature benches and tests substitute
        cal = calibration(g, n, dt) if case.profile is None else calibration(g, n, dt, case.profile)
        c_model = discrete_damping(g.kappa, dt) if g.kappa else 0.0
        omega_max = highest_frequency(cal, g)
        limit = stable_limit(omega_max, c_model)
        if case.mujoco.timestep_star is not None or dt <= STABILITY_MARGIN * limit * (1 + 1e-9):
            break
        dt = _automatic_timestep(case, limit)
    if n > SEGMENTS[case.mujoco.fidelity] and segments is None and not case.mujoco.segments and case.profile is None:
        why = (f"for the stiff tip spring phi = {g.phi:.4g}" if _stiff_spring_segments(g) >= n
               else "at no extra steps: dt stays at the output interval")
        cal = dataclasses.replace(cal, source=f"{cal.source} (N raised from {SEGMENTS[case.mujoco.fidelity]} "
                                              f"to {n} {why})")
    if dt >= limit:
        raise CaseError(f"{case.source or case.name}: mujoco.timestep_star: {dt:g} is above the stable limit "
                        f"{limit:.4g} of the N = {n} chain (omega_max = {omega_max:.4g}; accepted: < {limit:.4g}, "
                        f"or leave it out for the automatic {STABILITY_MARGIN:g} x limit)")
    return Design(segments=n, timestep=dt, calibration=cal, omega_max=omega_max, stable_limit=limit, drag=c_model)


def _new_spec(case: Case, name: str, *, timestep: float, drag: float) -> mujoco.MjSpec:
    """An empty spec with the pipette's options: Euler at `timestep`, no gravity or contacts, and
    the inertia-box viscous drag for the model's c = `drag` (mu = 2 c / (3 pi), density 0)."""
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.comment = units_mod.describe(case)
    spec.compiler.inertiafromgeom = mujoco.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    opt = spec.option
    opt.timestep = timestep
    opt.integrator = INTEGRATOR
    opt.gravity = [0.0, 0.0, 0.0]
    opt.density = 0.0
    opt.viscosity = 2.0 * drag / (3.0 * math.pi)
    opt.disableflags |= mujoco.mjtDisableBit.mjDSBL_CONTACT
    spec.stat.extent = 1.2
    spec.stat.center = [0.5, 0.0, 0.0]
    return spec


def _follower_load(spec: mujoco.MjSpec, force: float) -> None:
    """Actuator axial_load: the compressive force `force` along the tip tangent (a follower load)."""
    load = spec.add_actuator(name="axial_load", target="tip", trntype=mujoco.mjtTrn.mjTRN_SITE,
                             gear=[1, 0, 0, 0, 0, 0])
    load.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    load.gainprm[0] = 0.0
    load.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    load.biasprm[:3] = [-force, 0.0, 0.0]


def _holder(spec: mujoco.MjSpec, u, *, out_of_plane: bool):
    """The heavy holder body on its lateral slider(s): base_slide (+y) and, in 3D, base_slide_z."""
    holder = spec.worldbody.add_body(name="holder")
    holder.explicitinertial = True
    holder.mass = HOLDER_MASS
    holder.ipos = [0, 0, 0]  # unset (nan) ipos would drop the <inertial> from to_xml
    holder.inertia = [HOLDER_INERTIA] * 3
    holder.add_joint(name="base_slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
    if out_of_plane:
        holder.add_joint(name="base_slide_z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    holder.add_geom(name="holder_geom", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[-0.08, 0, 0, 0, 0, 0],
                    size=[2.0 * u.outer_radius, 0, 0], contype=0, conaffinity=0, group=1,
                    rgba=[0.6, 0.6, 0.65, 1.0])
    return holder


def _segment(parent, i: int, cal: ChainCalibration, radius: float):
    """Body seg_i (no joints) with cal's mass, COM and inertia, its capsule drawn at `radius`."""
    b = parent.add_body(name=f"seg_{i}", pos=[0.0 if i == 0 else float(cal.length[i - 1]), 0, 0])
    b.explicitinertial = True
    b.mass = float(cal.mass[i])
    b.ipos = [float(cal.com[i]), 0, 0]
    # drag diameter: 3 pi mu d = c h with mu = 2 c / (3 pi); clipped to what a box can reach
    ell = math.sqrt(12 * float(cal.inertia[i]) / float(cal.mass[i]))
    d = min(max(float(cal.length[i]) / 2.0, ell / 3.0), math.sqrt(5.0) * ell / 3.0)
    b.inertia = [axial_inertia_for(float(cal.mass[i]), float(cal.inertia[i]), d),
                 float(cal.inertia[i]), float(cal.inertia[i])]
    b.add_geom(name=f"seg_{i}_geom", type=mujoco.mjtGeom.mjGEOM_CAPSULE, fromto=[0, 0, 0, float(cal.length[i]), 0, 0],
               size=[radius, 0, 0], contype=0, conaffinity=0, group=1, rgba=[0.75, 0.85, 0.95, 0.6])
    return b


def native_drag(cal: ChainCalibration, drag: float, choice: bool | None = None) -> bool:
    """Whether the planar chain gets the compiled drag (models/drag_plugin.py): only where the drag
    is proportional to the mass (uniform rods: mass h, inertia h^3/12; not a profiled section) and
    c > 0. choice None: if the plugin builds here; False: never (portable MJCF); True: required."""
    if choice is False or drag == 0.0:
        return False
    proportional = _mass_proportional(cal)
    if choice is None:
        return proportional and drag_plugin.available()
    if not proportional:
        raise CaseError("native_drag: the chain's drag is not proportional to its mass (a profiled section); "
                        "accepted: None or False")
    if not drag_plugin.available():
        raise PipetteError(f"native_drag: the compiled drag is unavailable: {drag_plugin.status()}")
    return True


def build_spec(case: Case, *, segments: int | None = None,
               design: Design | tuple[Design, Design] | None = None,
               native: bool | None = None) -> mujoco.MjSpec:
    """The pipette model of `case` (a pure function of the case): names as in the module docstring.

    design: a `design(case, segments=...)` already computed (skips recomputing the calibration);
    for a 3D case (case.tilt) the pair `design_3d(case)` and the 3D chain (`_build_spec_3d`).
    native: the drag as the compiled plugin `fluid_drag` instead of the inertia-box model (same
    force; `native_drag`): None where it is available, False for a model loadable anywhere.
    """
    if case.tilt is not None:
        if isinstance(design, Design):
            raise CaseError(f"{case.source or case.name}: a 3D case needs design_3d(case), one design per plane")
        return _build_spec_3d(case, design if design is not None else design_3d(case, segments=segments))
    g = case.groups
    des = design if design is not None else globals()["design"](case, segments=segments)
    n, dt, cal, c_model = des.segments, des.timestep, des.calibration, des.drag
    u = units_mod.units(case)
    k = units_mod.constants(g)

    plugin = native_drag(cal, c_model, native)
    spec = _new_spec(case, f"pipette_{case.name}", timestep=dt, drag=0.0 if plugin else c_model)
    opt = spec.option
    if plugin:
        drag_plugin.add(spec, kappa=c_model, exclude=("holder", "membrane_anchor") if g.tip == "pinned" else ("holder",))

    holder = _holder(spec, u, out_of_plane=False)
    parent = holder
    for i in range(n):
        b = _segment(parent, i, cal, u.outer_radius if case.profile is None else
                     u.outer_radius * float(case.profile.outer(float(cal.length[:i].sum() + cal.length[i] / 2))))
        b.add_joint(name=f"hinge_{i}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1],
                    stiffness=float(cal.stiffness[i]))
        parent = b
    parent.add_site(name="tip", pos=[float(cal.length[-1]), 0, 0], size=[1.5 * u.outer_radius, 0, 0])

    # drive: force = M_b ctrl - M_b w_s^2 q - (2 M_b w_s - c_holder) qdot; c_holder cancels the
    # holder's own (tiny) inertia-box drag, so the feedforward M_b b'' is exact (sim/drive.py); the
    # compiled drag leaves the holder out (viscosity 0 here: c_holder = 0).
    c_holder = 3 * math.pi * opt.viscosity * math.sqrt(6 * HOLDER_INERTIA / HOLDER_MASS)
    drive = spec.add_actuator(name="drive", target="base_slide", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    drive.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    drive.gainprm[0] = HOLDER_MASS
    drive.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    drive.biasprm[:3] = [0.0, -HOLDER_MASS * SERVO_OMEGA**2, -2 * HOLDER_MASS * SERVO_OMEGA + c_holder]

    if g.tip == "spring":
        spec.worldbody.add_site(name="membrane_ref", pos=[1.0, 0, 0], size=[u.outer_radius, 0, 0])
        spring = spec.add_actuator(name="membrane_spring", target="tip", refsite="membrane_ref",
                                   trntype=mujoco.mjtTrn.mjTRN_SITE, gear=[0, 1, 0, 0, 0, 0])
        spring.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        spring.gainprm[0] = 0.0
        spring.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        spring.biasprm[:3] = [0.0, -k.tip_spring, 0.0]
    elif g.tip == "pinned":
        anchor = spec.worldbody.add_body(name="membrane_anchor", pos=[1.0, 0, 0])
        anchor.explicitinertial = True
        anchor.mass = ANCHOR_MASS
        anchor.ipos = [0, 0, 0]
        anchor.inertia = [ANCHOR_MASS * 1e-4] * 3
        anchor.add_joint(name="membrane_axial", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[1, 0, 0])
        anchor.add_site(name="membrane_site", size=[u.outer_radius, 0, 0])
        pin = spec.add_equality(name="membrane_pin", type=mujoco.mjtEq.mjEQ_CONNECT,
                                objtype=mujoco.mjtObj.mjOBJ_SITE, name1="tip", name2="membrane_site")
        pin.solref = [2 * dt, 1.0]  # the stiffest MuJoCo allows (refsafe: time constant >= 2 dt)
        pin.solimp = [0.9999, 0.9999, 0.001, 0.5, 2.0]
    if k.axial_force:
        _follower_load(spec, k.axial_force)

    spec.add_sensor(name="tip_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname="tip")
    spec.add_sensor(name="base_pos", type=mujoco.mjtSensor.mjSENS_JOINTPOS, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                    objname="base_slide")
    spec.add_sensor(name="base_vel", type=mujoco.mjtSensor.mjSENS_JOINTVEL, objtype=mujoco.mjtObj.mjOBJ_JOINT,
                    objname="base_slide")
    return spec


# ------------------------------------------------------------------------------ 3D chain (tilt variant)
def plane_cases(case: Case) -> tuple[Case, Case]:
    """The planar cases of the two principal bending planes of a 3D case (along e, across e):
    phi_1 = phi (1 + (k_N/k_L - 1) sin^2 alpha), phi_2 = phi (docs/variants/tilt.md)."""
    phis = case.tilt.principal_phi(case.groups.phi)
    return tuple(case.replace(groups=dataclasses.replace(case.groups, phi=p), tilt=None) for p in phis)


def design_3d(case: Case, *, segments: int | None = None) -> tuple[Design, Design]:
    """One design per principal plane with a common N (the larger automatic one) and dt (the
    smaller): each plane's hinges get that plane's spectrum calibration for its phi_j."""
    cases = plane_cases(case)
    if case.groups.tip == "pinned":
        raise CaseError(f"{case.source or case.name}: mujoco: a 3D case with contact = pinned is not supported "
                        "(use --method analytic or numeric)")
    n = segments if segments is not None else max(segments_for(c) for c in cases)
    des = [design(c, segments=n) for c in cases]
    dt = min(d.timestep for d in des)
    if any(d.timestep != dt for d in des):
        des = [design(c.replace(mujoco=dataclasses.replace(c.mujoco, timestep_star=dt)), segments=n) for c in cases]
    return des[0], des[1]


def _build_spec_3d(case: Case, designs: tuple[Design, Design]) -> mujoco.MjSpec:
    """The 3D chain: the planar model's holder, segments, follower load and drag, with

    - two holder slides base_slide (+y, actuator drive) and base_slide_z (+z, actuator drive_z);
    - two hinges per segment, hinge1_i (bending along e, axis x cross e) and hinge2_i (bending
      across e, axis x cross e_perp), stiffness from each plane's calibration;
    - site membrane_ref rotated by beta about x (local y = e, local z = e_perp) and the springs
      membrane_spring_1 / _2 (-lam phi_j along each principal axis);
    - membrane_load: the dead load T sin(alpha) along +e (world-fixed through the refsite),
      force = lam p ctrl with ctrl = the model displacement per unit w* (sim/run.py sets it).
    """
    d1, d2 = designs
    g = case.groups
    cal1, cal2 = d1.calibration, d2.calibration
    if not (np.allclose(cal1.mass, cal2.mass) and np.allclose(cal1.length, cal2.length)
            and np.allclose(cal1.inertia, cal2.inertia)):
        raise CaseError(f"{case.source or case.name}: the two planes' calibrations disagree on the segments")
    n, dt, c_model = d1.segments, d1.timestep, d1.drag
    u = units_mod.units(case)
    e = case.tilt.direction
    ey, ez = float(e[0]), float(e[1])

    spec = _new_spec(case, f"pipette3d_{case.name}", timestep=dt, drag=c_model)
    opt = spec.option

    holder = _holder(spec, u, out_of_plane=True)
    parent = holder
    for i in range(n):
        b = _segment(parent, i, cal1, u.outer_radius)
        # x cross e and x cross e_perp: a positive angle moves the distal end along +e, +e_perp
        b.add_joint(name=f"hinge1_{i}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -ez, ey],
                    stiffness=float(cal1.stiffness[i]))
        b.add_joint(name=f"hinge2_{i}", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, -ey, -ez],
                    stiffness=float(cal2.stiffness[i]))
        parent = b
    parent.add_site(name="tip", pos=[float(cal1.length[-1]), 0, 0], size=[1.5 * u.outer_radius, 0, 0])

    c_holder = 3 * math.pi * opt.viscosity * math.sqrt(6 * HOLDER_INERTIA / HOLDER_MASS)
    for name, joint in (("drive", "base_slide"), ("drive_z", "base_slide_z")):
        drv = spec.add_actuator(name=name, target=joint, trntype=mujoco.mjtTrn.mjTRN_JOINT)
        drv.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        drv.gainprm[0] = HOLDER_MASS
        drv.biastype = mujoco.mjtBias.mjBIAS_AFFINE
        drv.biasprm[:3] = [0.0, -HOLDER_MASS * SERVO_OMEGA**2, -2 * HOLDER_MASS * SERVO_OMEGA + c_holder]

    beta = case.tilt.azimuth
    spec.worldbody.add_site(name="membrane_ref", pos=[1.0, 0, 0], quat=[math.cos(beta / 2), math.sin(beta / 2), 0, 0],
                            size=[u.outer_radius, 0, 0])
    if g.tip == "spring":
        for j, (gear, des) in enumerate((([0, 1, 0, 0, 0, 0], d1), ([0, 0, 1, 0, 0, 0], d2)), start=1):
            spring = spec.add_actuator(name=f"membrane_spring_{j}", target="tip", refsite="membrane_ref",
                                       trntype=mujoco.mjtTrn.mjTRN_SITE, gear=gear)
            spring.gaintype = mujoco.mjtGain.mjGAIN_FIXED
            spring.gainprm[0] = 0.0
            spring.biastype = mujoco.mjtBias.mjBIAS_AFFINE
            spring.biasprm[:3] = [0.0, -units_mod.constants(plane_cases(case)[j - 1].groups).tip_spring, 0.0]
    if case.tilt.lateral_load:
        load = spec.add_actuator(name="membrane_load", target="tip", refsite="membrane_ref",
                                 trntype=mujoco.mjtTrn.mjTRN_SITE, gear=[0, 1, 0, 0, 0, 0])
        load.gaintype = mujoco.mjtGain.mjGAIN_FIXED
        load.gainprm[0] = g.lam * case.tilt.lateral_load
        load.biastype = mujoco.mjtBias.mjBIAS_NONE
    if g.zeta:
        _follower_load(spec, g.zeta)  # T cos(alpha): the normal force's part along the pipette
    spec.add_sensor(name="tip_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS, objtype=mujoco.mjtObj.mjOBJ_SITE,
                    objname="tip")
    return spec


def build_model(case: Case, *, segments: int | None = None,
                design: Design | tuple[Design, Design] | None = None, native: bool | None = None) -> mujoco.MjModel:
    return build_spec(case, segments=segments, design=design, native=native).compile()


def export_mjcf(case: Case, path, *, segments: int | None = None) -> str:
    """Write the self-contained MJCF of `case` (no assets, no plugin: the inertia-box drag, which
    any MuJoCo loads); returns the XML text."""
    from icsi_pipette.trace import atomic_write

    xml = build_spec(case, segments=segments, native=False).to_xml()

    def write(tmp: str) -> None:
        with open(tmp, "w") as fh:
            fh.write(xml)

    atomic_write(path, write)
    return xml
