"""Static stability: the centre of mass against the support polygon.

The static stability margin is the signed distance from the centre of mass's ground
projection to the edge of the support polygon: positive inside (the distance to the
nearest edge), negative outside (minus the distance to the polygon).  The support
polygon is the convex hull of the ground points of the track pods in contact.  A pod
contributes both of its ends (the ankle, D-H frame 4, and the track tip, frame 5) when
it lies on the surface, and only the end that touches when it is tilted (a pod resting on
one end supports the robot there only), plus its contact points (a pod lying across a
step edge carries load on the edge).

Two CoM sources: :func:`com_world_measured` sums the simulated links (what the trial
records), :func:`com_body_model` is the kinematic mass model of the config (what the gait
planner checks a keyframe with before it moves).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .config import LEGS, RobotConfig
from .kinematics import Memo, _base_transform, dh_transform, leg_frames_shared


# ----------------------------------------------------------------------------- geometry
def convex_hull(points) -> np.ndarray:
    """2-D convex hull, counter-clockwise, without collinear points (Andrew's chain)."""
    return np.array(_hull(points), dtype=float).reshape(-1, 2)


def _hull(points) -> list:
    """:func:`convex_hull` as a list of (x, y) tuples."""
    if isinstance(points, list) and _float_pairs(points):
        pts = sorted({(x, y) for x, y in points})
    else:
        pts = sorted({(x, y) for x, y in np.asarray(points, float).reshape(-1, 2).tolist()})
    if len(pts) <= 2:
        return pts

    # the turn test inlined (a call per point costs more than the test):
    # cross(o, a, p) = (a.x - o.x)(p.y - o.y) - (a.y - o.y)(p.x - o.x) <= 1e-15: drop a
    lower: list = []
    for p in pts:
        px, py = p
        while len(lower) >= 2:
            (ox, oy), (ax, ay) = lower[-2], lower[-1]
            if not (ax - ox) * (py - oy) - (ay - oy) * (px - ox) <= 1e-15:
                break
            lower.pop()
        lower.append(p)
    upper: list = []
    for p in reversed(pts):
        px, py = p
        while len(upper) >= 2:
            (ox, oy), (ax, ay) = upper[-2], upper[-1]
            if not (ax - ox) * (py - oy) - (ay - oy) * (px - ox) <= 1e-15:
                break
            upper.pop()
        upper.append(p)
    return lower[:-1] + upper[:-1]


def _float_pairs(points: list) -> bool:
    """A list of (x, y) tuples of Python floats (judged by its first item): read as it is."""
    return bool(points) and type(points[0]) is tuple and type(points[0][0]) is float


def _segment_distance(p, a, b) -> float:
    """Distance from ``p`` to the segment ``a``-``b`` (2-D points as (x, y) floats), in
    plain floats: the very arithmetic numpy's 2-vector dot products and norm do."""
    px, py = p
    ax, ay = a
    abx, aby = b[0] - ax, b[1] - ay
    L2 = abx * abx + aby * aby
    t = 0.0 if L2 == 0 else min(1.0, max(0.0, ((px - ax) * abx + (py - ay) * aby) / L2))
    dx, dy = px - (ax + t * abx), py - (ay + t * aby)
    return math.sqrt(dx * dx + dy * dy)


def support_margin(com_xy, points_xy) -> float:
    """Signed distance (m) from ``com_xy`` to the edge of the convex hull of
    ``points_xy``: positive inside, negative outside.  Fewer than three non-collinear
    points make a degenerate polygon: the result is minus the distance to it."""
    return hull_margin(com_xy, support_hull(points_xy))


def support_hull(points_xy) -> tuple[list, list]:
    """The convex hull of ``points_xy`` (:func:`convex_hull`, as (x, y) floats) and its
    edges: what :func:`hull_margin` measures against, made once for many centres of mass
    over the same support."""
    hull = _hull(points_xy)
    n = len(hull)
    edges = [(hull[i], hull[(i + 1) % n]) for i in range(n if n > 2 else 1)] if n > 1 else []
    return hull, edges


def hull_margin(com_xy, support: tuple[list, list]) -> float:
    """:func:`support_margin` over a :func:`support_hull`."""
    hull, edges = support
    p = np.asarray(com_xy, dtype=float)[:2].tolist()
    if len(hull) == 0:
        return -np.inf
    if len(hull) == 1:
        dx, dy = p[0] - hull[0][0], p[1] - hull[0][1]
        return -math.sqrt(dx * dx + dy * dy)
    dist = min(_segment_distance(p, a, b) for a, b in edges)
    if len(hull) < 3:
        return -dist
    inside = all(
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0 for a, b in edges
    )
    return dist if inside else -dist


# ----------------------------------------------------------------------------- CoM
def leg_link_coms(robot: RobotConfig, leg: str, q: Sequence[float]):
    """(mass kg, COM in the body frame) of a leg's links, as the URDF generator places
    them (link 1 at the shoulder, link k's COM at (a_k/2, 0, b_k) in its own frame).
    Remembered (:class:`~.kinematics.Memo`): callers must not modify the result."""
    qa = np.asarray(q, dtype=float)
    key = (id(robot), leg, qa.tobytes())
    hit = _COMS.get(key, robot)
    if hit is not None:
        return hit
    T0 = _base_transform(robot, leg)
    frames = leg_frames_shared(robot, qa)
    q = qa.tolist()
    out = [(robot.link1_mass_kg, T0[:3, 3].copy())]
    masses = {2: robot.link2.mass_kg, 3: robot.link3.mass_kg, 4: robot.track_mass_kg}
    for k, m in masses.items():
        row = robot.dh[k - 1]
        link = frames[k - 1] @ dh_transform(q[k - 1], 0.0, 0.0, 0.0)
        c = T0 @ link @ np.array([row.a_m / 2, 0.0, row.b_m, 1.0])
        out.append((m, c[:3]))
    for _, c in out:
        c.flags.writeable = False
    return _COMS.put(key, robot, tuple(out))


_COMS = Memo()


def com_body_model(robot: RobotConfig, q16: Sequence[float], payload_kg: float = 0.0):
    """Centre of mass in the body frame for the 16 URDF joint angles (legs fl fr rl rr)
    from the config's mass model (a payload sits at the body origin)."""
    q16 = np.asarray(q16, dtype=float)
    m_tot = robot.body_mass_kg + payload_kg
    acc = np.zeros(3)
    for k, leg in enumerate(LEGS):
        for m, c in leg_link_coms(robot, leg, q16[4 * k : 4 * k + 4]):
            m_tot += m
            acc += m * c
    return acc / m_tot


class MeasuredCoM:
    """Whole-robot centre of mass from the simulated links (masses read once)."""

    def __init__(self, sim):
        self.sim = sim
        self.links = sorted(j.link for j in sim.joints.values())  # every joint's child
        (base,) = set(sim.links.values()) - set(self.links)  # the root link: no joint's
        self.m_base = sim.link_mass_kg(base)
        self.m = np.array([sim.link_mass_kg(i) for i in self.links])
        self.total = self.m_base + float(self.m.sum())

    def world(self) -> np.ndarray:
        pos, _ = self.sim.body_pose()
        coms = self.sim.link_com_positions(self.links)
        return (self.m_base * pos + self.m @ coms) / self.total


def pod_support_points(
    ends_world: np.ndarray,
    contacts_world: Sequence[np.ndarray],
    radius_m: float,
    tol_m: float = 0.012,
) -> np.ndarray:
    """Ground points (x, y) of one pod in contact: its ends (2x3 world centres of the end
    caps) that touch (a contact within ``radius + tol`` of the end centre), and its contact
    points (a pod lying across a step edge carries load there too).  Empty when the pod has
    no contact."""
    out = pod_support_list(ends_world, contacts_world, radius_m, tol_m)
    return np.array(out) if out else np.zeros((0, 2))


def pod_support_list(ends_world, contacts_world, radius_m: float, tol_m: float = 0.012) -> list:
    """:func:`pod_support_points` as a list of (x, y) floats."""
    if len(contacts_world) == 0:
        return []
    return pod_support_rows(_rows(ends_world), _rows(contacts_world), radius_m, tol_m)


def pod_support_rows(ends, contacts, radius_m: float, tol_m: float = 0.012) -> list:
    """:func:`pod_support_list` of ends and contacts given as rows of (x, y, z) Python
    floats (the engine's: no conversion), as a list of (x, y) floats."""
    if not contacts:
        return []
    lim = radius_m + tol_m
    out = []
    for ex, ey, ez in ends:
        # the nearest contact's distance, as numpy's norm sums it: (dx^2 + dy^2) + dz^2
        near = min(
            math.sqrt(((cx - ex) * (cx - ex) + (cy - ey) * (cy - ey)) + (cz - ez) * (cz - ez))
            for cx, cy, cz in contacts
        )
        if near <= lim:
            out.append((ex, ey))
    out.extend((c[0], c[1]) for c in contacts)
    return out


def _rows(x) -> list:
    return np.asarray(x, dtype=float).reshape(-1, 3).tolist()


__all__ = [
    "MeasuredCoM",
    "com_body_model",
    "convex_hull",
    "hull_margin",
    "leg_link_coms",
    "pod_support_list",
    "pod_support_points",
    "pod_support_rows",
    "support_hull",
    "support_margin",
]
