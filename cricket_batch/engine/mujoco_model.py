"""The MuJoCo model of the robot and its world, generated from the config (never edited).

The robot is the config's URDF (written by ``urdfgen`` from the D-H table, masses,
inertias, home pose and joint ranges) read by ``mujoco.MjSpec.from_file``, so both engines
load the same rigid bodies, inertias (the reflected rotor inertia lumped into the link
inertia as ``urdfgen`` writes it, not as MuJoCo armature: the engines then differ only in
contact physics) and joint limits.  To it this module adds what a URDF cannot say:

* a free joint on the body;
* belts: each pod's flat box is split into its two runs (a bottom and a top box, each half
  the pod's height), each with a constant surface velocity along the pod, and the two end
  cylinders turn about their axes, so the surface runs at the belt speed everywhere, under,
  over and around both ends (``geom/surfacevel``, MuJoCo >= 3.11);
* contact filtering as PyBullet's (robot geoms touch the world, not each other);
* the ground and the step, built from the config (the robot apart from the world).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from ..model.config import LEGS, Config
from ..model.kinematics import leg_lateral_sign

ROBOT_CONTYPE, ROBOT_CONAFFINITY = 2, 1  # robot geoms collide with the world only
WORLD_CONTYPE, WORLD_CONAFFINITY = 1, 2
ROBOT_GROUP, WORLD_GROUP = 3, 0  # geom groups: the range sensor's rays see the world only


@dataclass
class BeltGeoms:
    """Pod geom ids and each geom's surface velocity (6 numbers) at a belt speed of 1 m/s."""

    geom_ids: np.ndarray  # (n,)
    pod_of_geom: np.ndarray  # (n,) leg index 0..3
    unit_surfacevel: np.ndarray  # (n, 6)


def robot_spec(cfg: Config, urdf_path: str | None = None) -> mujoco.MjSpec:
    """The robot as an ``MjSpec``: the URDF plus free joint, belt geoms and contact bits."""
    path = str(urdf_path or cfg.urdf_path)
    try:
        spec = mujoco.MjSpec.from_file(path)
    except Exception as exc:  # mujoco raises ValueError with its own message
        raise ValueError(f"MuJoCo cannot read the URDF {path}: {exc}") from None
    spec.compiler.discardvisual = True
    spec.compiler.fusestatic = False  # keep {leg}_track_tip bodies (the tips)
    mj = cfg.mujoco
    opt = spec.option
    opt.timestep = cfg.sim.dt_s
    opt.iterations = cfg.sim.solver_iterations
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = mj.impratio
    opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    opt.gravity = [0.0, 0.0, -9.81]
    # friction as PyBullet combines it, the product of the two surfaces': each geom stores
    # its coefficient squared and MuJoCo takes the geometric mean
    opt.fricmix = mujoco.mjtFricMix.mjFRICMIX_GEOMETRIC
    spec.body("body").add_freejoint(name="root")
    r = cfg.robot.track_tip_radius_m
    for i, g in enumerate(list(spec.geoms)):
        if not g.name:
            g.name = f"{g.parent.name}_geom{i}"
        g.contype, g.conaffinity = ROBOT_CONTYPE, ROBOT_CONAFFINITY
        g.group = ROBOT_GROUP
        g.solref = [mj.contact_timeconst_s, mj.contact_dampratio]
    for leg in LEGS:
        pod = spec.body(f"{leg}_l4")
        boxes = [g for g in pod.geoms if g.type == mujoco.mjtGeom.mjGEOM_BOX]
        if len(boxes) != 1:
            raise ValueError(f"{leg}_l4 must have one box geom (the pod), found {len(boxes)}")
        box = boxes[0]
        half_len, _, half_w = (float(v) for v in box.size)
        cx, cy, cz = (float(v) for v in box.pos)
        spec.delete(box)
        s = leg_lateral_sign(leg)
        for side in (-1.0, 1.0):  # bottom run (link -y), top run (link +y)
            pod.add_geom(
                name=f"{leg}_belt_{'bottom' if side < 0 else 'top'}",
                type=mujoco.mjtGeom.mjGEOM_BOX,
                size=[half_len, r / 2, half_w],
                pos=[cx, cy + side * r / 2, cz],
                contype=ROBOT_CONTYPE,
                conaffinity=ROBOT_CONAFFINITY,
                group=ROBOT_GROUP,
                solref=[mj.contact_timeconst_s, mj.contact_dampratio],
                # belt at 1 m/s: omega z x p with omega = s / r; placeholder speed so that
                # the compiler turns surface velocities on (reset per step)
                surfacevel=[-side * s, 0, 0, 0, 0, 0],
            )
        for i, g in enumerate(c for c in pod.geoms if c.type == mujoco.mjtGeom.mjGEOM_CYLINDER):
            g.name = f"{leg}_belt_end{i}"
            g.surfacevel = [0, 0, 0, 0, 0, s / r]
    mot = cfg.motors
    for leg in LEGS:
        for i in range(1, 5):
            a = spec.add_actuator(
                name=f"{leg}_a{i}", target=f"{leg}_j{i}", trntype=mujoco.mjtTrn.mjTRN_JOINT
            )
            a.set_to_position(kp=mot.kp_nm_per_rad, kv=mot.kd_nm_s_per_rad)
            a.forcelimited = True
            a.forcerange = [-mot.leg.torque_limit_nm, mot.leg.torque_limit_nm]
    return spec


def belt_geoms(model: mujoco.MjModel) -> BeltGeoms:
    ids, pods, unit = [], [], []
    r_by_geom = model.geom_size[:, 0]
    for k, leg in enumerate(LEGS):
        s = leg_lateral_sign(leg)
        for name in ("bottom", "top", "end0", "end1"):
            gid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, f"{leg}_belt_{name}")
            if gid < 0:
                continue
            ids.append(gid)
            pods.append(k)
            if name == "bottom":
                unit.append([s, 0, 0, 0, 0, 0])
            elif name == "top":
                unit.append([-s, 0, 0, 0, 0, 0])
            else:
                unit.append([0, 0, 0, 0, 0, s / r_by_geom[gid]])
    return BeltGeoms(np.array(ids, int), np.array(pods, int), np.array(unit, float))


def set_robot_friction(
    model: mujoco.MjModel, cfg: Config, link_friction: float = 0.5, spec=None
) -> None:
    """The robot's own friction coefficients (squared: MuJoCo's geometric mean of two
    squares is PyBullet's product): belts ``track.friction``, other parts
    ``link_friction`` (``Robot``'s value on PyBullet).  Also into ``spec`` when given, so
    that a recompile keeps them."""
    belts = belt_geoms(model).geom_ids
    robot = np.flatnonzero(model.geom_bodyid > 0)
    model.geom_friction[robot, 0] = link_friction**2
    model.geom_friction[belts, 0] = cfg.track.friction**2
    if spec is not None:
        for g in robot:
            sg = spec.geom(model.geom(g).name)
            sg.friction = [float(model.geom_friction[g, 0]), *sg.friction[1:]]


def urdf_problem(urdf: Path, exc: BaseException) -> str:
    """One line on a URDF MuJoCo cannot build the robot from: unreadable, without the
    Cricket's named links, or of the roller track model (pods of rollers, not one box)."""
    text = " ".join(str(exc).split()) or type(exc).__name__
    text = text.removeprefix(f"MuJoCo cannot read the URDF {urdf}: ")
    if isinstance(exc, AttributeError | KeyError):
        text = (
            "it lacks the links and joints of the naming convention (legs fl fr rl rr, "
            f"joints {{leg}}_j1..j4, the pod {{leg}}_l4) ({text})"
        )
    if "rollers" in Path(urdf).name or "box geom" in text:
        text += " (MuJoCo takes the traction track model: a URDF whose pods are one box each)"
    return f"MuJoCo cannot build the robot from {urdf}: {text[:300]}"
