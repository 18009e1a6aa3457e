"""Reach with static stability: the highest step at which a leg lift can be statically
stable, besides reachable.

The walking gaits are quasi-static: a leg lifts only when the centre of mass lies inside
the support polygon of the standing pods with at least ``gait.stability_margin_m``.  A lift
that is reachable but cannot be statically stable in any pose is not reachable by such a
gait.  This module asks, for one :class:`reach.Lift` (of a gait's registry entry) and a
step height H,
whether some pose meets the kinematic conditions below and also puts the centre of mass
of the config's mass model (:func:`stability.com_body_model`: the body, a payload at its
origin, the links) inside the support polygon (:func:`stability.support_margin`) with that
margin, at each phase of the lift: lift-off (the lifting pod still where it stood; the
moment it leaves the ground), over the edge, and landed.

The pose: the body's centre height z, pitch theta (nose-up), the face's x (the body's
centre at x = y = 0), and every leg's four joint angles within their ranges.  **The legs
may leave their sagittal plane** (theta1 != 0, within its range or ``theta1_max_rad``): a
pod's lateral place relative to the body, so the body's lateral shift over the standing
pods, follows from theta1, as in the gaits' sways.  With ``theta1_max_rad`` = 0 the legs
stay in their sagittal planes and the body cannot shift sideways over its pods (the
centre of mass stays on the body's centre line).  One body pose and one placement of
the standing pods serve all three phases (the body does not move while the pod is in
the air).

Conditions (those of :mod:`reach`'s first study, in joint space, plus the lift-off and
the links):

- a standing pod's trailing end (front pod: its ankle, D-H frame 4; rear pod: its tip,
  frame 5) rests on its surface (its cap centre h/2 above the ground, or above the top if
  the leg is in ``on_top``), the leading end not lower and not behind it, the pod at most
  40 deg from flat.  A pod flat on its surface (both cap centres at h/2) supports at both
  ends, a tilted pod at its trailing end only: the same points rule as the gaits.  The
  search tries each flat/tilted choice of the standing pods;
- a pod on the top lies wholly over it (both cap centres a cap radius or more past the
  face); a pod on the ground, the lifting one at lift-off included, stays a cap radius or
  more before the face;
- over the edge: the lifting pod's leading cap centre ``lift_clearance_m`` above its
  resting height on the top, a cap radius past the face, the leading end raised by 0 to
  ``land_pitch_deg``, the pod (a capsule of radius h/2) clear of the step; landed: flat
  on the top (raised at its leading end with the other end behind the face, it would cut
  the edge), its leading cap a cap radius or more past the face;
- the body box (its side outline) and every leg's links (shoulder-knee, knee-ankle, half
  their thickness round them) out of the step and above the ground.

Not modelled: the links of one leg against another's or the body, the pods' widths and
their contacts with each other, and how the robot moves from one lift's pose to the next
(whole-body's forward roll, for instance).  Each search is local (``scipy.optimize``
SLSQP, finite-difference Jacobians, from fixed starting poses: deterministic): from a
checked pose at h/2 it climbs, raising a cap on H.  A result counts only if its pose
passes the exact check (:meth:`Problem.check`), so a limit it reports is a pose that
exists; the true limit may be higher if every path misses it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .config import LEGS, Config
from .reach import BodyPose, Lift
from .reach_problem import (
    CLIMB_STEP_H,
    PHASES,
    LegGeometry,
    Problem,
    StablePose,
    _lead_trail,
    flat_choices,
    pod_step_clearance,
)


# ----------------------------------------------------------------------------- searches
def climb(prob: Problem, u0, margin_m: float | None, step_m: float, path=None) -> np.ndarray:
    """From a checked pose ``u0`` (height free), raise the height: solve for the highest
    H with H capped at the last height + ``step_m``, again while the cap binds; a solve
    that ends unchecked is retried twice with half the step.  The last checked pose
    (each checked pose on the way appended to ``path`` as a :class:`StablePose`)."""
    u, cap, tries = np.asarray(u0, float), float(u0[0]) + step_m, 2
    top = prob.bounds[0][1]
    while cap <= top + 1e-12:
        prob.bounds[0] = (0.0, cap)
        r = prob.solve(u, margin_m)
        if r is None:
            if tries == 0:
                break
            tries, step_m = tries - 1, 0.5 * step_m
        else:
            u = r
            if path is not None:
                path.append(prob.pose(u))
            if r[0] < cap - 1e-6:
                break  # the highest pose this path finds, below the cap
        cap = float(u[0]) + step_m
    prob.bounds[0] = (0.0, top)
    return u


def _first_pose(prob: Problem, margin_m: float | None, height_m: float):
    """A checked pose at a low height from the fixed starts (the first that checks)."""
    top = prob.bounds[0][1]
    prob.bounds[0] = (0.0, height_m)
    try:
        for u0 in prob.starts(height_m):
            u = prob.solve(u0, margin_m)
            if u is not None:
                return u
        return None
    finally:
        prob.bounds[0] = (0.0, top)


def highest_pose(
    cfg: Config,
    lift: Lift,
    margin_m: float | None,
    payload_kg: float = 0.0,
    starts_from=(),
    path: list | None = None,
    theta1_max_rad: float | None = None,
) -> StablePose | None:
    """The highest step (and its pose) the search finds for ``lift``: kinematics only
    (``margin_m`` None: the standing pods may tilt, the margins are not asked) or with
    every margin >= ``margin_m`` (each flat/tilted choice of the standing pods tried).
    Each path starts from a checked pose at h/2 (or from ``starts_from``) and
    :func:`climb` s in steps of ``CLIMB_STEP_H`` h (its checked poses appended to
    ``path``).  None if no start gives a checked pose."""
    stand = [x for x in LEGS if x != lift.leg]
    choices = [dict.fromkeys(stand, False)] if margin_m is None else flat_choices(stand)
    h = cfg.h_m
    best: StablePose | None = None
    for flat in choices:
        prob = Problem(cfg, lift, flat, None, payload_kg, theta1_max_rad)
        u0s = [prob.vector(p) for p in starts_from]
        first = _first_pose(prob, margin_m, 0.5 * h)
        if first is not None:
            u0s.append(first)
        for u0 in u0s:
            if not prob.check(u0, margin_m):
                continue
            u = climb(prob, u0, margin_m, CLIMB_STEP_H * h, path)
            if best is None or u[0] > best.height_m:
                best = prob.pose(u)
    return best


def best_margin_pose(
    cfg: Config,
    lift: Lift,
    height_m: float,
    payload_kg: float = 0.0,
    starts_from=(),
    theta1_max_rad: float | None = None,
) -> StablePose | None:
    """At step height ``height_m``: the pose with the largest least support margin (over
    the lift's three phases) that the search finds, or None if it finds no pose meeting
    the kinematic conditions.  It starts from each pose of ``starts_from`` (with that
    pose's flat/tilted choice), or if there are none from the fixed starts with each
    choice."""
    stand = [x for x in LEGS if x != lift.leg]
    if starts_from:
        tries = [(p.flat, [p]) for p in starts_from]
    else:
        tries = [(flat, []) for flat in flat_choices(stand)]
    best: StablePose | None = None
    for flat, poses in tries:
        prob = Problem(cfg, lift, flat, height_m, payload_kg, theta1_max_rad)
        u0s = [prob.vector(p) for p in poses] if poses else prob.starts(height_m)
        for u0 in u0s:
            # a start that checks at this height counts too (the solve may not finish)
            for u in (prob.solve(u0, maxiter=150), u0 if prob.check(u0) else None):
                if u is not None:
                    p = prob.pose(u)
                    if best is None or p.margin_m > best.margin_m:
                        best = p
    return best


@dataclass(frozen=True)
class LiftReach:
    """One lift's limits (m): kinematic and statically stable, and the poses found."""

    lift: Lift
    kinematic_m: float
    stable_m: float
    kinematic_pose: StablePose | None
    stable_pose: StablePose | None
    path: tuple = ()  # the checked poses of the stable search's climbs


def lift_reach(
    cfg: Config, lift: Lift, payload_kg: float = 0.0, theta1_max_rad: float | None = None
) -> LiftReach:
    """Both limits of ``lift``.  The kinematic search also starts from the stable pose,
    and a stable pose is a reachable one, so the stable limit never exceeds the
    kinematic one."""
    path: list = []
    m = cfg.gait.stability_margin_m
    stable = highest_pose(cfg, lift, m, payload_kg, (), path, theta1_max_rad)
    starts = () if stable is None else (stable,)
    kin = highest_pose(cfg, lift, None, payload_kg, starts, None, theta1_max_rad)
    if stable is not None and (kin is None or kin.height_m < stable.height_m):
        kin = stable
    return LiftReach(
        lift,
        0.0 if kin is None else kin.height_m,
        0.0 if stable is None else stable.height_m,
        kin,
        stable,
        tuple(path),
    )


@dataclass(frozen=True)
class GaitReach:
    """A gait's reach (m): the least over its lifts, kinematic and statically stable,
    and the lift that sets each."""

    gait: str
    kinematic_m: float
    stable_m: float
    kinematic_leg: str
    stable_leg: str
    lifts: dict  # lifting leg -> LiftReach


def reach_limits(
    cfg: Config,
    gaits: dict,
    payload_kg: float = 0.0,
    progress=None,
    theta1_max_rad: float | None = None,
) -> list[GaitReach]:
    """Each gait's reach (``gaits``: gait name -> its lifts, :class:`Lift` or ``(leg,
    on_top)`` pairs, as the gait registry holds them): :func:`lift_reach` for each of its
    lifts (a lift two gaits share is searched once); ``progress(done, total, lift)`` after
    each lift searched."""
    lifts = {g: tuple(x if isinstance(x, Lift) else Lift(*x) for x in v) for g, v in gaits.items()}
    todo: list[Lift] = []
    for gait in lifts:
        todo += [x for x in lifts[gait] if x not in todo]
    found: dict[Lift, LiftReach] = {}
    for i, lift in enumerate(todo):
        found[lift] = lift_reach(cfg, lift, payload_kg, theta1_max_rad)
        if progress is not None:
            progress(i + 1, len(todo), lift)
    out = []
    for gait in lifts:
        per = {x.leg: found[x] for x in lifts[gait]}
        k = min(per, key=lambda leg: per[leg].kinematic_m)
        s = min(per, key=lambda leg: per[leg].stable_m)
        out.append(GaitReach(gait, per[k].kinematic_m, per[s].stable_m, k, s, per))
    return out


def lift_pose_at(
    cfg: Config,
    lift: Lift,
    height_m: float,
    found: LiftReach | None = None,
    payload_kg: float = 0.0,
    theta1_max_rad: float | None = None,
):
    """:func:`best_margin_pose` at ``height_m``, starting (if ``found``, a
    :func:`lift_reach` result, is given) from the pose nearest in height of each
    flat/tilted choice on the stable search's climbs."""
    near: dict = {}
    for p in () if found is None else found.path:
        key = tuple(sorted(p.flat.items()))
        if key not in near or abs(p.height_m - height_m) < abs(near[key].height_m - height_m):
            near[key] = p
    starts = list(near.values())
    return best_margin_pose(cfg, lift, height_m, payload_kg, starts, theta1_max_rad)


def pod_ends_world(cfg: Config, p: StablePose) -> dict:
    """World (x, y, z) of each pod's (leading, trailing) end in a pose: the standing
    legs by name, the lifting leg as "<leg> <phase>"."""
    R, o = BodyPose(p.z_m, p.pitch_rad).rotation(), np.array([0.0, 0.0, p.z_m])
    out = {}
    items = list(p.q.items()) + [(f"{p.lift.leg} {k}", q) for k, q in p.q_lift.items()]
    for name, q in items:
        leg = name.split()[0]
        ank, tip, _, _ = LegGeometry(cfg.robot, leg).points(q)
        out[name] = tuple(o + R @ e for e in _lead_trail(leg, ank, tip))
    return out


def describe_pose(cfg: Config, p: StablePose | None) -> str:
    """One line: the margins, the body, each standing pod's trailing end and the lifting
    pod's leading end (x from the face: x-face; world y) and theta1."""
    if p is None:
        return "no pose found"
    ends = pod_ends_world(cfg, p)
    parts = [
        "margin "
        + "/".join(f"{1000 * p.margins[k]:.1f}" for k in PHASES)
        + " mm (lift-off/over/landed)",
        f"body centre {p.z_m:.3f} m up at x-face {-p.face_x_m:+.3f}, pitch "
        f"{math.degrees(p.pitch_rad):.1f} deg",
    ]
    for leg, q in p.q.items():
        lead, trail = ends[leg]
        parts.append(
            f"{leg} {'flat' if p.flat[leg] else 'tilted'} at x-face {trail[0] - p.face_x_m:+.3f}"
            f" y {trail[1]:+.3f} theta1 {math.degrees(q[0]):+.0f} deg"
        )
    for k in PHASES:
        lead, trail = ends[f"{p.lift.leg} {k}"]
        parts.append(
            f"{p.lift.leg} {k} lead at x-face {lead[0] - p.face_x_m:+.3f} y {lead[1]:+.3f}"
            f" theta1 {math.degrees(p.q_lift[k][0]):+.0f} deg"
        )
    return "; ".join(parts)


__all__ = [
    "PHASES",
    "GaitReach",
    "LegGeometry",
    "LiftReach",
    "Problem",
    "StablePose",
    "best_margin_pose",
    "describe_pose",
    "lift_pose_at",
    "pod_ends_world",
    "flat_choices",
    "highest_pose",
    "lift_reach",
    "pod_step_clearance",
    "reach_limits",
]
