"""The viewing scene: models/scene.xml (lights, cameras, dish, medium) + the pipette model attached.

Menagerie separates a robot's model from its scene; here the pipette model (models/pipette.py,
what sim/ runs) is attached with `MjSpec.attach` under the prefix "pipette/" into the scene, which
adds only visual, massless, collision-free geometry: the shoulder of the drawn tip, the holding
pipette, the oocyte (oolemma, indented by the tip when the membrane is in contact, and the zona
pellucida) and the culture medium (a translucent volume, shown for cases in liquid).

Units are the pipette model's (length unit L, the drawn-tip length). Scene frame: +x along the
pipette axis (tip base at 0, tip at 1), +y the lateral direction of the vibration, +z up. The
pipette model's own axes are read from the compiled model and rotated onto this frame, so the
scene does not depend on the builder's choice of axes.

The scene is for display only: the renderer sets the pipette joints from a simulated history
(magnified laterally) and calls mj_forward; nothing is ever stepped here.
"""

from __future__ import annotations

import dataclasses
import math
import pathlib
import re

import mujoco
import numpy as np

from icsi_pipette.errors import PipetteError
from icsi_pipette.models import units
from icsi_pipette.models.params import Case, planar_only

SCENE_XML = pathlib.Path(__file__).with_name("scene.xml")
PREFIX = "pipette/"

# Nominal geometry used for the display of group-only cases [m]: the model's own (models/units.py).
NOMINAL = {"length": units.NOMINAL_LENGTH, "outer_diameter": units.NOMINAL_OUTER_DIAMETER,
           "inner_diameter": units.NOMINAL_INNER_DIAMETER}
OOCYTE_RADIUS = 50e-6  # oolemma, m (paper: diameter about 100 um)
ZONA_THICKNESS = 8e-6  # m, display only
HOLDING_OUTER_RADIUS = 55e-6  # m, a typical holding pipette (display only)
HOLDING_INNER_RADIUS = 12e-6
FREE_GAP = 30e-6  # gap tip -> oolemma when the membrane is not in contact, m
# Fold radius r of the indentation cone at 65 % depth (paper, Fig. 8 data: r = 37.1 um at R = 50 um).
FOLD_RADIUS_65 = 37.1e-6
SHOULDER_LENGTH, SHOULDER_RADIUS = 0.6, 0.12  # model units (L): the taper behind the drawn tip, display only
DEFAULT_DEPTH = 0.65  # indentation depth / oocyte diameter for contact cases (Fig. 6: "around 65 %")


class SceneError(PipetteError):
    """The pipette model does not have what the scene needs."""


@dataclasses.dataclass(frozen=True)
class Scene:
    """A compiled viewing scene and how to pose it.

    joint_qpos: sim joint name (e.g. "hinge_3") -> qpos address in `model` (pose() magnifies
    base_slide and hinge_*, the planar lateral motion; others, e.g. a pinned tip's axial anchor,
    are shown as simulated);
    tip_length: tip length in model units (1 for the L unit system); metres_per_unit: metres per
    model unit (L); in_liquid / contact: what the scene shows.
    """

    model: mujoco.MjModel
    joint_qpos: dict[str, int]
    tip_length: float
    metres_per_unit: float
    in_liquid: bool
    contact: bool
    depth: float
    dent_weight: np.ndarray | None = None  # (V,) share of the tip's offset each oolemma vertex takes
    dent_rest: np.ndarray | None = None  # (V, 3) the oolemma mesh vertices at rest (mesh frame)

    def dent_vertices(self, data: mujoco.MjData) -> np.ndarray | None:
        """Oolemma mesh vertices (V, 3) with the dent dragged by the tip's displayed lateral offset.

        The membrane sticks to the tip (no slip, paper assumption (i)): the apex moves with the
        tip, the fold circle stays; in between the offset falls off linearly with the radius.
        None when the membrane is not in contact. Call after pose().
        """
        if self.dent_weight is None:
            return None
        g = self.model.geom("oolemma").id
        offset = np.array([0.0, data.site(PREFIX + "tip").xpos[1], 0.0])
        local = data.geom_xmat[g].reshape(3, 3).T @ offset
        return self.dent_rest + self.dent_weight[:, None] * local[None, :]

    def pose(self, data: mujoco.MjData, qpos: dict[str, float], *, magnify: float = 1.0) -> None:
        """Set the pipette joints from one simulated state {joint name: value}, magnified; mj_forward."""
        data.qpos[:] = self.model.qpos0
        for name, adr in self.joint_qpos.items():
            if name in qpos:
                lateral = name == "base_slide" or name.startswith("hinge_")
                data.qpos[adr] = (magnify if lateral else 1.0) * float(qpos[name])
        mujoco.mj_forward(self.model, data)


def geometry(case: Case) -> dict[str, float]:
    """Lengths for display [m]: the case's own, or the paper's nominal geometry for group-only cases."""
    if case.physical is not None:
        p = case.physical
        return {"length": p.length, "outer_diameter": p.outer_diameter, "inner_diameter": p.inner_diameter}
    return dict(NOMINAL)


def _revolve(xs: np.ndarray, rs: np.ndarray, *, sides: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """Surface of revolution about +x of the profile (xs, rs) (K,), as (vertices (V,3), faces (F,3)).

    A profile point with r = 0 becomes one pole vertex. Faces wind outward for a profile that
    runs from -x to +x along the outer surface.
    """
    phi = np.linspace(0.0, 2 * np.pi, sides, endpoint=False)
    verts, rings = [], []
    for x, r in zip(xs, rs):
        if r <= 0:
            rings.append([len(verts)])
            verts.append((x, 0.0, 0.0))
        else:
            rings.append(list(range(len(verts), len(verts) + sides)))
            verts.extend((x, r * math.cos(p), r * math.sin(p)) for p in phi)
    faces = []
    for a, b in zip(rings[:-1], rings[1:]):
        for k in range(sides):
            k1 = (k + 1) % sides
            if len(a) == 1 and len(b) > 1:
                faces.append((a[0], b[k1], b[k]))
            elif len(b) == 1 and len(a) > 1:
                faces.append((a[k], a[k1], b[0]))
            elif len(a) > 1:
                faces.append((a[k], a[k1], b[k1]))
                faces.append((a[k], b[k1], b[k]))
    return np.asarray(verts, float), np.asarray(faces, np.int32)


def oolemma_profile(radius: float, depth: float, fold_radius: float, *, n: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """Profile (x, r) of the oolemma about its centre, the tip approaching from -x.

    Undeformed (depth 0): a sphere. Indented: the paper's Fig. 2(a) picture: a cone from the tip
    (apex at depth `depth` behind the pole) to the fold circle of radius `fold_radius` on the sphere.
    The cell's volume change is ignored (display only).
    """
    if depth <= 0:
        th = np.linspace(0.0, np.pi, n)
        return -radius * np.cos(th), radius * np.sin(th)
    fold_radius = min(fold_radius, 0.999 * radius)
    th_f = math.asin(fold_radius / radius)
    apex = -radius + depth
    th = np.linspace(th_f, np.pi, n)
    cone = np.linspace(0.0, 1.0, 8)
    x_f = -radius * math.cos(th_f)
    xs = np.concatenate([apex + (x_f - apex) * cone, -radius * np.cos(th[1:])])
    rs = np.concatenate([fold_radius * cone, radius * np.sin(th[1:])])
    return xs, rs


def _frame_of(spec: mujoco.MjSpec) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Read the pipette model's axes at qpos0: (origin, axis, lateral, tip length) in its world frame."""
    m = spec.copy().compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    try:
        tip = d.site("tip").xpos.copy()
        root = d.body("seg_0").xpos.copy()
        slide = m.joint("base_slide")
    except KeyError as e:
        raise SceneError(f"pipette model: missing element {e} (needs site 'tip', body 'seg_0', joint 'base_slide')") from None
    holder = m.body(int(slide.bodyid[0]))
    lateral = d.xmat[holder.id].reshape(3, 3) @ slide.axis
    axis = tip - root
    length = float(np.linalg.norm(axis))
    axis /= length
    lateral = lateral - axis * (lateral @ axis)
    if np.linalg.norm(lateral) < 1e-9:
        raise SceneError("pipette model: base_slide moves along the tip axis (expected a lateral slider)")
    return root, axis, lateral / np.linalg.norm(lateral), length


def build_scene_spec(case: Case, pipette: mujoco.MjSpec, *, width: int = 1280, height: int = 720,
                     depth: float | None = None) -> tuple[mujoco.MjSpec, dict]:
    """The scene spec with the pipette attached, and facts the renderer needs.

    pipette: the pipette model spec (models/pipette.py `build`; its inertia-box drag: no plugin to
    activate in the scene). depth: indentation depth / oocyte diameter for contact cases (default
    0.65, Fig. 6); ignored for a free tip.
    """
    planar_only(case, "render scene")
    root, axis, lateral, length = _frame_of(pipette)
    if abs(length - 1.0) > 0.02:
        raise SceneError(f"pipette model: tip length {length:g} model units; the scene expects the L unit system (1)")
    geo = geometry(case)
    unit = geo["length"]  # metres per model unit
    contact = case.groups.tip in ("spring", "pinned")
    depth = (DEFAULT_DEPTH if depth is None else depth) if contact else 0.0
    if not 0.0 <= depth < 0.9:
        raise SceneError(f"indentation depth {depth:g}: out of range (accepted: 0 to 0.9 of the diameter)")

    scene = mujoco.MjSpec.from_file(str(SCENE_XML))
    scene.visual.global_.offwidth = max(int(width), 64)
    scene.visual.global_.offheight = max(int(height), 64)

    # rotation taking the model's (axis, lateral, normal) onto the scene's (x, y, z)
    src = np.column_stack([axis, lateral, np.cross(axis, lateral)])
    rot = src.T  # world_scene = rot @ world_model
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, rot.flatten())
    mount = scene.frame("pipette_mount")
    mount.quat = quat
    mount.pos = -rot @ root
    for attr in ("gravity", "timestep", "viscosity", "density", "integrator", "wind", "magnetic"):
        setattr(scene.option, attr, getattr(pipette.option, attr))  # the model's options win (no attach conflict)
    scene.attach(pipette, prefix=PREFIX, frame=mount)

    in_liquid = case.groups.kappa > 0
    medium = scene.geom("medium")
    if not in_liquid:
        medium.rgba = [0, 0, 0, 0]
        medium.group = 3

    # tip colour: mercury shows as a silver core through the glass
    fill = case.physical.fill_material if case.physical is not None else ("mercury" if case.groups.lam < 1.5 else "empty")
    for g in scene.geoms:
        if re.fullmatch(re.escape(PREFIX) + r"seg_\d+_geom", g.name or ""):
            g.material = "mercury" if fill == "mercury" else "glass"
            g.rgba = [0.5, 0.5, 0.5, 1]  # MuJoCo's default rgba: the material's colour applies

    # oocyte: centre on the axis beyond the tip
    R = OOCYTE_RADIUS / unit
    zona = (OOCYTE_RADIUS + ZONA_THICKNESS) / unit
    d_abs = depth * 2 * R
    centre = length + (R - d_abs if contact else R + FREE_GAP / unit)
    xs, rs = oolemma_profile(R, d_abs, FOLD_RADIUS_65 / unit)
    _add_mesh(scene, "oolemma", xs, rs, pos=(centre, 0, 0), material="oolemma")
    wb = scene.worldbody
    wb.add_geom(name="zona", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[zona, 0, 0], pos=[centre, 0, 0],
                material="zona", contype=0, conaffinity=0, group=1, density=0)

    # holding pipette: coaxial, opposite side, its mouth on the zona (fire-polished lip)
    ro, ri = HOLDING_OUTER_RADIUS / unit, HOLDING_INNER_RADIUS / unit
    x0 = centre + zona * 0.98
    lip = np.linspace(-np.pi / 2, np.pi / 2, 9)
    half = (ro - ri) / 2
    xs = np.concatenate([[x0 + 3.0], x0 + half - half * np.cos(lip), [x0 + 3.0]])
    rs = np.concatenate([[ri], (ri + ro) / 2 - half * np.sin(lip), [ro]])
    _add_mesh(scene, "holding_pipette", xs[::-1], rs[::-1], pos=(0, 0, 0), material="holding_glass")

    info = {"metres_per_unit": unit, "tip_length": length, "in_liquid": in_liquid, "contact": contact,
            "depth": depth, "fill": fill, "outer_radius": geo["outer_diameter"] / 2 / unit,
            "oocyte_centre": (centre, 0.0, 0.0), "oocyte_radius": R, "fold_radius": min(FOLD_RADIUS_65 / unit, 0.999 * R)}
    return scene, info


def _add_mesh(spec: mujoco.MjSpec, name: str, xs: np.ndarray, rs: np.ndarray, *, pos, material: str,
              body=None, quat=None) -> None:
    """A visual-only (massless, collision-free) surface of revolution `name` with mesh `name`_mesh."""
    verts, faces = _revolve(np.asarray(xs), np.asarray(rs))
    mesh = spec.add_mesh(name=f"{name}_mesh")
    mesh.uservert = verts.flatten().tolist()
    mesh.userface = faces.flatten().tolist()
    mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
    extra = {} if quat is None else {"quat": list(quat)}
    (body or spec.worldbody).add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_MESH, meshname=f"{name}_mesh",
                                      pos=list(pos), material=material, contype=0, conaffinity=0, group=1,
                                      density=0, **extra)


def build_scene(case: Case, pipette: mujoco.MjSpec, *, width: int = 1280, height: int = 720,
                depth: float | None = None) -> Scene:
    """Compile the viewing scene for CASE (see build_scene_spec), with the shoulder on the holder."""
    spec, info = build_scene_spec(case, pipette, width=width, height=height, depth=depth)
    # the shoulder rides on the holder body: place it from the compiled pose at qpos0
    m = spec.copy().compile()
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    holder_id = int(m.joint(PREFIX + "base_slide").bodyid[0])
    holder_name = m.body(holder_id).name
    h_pos, h_mat = d.xpos[holder_id].copy(), d.xmat[holder_id].reshape(3, 3).copy()
    holder = spec.body(holder_name)
    for g in list(holder.geoms):  # the model's own holder geometry is replaced by the shoulder
        g.group = 3
    r_tip = info["outer_radius"]
    taper = np.linspace(0.0, 1.0, 16)
    xs = np.concatenate([[-3.0], SHOULDER_LENGTH * (taper - 1)])
    rs = np.concatenate([[SHOULDER_RADIUS], r_tip + (SHOULDER_RADIUS - r_tip) * (1 - taper) ** 2.5])
    xs, rs = np.concatenate([[-3.0], xs, [0.0]]), np.concatenate([[0.0], rs, [0.0]])
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, h_mat.T.flatten())
    _add_mesh(spec, "shoulder", xs, rs, pos=h_mat.T @ (np.zeros(3) - h_pos), quat=quat, material="glass",
              body=holder)
    model = spec.compile()
    dent = _dent_weights(model, info) if info["contact"] else None
    joints = {}
    for j in range(model.njnt):
        name = model.joint(j).name
        if name.startswith(PREFIX):
            joints[name[len(PREFIX):]] = int(model.jnt_qposadr[j])
    return Scene(model=model, joint_qpos=joints, tip_length=info["tip_length"],
                 metres_per_unit=info["metres_per_unit"], in_liquid=info["in_liquid"], contact=info["contact"],
                 depth=info["depth"], dent_weight=dent, dent_rest=_mesh_vertices(model, "oolemma_mesh") if dent is not None else None)


def _mesh_vertices(model: mujoco.MjModel, name: str) -> np.ndarray:
    mesh = model.mesh(name)
    adr, n = int(mesh.vertadr[0]), int(mesh.vertnum[0])
    return model.mesh_vert[adr:adr + n].copy()


def _dent_weights(model: mujoco.MjModel, info: dict) -> np.ndarray:
    """(V,) weight of each oolemma vertex in the tip's drag: 1 at the apex, 0 at the fold and beyond.

    The cone's vertices are the ones strictly inside the undeformed sphere (the compiler re-centres
    and re-orders nothing we rely on: weights come from the compiled positions).
    """
    d = mujoco.MjData(model)
    mujoco.mj_forward(model, d)
    g = model.geom("oolemma").id
    world = d.geom_xpos[g] + _mesh_vertices(model, "oolemma_mesh") @ d.geom_xmat[g].reshape(3, 3).T
    centre, radius, fold = np.array(info["oocyte_centre"]), info["oocyte_radius"], info["fold_radius"]
    rho = np.hypot(world[:, 1] - centre[1], world[:, 2] - centre[2])
    inside = np.linalg.norm(world - centre, axis=1) < radius * (1 - 1e-6)
    return np.where(inside, np.clip(1.0 - rho / fold, 0.0, 1.0), 0.0)
