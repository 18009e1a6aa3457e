"""The MuJoCo engine behind the seam: the same methods as the PyBullet ``Sim``, in the
project's own types, on a model generated from the config (``mujoco_model``).

Indices follow PyBullet's so that everything above the seam runs unchanged: joint ``j``
is the URDF's j-th joint (fixed ones included) and link ``j`` its child; the base is -1.
The world's ground and step get body ids after the robot's (0).  The belts are MuJoCo's
own (:meth:`MujocoEngine.track_drive`), and so are the leg servos (:meth:`servo_drive`):
position actuators with the PD law of ``Robot.servo_step``.

Meter timing: MuJoCo computes a step's actuator and contact forces inside ``mj_step``, so
the servo and the drive report, before each step, the torques and speeds of the step just
taken (exact pairs, one step later than on PyBullet: the integral is the same left sum,
shifted by one 2 ms step).
"""

from __future__ import annotations

import copy
import functools
import operator
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from . import mujoco_query as _q
from .base import Contact, JointInfo, NamedParts, SimError
from .mujoco_block import BlockRunner, add_robot_sensors, add_touch_sensor, sensors_off
from .mujoco_drives import N_LEG_JOINTS, MujocoBelts, MujocoServos
from .mujoco_model import (
    WORLD_CONAFFINITY,
    WORLD_CONTYPE,
    WORLD_GROUP,
    robot_spec,
    set_robot_friction,
    urdf_problem,
)
from .mujoco_query import xyzw as _xyzw


class MujocoEngine(NamedParts):
    """One MuJoCo model (robot + world) and its data."""

    REVOLUTE = 0  # PyBullet's constants, so JointInfo.kind reads the same on both
    FIXED = 4
    mj_step = staticmethod(mujoco.mj_step)  # the bare engine step (the bench times it)

    def __init__(self, dt_s: float, solver_iterations: int = 50, gui: bool = False):
        if gui:
            raise SimError("--gui is PyBullet's; the MuJoCo engine runs headless")
        self.dt_s = dt_s
        self.solver_iterations = solver_iterations
        self.gui = False
        self.steps = 0
        self.robot: int | None = None
        self.joints: dict[str, JointInfo] = {}
        self.links: dict[str, int] = {}
        self.spec = None
        self._m = None
        self._d = None
        self._stale = False  # the model needs work before use: a compile or _set_const
        self._needs_compile = False  # world geoms the model has no slot for were added
        self._spare: list[tuple[str, int, int]] = []  # world slots not claimed yet
        self.cfg = None
        self._world: dict[int, int] = {}  # our body id -> MuJoCo geom id (ground, step)
        self._geom_body: dict[int, int] = {}  # MuJoCo world geom id -> our body id
        self._world_names: dict[int, str] = {}  # our body id -> world geom name
        self._next_body = 1
        self._servos: MujocoServos | None = None
        self._belts: MujocoBelts | None = None
        self._python_servo = False
        self._pending_force = False
        self._world_group = np.zeros(6, dtype=np.uint8)
        self._world_group[WORLD_GROUP] = 1

    # ------------------------------------------------------------------ lifecycle
    @property
    def m(self) -> mujoco.MjModel:
        """The compiled model (brought up to date here: see :meth:`_refresh`)."""
        if self._stale:
            self._refresh()
        return self._m

    @property
    def d(self) -> mujoco.MjData:
        if self._stale:
            self._refresh()
        return self._d

    def close(self) -> None:
        if self._d is not None and not self._needs_compile:
            _DATA.give(self._m, self._d)
        self._m = self._d = None
        self._stale = self._needs_compile = False
        self._spare = []

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def load_model(self, cfg, position_m) -> int:
        self.cfg = cfg
        if cfg.sim.dt_s != self.dt_s:
            raise SimError("the engine's step differs from the config's")
        urdf = Path(cfg.urdf_path)
        try:
            spec, entry = _SPECS.copy(cfg, urdf)  # the robot's own friction is in the spec
        except (ValueError, KeyError, IndexError, AttributeError, TypeError) as exc:
            raise SimError(urdf_problem(urdf, exc)) from None
        pos = tuple(float(v) for v in position_m)
        spec.body("body").pos = list(pos)
        self.spec = spec
        if entry.model is None or entry.model_pos != pos:  # a copy of it is a compile
            (entry.model, entry.slots), entry.model_pos = _with_world_slots(spec, cfg), pos
            sensors_off(entry.model)
        self._m = copy.copy(entry.model)
        self._spare = _spare_slots(self._m) if entry.slots else []
        self._belt_ids = None
        self._d = _DATA.take(self._m)
        if entry.index is None:  # the same numbering for every copy of the spec
            entry.index = self._index(urdf)
        self._set_index(entry.index)
        mujoco.mj_forward(self.m, self.d)
        self.robot = 0
        self._servos = MujocoServos(self.m, self.d, cfg)
        return self.robot

    def _index(self, urdf: Path) -> tuple[dict, ...]:
        """PyBullet's joint and link numbering, read from the URDF's joint order: (joints,
        links, link -> body, link -> qpos address, link -> dof address)."""
        joints_in_order, root_link = _urdf_joints(*_file_key(urdf))
        m = self.m
        joints, links = {}, {}
        link_body = {-1: m.body("body").id}
        link_qadr: dict[int, int] = {}
        link_dof: dict[int, int] = {}
        for j, (name, child, is_fixed, lo, hi, eff, vel) in enumerate(joints_in_order):
            joints[name] = JointInfo(
                j, name, self.FIXED if is_fixed else self.REVOLUTE, lo, hi, eff, vel, child
            )
            links[child] = j
            link_body[j] = m.body(child).id
            if not is_fixed:
                jid = m.joint(name).id
                link_qadr[j] = int(m.jnt_qposadr[jid])
                link_dof[j] = int(m.jnt_dofadr[jid])
        links[root_link] = -1
        return joints, links, link_body, link_qadr, link_dof

    def _set_index(self, index: tuple[dict, ...]) -> None:
        joints, links, link_body, link_qadr, link_dof = index
        self.joints, self.links = dict(joints), dict(links)
        self._link_body, self._link_qadr, self._link_dof = (
            dict(link_body),
            dict(link_qadr),
            dict(link_dof),
        )
        self._body_link = {b: k for k, b in self._link_body.items()}
        self._geom_link = np.array(
            [self._body_link.get(int(b), -2) for b in self.m.geom_bodyid], dtype=int
        )

    def _refresh(self) -> None:
        """Before the model is used: compiled again if world geoms were added that it has
        no slot for; else the constants MuJoCo derives from masses (``mj_setConst``)
        recomputed after a mass changed (what a compile would give: tested)."""
        if self._needs_compile:
            self._recompile()
        else:
            self._set_const()

    def _set_const(self) -> None:
        self._stale = False
        m = self._m
        scratch = _DATA.take(m)  # mj_setConst works at qpos0 in a data of its own
        mujoco.mj_setConst(m, scratch)
        _DATA.give(m, scratch)
        mujoco.mj_forward(m, self._d)

    def _recompile(self) -> None:
        # world geoms change no joint: the state carries over as it is
        self._stale = self._needs_compile = False
        self._spare = []
        m0, d0 = self._m, self._d
        qpos, qvel, t = d0.qpos.copy(), d0.qvel.copy(), d0.time
        _DATA.give(m0, d0)
        self._m = self.spec.compile()
        sensors_off(self._m)
        self._blocks = None
        self._belt_ids = None
        self._d = _DATA.take(self._m)
        self._d.qpos[:], self._d.qvel[:], self._d.time = qpos, qvel, t
        self._world = {b: self._m.geom(nm).id for b, nm in self._world_names.items()}
        self._geom_body = {g: b for b, g in self._world.items()}
        # friction and masses set since load are in the spec too (mirrored when set)
        self._servos = MujocoServos(self.m, self.d, self.cfg)
        if self._servo_targets is not None:
            self._servos.hold(*self._servo_targets)
        self._geom_link = np.array(
            [self._body_link.get(int(b), -2) for b in self.m.geom_bodyid], dtype=int
        )
        mujoco.mj_forward(self.m, self.d)

    _servo_targets = None
    _belt_ids: set[int] | None = None

    # ------------------------------------------------------------------ world
    def _add_world_geom(self, name, **kw) -> int:
        _world_geom(self.spec, self.cfg, name, **kw)  # the spec stays the whole model
        body = self._next_body
        self._next_body += 1
        self._world_names[body] = name
        spare = self._spare
        if not self._needs_compile and spare and _fits(spare[0], name, kw):
            _, _, gid = spare.pop(0)  # the model has this geom: set it as a compile would
            _claim_slot(self._m, gid, kw)
            self._world[body] = gid
            self._geom_body[gid] = body
            self._stale = True  # brought up to date before the next use, as a compile was
        else:  # compiled when next needed (the model's slots and this geom: one compile)
            self._needs_compile = self._stale = True
        return body

    def _friction3(self, friction: float) -> list[float]:
        mj = self.cfg.mujoco
        return [friction * friction, mj.torsional_friction, mj.rolling_friction]

    def add_ground(self, friction: float) -> int:
        return self._add_world_geom(
            "ground",
            type=mujoco.mjtGeom.mjGEOM_PLANE,
            size=[0, 0, 1],
            friction=self._friction3(friction),
        )

    def add_box(self, half_extents_m, position_m, friction: float, rgba=None) -> int:
        return self._add_world_geom(
            f"box{self._next_body}",
            type=mujoco.mjtGeom.mjGEOM_BOX,
            size=[float(v) for v in half_extents_m],
            pos=[float(v) for v in position_m],
            friction=self._friction3(friction),
        )

    # ------------------------------------------------------------------ robot
    def _link_geoms(self, link: int) -> np.ndarray:
        return np.flatnonzero(self.m.geom_bodyid == self._link_body[link])

    def set_link_friction(self, link: int, friction: float) -> None:
        """Friction of a link's geoms; the belts keep ``track.friction`` (MuJoCo's own)."""
        m = self.m
        if self._belt_ids is None:  # geom ids change when a world geom is compiled in
            self._belt_ids = {
                m.geom(f"{leg}_belt_{n}").id
                for leg in ("fl", "fr", "rl", "rr")
                for n in ("bottom", "top", "end0", "end1")
            }
        f2 = friction * friction
        for g in self._link_geoms(link):
            if int(g) in self._belt_ids or m.geom_friction[g, 0] == f2:
                continue  # a belt, or the value it has (in the spec too: mirrored)
            m.geom_friction[g, 0] = f2
            sg = self.spec.geom(m.geom(g).name)
            sg.friction = [f2, *sg.friction[1:]]

    def set_link_dynamics(self, link: int, **kwargs) -> None:
        """PyBullet's ``changeDynamics`` options that mean something here: the friction of
        a non-belt link (``lateralFriction``).  Damping is zero here already; the belts'
        anisotropic friction is PyBullet's stand-in for a belt, which MuJoCo has."""
        if "localInertiaDiagonal" in kwargs:
            raise SimError("roller tracks are a PyBullet model; MuJoCo has belts")
        f = kwargs.get("lateralFriction")
        if f is not None and "anisotropicFriction" not in kwargs:
            self.set_link_friction(link, f)

    def link_mass_kg(self, link: int) -> float:
        return float(self.m.body_mass[self._link_body[link]])

    def set_link_mass_kg(self, link: int, mass_kg: float) -> None:
        b = self._link_body[link]
        self.m.body_mass[b] = mass_kg
        self.spec.body(self.m.body(b).name).mass = mass_kg
        self._stale = True  # the constants derived from masses, before the next use

    def total_mass_kg(self) -> float:
        return float(self.m.body_mass[1:].sum())

    def disable_default_motors(self, indices) -> None:
        pass  # MuJoCo joints have no default motors

    def reset_joints(self, indices, positions_rad) -> None:
        for j, q in zip(indices, positions_rad, strict=True):
            self.d.qpos[self._link_qadr[j]] = float(q)
            self.d.qvel[self._link_dof[j]] = 0.0
        mujoco.mj_forward(self.m, self.d)

    def reset_base(self, position_m, orientation_quat=(0, 0, 0, 1)) -> None:
        x, y, z, w = orientation_quat
        self.d.qpos[0:3] = position_m
        self.d.qpos[3:7] = (w, x, y, z)
        self.d.qvel[0:6] = 0.0
        mujoco.mj_forward(self.m, self.d)

    # ------------------------------------------------------------------ drives
    def servo_drive(self, robot):
        """The leg servos as MuJoCo position actuators (see ``MujocoServos``)."""
        return _ServoDrive(self)

    def track_drive(self, robot, surface_friction: dict[int, float]):
        self._belts = MujocoBelts(self.m, self.d, self.cfg)
        return _BeltDrive(self)

    # ------------------------------------------------------------------ stepping
    def step(self) -> None:
        if self._servos is not None and not self._python_servo:
            self._servos.before_step()
        belts = self._belts
        if belts is not None:
            belts.before_step()
        self.mj_step(self.m, self.d)
        if belts is not None:
            belts.after_step()
        if self._pending_force:
            self.d.xfrc_applied[:] = 0.0
            self._pending_force = False
        self.steps += 1

    _blocks: BlockRunner | None = None
    supports_blocks = True

    def run_block(self, n_steps: int, every: int = 1):
        """``n_steps`` steps in one call (``mujoco_block``) when the belts run and the servos
        are the native ones, and no per-step rule would act in them; else None."""
        if self._belts is None or self._python_servo or self._pending_force:
            return None
        if self._blocks is None:
            self.m  # noqa: B018 - compiles a new world geom first
            bodies = dict(self._world)
            self._blocks = BlockRunner(self, self.cfg.mujoco.belt_contact_slots, bodies)
        return self._blocks.run(n_steps, every)

    def end_block(self, row: int) -> None:
        """Leave the state as it was after the last block's step ``row``."""
        self._blocks.restore(row)

    def torque_control(self, indices, torques_nm) -> None:
        """Torque command (lasts one step): the Python servo path; turns the native
        position actuators off."""
        if not self._python_servo:
            self._python_servo = True
            self.m.actuator_gainprm[:, 0] = 0.0
            self.m.actuator_biasprm[:, :3] = 0.0
        for j, t in zip(indices, torques_nm, strict=True):
            self.d.qfrc_applied[self._link_dof[j]] = t

    def velocity_control(self, indices, velocities_rad_s, forces_nm) -> None:
        raise SimError("velocity-controlled joints (roller tracks) are PyBullet's model")

    def apply_force(self, link: int, force_n, position_m) -> None:
        b = self._link_body[link]
        f = np.asarray(force_n, dtype=float)
        r = np.asarray(position_m, dtype=float) - self.d.xipos[b]
        self.d.xfrc_applied[b, :3] += f
        self.d.xfrc_applied[b, 3:] += np.cross(r, f)
        self._pending_force = True

    # ------------------------------------------------------------------ state
    def joint_states(self, indices):
        qa = [self._link_qadr[j] for j in indices]
        da = [self._link_dof[j] for j in indices]
        tau = self.d.qfrc_actuator[da] + self.d.qfrc_applied[da]
        return self.d.qpos[qa].copy(), self.d.qvel[da].copy(), tau

    def joint_states_raw(self, indices) -> tuple:
        q, qd, tau = self.joint_states(indices)
        return tuple(
            (a, b, (0.0,) * 6, c)
            for a, b, c in zip(q.tolist(), qd.tolist(), tau.tolist(), strict=True)
        )

    def body_pose(self):
        q = self.d.qpos
        return q[0:3].copy(), np.array([q[4], q[5], q[6], q[3]])

    def body_pose_raw(self):
        q = self.d.qpos
        return (q[0], q[1], q[2]), (q[4], q[5], q[6], q[3])

    def body_velocity(self):
        v, w = self.body_velocity_raw()
        return np.array(v), np.array(w)

    def body_velocity_raw(self):
        """World linear and angular velocity of the base (MuJoCo's free joint has the
        angular one in the body frame)."""
        v = self.d.qvel
        w = self.d.xmat[self._link_body[-1]].reshape(3, 3) @ v[3:6]
        return (v[0], v[1], v[2]), (w[0], w[1], w[2])

    def link_positions(self, links) -> list[tuple]:
        lb = self._link_body
        return [tuple(p) for p in self.d.xpos[[lb[k] for k in links]].tolist()]

    def link_frames(self, links):
        d = self.d
        return [
            (d.xpos[self._link_body[k]].copy(), np.array(_xyzw(d.xquat[self._link_body[k]])))
            for k in links
        ]

    def link_kinematics(self, links):
        return _q.link_kinematics(self, links)

    link_com_positions = _q.link_com_positions

    def contacts(self, other: int | None = None) -> list[Contact]:
        """The robot's contacts with the world (MuJoCo filters robot-robot pairs out)."""
        return _q.contacts(self, other)

    link_contact_points = _q.link_contact_points

    def ray_test(self, starts, ends):
        """(hit body id or -1, hit fraction, hit point) per ray; see ``mujoco_query``."""
        return _q.ray_test(self, starts, ends)

    def render_rgb(self, eye, target, up=(0, 0, 1), width=480, height=320, fov_deg=40.0):
        return _q.render_rgb(self, eye, target, up, width, height, fov_deg)

    euler = staticmethod(_q.euler)
    euler_rows = staticmethod(_q.euler_rows)
    rotation = staticmethod(_q.rotation)
    quaternion = staticmethod(_q.quaternion)

    @staticmethod
    def engine_version() -> str:
        return f"mujoco {mujoco.__version__}"


def _file_key(path: Path) -> tuple[str, int, int]:
    st = path.stat()
    return _resolved(str(path)), st.st_mtime_ns, st.st_size


@functools.lru_cache(maxsize=64)
def _resolved(path: str) -> str:
    return str(Path(path).resolve())


@functools.lru_cache(maxsize=8)
def _urdf_joints(path: str, _mtime_ns: int, _size: int) -> tuple[tuple, str]:
    """The URDF's joints in order, (name, child link, fixed?, lower, upper, effort,
    velocity), and its root link; read once per file version and process."""
    root = ET.parse(path).getroot()
    out = []
    for el in root.iter("joint"):
        lim = el.find("limit")
        lo, hi = (
            (float(lim.get("lower", 0)), float(lim.get("upper", -1)))
            if lim is not None
            else (0.0, -1.0)
        )
        eff = float(lim.get("effort", 0)) if lim is not None else 0.0
        vel = float(lim.get("velocity", 0)) if lim is not None else 0.0
        out.append(
            (el.get("name"), el.find("child").get("link"), el.get("type") == "fixed",
             lo, hi, eff, vel)
        )  # fmt: skip
    return tuple(out), root.find("link").get("name")


# the world geoms a trial adds, in order (``build_world``: the ground, then the step):
# the model a trial starts from has them already, switched off (no contacts, a geom group
# nothing looks at), so that adding them sets their fields instead of compiling again
WORLD_SLOTS = (("ground", mujoco.mjtGeom.mjGEOM_PLANE), ("box2", mujoco.mjtGeom.mjGEOM_BOX))
_SPARE_GROUP = 5  # the unclaimed slots' geom group (rays and pictures see WORLD_GROUP)
_PLANE, _BOX = int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_BOX)


def _world_geom(spec: mujoco.MjSpec, cfg, name: str, **kw) -> None:
    """A world geom and its touch sensor, as every world geom is added to a spec."""
    mj = cfg.mujoco
    spec.worldbody.add_geom(
        name=name,
        contype=WORLD_CONTYPE,
        conaffinity=WORLD_CONAFFINITY,
        group=WORLD_GROUP,
        solref=[mj.contact_timeconst_s, mj.contact_dampratio],
        **kw,
    )
    add_touch_sensor(spec, name)


def _with_world_slots(spec: mujoco.MjSpec, cfg) -> tuple[mujoco.MjModel, bool]:
    """The robot compiled with the world's slots (``WORLD_SLOTS``: the ground's plane and
    a unit box), and whether their fields can be set later as a compile sets them (the
    world body's bounding volumes: a root over the plane's leaf, then the box's)."""
    s = spec.copy()
    for name, kind in WORLD_SLOTS:
        size = [0.0, 0.0, 1.0] if kind == mujoco.mjtGeom.mjGEOM_PLANE else [1.0, 1.0, 1.0]
        _world_geom(s, cfg, name, type=kind, size=size, friction=[1.0, 0.005, 0.0001])
    m = s.compile()
    g0, g1 = (m.geom(nm).id for nm, _ in WORLD_SLOTS)
    a, n = int(m.body_bvhadr[0]), int(m.body_bvhnum[0])
    ok = (
        n == 3
        and m.bvh_child[a].tolist() == [1, 2]
        and m.bvh_nodeid[a : a + 3].tolist() == [-1, g0, g1]
        and (m.geom_quat[[g0, g1]] == [1.0, 0.0, 0.0, 0.0]).all()
        and not m.body_pos[0].any()
        and not m.body_ipos[0].any()
    )
    return m, bool(ok)


def _spare_slots(m: mujoco.MjModel) -> list[tuple[str, int, int]]:
    """A fresh copy's slots, switched off until claimed: (name, geom type, geom id)."""
    out = []
    for name, kind in WORLD_SLOTS:
        gid = m.geom(name).id
        m.geom_contype[gid] = m.geom_conaffinity[gid] = 0
        m.geom_group[gid] = _SPARE_GROUP
        out.append((name, int(kind), gid))
    return out


def _fits(slot: tuple[str, int, int], name: str, kw: dict) -> bool:
    """Can this slot be the geom ``kw``: the same name and type, and (a box) in front of
    the plane along x, where the bounding-volume tree keeps its order."""
    if slot[:2] != (name, int(kw["type"])):
        return False
    if slot[1] == _PLANE:
        return list(kw.get("size", ())) == [0, 0, 1] and "pos" not in kw
    return float(kw["pos"][0]) >= 0.0 and len(kw.get("size", ())) == 3


def _claim_slot(m: mujoco.MjModel, gid: int, kw: dict) -> None:
    """Give a world slot the fields a compile of the geom ``kw`` gives: size, place,
    friction, contact bits and group, bounding sphere and box, and the world body's
    bounding volumes (the compiler's arithmetic, in the same order; tested against a
    compile, array by array)."""
    if int(kw["type"]) == _BOX:
        size = np.asarray(kw["size"], dtype=float)
        m.geom_size[gid] = size
        m.geom_pos[gid] = np.asarray(kw["pos"], dtype=float)
        m.geom_rbound[gid] = np.sqrt(size[0] * size[0] + size[1] * size[1] + size[2] * size[2])
        m.geom_aabb[gid] = (0.0, 0.0, 0.0, *size)
    m.geom_friction[gid] = kw["friction"]
    m.geom_contype[gid], m.geom_conaffinity[gid] = WORLD_CONTYPE, WORLD_CONAFFINITY
    m.geom_group[gid] = WORLD_GROUP
    _world_bvh(m)


def _world_bvh(m: mujoco.MjModel) -> None:
    """The world body's bounding volumes (root, plane, box) from its geoms, as the
    compiler makes them: each leaf's corners placed (identity rotations), the root their
    hull; stored as centre and half sizes."""
    a = int(m.body_bvhadr[0])
    leaves = []
    for node in (a + 1, a + 2):
        g = int(m.bvh_nodeid[node])
        c, h, p = m.geom_aabb[g, :3], m.geom_aabb[g, 3:], m.geom_pos[g]
        lo, hi = (c - h) + p, (c + h) + p
        leaves.append((lo, hi))
        _store_box(m.bvh_aabb[node], lo.copy(), hi.copy())
    lo = np.minimum(leaves[0][0], leaves[1][0])
    hi = np.maximum(leaves[0][1], leaves[1][1])
    _store_box(m.bvh_aabb[a], lo, hi)


def _store_box(out: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    """A node's box as the compiler stores it: flat sides widened by mjEPS, then centre
    and half sizes."""
    flat = np.abs(lo - hi) < _MJ_EPS
    lo[flat] -= _MJ_EPS
    hi[flat] += _MJ_EPS
    out[:3] = (hi + lo) / 2
    out[3:] = (hi - lo) / 2


_MJ_EPS = 1e-14  # MuJoCo's mjEPS


class _SpecEntry:
    """A cached robot spec, its compiled model and that model's joint and link numbering
    (found by the first engine that compiles a copy)."""

    def __init__(self, spec: mujoco.MjSpec):
        self.spec = spec
        self.index: tuple[dict, ...] | None = None
        # the compiled robot at a base position: trials start from copies of it (a copy
        # is half a compile) and change the copy (masses, friction, pose)
        self.model: mujoco.MjModel | None = None
        self.model_pos: tuple | None = None
        self.slots = False  # the model's world slots can be claimed (``_with_world_slots``)


class _SpecCache:
    """The robot's spec with the block's sensors (``robot_spec``) and the robot's own
    friction coefficients (``set_robot_friction``), built once per config and URDF version
    in a process (a sweep's trials share it); each trial starts from a copy (the config's
    hash is kept with the config object: ``Config.hash``)."""

    def __init__(self, size: int = 4):
        self.size = size
        self.specs: dict[tuple, _SpecEntry] = {}  # (URDF file, config hash, slots) -> entry

    def copy(self, cfg, urdf: Path) -> tuple[mujoco.MjSpec, _SpecEntry]:
        fkey = _file_key(urdf)
        # the sensor slots are left out of the config's hash (speed only), not of the spec
        key = (*fkey, cfg.hash(), cfg.mujoco.belt_contact_slots)
        entry = self.specs.get(key)
        if entry is None:
            spec = robot_spec(cfg, str(urdf))
            add_robot_sensors(spec, cfg.mujoco.belt_contact_slots)
            set_robot_friction(spec.compile(), cfg, spec=spec)
            if len(self.specs) >= self.size:
                self.specs.pop(next(iter(self.specs)))
            entry = self.specs[key] = _SpecEntry(spec)
        return entry.spec.copy(), entry


_SPECS = _SpecCache()


class _DataPool:
    """Spare ``MjData`` for models of the same sizes: a trial's data goes back here when
    its engine closes (or recompiles), and the next model of those sizes takes it, reset.
    MuJoCo's Python wrapper takes about 0.45 ms to make an ``MjData`` and ``mj_resetData``
    5 us; a reset one is a fresh one (``mj_makeData`` is allocation and ``mj_resetData``;
    the C API takes model and data apart, so any model of the same sizes may use it).
    Same rows and series, bit for bit (``tests/test_mujoco.py``)."""

    def __init__(self, keep: int = 2):
        # a trial closes one data per model size (the robot's, then robot and world's);
        # two per size leave room for two engines open at once in one process
        self.keep = keep
        self.free: dict[tuple, list[mujoco.MjData]] = {}
        self._sizes = None  # reads the model's int attributes n...: nq, nbuffer, ...

    def key(self, m: mujoco.MjModel) -> tuple:
        if self._sizes is None:
            names = [a for a in dir(m) if a[:1] == "n" and type(getattr(m, a)) is int]
            self._sizes = operator.attrgetter(*names)
        return self._sizes(m)

    def take(self, m: mujoco.MjModel) -> mujoco.MjData:
        spare = self.free.get(self.key(m))
        if not spare:
            return mujoco.MjData(m)
        d = spare.pop()
        mujoco.mj_resetData(m, d)
        return d

    def give(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        spare = self.free.setdefault(self.key(m), [])
        if len(spare) < self.keep and all(x is not d for x in spare):
            spare.append(d)


_DATA = _DataPool()


class _ServoDrive:
    """``Robot``'s servo on MuJoCo: targets to the position actuators; per step, the
    speed rule, and the last step's actuator torques and speeds for the meter."""

    def __init__(self, eng: MujocoEngine):
        self.eng = eng

    def hold(self, q_rad, qd_rad_s=None) -> None:
        self.eng._servo_targets = (q_rad, qd_rad_s)
        self.eng._servos.hold(q_rad, qd_rad_s)

    def step(self) -> tuple[list[float], list[float]]:
        d = self.eng.d
        return (
            d.actuator_force[:N_LEG_JOINTS].tolist(),
            d.actuator_velocity[:N_LEG_JOINTS].tolist(),
        )


class _BeltDrive:
    """The seam's ``TrackDrive`` on MuJoCo: commands the belt speeds, returns the last
    step's drive torques and speeds."""

    def __init__(self, eng: MujocoEngine):
        self.eng = eng

    def apply(self, belt_speed_m_s) -> tuple[list[float], list[float]]:
        b = self.eng._belts
        b.command_speeds(belt_speed_m_s)
        tau, om = b.drive_torque_speed()
        return tau.tolist(), om.tolist()
