"""Planning for the walking gaits: keyframes and sways as pure functions.

Nothing here reads an engine or a trial context: every function takes the robot's
config, joint angles and the sensed poses and points as arguments, so the planning can be
tested without a simulation (tests/test_gait_plan.py).  The gaits (:mod:`.gaits`) sense
(:mod:`.gait_sense`), plan here, and execute (:mod:`.gait_motion`).
"""

from __future__ import annotations

import math

import numpy as np

from ..model.config import LEGS, Config
from ..model.kinematics import (
    IKError,
    Memo,
    _base_transform,
    ik_tip_body,
    joint_limits,
    leg_frames_shared,
)
from ..model.stability import com_body_model, hull_margin, support_hull

FRONT = ("fl", "fr")
REAR = ("rl", "rr")
LIFT_OVERHANG_FRACS = (1.0, 0.75, 0.5)  # a lift's overhang, shortened if out of reach
IDX = {leg: k for k, leg in enumerate(LEGS)}
_LEG_BODY = Memo()  # LegModel.leg_body's results
FWD = {"fl": 1.0, "fr": 1.0, "rl": -1.0, "rr": -1.0}  # which way a pod's tip points


def tilted(R, tilt_rad: float) -> np.ndarray:
    """Body rotation ``R`` pitched a further ``tilt_rad`` nose-up about the body's
    horizontal lateral axis (Rodrigues)."""
    h = np.array([R[0, 0], R[1, 0], 0.0])
    h /= np.linalg.norm(h)
    axis = np.array([h[1], -h[0], 0.0])  # right-hand: x -> +z is a rotation about -y
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    c, s = math.cos(tilt_rad), math.sin(tilt_rad)
    return (np.eye(3) + s * K + (1 - c) * K @ K) @ R


def wrap_near(q, ref):
    """``q`` wrapped by multiples of 2 pi to within pi of ``ref``."""
    return ref + (np.asarray(q) - ref + math.pi) % (2 * math.pi) - math.pi


def heading(R) -> np.ndarray:
    """The body's heading: its x axis projected on the ground, unit length."""
    h = np.array([R[0, 0], R[1, 0], 0.0])
    h /= np.linalg.norm(h)
    return h


def nose_up(R) -> float:
    """Pitch of the body's x axis above the horizontal (rad)."""
    return math.atan2(R[2, 0], math.hypot(R[0, 0], R[1, 0]))


def pivot_shift(R, pivot_b, tilt_rad: float) -> np.ndarray:
    """The body translation that keeps the body point ``pivot_b`` in place when the body
    tilts by ``tilt_rad`` (:func:`tilted`)."""
    return R @ pivot_b - tilted(R, tilt_rad) @ pivot_b


def tip_from_ankle(a4: float, leg: str, h, ankle_w, elev: float, side_m: float | None = None):
    """World track-tip position of a pod of length ``a4`` with its ankle cap centre at
    ``ankle_w`` and world pitch ``elev`` (tip end raised positive), in the heading plane
    ``h``; ``side_m``: plus the tip's sideways offset from the ankle (to the body's left)."""
    d = a4 * (FWD[leg] * math.cos(elev) * h + np.array([0.0, 0.0, math.sin(elev)]))
    if side_m is not None:
        side = np.array([-h[1], h[0], 0.0])  # body's left, horizontal
        d = d + side_m * side
    return np.asarray(ankle_w, dtype=float) + d


def lift_heights(g, H: float, r: float, a4: float, overhang_m: float, trail_min: float):
    """A lift's heights over a step of height ``H``: (z_clear, z_land, land pitch).

    ``z_clear``: the leading cap centre's height to pass over the edge (``H`` + radius +
    ``lift_clearance_m``); ``z_land``: its height where it lands ``overhang_m`` past the
    face, the pod pitched up by the land pitch (``land_pitch_deg``, less if the trailing
    end, ``a4`` behind, would come below ``trail_min``)."""
    z_clear = H + r + g.lift_clearance_m
    lam = math.radians(g.land_pitch_deg)
    for _ in range(3):
        z_land = H + r / math.cos(lam) + max(0.0, overhang_m * math.tan(lam))
        lam = min(
            math.radians(g.land_pitch_deg),
            math.asin(max(-1.0, min(1.0, (z_land - trail_min) / a4))),
        )
    return z_clear, z_land, lam


def raise_pitch(g, lam0, lam, z_clear, trail_min, a4, steep_front: bool) -> float:
    """Pitch of the raise keyframe: at least the landing pitch ``lam`` (or the pod's pitch
    now ``lam0``), at most what keeps the trailing end at ``trail_min`` as the leading end
    reaches ``z_clear``; ``steep_front``: that steepest pitch, up to
    ``raise_pitch_max_deg``."""
    lam_low = math.asin(max(-1.0, min(1.0, (z_clear - trail_min) / a4)))
    if steep_front:
        return min(lam_low, math.radians(g.raise_pitch_max_deg))
    return min(max(lam0, lam), lam_low)


def step_on_keyframes(
    g, H, r, a4, leg, lead, trail, hv, y_lead, face_x, overhang_m, steep=False, side_m=None
) -> list[dict]:
    """World keyframes that put a pod's leading end (the tip of a front pod, the ankle of
    a rear pod, now at ``lead``, the other end at ``trail``) onto the step top, its
    leading end on the line parallel to the heading ``hv`` through (``lead`` x,
    ``y_lead``): a yawed body carries its pod along its own sides, not along x:

    1. raise the leading end ``lift_clearance_m`` over the top edge, the trailing end
       just off the ground (half the clearance);
    2. carry the leading end ``overhang_m`` past the face, the pod's leading end up
       by ``land_pitch_deg`` (less if the trailing end would touch the ground), its
       cap ``lift_clearance_m`` higher than where it will land;
    3. lower it until the pod's axis passes one pod radius (less ``press_m``) over
       the step's edge: the pod rests on the edge and presses its leading end down.

    ``side_m``: a rear pod's tip this far to the body's left of its ankle (the ankle cap
    and the tip sit ``b4`` apart along the ankle axis), kept in its targets.
    """
    front = leg in FRONT
    lam0 = math.atan2(lead[2] - trail[2], abs(float((lead - trail) @ hv)))
    ground_z = float(trail[2]) - r  # the pod stands on its trailing end now
    trail_min = ground_z + r + 0.5 * g.lift_clearance_m
    z_clear, z_land, lam = lift_heights(g, H, r, a4, overhang_m, trail_min)
    lam1 = raise_pitch(g, lam0, lam, z_clear, trail_min, a4, front and steep)
    slope = float(hv[1]) / float(hv[0])  # y per x along the heading
    p1 = np.array([lead[0], y_lead, z_clear])
    x2 = face_x + overhang_m
    p2 = np.array([x2, y_lead + slope * (x2 - lead[0]), z_land + g.lift_clearance_m])
    p3 = p2 - np.array([0.0, 0.0, g.lift_clearance_m + g.press_m])
    keys = []
    for p, la in ((p1, lam1), (p2, lam), (p3, lam)):
        if front:
            keys.append({leg: (p, la)})
        else:
            keys.append({leg: (tip_from_ankle(a4, leg, hv, p, -la, side_m), -la)})
    return keys


def step_clearance(ankle, tip, face_x: float, H: float, r: float, n: int = 5) -> float:
    """Least distance, in the x-z plane, from the surface of a pod (a capsule of radius
    ``r`` from ``ankle`` to ``tip``) to the step block (x >= ``face_x``, z <= ``H``);
    negative: the pod is inside the block by that much."""
    a, t = np.asarray(ankle, dtype=float), np.asarray(tip, dtype=float)
    best = math.inf
    for s in np.linspace(0.0, 1.0, n):
        p = a + s * (t - a)
        dx, dz = face_x - float(p[0]), float(p[2]) - H
        d = max(dx, dz) if dx <= 0 and dz <= 0 else math.hypot(max(dx, 0.0), max(dz, 0.0))
        best = min(best, d - r)
    return best


def via_targets(a4: float, leg: str, hv, target0, target1, n: int) -> list[dict]:
    """``n`` keyframe targets of ``leg`` (world tip, world pod elevation) from
    ``target0`` to ``target1`` (the last), its leading end (a front pod's tip, a rear
    pod's ankle) and its elevation moving in equal steps along straight lines."""
    (p0, e0), (p1, e1) = target0, target1

    def lead(p, e):
        p = np.asarray(p, dtype=float)
        return p if leg in FRONT else p - (tip_from_ankle(a4, leg, hv, np.zeros(3), e))

    l0, l1 = lead(p0, e0), lead(p1, e1)
    out = []
    for i in range(1, n + 1):
        s = i / n
        e = e0 + s * (e1 - e0)
        q = l0 + s * (l1 - l0)
        out.append({leg: (q if leg in FRONT else tip_from_ankle(a4, leg, hv, q, e), e)})
    return out


def sway_grid(radius: float, n: int, lateral: bool, raise_m: float) -> list[tuple]:
    """Candidate body shifts (dx, dy, dz) of a sway: a grid within ``radius``
    horizontally (``n`` points a side; ``lateral`` False: along x only, 2n-1 points),
    up by 0, half or all of ``raise_m``."""
    dys = np.linspace(-radius, radius, n) if lateral else np.zeros(1)
    dzs = (0.0, 0.5 * raise_m, raise_m) if raise_m > 0 else (0.0,)
    return [
        (dx, dy, dz)
        for dz in dzs
        for dx in np.linspace(-radius, radius, 2 * n - 1 if not lateral else n)
        for dy in dys
        if math.hypot(dx, dy) <= radius + 1e-12
    ]


def sway_score(m_min: float, target: float, dx, dy, dz, prefer) -> float:
    """A sway's score: its least margin up to ``target``, plus a little for going along
    ``prefer`` and less for going across it or up."""
    along = dx * prefer[0] + dy * prefer[1]
    across = abs(dx * prefer[1] - dy * prefer[0])
    return min(m_min, target) + 0.2 * along - 0.2 * across - 0.1 * dz


class LegModel:
    """The legs' kinematics and the mass model of one robot config: forward and inverse
    kinematics within the joint limits, and the keyframe planner (:meth:`plan`).  Pure:
    no engine; ``payload_kg`` is the load the mass model carries besides the links."""

    def __init__(self, cfg: Config, payload_kg: float = 0.0):
        self.rb = cfg.robot
        self.max_yaw_step_rad = cfg.gait.max_yaw_step_rad
        self.limits = {leg: joint_limits(self.rb, leg) for leg in LEGS}
        self._limits_tol = {leg: (lo - 1e-9, hi + 1e-9) for leg, (lo, hi) in self.limits.items()}
        self.payload_kg = payload_kg
        self.ik_error_max_m = 0.0
        self._plans: dict = {}  # plan()'s results (or IKError) per exact input

    def leg_body(self, leg: str, q4) -> tuple[np.ndarray, float]:
        """Body-frame tip position and pod pitch (tip end raised) of a leg at ``q4``."""
        qa = np.asarray(q4, dtype=float)
        key = (id(self.rb), leg, qa.tobytes())
        hit = _LEG_BODY.get(key, self.rb)
        if hit is not None:
            return hit
        T = _base_transform(self.rb, leg)
        fr = leg_frames_shared(self.rb, qa)
        ank = (T @ fr[3])[:3, 3]
        tip = (T @ fr[4])[:3, 3]
        d = tip - ank
        tip.flags.writeable = False
        return _LEG_BODY.put(key, self.rb, (tip, math.atan2(d[2], FWD[leg] * d[0])))

    def pod_ends_world(self, leg: str, q4, pos, R) -> tuple[np.ndarray, np.ndarray]:
        """World centres of a leg's ankle (frame 4) and tip (frame 5) caps at ``q4``, the
        body at (``pos``, ``R``)."""
        T = _base_transform(self.rb, leg)
        fr = leg_frames_shared(self.rb, q4)
        return pos + R @ (T @ fr[3])[:3, 3], pos + R @ (T @ fr[4])[:3, 3]

    def path_clearance(self, leg, q0, q1, pos, R, step, n: int = 9) -> float:
        """Least :func:`step_clearance` of ``leg``'s pod along the straight joint-space
        path from ``q0`` to ``q1`` (full joint vectors; a keyframe move's path), the body
        held at (``pos``, ``R``); ``step``: (face x, height, pod radius)."""
        k = IDX[leg]
        a0, a1 = np.asarray(q0[4 * k : 4 * k + 4]), np.asarray(q1[4 * k : 4 * k + 4])
        return min(
            step_clearance(*self.pod_ends_world(leg, a0 + s * (a1 - a0), pos, R), *step)
            for s in np.linspace(0.0, 1.0, n)
        )

    def ik(self, leg: str, p_body, pitch_body: float, q_ref) -> np.ndarray:
        """Joint angles of ``leg`` for a body-frame tip and pod pitch, near ``q_ref``;
        IKError if out of reach, out of the joint limits, or if the shoulder's yaw would
        jump by more than ``max_yaw_step_rad``."""
        q = ik_tip_body(self.rb, leg, p_body, pitch_body)
        q = wrap_near(q, q_ref)
        lo, hi = self._limits_tol[leg]
        if (q < lo).any() or (q > hi).any():
            raise IKError(f"{leg}: joint angles {np.round(q, 3)} outside the joint limits")
        dj1 = abs(float(q[0] - q_ref[0]))
        if dj1 > self.max_yaw_step_rad:
            # the tip passes near the shoulder's yaw axis, where theta1 flips: the pod would
            # swing round (sliding its standing end sideways), treat as out of reach
            raise IKError(f"{leg}: theta1 would jump by {dj1:.2f} rad")
        tip, _ = self.leg_body(leg, q)
        e = tip - p_body
        self.ik_error_max_m = max(self.ik_error_max_m, math.sqrt(e.dot(e)))  # |e|, as norm
        return q

    def lowered(self, leg: str, qk, R, dz_m: float):
        """Joint angles of ``leg`` (now ``qk``) with its pod lowered ``dz_m`` (world
        vertical, pitch kept), or None if that is out of reach or range."""
        tip_b, pitch_b = self.leg_body(leg, qk)
        try:
            down = R.T @ np.array([0.0, 0.0, dz_m])
            qn = ik_tip_body(self.rb, leg, tip_b - down, pitch_b)
        except IKError:
            return None
        qn = wrap_near(qn, qk)
        lo, hi = self.limits[leg]
        if np.any(qn < lo) or np.any(qn > hi) or abs(float(qn[0] - qk[0])) > 0.1:
            return None
        return qn

    def plan(
        self,
        q_base,
        pos,
        R,
        targets: dict | None = None,
        shift=(0.0, 0.0, 0.0),
        tilt_rad=0.0,
        carried=(),
    ):
        """Joint angles and predicted world CoM of a keyframe from joint angles ``q_base``
        and body pose (``pos``, ``R``).

        ``targets``: leg -> (tip world position, pod world elevation rad) for moving legs;
        ``shift``: a world translation of the body, the other legs' pods staying put;
        ``tilt_rad``: a nose-up rotation of the body about its lateral axis (through its
        origin, after the shift), the other legs' pods staying put; ``carried``: legs
        whose joint angles are kept (their pods move with the body: rolling on free
        belts).

        Remembered per exact input (the sway search plans the same keyframes from the
        same pose many times over); the results are copies."""
        key = _plan_key(q_base, pos, R, targets, shift, tilt_rad, carried, self.payload_kg)
        hit = self._plans.get(key)
        if hit is None:
            try:
                hit = self._plan(q_base, pos, R, targets, shift, tilt_rad, carried)
            except IKError as exc:
                hit = exc
            if len(self._plans) >= 4096:
                self._plans.pop(next(iter(self._plans)))
            self._plans[key] = hit
        if isinstance(hit, IKError):
            raise IKError(*hit.args)
        return hit[0].copy(), hit[1].copy()

    def _plan(self, q_base, pos, R, targets, shift, tilt_rad, carried):
        targets = targets or {}
        shift = np.asarray(shift, dtype=float)
        pos_new = pos + shift
        R_new = tilted(R, tilt_rad) if tilt_rad else R
        theta = nose_up(R_new)
        q1 = np.array(q_base, dtype=float)
        for leg in LEGS:
            k = IDX[leg]
            if leg in carried and leg not in targets:
                continue
            if leg in targets:
                p_w, elev = targets[leg]
                p_b = R_new.T @ (np.asarray(p_w, float) - pos_new)
                pitch_b = elev - FWD[leg] * theta
            elif tilt_rad:
                tip_b, pitch_b = self.leg_body(leg, q1[4 * k : 4 * k + 4])
                p_b = R_new.T @ (pos + R @ tip_b - pos_new)
                pitch_b = pitch_b - FWD[leg] * tilt_rad
            elif np.any(shift != 0):
                tip_b, pitch_b = self.leg_body(leg, q1[4 * k : 4 * k + 4])
                p_b = tip_b - R.T @ shift
            else:
                continue
            q1[4 * k : 4 * k + 4] = self.ik(leg, p_b, pitch_b, q1[4 * k : 4 * k + 4])
        com = pos_new + R_new @ com_body_model(self.rb, q1, self.payload_kg)
        return q1, com

    def com(self, q, pos, R) -> np.ndarray:
        """Predicted world CoM at joint angles ``q`` and body pose (``pos``, ``R``)."""
        return pos + R @ com_body_model(self.rb, q, self.payload_kg)

    def best_sway(self, q0, pos, R, keys, pts_stay, pts_all, prefer, grid, target):
        """The shift of ``grid`` (:func:`sway_grid`) before the keyframes ``keys`` that
        keeps every keyframe reachable and scores best (:func:`sway_score`): its margin
        over ``pts_all`` after the shift and over ``pts_stay`` at every keyframe; of
        equal scores, the first in ``grid``.  Returns (shift, least margin), or None if
        no shift reaches.

        A shift's score is at most its score at the margin ``target``, and falls with each
        keyframe's margin: the shifts are tried from the highest such bound down, and one
        that can no longer beat the best (nor tie it from earlier in ``grid``) is dropped
        unplanned.  The same choice as planning every shift, in fewer plans."""
        pv = np.asarray(prefer, dtype=float)
        order = sorted(
            (-sway_score(math.inf, target, dx, dy, dz, pv), i, dx, dy, dz)
            for i, (dx, dy, dz) in enumerate(grid)
        )
        best, best_score, best_i = None, -np.inf, -1
        sup_all, sup_stay = support_hull(pts_all), support_hull(pts_stay)  # hulls made once
        for neg_bound, i, dx, dy, dz in order:
            if -neg_bound < best_score:
                break  # nor any after it: their bounds are no higher
            if -neg_bound == best_score and i > best_i:
                continue  # at most a tie, and later in the grid than the best
            shift = np.array([dx, dy, dz])
            try:
                q, com = self.plan(q0, pos, R, {}, shift)
                m_min = hull_margin(com[:2], sup_all)
                for tg in keys:
                    bound = sway_score(m_min, target, dx, dy, dz, pv)
                    if bound < best_score or (bound == best_score and i > best_i):
                        break
                    q, com = self.plan(q, pos + shift, R, tg)
                    m_min = min(m_min, hull_margin(com[:2], sup_stay))
            except IKError:
                continue
            score = sway_score(m_min, target, dx, dy, dz, pv)
            if score > best_score or (score == best_score and i < best_i):
                best, best_score, best_i = (shift, m_min), score, i
        return best

    def roll_pose(self, q, R, H: float, r: float) -> tuple[float, np.ndarray]:
        """The body's height above the rear pods' ground and its rotation (the heading of
        ``R``, level sideways) when it rolls with the legs held at ``q``, the front pods
        on a top ``H`` above the rear pods' ground: the pitch at which the lowest point
        of the front pods (capsules of radius ``r``) is ``H`` above that of the rear pods
        (bisection)."""
        R0 = level_rotation(R)
        zero = np.zeros(3)

        def low(legs, Rt) -> float:
            return (
                min(
                    min(
                        float(e[2])
                        for e in self.pod_ends_world(x, q[4 * IDX[x] : 4 * IDX[x] + 4], zero, Rt)
                    )
                    for x in legs
                )
                - r
            )

        def gap(th) -> float:
            Rt = tilted(R0, th)
            return low(FRONT, Rt) - low(REAR, Rt) - H

        lo, hi = -math.pi / 3, math.pi / 3
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if gap(mid) < 0 else (lo, mid)
        Rt = tilted(R0, 0.5 * (lo + hi))
        return -low(REAR, Rt), Rt


def _bytes(x) -> bytes:
    return np.asarray(x, dtype=float).tobytes()


def _plan_key(q_base, pos, R, targets, shift, tilt_rad, carried, payload_kg) -> tuple:
    """An exact key of a plan's input (bytes of the arrays, floats by their hex: -0.0 and
    0.0 apart)."""
    tg = tuple(
        (leg, _bytes(p_w), float(elev).hex()) for leg, (p_w, elev) in (targets or {}).items()
    )
    return (
        _bytes(q_base),
        _bytes(pos),
        _bytes(R),
        tg,
        _bytes(shift),
        float(tilt_rad).hex(),
        tuple(carried),
        float(payload_kg).hex(),
    )


def level_rotation(R) -> np.ndarray:
    """The body rotation with ``R``'s heading, level (no pitch, no roll)."""
    h = heading(R)
    return np.array([[h[0], -h[1], 0.0], [h[1], h[0], 0.0], [0.0, 0.0, 1.0]])


def belly_over_edge(rb, pos, R, face_x: float, H: float, n: int = 21) -> float:
    """Least height above the step top of the body's underside (its centre line, a box
    of the config's length and height) at the points that are at or past the step face:
    with the body at (``pos``, ``R``) after a roll forward with its pose kept, what passed
    over the top edge on the way; +inf if no part of the body is past the face."""
    hx, hz = 0.5 * rb.body_length_m, 0.5 * rb.body_height_m
    best = math.inf
    for u in np.linspace(-hx, hx, n):
        p = np.asarray(pos, dtype=float) + R @ np.array([u, 0.0, -hz])
        if p[0] >= face_x:
            best = min(best, float(p[2]) - H)
    return best
