"""Reach study: the highest step each walking gait can reach in principle.

:func:`reach_stable.reach_limits` (what ``cricket reach`` prints) is the search of
:mod:`reach_stable`, which imports this module (not the other way round): in joint space,
theta1 free, the lifting pod also standing on the ground before it lifts, the leg links
out of the step, and besides the kinematic limit the statically stable one (the centre
of mass over the standing pods with ``gait.stability_margin_m``).  This module holds the
gaits' lifts (:class:`Lift`; each walking gait's are in its registry entry), the step
geometry both searches use, and the first
study, a grid search in the legs' sagittal planes (:func:`lift_feasible`,
:func:`lift_limit`; 7.2h with the default robot, the pods never asked to start from the
ground, the body centre at most 0.5 m up):

A pure kinematic question, answered from the D-H table, the joint ranges (centred on the
home pose), the shoulder placement, the body box and the pod radius (h/2); no physics, no
stability.  It asks of every leg lift a gait makes whether some body pose and some
placement of the standing pods let the lifting leg carry its pod over the step's edge
and set it on the top, every leg within its joint ranges:

- the body stands at height ``z`` (its centre) and pitch ``theta`` (nose-up positive), at
  any horizontal distance from the face, and its box does not enter the step;
- each standing pod rests on its surface (the ground, or the step top if it is already
  up), somewhere under its shoulder, at a world pitch between flat and 40 deg (its end
  on the surface), without entering the step;
- the lifting pod reaches two poses, both clear of the step (a pod is the stadium of
  radius h/2 around the D-H segment a4): over the edge, its leading end cap centre
  ``lift_clearance_m`` higher than on the top, just past the face; and landed, its
  leading cap resting on the top (centre at H + h/2) a cap radius or more past the face,
  its leading end raised by 0 to ``land_pitch_deg``.

Legs work in their sagittal plane (theta1 = 0: the pods keep their home track width).
A front pod's leading end is its tip (D-H frame 5), a rear pod's its ankle (frame 4).
The whole-body gait lifts the front legs (every other pod on the ground) and then the
rear legs (the front pods on the top); the rear-body gait rolls its front pods up the
step (a matter of traction, not reach) and lifts only the rear legs.  A gait's reach is
the least over its lifts, found by bisection on H to ``tol_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from .config import Config, RobotConfig
from .kinematics import (
    body_to_leg,
    home_angles,
    joint_limits,
    leg_angle_sign,
    leg_base_position,
)

# pose grids of the search (body centre height, pitch, the face's distance ahead of the
# lifting shoulder, the pods' placements): coarse enough for seconds, fine to ~1 cm
_Z_GRID_M = np.arange(0.10, 0.50001, 0.02)
_PITCH_GRID_DEG = np.arange(-10.0, 40.0001, 5.0)
_STAND_PITCH_DEG = (0.0, 10.0, 20.0, 30.0, 40.0)
_STAND_OFFSET_M = np.arange(-0.25, 0.25001, 0.05)


@dataclass(frozen=True)
class Lift:
    """One leg lift of a gait: which leg, and which other legs stand on the top."""

    leg: str
    on_top: tuple[str, ...]


@dataclass(frozen=True)
class BodyPose:
    """The body's centre height (m), pitch (rad, nose-up) and world x of its centre."""

    z_m: float
    pitch_rad: float
    x_m: float = 0.0

    def rotation(self) -> np.ndarray:
        c, s = math.cos(self.pitch_rad), math.sin(self.pitch_rad)
        return np.array([[c, 0.0, -s], [0.0, 1.0, 0.0], [s, 0.0, c]])

    def to_world(self, p_body) -> np.ndarray:
        return np.array([self.x_m, 0.0, self.z_m]) + self.rotation() @ np.asarray(p_body, float)

    def to_body(self, p_world) -> np.ndarray:
        d = np.asarray(p_world, float) - np.array([self.x_m, 0.0, self.z_m])
        return self.rotation().T @ d


# ----------------------------------------------------------------------------- geometry
def step_distance(p_xz, face_x_m: float, height_m: float) -> float:
    """Signed distance (m) from a point (x, z) to the step (x >= face, z <= height):
    negative inside, the distance to the nearest face or edge outside."""
    x, z = float(p_xz[0]), float(p_xz[1])
    dx, dz = face_x_m - x, z - height_m
    if dx <= 0 and dz <= 0:
        return max(dx, dz)
    return math.hypot(max(dx, 0.0), max(dz, 0.0))


def segment_clear(a_xz, b_xz, face_x_m: float, height_m: float, r_m: float) -> bool:
    """Whether the segment a-b stays at least ``r_m`` (>= 0) from the step (outside it).

    Exact: a segment outside the step's quarter plane is nearest to it at one of its
    ends or at the step's edge (its corner), and it passes through the quarter plane iff
    it runs from the face's side (x < face, z <= top) to above the top (x >= face, z >
    top) below the corner."""
    a, b = np.asarray(a_xz, float), np.asarray(b_xz, float)
    if step_distance(a, face_x_m, height_m) < r_m or step_distance(b, face_x_m, height_m) < r_m:
        return False
    corner = np.array([face_x_m, height_m])
    ab = b - a
    L2 = float(ab @ ab)
    t = 0.0 if L2 == 0 else min(1.0, max(0.0, float((corner - a) @ ab) / L2))
    if float(np.linalg.norm(corner - (a + t * ab))) < r_m:
        return False
    return not _crosses_corner(a, b, face_x_m, height_m)


def _crosses_corner(a, b, face_x_m: float, height_m: float) -> bool:
    """Both ends outside the step: whether the segment cuts through it (below its
    corner, from the face's side to above the top)."""
    lo, hi = (a, b) if a[0] <= b[0] else (b, a)
    if not (lo[0] < face_x_m <= hi[0]):
        return False
    if lo[1] > height_m and hi[1] > height_m:
        return False
    # the height of the segment at the face
    z = lo[1] + (hi[1] - lo[1]) * (face_x_m - lo[0]) / (hi[0] - lo[0])
    return z <= height_m


def body_clear(robot: RobotConfig, pose: BodyPose, face_x_m: float, height_m: float) -> bool:
    """The body box (its side outline) stays out of the step and above the ground."""
    hx, hz = 0.5 * robot.body_length_m, 0.5 * robot.body_height_m
    corners = [pose.to_world((sx * hx, 0.0, sz * hz)) for sx, sz in ((-1, -1), (1, -1), (1, 1))]
    xz = [np.array([c[0], c[2]]) for c in corners]
    if min(p[1] for p in xz) < 0.0:
        return False
    return all(
        segment_clear(p, q, face_x_m, height_m, 0.0) for p, q in zip(xz[:-1], xz[1:], strict=True)
    )


def is_front(leg: str) -> bool:
    return leg[0] == "f"


def pod_from_lead(robot: RobotConfig, leg: str, lead_xz, pitch_rad: float):
    """World (x, z) of a pod's ankle and tip from its leading end and its world pitch
    (leading end raised positive): a front pod leads with its tip, a rear pod with its
    ankle; both point the leading end forward (+x)."""
    a4 = robot.dh[3].a_m
    lead = np.asarray(lead_xz, float)
    trail = lead - a4 * np.array([math.cos(pitch_rad), math.sin(pitch_rad)])
    return (trail, lead) if is_front(leg) else (lead, trail)


def leg_reaches(robot: RobotConfig, leg: str, pose: BodyPose, ankle_xz, tip_xz) -> bool:
    """Whether ``leg`` can put its ankle and tip at these world (x, z) points, in its
    sagittal plane, within its joint ranges."""
    y = _home_tip_y(robot, leg)
    tip_b = pose.to_body((tip_xz[0], y, tip_xz[1]))
    ank_b = pose.to_body((ankle_xz[0], y, ankle_xz[1]))
    # the ankle (frame 4) lies within a2 + a3 of the shoulder, and no nearer than |a2 - a3|
    a2, a3 = robot.dh[1].a_m, robot.dh[2].a_m
    s = leg_base_position(robot, leg)
    dist = math.hypot(ank_b[0] - s[0], ank_b[2] - s[2])
    if dist > a2 + a3 + 1e-9 or dist < abs(a2 - a3) - 1e-9:
        return False
    d = tip_b - ank_b
    sign = 1.0 if is_front(leg) else -1.0
    pitch_b = math.atan2(d[2], sign * d[0])  # tip end raised positive
    return _ik_within_ranges(robot, leg, tip_b, pitch_b)


def planar_ik(robot: RobotConfig, leg: str, tip_b, pitch_b: float) -> list[np.ndarray]:
    """Joint angles (theta1 = 0, both elbows, each angle on the branch nearest home)
    that put the tip at ``tip_b`` (body frame, in the leg's sagittal plane) with the pod
    pitched ``pitch_b`` (body frame, tip end raised): the planar 3R chain a2, a3, a4 of
    frame 1 (reach x1, height z1, segment angle phi = theta2 + theta3 + theta4)."""
    (_, a2, _), (_, a3, _), (_, a4, _) = ((d.b_m, d.a_m, d.alpha_rad) for d in robot.dh[1:])
    p = body_to_leg(robot, leg, tip_b)
    phi = -leg_angle_sign(leg) * pitch_b
    wx, wz = p[0] - a4 * math.cos(phi), p[2] - a4 * math.sin(phi)
    c3 = (wx * wx + wz * wz - a2 * a2 - a3 * a3) / (2 * a2 * a3)
    if not -1.0 - 1e-12 <= c3 <= 1.0 + 1e-12:
        return []
    home = home_angles(robot, leg)
    out = []
    for elbow in (1.0, -1.0):
        t3 = elbow * math.acos(max(-1.0, min(1.0, c3)))
        t2 = math.atan2(wz, wx) - math.atan2(a3 * math.sin(t3), a2 + a3 * math.cos(t3))
        q = np.array([0.0, t2, t3, phi - t2 - t3])
        out.append(home + (q - home + math.pi) % (2 * math.pi) - math.pi)
    return out


def _ik_within_ranges(robot: RobotConfig, leg: str, tip_b, pitch_b: float) -> bool:
    """Whether a :func:`planar_ik` solution lies within the joint ranges."""
    lo, hi = joint_limits(robot, leg)
    return any(
        bool(np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9))
        for q in planar_ik(robot, leg, tip_b, pitch_b)
    )


@lru_cache(maxsize=64)
def _home_tip_y_cached(robot: RobotConfig, leg: str) -> float:
    from .kinematics import tip_in_body

    return float(tip_in_body(robot, leg, home_angles(robot, leg))[1])


def _home_tip_y(robot: RobotConfig, leg: str) -> float:
    return _home_tip_y_cached(robot, leg)


# ----------------------------------------------------------------------------- lifts
def lift_reaches(
    robot: RobotConfig,
    leg: str,
    pose: BodyPose,
    face_x_m: float,
    height_m: float,
    clearance_m: float,
    land_pitch_max_rad: float,
) -> bool:
    """Whether ``leg`` can carry its pod over the edge and land it on the top (the two
    poses of the module docstring), the body at ``pose``."""
    r = robot.track_tip_radius_m
    z_top = height_m + r
    pitches = np.linspace(0.0, max(0.0, land_pitch_max_rad), 3)
    over = False
    for lam in pitches:  # over the edge: the leading cap just past the face, raised
        ank, tip = pod_from_lead(robot, leg, (face_x_m + r, z_top + clearance_m), lam)
        if _pod_clear(ank, tip, face_x_m, height_m, r) and leg_reaches(robot, leg, pose, ank, tip):
            over = True
            break
    if not over:
        return False
    for lam in pitches:  # landed: the leading cap on the top
        for d in (r, r + 0.04, r + 0.08):
            ank, tip = pod_from_lead(robot, leg, (face_x_m + d, z_top), lam)
            if _pod_clear(ank, tip, face_x_m, height_m, r - 1e-6) and leg_reaches(
                robot, leg, pose, ank, tip
            ):
                return True
    return False


def _pod_clear(ank, tip, face_x_m, height_m, r) -> bool:
    return min(ank[1], tip[1]) >= r - 1e-9 and segment_clear(ank, tip, face_x_m, height_m, r - 1e-9)


def stands(
    robot: RobotConfig,
    leg: str,
    pose: BodyPose,
    surface_z_m: float,
    face_x_m: float,
    height_m: float,
) -> bool:
    """Whether ``leg``'s pod can rest on its surface (ground 0 or the top ``height_m``)
    somewhere under its shoulder, its end on the surface, clear of the step."""
    r = robot.track_tip_radius_m
    a4 = robot.dh[3].a_m
    sx = pose.to_world(leg_base_position(robot, leg))[0]
    on_top = surface_z_m > 0.0
    for deg in _STAND_PITCH_DEG:
        lam = math.radians(deg)
        for u in _STAND_OFFSET_M:
            # the resting end (front: ankle; rear: tail tip) on the surface at sx + u
            rest = np.array([sx + u, surface_z_m + r])
            up = a4 * np.array([math.cos(lam), math.sin(lam)])
            ank, tip = (rest, rest + up) if is_front(leg) else (rest + up, rest)
            if on_top:
                if min(ank[0], tip[0]) < face_x_m + r - 1e-9:
                    continue  # not wholly over the top
            elif not _pod_clear(ank, tip, face_x_m, height_m, r):
                continue
            if leg_reaches(robot, leg, pose, ank, tip):
                return True
    return False


@dataclass(frozen=True)
class LiftPose:
    """Where a lift is feasible: the body pose and the face's world x (body centre at 0)."""

    body: BodyPose
    face_x_m: float


def lift_feasible(cfg: Config, lift: Lift, height_m: float) -> LiftPose | None:
    """A body pose and face from which ``lift`` reaches at step height ``height_m``
    with every standing leg within range; None if no pose on the grid does."""
    robot, g = cfg.robot, cfg.gait
    clearance, lam_max = g.lift_clearance_m, math.radians(g.land_pitch_deg)
    sx_leg = leg_base_position(robot, lift.leg)[0]
    others = [x for x in ("fl", "fr", "rl", "rr") if x != lift.leg]
    for z in _Z_GRID_M:
        for deg in _PITCH_GRID_DEG:
            pose = BodyPose(float(z), math.radians(float(deg)))
            shoulder_x = pose.to_world((sx_leg, 0.0, 0.0))[0]
            for ahead in np.arange(-0.1, 0.5001, 0.02):
                face = float(shoulder_x + ahead)
                if not body_clear(robot, pose, face, height_m):
                    continue
                if not lift_reaches(robot, lift.leg, pose, face, height_m, clearance, lam_max):
                    continue
                if all(
                    stands(robot, x, pose, height_m if x in lift.on_top else 0.0, face, height_m)
                    for x in others
                ):
                    return LiftPose(pose, face)
    return None


def lift_limit(cfg: Config, lift: Lift, hi_m: float = 1.0, tol_m: float = 0.0025) -> float:
    """Highest step height (m) at which ``lift`` is feasible, by bisection (feasibility
    is taken to be monotone in height); 0 if it fails already at ``tol_m``."""
    lo, hi = 0.0, hi_m
    if lift_feasible(cfg, lift, tol_m) is None:
        return 0.0
    lo = tol_m
    while hi - lo > tol_m:
        mid = 0.5 * (lo + hi)
        if lift_feasible(cfg, lift, mid) is None:
            hi = mid
        else:
            lo = mid
    return lo
