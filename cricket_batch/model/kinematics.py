"""Leg kinematics from the paper's D-H table (eq. 1, rotation typo fixed).

Frame numbering follows the paper: frame 1 is the shoulder (where the j1 and j2 axes
cross), frame 5 the track tip.  ``{}^iT_{i+1} = R_z(theta_i) T_z(b_i) T_x(a_i) R_x(alpha_i)``
(standard D-H).  The front-left leg follows Table 1; every other leg mirrors it through
the fixed shoulder rotation ``leg_base_rotation`` and the angle sign ``leg_angle_sign``
("signs difference only").

Body frame: x forward, y left, z up.  Leg frame 1 axes for each leg (x0 along the leg's
reach at theta_1 = 0, the lateral offset b2+b3+b4 points outward along -y0):

=====  ========  ========  ========  ======
leg    x0        y0        z0        sign
=====  ========  ========  ========  ======
fl     +x        -y        -z        +1
fr     +x        +y        +z        -1
rl     -x        -y        +z        -1
rr     -x        +y        -z        +1
=====  ========  ========  ========  ======

With this choice the same D-H angles, theta2..4 multiplied by ``sign`` (theta1 unchanged),
give mirror-image poses.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .config import LEGS, RobotConfig

_BASE_ROT = {
    "fl": np.diag([1.0, -1.0, -1.0]),
    "fr": np.eye(3),
    "rl": np.diag([-1.0, -1.0, 1.0]),
    "rr": np.diag([-1.0, 1.0, -1.0]),
}
_ANGLE_SIGN = {"fl": 1.0, "fr": -1.0, "rl": -1.0, "rr": 1.0}
_POS_SIGN = {"fl": (1, 1), "fr": (1, -1), "rl": (-1, 1), "rr": (-1, -1)}


def leg_angle_sign(leg: str) -> float:
    return _ANGLE_SIGN[leg]


def leg_lateral_sign(leg: str) -> float:
    """+1 where the leg's lateral axis z4 (outward) is the body's +y (left legs)."""
    return 1.0 if leg in ("fl", "rl") else -1.0


def is_front(leg: str) -> bool:
    return leg[0] == "f"


def leg_base_rotation(leg: str) -> np.ndarray:
    return _BASE_ROT[leg].copy()


def leg_base_position(robot: RobotConfig, leg: str) -> np.ndarray:
    sx, sy = _POS_SIGN[leg]
    return np.array([sx * robot.shoulder_x_m, sy * robot.shoulder_y_m, robot.shoulder_z_m])


def leg_base_transform(robot: RobotConfig, leg: str) -> np.ndarray:
    return _base_transform(robot, leg).copy()


_EYE4 = np.eye(4)
_EYE4.flags.writeable = False


class Memo:
    """The results of a pure function of a robot config and joint angles, kept for the
    last ``size`` distinct inputs (keyed by the robot object and the angles' bytes, so
    -0.0 and 0.0 stay apart): the planner asks for the same legs' frames many times over.
    Results are returned as stored (callers must not modify them)."""

    def __init__(self, size: int = 4096):
        self.size = size
        self._d: dict = {}

    def get(self, key, robot):
        hit = self._d.get(key)
        return hit[1] if hit is not None and hit[0] is robot else None

    def put(self, key, robot, value):
        d = self._d
        if len(d) >= self.size:
            d.pop(next(iter(d)))
        d[key] = (robot, value)
        return value


def _robot_consts(robot: RobotConfig) -> tuple:
    """Constants of a robot config, computed once per config object: (D-H rows (b, a,
    cos alpha, sin alpha), base transforms per leg, (a2, a3, a4, lateral offset) of
    :func:`ik_tip`, per leg (base position, home angles, elbow sign)), all read-only."""
    hit = _CONSTS.get(id(robot))
    if hit is not None and hit[0] is robot:
        return hit[1]
    rows = tuple((r.b_m, r.a_m, math.cos(r.alpha_rad), math.sin(r.alpha_rad)) for r in robot.dh)
    base, legs = {}, {}
    for leg in LEGS:
        T = np.eye(4)
        T[:3, :3] = _BASE_ROT[leg]
        T[:3, 3] = leg_base_position(robot, leg)
        T.flags.writeable = False
        base[leg] = T
        pos, home = leg_base_position(robot, leg), home_angles(robot, leg)
        pos.flags.writeable = home.flags.writeable = False
        legs[leg] = (pos, home, float(np.sign(home[2]) or 1.0))  # ik_tip_body's elbow
    (_, _, _), (_, a2, _), (_, a3, _), (_, a4, _) = dh_params(robot)
    ik = (a2, a3, a4, lateral_offset_m(robot))
    if len(_CONSTS) > 64:
        _CONSTS.clear()
    consts = (rows, base, ik, legs)
    _CONSTS[id(robot)] = (robot, consts)
    return consts


_CONSTS: dict = {}


def _base_transform(robot: RobotConfig, leg: str) -> np.ndarray:
    """:func:`leg_base_transform`, shared and read-only."""
    return _robot_consts(robot)[1][leg]


def dh_transform(theta: float, b: float, a: float, alpha: float) -> np.ndarray:
    """Standard D-H: Rz(theta) Tz(b) Tx(a) Rx(alpha)."""
    return _dh(theta, b, a, math.cos(alpha), math.sin(alpha))


def _dh(theta: float, b: float, a: float, ca: float, sa: float) -> np.ndarray:
    ct, st = math.cos(theta), math.sin(theta)
    return np.array(
        [ct, -st * ca, st * sa, a * ct, st, ct * ca, -ct * sa, a * st, 0.0, sa, ca, b]
        + [0.0, 0.0, 0.0, 1.0]
    ).reshape(4, 4)


def dh_params(robot: RobotConfig) -> list[tuple[float, float, float]]:
    return [(r.b_m, r.a_m, r.alpha_rad) for r in robot.dh]


def leg_frames(robot: RobotConfig, q: Sequence[float]) -> list[np.ndarray]:
    """Frames 1..5 of a leg, expressed in frame 1 (5 transforms; the first is identity)."""
    return [F.copy() for F in leg_frames_shared(robot, q)]


_FRAMES = Memo()


def leg_frames_shared(robot: RobotConfig, q: Sequence[float]) -> tuple[np.ndarray, ...]:
    """:func:`leg_frames`, the same numbers, remembered (:class:`Memo`) and read-only."""
    qa = np.asarray(q, dtype=float)
    key = (id(robot), qa.tobytes())
    hit = _FRAMES.get(key, robot)
    if hit is not None:
        return hit
    rows = _robot_consts(robot)[0]
    frames = [_EYE4]
    T = _EYE4
    for theta, (b, a, ca, sa) in zip(qa.tolist(), rows, strict=True):
        T = T @ _dh(theta, b, a, ca, sa)
        T.flags.writeable = False
        frames.append(T)
    return _FRAMES.put(key, robot, tuple(frames))


def fk_tip(robot: RobotConfig, q: Sequence[float]) -> np.ndarray:
    """``1T5``: frame 1 to the track tip (4x4), by chaining the D-H transforms."""
    return leg_frames(robot, q)[-1]


def fk_tip_closed_form(robot: RobotConfig, q: Sequence[float]) -> np.ndarray:
    """Eq. (1) of the paper, with the third rotation row ``s234, c234, 0``.

    Valid for the paper's table (alpha1 = pi/2, a1 = b1 = 0, alpha2..4 = 0)."""
    t1, t2, t3, t4 = q
    (_, _, _), (b2, a2, _), (b3, a3, _), (b4, a4, _) = dh_params(robot)
    c1, s1 = math.cos(t1), math.sin(t1)
    c2, s2 = math.cos(t2), math.sin(t2)
    c23, s23 = math.cos(t2 + t3), math.sin(t2 + t3)
    c234, s234 = math.cos(t2 + t3 + t4), math.sin(t2 + t3 + t4)
    reach = a2 * c2 + a3 * c23 + a4 * c234
    d = b2 + b3 + b4
    return np.array(
        [
            [c1 * c234, -c1 * s234, s1, d * s1 + c1 * reach],
            [s1 * c234, -s1 * s234, -c1, -d * c1 + s1 * reach],
            [s234, c234, 0.0, a2 * s2 + a3 * s23 + a4 * s234],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def lateral_offset_m(robot: RobotConfig) -> float:
    return sum(r.b_m for r in robot.dh[1:])


class IKError(ValueError):
    """The requested track-tip position is out of the leg's reach."""


def ik_tip(
    robot: RobotConfig,
    p: Sequence[float],
    phi: float,
    elbow: float = 1.0,
    allow_behind: bool = True,
) -> np.ndarray:
    """Joint angles putting the track tip at ``p`` (frame 1) with the outer segment at
    angle ``phi = theta2 + theta3 + theta4`` in the leg plane.

    The leg has four joints for a 3-D point, so the segment angle ``phi`` is the extra
    input.  ``elbow`` (+1/-1) picks the sign of ``theta3``.  The tip ahead of the j1 axis
    is tried first; ``allow_behind`` also accepts the branch with the tip behind it.
    Raises :class:`IKError`."""
    x, y, z = (float(v) for v in p)
    a2, a3, a4, d = _robot_consts(robot)[2]
    rho2 = x * x + y * y - d * d
    if rho2 < 0:
        raise IKError(f"tip target {p} is inside the lateral offset")
    # the in-plane reach is +rho (tip ahead of the j1 axis) or -rho (behind it)
    reaches = (math.sqrt(rho2), -math.sqrt(rho2)) if allow_behind else (math.sqrt(rho2),)
    for rho in reaches:
        t1 = math.atan2(y, x) - math.atan2(-d, rho)
        # wrist (frame 4 origin) in the leg plane
        wx = rho - a4 * math.cos(phi)
        wz = z - a4 * math.sin(phi)
        c3 = (wx * wx + wz * wz - a2 * a2 - a3 * a3) / (2 * a2 * a3)
        if -1 - 1e-12 <= c3 <= 1 + 1e-12:
            break
    else:
        raise IKError(f"tip target {p} with segment angle {phi:.3f} rad is out of reach")
    c3 = max(-1.0, min(1.0, c3))
    t3 = elbow * math.acos(c3)
    t2 = math.atan2(wz, wx) - math.atan2(a3 * math.sin(t3), a2 + a3 * math.cos(t3))
    t4 = phi - t2 - t3
    q = np.array([t1, t2, t3, t4])
    return (q + math.pi) % (2 * math.pi) - math.pi


def home_angles(robot: RobotConfig, leg: str) -> np.ndarray:
    """The leg's home (central) joint positions, as URDF joint positions."""
    base = np.asarray(robot.home_front_rad if is_front(leg) else robot.home_rear_rad, float)
    # mirroring flips the pitch joints (z0 flips); the yaw angle keeps its sign
    out = leg_angle_sign(leg) * base
    out[0] = base[0]
    return out


def joint_limits(robot: RobotConfig, leg: str) -> tuple[np.ndarray, np.ndarray]:
    home = home_angles(robot, leg)
    half = np.asarray(robot.joint_range_rad, dtype=float)
    return home - half, home + half


def tip_in_body(robot: RobotConfig, leg: str, q: Sequence[float]) -> np.ndarray:
    """Track-tip position in the body frame for URDF joint positions ``q``."""
    T = leg_base_transform(robot, leg) @ fk_tip(robot, q)
    return T[:3, 3]


def body_to_leg(robot: RobotConfig, leg: str, p_body: Sequence[float]) -> np.ndarray:
    R = _BASE_ROT[leg]
    return R.T @ (np.asarray(p_body, dtype=float) - _robot_consts(robot)[3][leg][0])


def ik_tip_body(
    robot: RobotConfig, leg: str, p_body: Sequence[float], pitch_body_rad: float
) -> np.ndarray:
    """URDF joint angles that put ``leg``'s track tip at ``p_body`` (body frame) with its
    outer segment pitched ``pitch_body_rad`` in the body's x-z plane (positive: the tip end
    raised for every leg, i.e. nose-up for front legs and tail-up for rear legs)."""
    sign = leg_angle_sign(leg)
    p_leg = body_to_leg(robot, leg, p_body)
    # In frame 1, z0 points down for sign=+1 legs and up for sign=-1 legs; tip-raised is
    # negative phi for sign=+1 legs.
    phi = -sign * pitch_body_rad * (1.0)
    _, home, elbow = _robot_consts(robot)[3][leg]
    q = ik_tip(robot, p_leg, phi, elbow=elbow, allow_behind=False)
    # the branch of each angle nearest home (limits are centred on home)
    return home + (q - home + math.pi) % (2 * math.pi) - math.pi


__all__ = [
    "LEGS",
    "IKError",
    "body_to_leg",
    "dh_transform",
    "fk_tip",
    "fk_tip_closed_form",
    "home_angles",
    "ik_tip",
    "ik_tip_body",
    "joint_limits",
    "leg_angle_sign",
    "leg_base_transform",
    "leg_frames",
    "tip_in_body",
]
