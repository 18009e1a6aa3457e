"""The PyBullet engine: the one place that talks to PyBullet.

A :class:`BulletEngine` owns one physics client (DIRECT unless ``gui=True``) and exposes plainly
named accessors in the project's own types (:mod:`cricket_batch.engine.base`).  Nothing
outside ``engine/`` imports pybullet.
"""

from __future__ import annotations

import os
import sys
from operator import itemgetter

import numpy as np

from .base import (
    BASE_LINK,
    Contact,
    JointInfo,
    JointKind,
    JointStates,
    LinkDynamics,
    LinkState,
    NamedParts,
    RayHit,
    SimError,
    display_available,
    display_problem,
)


def _quiet_import():
    """Import pybullet without its "build time" banner on stderr."""
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError, AttributeError):
        import pybullet

        return pybullet
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)
    return pybullet


p = _quiet_import()


__all__ = ["BulletEngine", "SimError", "display_available"]

# pybullet's contact tuple: (flag, bodyA, bodyB, linkA, linkB, posOnA, posOnB, normalOnB,
# distance, normalForce, ...), bodyA the robot: the fields of a Contact, in its order
_CONTACT_FIELDS = itemgetter(2, 3, 4, 5, 7, 9)
_new_tuple = tuple.__new__  # a named tuple from its fields' tuple, without its __new__


# PyBullet's joint types in the project's words (a URDF continuous joint is REVOLUTE)
_JOINT_KIND = {
    p.JOINT_REVOLUTE: JointKind.REVOLUTE,
    p.JOINT_PRISMATIC: JointKind.PRISMATIC,
    p.JOINT_FIXED: JointKind.FIXED,
}


# LinkDynamics field -> changeDynamics keyword
_DYNAMICS_KEYWORDS = (
    ("friction", "lateralFriction"),
    ("anisotropic_friction", "anisotropicFriction"),
    ("linear_damping_1_s", "linearDamping"),
    ("angular_damping_1_s", "angularDamping"),
    ("inertia_diagonal_kg_m2", "localInertiaDiagonal"),
)


class BulletEngine(NamedParts):
    """A PyBullet client with the world and the robot loaded into it.  Its joint and link
    numbering is PyBullet's own, which is the project's (``engine.base.Engine``)."""

    def __init__(self, dt_s: float, solver_iterations: int = 50, gui: bool = False):
        if gui and (problem := display_problem()) is not None:
            raise SimError(problem)
        self.client = p.connect(p.GUI if gui else p.DIRECT)
        if self.client < 0:
            raise SimError("could not connect to the PyBullet physics server")
        self.gui = gui
        self.dt_s = dt_s
        p.resetSimulation(physicsClientId=self.client)
        p.setGravity(0, 0, -9.81, physicsClientId=self.client)
        p.setPhysicsEngineParameter(
            fixedTimeStep=dt_s,
            numSolverIterations=solver_iterations,
            numSubSteps=0,
            deterministicOverlappingPairs=1,
            physicsClientId=self.client,
        )
        if gui:
            p.configureDebugVisualizer(p.COV_ENABLE_GUI, 0, physicsClientId=self.client)
        self.robot: int | None = None
        self.steps = 0  # engine steps so far: state read between two steps is the same
        self.joints: dict[str, JointInfo] = {}
        self.links: dict[str, int] = {}

    # ----------------------------------------------------------------- lifecycle
    def close(self) -> None:
        if self.client is not None and self.client >= 0:
            try:
                p.disconnect(physicsClientId=self.client)
            except p.error:
                pass
            self.client = -1

    def __enter__(self) -> BulletEngine:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    supports_blocks = False

    def run_block(self, n_steps: int, every: int = 1) -> None:
        """No blocks: PyBullet's servos and track traction are Python at every step."""
        return None

    def end_block(self, row: int) -> None:
        raise SimError("PyBullet runs no blocks")

    def run_plan(self, q_rad, qd_rad_s) -> None:
        """No blocks (see :meth:`run_block`)."""
        return None

    def step(self) -> None:
        p.stepSimulation(physicsClientId=self.client)
        self.steps += 1

    def set_physics_substeps(self, n: int) -> None:
        """Physics steps of ``dt_s / n``: a caller then makes ``n`` :meth:`step` calls per
        step of ``dt_s`` (the track traction, evaluated at each; see ``TractionTracks``)."""
        p.setPhysicsEngineParameter(fixedTimeStep=self.dt_s / n, physicsClientId=self.client)

    # ----------------------------------------------------------------- world
    def add_ground(self, friction: float) -> int:
        shape = p.createCollisionShape(p.GEOM_PLANE, physicsClientId=self.client)
        self._resets += 1  # a new body: contacts queried afresh
        body = p.createMultiBody(0, shape, physicsClientId=self.client)
        p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=self.client)
        return body

    def add_box(
        self,
        half_extents_m: tuple[float, float, float],
        position_m: tuple[float, float, float],
        friction: float,
        rgba: tuple[float, float, float, float] = (0.7, 0.7, 0.65, 1.0),
    ) -> int:
        col = p.createCollisionShape(
            p.GEOM_BOX, halfExtents=half_extents_m, physicsClientId=self.client
        )
        vis = p.createVisualShape(
            p.GEOM_BOX, halfExtents=half_extents_m, rgbaColor=rgba, physicsClientId=self.client
        )
        self._resets += 1
        body = p.createMultiBody(0, col, vis, basePosition=position_m, physicsClientId=self.client)
        p.changeDynamics(body, -1, lateralFriction=friction, physicsClientId=self.client)
        return body

    def load_robot(
        self, urdf_path: str, position_m, orientation_quat=(0, 0, 0, 1), self_collision=False
    ) -> int:
        flags = p.URDF_USE_INERTIA_FROM_FILE
        if self_collision:
            flags |= p.URDF_USE_SELF_COLLISION
        try:
            body = p.loadURDF(
                str(urdf_path),
                position_m,
                orientation_quat,
                flags=flags,
                physicsClientId=self.client,
            )
        except p.error as exc:
            raise SimError(f"cannot load URDF {urdf_path}: {exc}") from None
        self.robot = body
        self.joints, self.links = {}, {}
        for j in range(p.getNumJoints(body, physicsClientId=self.client)):
            info = p.getJointInfo(body, j, physicsClientId=self.client)
            name = info[1].decode()
            link = info[12].decode()
            kind = _JOINT_KIND.get(info[2], JointKind.OTHER)
            self.joints[name] = JointInfo(
                j, name, kind, info[8], info[9], info[10], info[11], link, j
            )
            self.links[link] = j
        self.links[p.getBodyInfo(body, physicsClientId=self.client)[0].decode()] = BASE_LINK
        return body

    def load_model(self, cfg, position_m) -> int:
        """Load the config's robot: its URDF (``robot.urdf``)."""
        return self.load_robot(str(cfg.urdf_path), position_m)

    def servo_drive(self, robot):
        """PyBullet has no servo of the PD law: None, so the robot layer runs it in Python."""
        return None

    def track_drive(self, robot, surface_friction: dict[int, float]):
        """PyBullet has no belts: None, so the robot layer drives the tracks from Python."""
        return None

    # ----------------------------------------------------------------- dynamics
    def set_link_dynamics(self, link: int, dynamics: LinkDynamics) -> None:
        """The link's properties that ``dynamics`` gives (``changeDynamics``)."""
        kw = {}
        for field, key in _DYNAMICS_KEYWORDS:
            value = getattr(dynamics, field)
            if value is not None:
                kw[key] = list(value) if isinstance(value, tuple) else value
        if kw:
            p.changeDynamics(self.robot, link, physicsClientId=self.client, **kw)

    def set_link_friction(self, link: int, friction: float) -> None:
        """Coulomb friction coefficient of one of the robot's links (BASE_LINK: the base)."""
        p.changeDynamics(self.robot, link, lateralFriction=friction, physicsClientId=self.client)

    def link_mass_kg(self, link: int) -> float:
        return float(p.getDynamicsInfo(self.robot, link, physicsClientId=self.client)[0])

    def set_link_mass_kg(self, link: int, mass_kg: float) -> None:
        p.changeDynamics(self.robot, link, mass=mass_kg, physicsClientId=self.client)

    def total_mass_kg(self) -> float:
        n = p.getNumJoints(self.robot, physicsClientId=self.client)
        return sum(self.link_mass_kg(i) for i in range(-1, n))

    def disable_default_motors(self, indices) -> None:
        """Every joint starts with a velocity motor; free the given ones."""
        p.setJointMotorControlArray(
            self.robot,
            list(indices),
            p.VELOCITY_CONTROL,
            targetVelocities=[0.0] * len(indices),
            forces=[0.0] * len(indices),
            physicsClientId=self.client,
        )

    def reset_joints(self, indices, positions_rad) -> None:
        self._resets += 1
        for j, q in zip(indices, positions_rad, strict=True):
            p.resetJointState(self.robot, j, float(q), 0.0, physicsClientId=self.client)

    def reset_base(self, position_m, orientation_quat=(0, 0, 0, 1)) -> None:
        self._resets += 1
        p.resetBasePositionAndOrientation(
            self.robot, position_m, orientation_quat, physicsClientId=self.client
        )

    # ----------------------------------------------------------------- commands
    def position_control(
        self,
        indices,
        targets_rad,
        forces_nm,
        kp: float,
        kd: float,
        max_velocity_rad_s: float | None = None,
    ) -> None:
        n = len(indices)
        p.setJointMotorControlArray(
            self.robot,
            indices,
            p.POSITION_CONTROL,
            targetPositions=targets_rad,
            targetVelocities=[0.0] * n,
            forces=forces_nm,
            positionGains=[kp] * n,
            velocityGains=[kd] * n,
            physicsClientId=self.client,
        )
        if max_velocity_rad_s is not None:
            for j in indices:
                p.changeDynamics(
                    self.robot, j, maxJointVelocity=max_velocity_rad_s, physicsClientId=self.client
                )

    def velocity_control(self, indices, velocities_rad_s, forces_nm) -> None:
        p.setJointMotorControlArray(
            self.robot,
            indices,
            p.VELOCITY_CONTROL,
            targetVelocities=velocities_rad_s,
            forces=forces_nm,
            physicsClientId=self.client,
        )

    def apply_force(self, link: int, force_n, position_m) -> None:
        """World-frame force at a world point; lasts one step."""
        p.applyExternalForce(
            self.robot, link, force_n, position_m, p.WORLD_FRAME, physicsClientId=self.client
        )

    def apply_forces(self, items) -> None:
        """World-frame forces at world points, ``(link, force, point)`` each, in order."""
        apply, robot, frame, client = p.applyExternalForce, self.robot, p.WORLD_FRAME, self.client
        for link, force_n, position_m in items:
            apply(robot, link, force_n, position_m, frame, physicsClientId=client)

    # ----------------------------------------------------------------- state
    def joint_states(self, indices) -> JointStates:
        """Positions (rad), velocities (rad/s) and applied motor torques (N m), arrays.

        The torque is ``appliedJointMotorTorque``: the motor's torque under position and
        velocity control (it reads 0 under torque control)."""
        st = p.getJointStates(self.robot, indices, physicsClientId=self.client)
        q = np.fromiter((s[0] for s in st), float, len(st))
        qd = np.fromiter((s[1] for s in st), float, len(st))
        tau = np.fromiter((s[3] for s in st), float, len(st))
        return JointStates(q, qd, tau)

    def joint_states_lists(self, indices) -> JointStates:
        """:meth:`joint_states` as tuples of floats (the per-step path: PyBullet's state
        tuples transposed in one call, nothing else made)."""
        st = p.getJointStates(self.robot, indices, physicsClientId=self.client)
        q, qd, _, tau = zip(*st)  # noqa: B905 - every state has its 4 items
        return _new_tuple(JointStates, (q, qd, tau))

    def torque_control(self, indices, torques_nm) -> None:
        """Torque command (a list of floats); lasts one step."""
        p.setJointMotorControlArray(
            self.robot, indices, p.TORQUE_CONTROL, forces=torques_nm, physicsClientId=self.client
        )

    def body_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, orn = p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)
        return np.array(pos), np.array(orn)

    def body_pose_raw(self) -> tuple[tuple, tuple]:
        """Base position (m) and quaternion as PyBullet's tuples (the judge's fast path)."""
        return p.getBasePositionAndOrientation(self.robot, physicsClientId=self.client)

    def body_velocity_raw(self) -> tuple[tuple, tuple]:
        """Base linear (m/s) and angular (rad/s) velocity as PyBullet's tuples."""
        return p.getBaseVelocity(self.robot, physicsClientId=self.client)

    def link_positions(self, links) -> list[tuple]:
        """URDF link-frame origins (m) as tuples.  Read with the links' velocities, which
        :meth:`link_kinematics` of some of these links then takes within the same step
        (the traction's pods after the gait's pod ends: one query a step, not two)."""
        return [s.frame_position_m for s in self._link_states(links)]

    def body_velocity(self) -> tuple[np.ndarray, np.ndarray]:
        v, w = p.getBaseVelocity(self.robot, physicsClientId=self.client)
        return np.array(v), np.array(w)

    @staticmethod
    def euler(orientation_quat) -> np.ndarray:
        return np.array(p.getEulerFromQuaternion(orientation_quat))

    @staticmethod
    def euler_rows(quats_xyzw) -> list[tuple[float, float, float]]:
        return [p.getEulerFromQuaternion(q) for q in np.asarray(quats_xyzw).tolist()]

    @staticmethod
    def rotation(orientation_quat) -> np.ndarray:
        return np.array(p.getMatrixFromQuaternion(orientation_quat)).reshape(3, 3)

    @staticmethod
    def quaternion(euler_rad) -> tuple:
        return p.getQuaternionFromEuler(euler_rad)

    def link_frames(self, links) -> list[tuple[np.ndarray, np.ndarray]]:
        """URDF link frames (not the centre-of-mass frames): positions and quaternions."""
        st = p.getLinkStates(self.robot, links, physicsClientId=self.client)
        return [(np.array(s[4]), np.array(s[5])) for s in st]

    def link_kinematics(self, links) -> list[LinkState]:
        """Centre-of-mass positions, orientations, linear and angular velocities."""
        key, kept = self._link_cache
        if key == (self.steps, self._resets, self.robot):
            try:
                return [kept[k] for k in links]
            except KeyError:
                pass
        return self._link_states(links)

    _link_cache: tuple = (None, {})

    def _link_states(self, links) -> list[LinkState]:
        """The links' states with their velocities, kept for this step (positions are
        the same numbers with or without the velocities)."""
        st = p.getLinkStates(self.robot, links, computeLinkVelocity=1, physicsClientId=self.client)
        new = tuple.__new__  # pybullet's 8 fields are LinkState's, in its order
        out = [new(LinkState, s) for s in st]
        key = (self.steps, self._resets, self.robot)
        self._link_cache = (key, dict(zip(links, out, strict=True)))
        return out

    def link_com_positions(self, links) -> np.ndarray:
        """World centres of mass of the links (n x 3): ``link_kinematics``'s
        ``com_position_m``, without the rest."""
        st = p.getLinkStates(self.robot, links, physicsClientId=self.client)
        return np.array([s[0] for s in st])

    def _robot_contacts(self) -> tuple:
        """All the robot's contact points as PyBullet gives them, queried once per engine
        step (PyBullet computes them in ``stepSimulation``; a reset queries again)."""
        key = (self.steps, self._resets, self.robot)
        if self._raw_contacts[0] != key:
            raw = p.getContactPoints(bodyA=self.robot, physicsClientId=self.client)
            self._raw_contacts = (key, raw)
        return self._raw_contacts[1]

    _raw_contacts: tuple = (None, ())
    _resets = 0

    def contacts(self, other: int | None = None) -> list[Contact]:
        """The robot's contacts (with ``other`` only, when given)."""
        if other is None:
            raw = self._robot_contacts()
        else:
            raw = p.getContactPoints(bodyA=self.robot, bodyB=other, physicsClientId=self.client)
        new = tuple.__new__
        return [new(Contact, _CONTACT_FIELDS(c)) for c in raw]

    def link_contact_points(self, links) -> list[list[tuple]]:
        """Per link of ``links``: the world points (on the robot, (x, y, z) floats) of its
        contacts with other bodies, in the order of :meth:`contacts`."""
        out: list[list[tuple]] = [[] for _ in links]
        slot = {k: i for i, k in enumerate(links)}
        robot = self.robot
        get = slot.get
        for c in self._robot_contacts():
            k = get(c[3])
            if k is not None and c[2] != robot:
                out[k].append(c[5])
        return out

    def ray_test(self, starts, ends) -> list[RayHit]:
        """Batch ray casts: (hit body id or -1, hit fraction, hit position) per ray."""
        res = p.rayTestBatch(starts, ends, physicsClientId=self.client)
        return [RayHit(r[0], r[2], np.array(r[3])) for r in res]

    def set_link_rgba(self, link: int, rgba) -> None:
        """Colour a link of the robot (drawing only: the physics does not see it)."""
        p.changeVisualShape(self.robot, link, rgbaColor=list(rgba), physicsClientId=self.client)

    def render_rgb(self, eye, target, up=(0, 0, 1), width=480, height=320, fov_deg=40.0):
        view = p.computeViewMatrix(eye, target, up, physicsClientId=self.client)
        proj = p.computeProjectionMatrixFOV(
            fov_deg, width / height, 0.05, 20.0, physicsClientId=self.client
        )
        _, _, rgba, _, _ = p.getCameraImage(
            width, height, view, proj, renderer=p.ER_TINY_RENDERER, physicsClientId=self.client
        )
        return np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3]

    @staticmethod
    def engine_version() -> str:
        return f"pybullet {p.getAPIVersion()}"
