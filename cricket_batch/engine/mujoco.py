"""The MuJoCo engine behind the seam: the protocol of ``engine.base.Engine`` in the
project's own types, on a model generated from the config (``mujoco_model``).

Joint and link indices are the project's numbering (``engine.base.Engine``), read from
the URDF's joint order and mapped here to MuJoCo's bodies, joints and dofs.  The robot's
body id is 0 and the world's ground and step get the ids after it.  The belts are MuJoCo's
own (:meth:`MujocoEngine.track_drive`), and so are the leg servos (:meth:`servo_drive`):
position actuators with the PD law of ``Robot.servo_step``.

Meter timing: MuJoCo computes a step's actuator and contact forces inside ``mj_step``, so
the servo and the drive report, before each step, the torques and speeds of the step just
taken (exact pairs, one step later than on PyBullet: the integral is the same left sum,
shifted by one 2 ms step).
"""

from __future__ import annotations

import copy
from pathlib import Path

import mujoco
import numpy as np

from . import mujoco_query as _q
from .base import (
    BASE_LINK,
    Contact,
    JointInfo,
    JointStates,
    LinkDynamics,
    NamedParts,
    RayHit,
    SimError,
)
from .mujoco_block import BlockRunner, sensors_off
from .mujoco_cache import DataPool, SpecCache, project_numbering
from .mujoco_drives import N_LEG_JOINTS, MujocoBelts, MujocoServos, use_substeps
from .mujoco_model import WORLD_GROUP, urdf_problem
from .mujoco_query import xyzw as _xyzw
from .mujoco_replay import run_plan
from .mujoco_world import claim_slot, fits, spare_slots, with_world_slots, world_geom


class MujocoEngine(NamedParts):
    """One MuJoCo model (robot + world) and its data."""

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
            (entry.model, entry.slots), entry.model_pos = with_world_slots(spec, cfg), pos
            sensors_off(entry.model)
        self._m = copy.copy(entry.model)
        self._spare = spare_slots(self._m) if entry.slots else []
        self._belt_ids = None
        self._d = _DATA.take(self._m)
        if entry.index is None:  # the same numbering for every copy of the spec
            entry.index = project_numbering(self.m, urdf)
        self._set_index(entry.index)
        mujoco.mj_forward(self.m, self.d)
        self.robot = 0
        self._servos = MujocoServos(self.m, self.d, cfg)
        use_substeps(self, cfg.mujoco.physics_substeps)
        return self.robot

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
        world_geom(self.spec, self.cfg, name, **kw)  # the spec stays the whole model
        body = self._next_body
        self._next_body += 1
        self._world_names[body] = name
        spare = self._spare
        if not self._needs_compile and spare and fits(spare[0], name, kw):
            _, _, gid = spare.pop(0)  # the model has this geom: set it as a compile would
            claim_slot(self._m, gid, kw)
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

    def set_link_dynamics(self, link: int, dynamics: LinkDynamics) -> None:
        """The friction of a link (not of a track pod's belt: a link given anisotropic
        friction is a belt's stand-in, and MuJoCo's belts are its own).  MuJoCo has no
        velocity damping of its own: only none is taken.  Inertias come from the model
        (roller tracks are PyBullet's model)."""
        if dynamics.inertia_diagonal_kg_m2 is not None:
            raise SimError("roller tracks are a PyBullet model; MuJoCo has belts")
        for damping in (dynamics.linear_damping_1_s, dynamics.angular_damping_1_s):
            if damping:
                raise SimError("MuJoCo's links have no velocity damping (0 only)")
        if dynamics.friction is not None and dynamics.anisotropic_friction is None:
            self.set_link_friction(link, dynamics.friction)

    def link_mass_kg(self, link: int) -> float:
        return float(self.m.body_mass[self._link_body[link]])

    def set_link_mass_kg(self, link: int, mass_kg: float) -> None:
        b = self._link_body[link]
        self.m.body_mass[b] = mass_kg
        self.spec.body(self.m.body(b).name).mass = mass_kg
        self._stale = True  # the constants derived from masses, before the next use

    def total_mass_kg(self) -> float:
        return float(self.m.body_mass[1:].sum())

    def set_link_rgba(self, link: int, rgba) -> None:
        """Colour a link's geoms (drawing only: the physics does not see it)."""
        m = self.m
        for g in self._link_geoms(link):
            m.geom_rgba[g] = rgba
            sg = self.spec.geom(m.geom(g).name)
            if sg is not None:  # a compile keeps it
                sg.rgba = list(rgba)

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
    def set_physics_substeps(self, n: int) -> None:
        """Physics steps of ``dt_s / n`` from now on (the model's step, and its spec's)."""
        self.spec.option.timestep = self.dt_s / n
        self.m.opt.timestep = self.dt_s / n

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
    _report = None  # with physics substeps: the last step's meter report (use_substeps)
    physics_substeps = 1  # physics steps per step (use_substeps)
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
        if n_steps == 0:
            return None
        return self._blocks.run(n_steps, every)

    run_plan = run_plan

    def end_block(self, row: int) -> None:
        """Leave the state as it was after the last block's step ``row``."""
        if self._blocks is None:
            raise SimError("no block ran")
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

    def position_control(
        self, indices, targets_rad, forces_nm, kp: float, kd: float, max_velocity_rad_s=None
    ) -> None:
        raise SimError("the engine's own position motors are PyBullet's; MuJoCo's leg "
                       "servos are servo_drive's")  # fmt: skip

    apply_force = _q.apply_force
    apply_forces = _q.apply_forces

    # ------------------------------------------------------------------ state
    def joint_states(self, indices) -> JointStates:
        """Positions (rad), velocities (rad/s) and actuator plus applied torques (N m)."""
        qa = [self._link_qadr[j] for j in indices]
        da = [self._link_dof[j] for j in indices]
        tau = self.d.qfrc_actuator[da] + self.d.qfrc_applied[da]
        return JointStates(self.d.qpos[qa].copy(), self.d.qvel[da].copy(), tau)

    def joint_states_lists(self, indices) -> JointStates:
        q, qd, tau = self.joint_states(indices)
        return JointStates(q.tolist(), qd.tolist(), tau.tolist())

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
        w = self.d.xmat[self._link_body[BASE_LINK]].reshape(3, 3) @ v[3:6]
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

    def ray_test(self, starts, ends) -> list[RayHit]:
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


_SPECS = SpecCache()
_DATA = DataPool()


class _ServoDrive:
    """``Robot``'s servo on MuJoCo: targets to the position actuators; per step, the
    speed rule, and the last step's actuator torques and speeds for the meter."""

    def __init__(self, eng: MujocoEngine):
        self.eng = eng

    def hold(self, q_rad, qd_rad_s=None) -> None:
        self.eng._servo_targets = (q_rad, qd_rad_s)
        self.eng._servos.hold(q_rad, qd_rad_s)

    def step(self) -> tuple[list[float], list[float]]:
        rep = self.eng._report
        if rep is not None:  # physics substeps: their report
            return rep[0][:N_LEG_JOINTS].tolist(), rep[1][:N_LEG_JOINTS].tolist()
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
        rep = self.eng._report
        if rep is not None:  # physics substeps: their report
            return rep[0][N_LEG_JOINTS:].tolist(), rep[1][N_LEG_JOINTS:].tolist()
        tau, om = b.drive_torque_speed()
        return tau.tolist(), om.tolist()
