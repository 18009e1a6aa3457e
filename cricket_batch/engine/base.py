"""The engine seam: the project's own types that every physics engine speaks.

Everything above ``engine/`` (robot, control, study) talks to a physics engine through a
:class:`Engine` (made by :func:`cricket_batch.engine.make_sim`) and these types, never
through an engine's own tuples or constants.  Each engine is one module here with every
method of :class:`Engine` (``engine_class`` checks), named in ``engine.ENGINES``.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from typing import TYPE_CHECKING, NamedTuple, Protocol

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from ..model.config import Config


class SimError(RuntimeError):
    """The physics client could not do what was asked (e.g. no display for the GUI)."""


BASE_LINK = -1
"""The link index of the robot's root link (the URDF's first link: the body)."""


class JointKind(Enum):
    """What a joint lets its child link do (a URDF ``continuous`` joint is ``REVOLUTE``
    with no limits; ``OTHER``: floating, planar and the like, which no part here drives)."""

    REVOLUTE = "revolute"
    PRISMATIC = "prismatic"
    FIXED = "fixed"
    OTHER = "other"


@dataclass(frozen=True)
class JointInfo:
    """One URDF joint as loaded.  ``lower``/``upper`` (rad, or m for a prismatic joint;
    ``lower > upper``: no limit), ``max_effort`` (N m, or N) and ``max_velocity`` (rad/s,
    or m/s) are the URDF's ``<limit>``; ``link_name`` is its child link (``link`` that
    link's index)."""

    index: int
    name: str
    kind: JointKind
    lower: float
    upper: float
    max_effort: float
    max_velocity: float
    link_name: str
    link: int


class JointStates(NamedTuple):
    """The states of some joints (``Engine.joint_states``), one item per joint in the
    order asked: numpy arrays, or (``joint_states_lists``, the per-step path) sequences
    of floats.  ``torque_nm`` is what the engine's own motor or actuator exerts (an
    engine may report 0 for a torque commanded by ``torque_control``: integrate the torque
    you command)."""

    position_rad: Sequence[float]
    velocity_rad_s: Sequence[float]
    torque_nm: Sequence[float]


@dataclass(frozen=True)
class LinkDynamics:
    """Physical properties of one of the robot's links (``Engine.set_link_dynamics``);
    a field left None keeps the link's value.

    - ``friction``: the link's Coulomb friction coefficient (a contact's coefficient is
      combined from its two bodies' by the engine);
    - ``anisotropic_friction``: friction scales along the link frame's x, y, z axes (a
      rigid track pod standing in for a belt: low along the pod); an engine with belts of
      its own leaves such a link's friction to its belts;
    - ``linear_damping_1_s``, ``angular_damping_1_s``: the engine's velocity damping of
      the link (a rate, 1/s; 0: none);
    - ``inertia_diagonal_kg_m2``: principal moments of inertia about the link's inertial
      frame (kg m^2)."""

    friction: float | None = None
    anisotropic_friction: tuple[float, float, float] | None = None
    linear_damping_1_s: float | None = None
    angular_damping_1_s: float | None = None
    inertia_diagonal_kg_m2: tuple[float, float, float] | None = None


class Contact(NamedTuple):
    """One contact point of the robot with a body (the world, or the robot itself).

    A named tuple: as cheap to build as the engine's own tuple in the per-step loop."""

    other_body: int  # the body touched: the ground, the step, or the robot (self-contact)
    link: int  # the robot's link in contact (BASE_LINK: the base)
    other_link: int  # the touched body's link (BASE_LINK: its base)
    position_m: tuple[float, float, float]  # the contact point on the robot, world frame
    normal: tuple[float, float, float]  # unit normal on the other body, towards the robot
    normal_force_n: float  # normal force of the contact (N), >= 0


class RayHit(NamedTuple):
    """What one ray of ``Engine.ray_test`` hit: the world body (-1: nothing), the hit's
    fraction of the ray (1.0: nothing) and the hit point (the ray's end: nothing)."""

    body: int
    fraction: float
    position_m: np.ndarray


class LinkState(NamedTuple):
    """A link's kinematics, world frame (``Engine.link_kinematics``)."""

    com_position_m: tuple[float, float, float]  # centre of mass
    com_orientation: tuple[float, float, float, float]  # quaternion (x, y, z, w)
    inertial_position_m: tuple[float, float, float]  # CoM in the link frame
    inertial_orientation: tuple[float, float, float, float]
    frame_position_m: tuple[float, float, float]  # the URDF link frame's origin
    frame_orientation: tuple[float, float, float, float]
    linear_velocity_m_s: tuple[float, float, float]  # of the centre of mass
    angular_velocity_rad_s: tuple[float, float, float]


class NamedParts:
    """Joint and link look-up by name over ``self.joints`` and ``self.links``: the part
    both engines share (each fills the two maps when it loads the robot)."""

    joints: dict[str, JointInfo]
    links: dict[str, int]

    def joint_index(self, name: str) -> int:
        try:
            return self.joints[name].index
        except KeyError:
            raise SimError(f"the URDF has no joint named '{name}'") from None

    def link_index(self, name: str) -> int:
        try:
            return self.links[name]
        except KeyError:
            raise SimError(f"the URDF has no link named '{name}'") from None


@dataclass(frozen=True)
class StepBlock:
    """``n`` engine steps taken in one call (``Engine.run_block(n, every)``).

    ``torque_nm`` and ``speed_rad_s`` (n, 20), row ``i`` for step ``i``, are what the
    servos and the belt drives (``ServoDrive.step`` then ``TrackDrive.apply``) would have
    returned before each step, in the meter's order.  The rest has a row for every
    ``every``-th step only (steps ``every - 1``, ``2 every - 1``, ...: the samples): the
    body's pose and velocities after that step, and ``tip_pos_m`` (n / every, 4, 3) and
    ``touching`` (world body id -> bool per row: the robot touches it), what
    ``link_positions`` and ``contacts`` would have said then.  The arrays may be views of
    the engine's buffers: valid until its next block."""

    torque_nm: np.ndarray
    speed_rad_s: np.ndarray
    body_pos_m: np.ndarray  # (n, 3)
    body_quat_xyzw: np.ndarray  # (n, 4)
    body_vel_m_s: np.ndarray  # (n, 3), world frame
    body_rate_rad_s: np.ndarray  # (n, 3), world frame
    tip_pos_m: np.ndarray
    touching: dict[int, np.ndarray]

    @property
    def steps(self) -> int:
        return int(self.torque_nm.shape[0])


class TrackDrive(Protocol):
    """The four belt drives.  ``apply`` is called every step before the engine steps: it
    drives the belts at the commanded speeds (m/s, fl fr rl rr) and returns the drives'
    torques (N m) and speeds (rad/s) that the energy meter integrates."""

    def apply(self, belt_speed_m_s) -> tuple[list[float], list[float]]: ...


class ServoDrive(Protocol):
    """The 16 leg servos run by the engine.  ``hold`` sets their targets; ``step`` is called
    every step before the engine steps and returns the torques (N m) and speeds (rad/s)
    that the energy meter integrates."""

    def hold(self, q_rad, qd_rad_s=None) -> None: ...

    def step(self) -> tuple[list[float], list[float]]: ...


class Engine(Protocol):
    """What the layers above ask of a physics engine (one world, one robot in it).

    Attributes: ``dt_s`` (step, s), ``steps`` (engine steps so far), ``robot`` (the
    robot's body id), ``joints`` (name -> :class:`JointInfo`), ``links`` (name -> link
    index), ``gui`` (a window is open), ``supports_blocks`` (``run_block`` may step a
    block; else it always returns None).

    Numbering, the project's (every engine gives the same numbers for the same URDF):
    joint ``k`` is the ``k``-th joint (fixed ones included) of the URDF's tree walked depth
    first from the root, each link's joints in file order (a URDF written parents first:
    its file order); the root link is :data:`BASE_LINK` and every other link has the index
    of the joint whose child it is (``JointInfo.link``).  Look indices up by name (``joints``,
    ``links``, ``link_index``); body ids (``robot``, ``add_ground``, ``add_box``) are the
    engine's, compared only with each other.  Positions are metres in the world frame,
    quaternions (x, y, z, w), Euler angles roll-pitch-yaw (rad), forces N, torques N m."""

    dt_s: float
    steps: int
    gui: bool
    supports_blocks: bool
    robot: int | None
    joints: dict[str, JointInfo]
    links: dict[str, int]

    # lifecycle and world
    def close(self) -> None: ...
    def step(self) -> None: ...
    def set_physics_substeps(self, n: int) -> None:
        """Physics steps of ``dt_s / n`` from now on (a caller makes ``n`` :meth:`step`
        calls per step of ``dt_s``)."""

    def add_ground(self, friction: float) -> int: ...
    def add_box(self, half_extents_m, position_m, friction: float, rgba=...) -> int: ...
    def load_model(self, cfg: Config, position_m) -> int:
        """Load the robot of ``cfg`` (its URDF, or a model the engine builds from it)."""

    def servo_drive(self, robot) -> ServoDrive | None:
        """The engine's own leg servos (the PD law of ``Robot.servo_step``), or None: then
        the robot layer computes the torques in Python and commands them."""

    def track_drive(self, robot, surface_friction: dict[int, float]) -> TrackDrive | None:
        """The engine's own belt drive, or None: then ``robot.tracks`` drives the belts
        with forces from Python."""

    def joint_index(self, name: str) -> int: ...
    def link_index(self, name: str) -> int: ...

    # dynamics
    def set_link_friction(self, link: int, friction: float) -> None: ...
    def set_link_dynamics(self, link: int, dynamics: LinkDynamics) -> None: ...
    def link_mass_kg(self, link: int) -> float: ...
    def set_link_mass_kg(self, link: int, mass_kg: float) -> None: ...
    def total_mass_kg(self) -> float: ...
    def disable_default_motors(self, indices) -> None: ...
    def reset_joints(self, indices, positions_rad) -> None: ...
    def reset_base(self, position_m, orientation_quat=(0, 0, 0, 1)) -> None: ...

    # commands (torques and forces last one step; motor commands persist)
    def run_block(self, n_steps: int, every: int = 1) -> StepBlock | None:
        """Take ``n_steps`` steps at once (a multiple of ``every``), with the servo targets
        and belt commands as they are, when the engine can do so exactly (else None and
        nothing happened: step one at a time).  ``end_block(i)`` then leaves the state
        after the block's step ``i``."""
        ...

    def end_block(self, row: int) -> None: ...

    def run_plan(self, q_rad, qd_rad_s):
        """Take this step (its commands as they are) and the next ``n`` with the leg servo
        targets ``q_rad``, ``qd_rad_s`` ((n, 16) each) and the belt commands as they are,
        in one block, when the engine can; then the step-by-step loop is replayed on the
        block's record (``engine.mujoco_replay.Replay``; ``study.walk_blocks``).  None:
        nothing happened (step one at a time)."""
        ...

    def torque_control(self, indices, torques_nm) -> None: ...
    def velocity_control(self, indices, velocities_rad_s, forces_nm) -> None: ...
    def position_control(
        self, indices, targets_rad, forces_nm, kp: float, kd: float, max_velocity_rad_s=None
    ) -> None: ...
    def apply_force(self, link: int, force_n, position_m) -> None: ...
    def apply_forces(self, items) -> None:
        """:meth:`apply_force` for each ``(link, force_n, position_m)`` of ``items``, in
        order (one call for a step's forces)."""

    # state
    def joint_states(self, indices) -> JointStates:
        """Positions (rad), velocities (rad/s), actuator torques (N m) as numpy arrays."""

    def joint_states_lists(self, indices) -> JointStates:
        """The same as sequences of floats: the per-step path (no arrays)."""

    def body_pose(self) -> tuple[np.ndarray, np.ndarray]: ...
    def body_pose_raw(self) -> tuple[tuple, tuple]:
        """Base position (m) and quaternion as tuples of floats (the per-step path)."""

    def body_velocity(self) -> tuple[np.ndarray, np.ndarray]: ...
    def body_velocity_raw(self) -> tuple[tuple, tuple]:
        """Base linear (m/s) and angular (rad/s) velocity, world frame, as tuples."""

    def link_positions(self, links) -> list[tuple]:
        """The links' frame origins (m) as tuples."""

    def link_frames(self, links) -> list[tuple[np.ndarray, np.ndarray]]:
        """The links' frames (the URDF's, not the centre-of-mass frames): positions and
        quaternions."""

    def link_kinematics(self, links) -> list[LinkState]: ...
    def link_com_positions(self, links) -> np.ndarray: ...
    def contacts(self, other: int | None = None) -> list[Contact]: ...
    def link_contact_points(self, links) -> list[list[tuple]]:
        """Per link of ``links``: its contacts' points with the world ((x, y, z) floats,
        the robot's side), in the order of :meth:`contacts`."""

    def ray_test(self, starts, ends) -> list[RayHit]: ...
    def render_rgb(self, eye, target, up=(0, 0, 1), width=480, height=320, fov_deg=40.0): ...
    def set_link_rgba(self, link: int, rgba) -> None: ...
    def euler(self, orientation_quat) -> np.ndarray: ...
    def euler_rows(self, quats_xyzw) -> np.ndarray | list[tuple[float, float, float]]: ...
    def rotation(self, orientation_quat) -> np.ndarray: ...
    def quaternion(self, euler_rad) -> tuple: ...
    def engine_version(self) -> str: ...


def protocol_members() -> tuple[str, ...]:
    """The names every engine must have: :class:`Engine`'s methods and attributes."""
    names = set(Engine.__annotations__)
    names.update(n for n, v in vars(Engine).items() if callable(v) and not n.startswith("_"))
    return tuple(sorted(names))


_INSTANCE_ATTRIBUTES = frozenset({"dt_s", "steps", "gui", "robot", "joints", "links"})


def missing_members(engine) -> list[str]:
    """The protocol's members that an engine (a class, or an instance) lacks; a class is
    not asked for the attributes its constructor sets (``dt_s``, ``joints``, ...)."""
    skip = _INSTANCE_ATTRIBUTES if isinstance(engine, type) else frozenset()
    return [n for n in protocol_members() if n not in skip and not hasattr(engine, n)]


def display_available() -> bool:
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def display_problem(timeout_s: float = 5.0) -> str | None:
    """Why a GUI window cannot open here, in words (None when it can): no display set, or
    an X display (``DISPLAY``) that does not open (tried with libX11, at most
    ``timeout_s``), so a GUI engine is never started only to fail in its own threads."""
    disp = os.environ.get("DISPLAY")
    if not disp:
        if os.environ.get("WAYLAND_DISPLAY"):
            return None
        return "--gui needs a display, and none is available (DISPLAY is unset)"
    import ctypes
    import ctypes.util
    import threading

    lib = ctypes.util.find_library("X11")
    if lib is None:
        return f"--gui: DISPLAY={disp}, but there is no X11 library (libX11) to open it"
    result: list[bool] = []

    def probe() -> None:
        try:
            x11 = ctypes.CDLL(lib)
            x11.XOpenDisplay.restype = ctypes.c_void_p
            x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
            x11.XCloseDisplay.argtypes = [ctypes.c_void_p]
            d = x11.XOpenDisplay(disp.encode())
            if d:
                x11.XCloseDisplay(d)
            result.append(bool(d))
        except (OSError, AttributeError):
            result.append(False)

    t = threading.Thread(target=probe, daemon=True)
    t.start()
    t.join(timeout_s)
    if not result:
        return f"--gui: the display DISPLAY={disp} does not answer"
    if not result[0]:
        return f"--gui: the display DISPLAY={disp} cannot be opened"
    return None
