"""The engine seam: the project's own types that every physics engine speaks.

Everything above ``engine/`` (robot, control, study) talks to a physics engine through a
:class:`Engine` (made by :func:`cricket_batch.engine.make_sim`) and these types, never
through an engine's own tuples or constants.  ``engine/bullet.py`` is the PyBullet engine;
a second engine is one more module here with the same methods, named in
``engine.ENGINES``.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import TYPE_CHECKING, NamedTuple, Protocol

if TYPE_CHECKING:  # pragma: no cover
    import numpy as np

    from ..model.config import Config


class SimError(RuntimeError):
    """The physics client could not do what was asked (e.g. no display for the GUI)."""


@dataclass(frozen=True)
class JointInfo:
    index: int
    name: str
    kind: int  # joint type: the engine's REVOLUTE or FIXED constant
    lower: float
    upper: float
    max_force: float
    max_velocity: float
    link_name: str


class Contact(NamedTuple):
    """One contact point of the robot with a body (the world, or the robot itself).

    A named tuple: as cheap to build as the engine's own tuple in the per-step loop."""

    other_body: int  # the body touched: the ground, the step, or the robot (self-contact)
    link: int  # the robot's link in contact (-1: the base)
    other_link: int  # the touched body's link (-1: its base)
    position_m: tuple[float, float, float]  # the contact point on the robot, world frame
    normal: tuple[float, float, float]  # unit normal on the other body, towards the robot
    normal_force_n: float  # normal force of the contact (N), >= 0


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
    robot's body id), ``joints`` (name -> :class:`JointInfo`), ``links`` (name -> index,
    the base is -1), ``gui`` (a window is open)."""

    dt_s: float
    steps: int
    supports_blocks: bool  # run_block may step a block (else it always returns None)
    robot: int | None
    joints: dict[str, JointInfo]
    links: dict[str, int]

    # lifecycle and world
    def close(self) -> None: ...
    def step(self) -> None: ...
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
    def set_link_dynamics(self, link: int, **kwargs) -> None: ...
    def link_mass_kg(self, link: int) -> float: ...
    def set_link_mass_kg(self, link: int, mass_kg: float) -> None: ...
    def total_mass_kg(self) -> float: ...
    def disable_default_motors(self, indices) -> None: ...
    def reset_joints(self, indices, positions_rad) -> None: ...
    def reset_base(self, position_m, orientation_quat=(0, 0, 0, 1)) -> None: ...

    # commands (each lasts one step)
    def run_block(self, n_steps: int, every: int = 1) -> StepBlock | None:
        """Take ``n_steps`` steps at once (a multiple of ``every``), with the servo targets
        and belt commands as they are, when the engine can do so exactly (else None and
        nothing happened: step one at a time).  ``end_block(i)`` then leaves the state
        after the block's step ``i``."""
        ...

    def end_block(self, row: int) -> None: ...

    def torque_control(self, indices, torques_nm) -> None: ...
    def velocity_control(self, indices, velocities_rad_s, forces_nm) -> None: ...
    def apply_force(self, link: int, force_n, position_m) -> None: ...

    # state
    def joint_states(self, indices) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...
    def joint_states_raw(self, indices) -> tuple:
        """Per joint a tuple whose items 0 and 1 are position (rad) and velocity (rad/s)."""

    def body_pose(self) -> tuple[np.ndarray, np.ndarray]: ...
    def body_pose_raw(self) -> tuple[tuple, tuple]: ...
    def body_velocity(self) -> tuple[np.ndarray, np.ndarray]: ...
    def body_velocity_raw(self) -> tuple[tuple, tuple]: ...
    def link_positions(self, links) -> list[tuple]: ...
    def link_frames(self, links) -> list[tuple[np.ndarray, np.ndarray]]: ...
    def link_kinematics(self, links) -> list[LinkState]: ...
    def link_com_positions(self, links) -> np.ndarray: ...
    def contacts(self, other: int | None = None) -> list[Contact]: ...
    def link_contact_points(self, links) -> list[list[np.ndarray]]: ...
    def ray_test(self, starts, ends) -> list[tuple[int, float, np.ndarray]]: ...
    def render_rgb(self, eye, target, up=(0, 0, 1), width=480, height=320, fov_deg=40.0): ...
    def set_link_rgba(self, link: int, rgba) -> None: ...
    def euler(self, orientation_quat) -> np.ndarray: ...
    def euler_rows(self, quats_xyzw) -> np.ndarray | list[tuple[float, float, float]]: ...
    def rotation(self, orientation_quat) -> np.ndarray: ...
    def quaternion(self, euler_rad) -> tuple: ...
    def engine_version(self) -> str: ...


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
