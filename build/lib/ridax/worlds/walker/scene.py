"""The walker's MJCF scene: SOLENODON IV's body (``envs/walker/solenodon.xml``) on a course.

:func:`scene_xml` adds the course's pylons, its wall and the contact pairs to the body's
MJCF. Only what must touch can touch: every geom has contype = conaffinity = 0 and the
scene lists explicit pairs,

- feet and torso with the floor (the walking itself);
- the torso and the legs' reach on each side (``legs_left``, ``legs_right``: capsules along
  the feet's line, so the body is 16 cm wide) with each pylon and the wall (collisions:
  frictionless, ``condim`` 1);
- with ``feet_collide``, the six feet with each pylon and the wall too (their contacts then
  count as collisions). By default they have no such pair: the feet reach wider than the
  whiskers (their spheres 9.4 cm out from the centre line, the whisker tips 8.3 cm) but pass
  through pylons, and only the legs' reach capsules (8 cm out) collide.

Two readings of the body the thesis leaves open are options (static: each changes the MJCF):

- ``whisker_reach``: how far the whisker tips stand beyond the body's sides (m). The thesis
  gives the vehicle as "16 cm wide (whisker to whisker)" (5.3.5) and its RI as keeping "the body
  of the vehicle from touching any vertical surfaces which would be detected by whisker sensors"
  (5.3.1), so the whiskers must reach past the body; by how much it does not say. ``None`` (the
  default) keeps the body's MJCF as it is: the packaged body's whisker tips stand 3 mm beyond
  the legs' reach. A number moves each whisker's tip along its own line (its base and angle
  kept) to stand that far beyond the body's side on its side (negative: inside it).
- ``feet_collide``: whether the feet collide with pylons and the wall (above). The thesis
  counts a collision as "any non-sensor contact with a vertical surface" (5.3.5).

The whiskers have no contact pairs: a contact pair with them pushed the pylons, in MuJoCo
and in MJX alike, even with a large ``gap`` or a near-zero ``solimp`` (measured on this
scene), and the thesis's whiskers are microswitches, not bumpers. Their touches are computed
from the whisker geoms' simulated poses (:func:`ridax.worlds.walker.env.whisker_touch`).

Pylons are planar: two damped slide joints (x, y) and no floor contact, so a push displaces
them and they come to rest; they cannot tip over (tippable pylons made MJX ~8x slower).
``pylons="static"`` fixes them instead (no joints: 18 DOFs rather than 112); the body still
collides with them, so collisions still count, but a push moves nothing.
"""

from __future__ import annotations

import dataclasses
import importlib.resources
import xml.etree.ElementTree as ET

import mujoco
import numpy as np

from ridax import _validate
from ridax.worlds.walker.course import Course

#: The body's geoms, by role, as the MJCF names them.
FEET = ("foot_lf", "foot_lm", "foot_lr", "foot_rf", "foot_rm", "foot_rr")
WHISKERS = ("whisker_left", "whisker_right")
BODY = ("torso", "legs_left", "legs_right")
#: The range of ``whisker_reach`` (m beyond the body's side; negative: inside it).
WHISKER_REACH = (-0.05, 0.2)
#: The servos the gait drives, in the order of its targets: six swings, then six lifts.
LEGS = ("lf", "lm", "lr", "rf", "rm", "rr")
SERVOS = tuple(f"swing_{leg}" for leg in LEGS) + tuple(f"lift_{leg}" for leg in LEGS)
#: How the pylons stand: "free" (two damped slide joints each: a push displaces them) or
#: "static" (fixed to the floor: no joints).
PYLONS = ("free", "static")


def body_path() -> str:
    """Path of the packaged SOLENODON IV body MJCF."""
    return str(importlib.resources.files("ridax.envs") / "walker" / "solenodon.xml")


@dataclasses.dataclass(frozen=True)
class Scene:
    """A loaded scene: the MuJoCo model and the ids the walker's senses need."""

    xml: str
    model: mujoco.MjModel
    pylon_qpos: np.ndarray  # int [n_pylons, 2]: qpos addresses of each pylon's (x, y); [0, 2] when static
    pylon_xy: np.ndarray  # float [n_pylons, 2]: their initial positions
    obstacle_geoms: np.ndarray  # int [n_pylons + 1]: pylon geoms, then the wall
    whisker_geoms: np.ndarray  # int [2]: left, right
    body_geoms: np.ndarray  # int [n]: non-whisker parts that count collisions
    pylons: str = "free"  # one of PYLONS
    whisker_reach: float = 0.0  # m the shorter whisker's tip stands beyond the body's side (measured)
    feet_collide: bool = False  # the feet collide with pylons and the wall, and count collisions


def check_options(pylons: str = "free", whisker_reach: float | None = None, feet_collide: bool = False) -> None:
    """ValueError, naming the field, for a bad scene option (before anything loads)."""
    if pylons not in PYLONS:
        raise ValueError(f"pylons: {pylons!r}; expected one of {', '.join(PYLONS)}")
    if whisker_reach is not None:
        _validate.number("whisker_reach", whisker_reach, *WHISKER_REACH)
    _validate.flag("feet_collide", feet_collide)


def scene_xml(
    course: Course,
    body: str | None = None,
    pylons: str = "free",
    whisker_reach: float | None = None,
    feet_collide: bool = False,
) -> str:
    """The MJCF text of the walker on ``course``. ``body``: the body's MJCF path (default
    :func:`body_path`); ``pylons``: one of :data:`PYLONS`; ``whisker_reach``, ``feet_collide``:
    see above. ValueError if it does not parse or lacks the parts named above."""
    check_options(pylons, whisker_reach, feet_collide)
    path = body or body_path()
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as error:
        raise ValueError(f"walker MJCF {path}: does not load: {error}") from None
    names = {g.get("name") for g in root.iter("geom")}
    missing = [n for n in (*FEET, *WHISKERS, *BODY, "floor") if n not in names]
    if missing:
        raise ValueError(f"walker MJCF {path}: lacks the geoms {missing}")
    if whisker_reach is not None:
        _set_whisker_reach(root, float(whisker_reach), f"walker MJCF {path}")
    world = root.find("worldbody")
    contact = root.find("contact")
    if contact is None:
        contact = ET.SubElement(root, "contact")
    for i, (x, y) in enumerate(course.pylon_xy()):
        pylon = ET.SubElement(world, "body", name=f"pylon{i}", pos=f"{x:.5f} {y:.5f} 0")
        for axis, name in (("1 0 0", "x"), ("0 1 0", "y")) if pylons == "free" else ():
            ET.SubElement(pylon, "joint", name=f"pylon{i}_{name}", type="slide", axis=axis, damping="3")
        ET.SubElement(
            pylon,
            "geom",
            name=f"pylon{i}",
            type="capsule",
            fromto=f"0 0 {course.pylon_radius:.4f} 0 0 {course.pylon_height:.4f}",
            size=f"{course.pylon_radius:.4f}",
            mass="0.05",
            rgba="0.9 0.4 0.1 1",
        )
    ET.SubElement(
        world,
        "geom",
        name="wall",
        type="plane",
        pos=f"{course.wall_x:.5f} {course.turn_radius:.5f} 0.1",
        zaxis="-1 0 0",
        size=f"0.1 {course.turn_radius + 0.6:.3f} 0.05",
        rgba="0.6 0.6 0.65 1",
    )
    obstacles = [f"pylon{i}" for i in range(len(course.pylon_xy()))] + ["wall"]
    for name in obstacles:
        for part in BODY + (FEET if feet_collide else ()):
            ET.SubElement(contact, "pair", geom1=part, geom2=name, condim="1")
    return ET.tostring(root, encoding="unicode")


def load(
    course: Course,
    body: str | None = None,
    pylons: str = "free",
    whisker_reach: float | None = None,
    feet_collide: bool = False,
) -> Scene:
    """Build and load the scene. ValueError, naming MuJoCo's complaint, if it does not load."""
    xml = scene_xml(course, body, pylons, whisker_reach, feet_collide)
    where = f"walker MJCF {body or body_path()}"
    try:
        model = mujoco.MjModel.from_xml_string(xml)
    except ValueError as error:
        raise ValueError(f"{where}: does not load: {' '.join(str(error).split())}") from None
    servos = tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_ACTUATOR, i) for i in range(model.nu))
    if servos != SERVOS:
        raise ValueError(
            f"{where}: its actuators are {list(servos)}; the gait drives these {len(SERVOS)} servos in this order: "
            f"{list(SERVOS)}"
        )
    if model.njnt == 0 or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
        raise ValueError(f"{where}: its first joint must be the body's free joint (the walker's pose is qpos[0:7])")
    n = len(course.pylon_xy())
    joint = lambda name: model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)]  # noqa: E731
    geom = lambda name: mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)  # noqa: E731
    return Scene(
        xml=xml,
        model=model,
        pylon_qpos=np.array(
            [[joint(f"pylon{i}_x"), joint(f"pylon{i}_y")] for i in range(n if pylons == "free" else 0)], dtype=np.int32
        ).reshape(-1, 2),
        pylon_xy=course.pylon_xy(),
        obstacle_geoms=np.array([geom(f"pylon{i}") for i in range(n)] + [geom("wall")], dtype=np.int32),
        whisker_geoms=np.array([geom(w) for w in WHISKERS], dtype=np.int32),
        body_geoms=np.array([geom(b) for b in BODY + (FEET if feet_collide else ())], dtype=np.int32),
        pylons=pylons,
        whisker_reach=round(min(_reaches(model)), 6),
        feet_collide=bool(feet_collide),
    )


def _torso_frame(model: mujoco.MjModel):
    """(data at qpos0 after kinematics, to_torso(points [n, 3] world) -> [n, 3] in the torso's frame)."""
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    torso = model.jnt_bodyid[0]
    origin, rot = data.xpos[torso].copy(), data.xmat[torso].reshape(3, 3).copy()
    return data, lambda p: (np.asarray(p) - origin) @ rot


def _sides(model: mujoco.MjModel) -> tuple[float, float]:
    """(left, right): the y of the body's outermost points (BODY geoms' bounding boxes) on each
    side, in the torso's frame, at qpos0."""
    data, to_torso = _torso_frame(model)
    lo, hi = np.inf, -np.inf
    for name in BODY:
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        centre, half = model.geom_aabb[g, :3], model.geom_aabb[g, 3:]
        rot = data.geom_xmat[g].reshape(3, 3)
        corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half + centre
        y = to_torso(data.geom_xpos[g] + corners @ rot.T)[:, 1]
        lo, hi = min(lo, y.min()), max(hi, y.max())
    return float(hi), float(lo)


def _whisker_ends(model: mujoco.MjModel, data, to_torso, name: str):
    """(base, tip, radius) of a whisker capsule in the torso's frame; the tip is the end farther out."""
    g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
    axis = data.geom_xmat[g].reshape(3, 3)[:, 2]
    half = model.geom_size[g, 1]
    a, b = to_torso(data.geom_xpos[g] - half * axis), to_torso(data.geom_xpos[g] + half * axis)
    outward = 1.0 if name == WHISKERS[0] else -1.0
    base, tip = (a, b) if outward * b[1] >= outward * a[1] else (b, a)
    return base, tip, float(model.geom_size[g, 0])


def _reaches(model: mujoco.MjModel) -> tuple[float, float]:
    """How far each whisker's tip (its capsule's surface) stands beyond the body's side (m)."""
    data, to_torso = _torso_frame(model)
    left, right = _sides(model)
    reach = []
    for name, side, outward in zip(WHISKERS, (left, right), (1.0, -1.0)):
        _, tip, radius = _whisker_ends(model, data, to_torso, name)
        reach.append(float(outward * (tip[1] - side) + radius))
    return reach[0], reach[1]


def _set_whisker_reach(root: ET.Element, reach: float, where: str) -> None:
    """Move each whisker's tip along its line so that it stands ``reach`` metres beyond the
    body's side (the whisker's ``fromto`` rewritten in its parent body's frame)."""
    try:
        model = mujoco.MjModel.from_xml_string(ET.tostring(root, encoding="unicode"))
    except ValueError as error:
        raise ValueError(f"{where}: does not load: {' '.join(str(error).split())}") from None
    if model.njnt == 0 or model.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE:
        raise ValueError(f"{where}: its first joint must be the body's free joint (the walker's pose is qpos[0:7])")
    data, to_torso = _torso_frame(model)
    torso = model.jnt_bodyid[0]
    torso_origin, torso_rot = data.xpos[torso], data.xmat[torso].reshape(3, 3)
    left, right = _sides(model)
    elements = {g.get("name"): g for g in root.iter("geom")}
    for name, side, outward in zip(WHISKERS, (left, right), (1.0, -1.0)):
        g = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, name)
        if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_CAPSULE:
            raise ValueError(f"whisker_reach: {where}: the whisker {name} is not a capsule")
        base, tip, radius = _whisker_ends(model, data, to_torso, name)
        span = outward * (tip[1] - base[1])
        target = side + outward * (reach - radius)  # the tip's axis end, in the torso's y
        scale = (target - base[1]) / (tip[1] - base[1]) if span > 1e-9 else -1.0
        if span <= 1e-9 or scale * np.linalg.norm(tip - base) < 1e-3:
            raise ValueError(
                f"whisker_reach: {reach:g} m; the whisker {name} of {where} cannot reach that far out along "
                "its line (its base stands beyond that, or it does not point outward)"
            )
        ends = np.stack([base, base + scale * (tip - base)]) @ torso_rot.T + torso_origin  # world
        parent = model.geom_bodyid[g]
        local = (ends - data.xpos[parent]) @ data.xmat[parent].reshape(3, 3)
        element = elements[name]
        for attribute in ("pos", "quat", "axisangle", "euler", "xyaxes", "zaxis"):
            element.attrib.pop(attribute, None)
        element.set("fromto", " ".join(f"{v:.6f}" for v in np.round(local.reshape(-1), 6) + 0.0))
