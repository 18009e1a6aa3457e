"""The walking gaits' body and pod moves: tilting, levelling and raising the body,
bringing pods home, retracting the front pods, pushing the body forward and creeping.
Short scripts (generators) over a gait's parts, like the lift procedures of
:mod:`.gait_steps` that use them."""

from __future__ import annotations

import math

import numpy as np

from ..model.config import LEGS
from ..model.kinematics import IKError
from ..model.stability import support_margin
from .gait_plan import (
    FRONT,
    IDX,
    REAR,
    belly_over_edge,
    heading,
    nose_up,
    pivot_shift,
    tip_from_ankle,
)


# ------------------------------------------------------------------ body and pods
def tilt_to(gait, ctx, pitch_rad: float, down: bool, pivot_x_m: float | None = None):
    """Tilt the body down (``down``) or up to ``pitch_rad`` if it is pitched beyond it,
    about a lateral axis through body x ``pivot_x_m`` (default: the rear shoulders),
    every pod kept where it stands; as large a part of the tilt as the legs reach
    (quarters)."""
    sense, motion, rb = gait.sense, gait.motion, gait.cfg.robot
    pos, R = sense.pose(ctx)
    if (nose_up(R) - pitch_rad) * (1 if down else -1) <= 0:
        return True
    yield from motion.touch_down(ctx)
    pos, R = sense.pose(ctx)
    excess = nose_up(R) - pitch_rad
    if excess * (1 if down else -1) <= 0:
        return True
    if pivot_x_m is None:
        pivot_x_m = -rb.shoulder_x_m
    s_rear = np.array([pivot_x_m, 0.0, rb.shoulder_z_m])
    stance = sense.stance(ctx)
    for frac in (1.0, 0.75, 0.5, 0.25):
        tilt = -frac * excess
        shift = pivot_shift(R, s_rear, tilt)
        try:
            q1, com = motion.plan_q(ctx, {}, shift, tilt_rad=tilt)
        except IKError:
            continue
        ok = yield from motion.execute(ctx, q1, sense.margin(ctx, com, stance))
        return ok
    return True


def level_body(gait, ctx):
    """Tilt a body pitched nose-up more than ``level_pitch_deg`` down to it, about its
    rear shoulders (:func:`tilt_to`)."""
    ok = yield from tilt_to(gait, ctx, math.radians(gait.g.level_pitch_deg), down=True)
    return ok


def raise_front(gait, ctx):
    """Before a front lift: tilt the body nose-up about its rear shoulders until the
    front shoulders are ``front_shoulder_over_step_m`` above the step top (if they are
    lower): the lifting leg then reaches over the edge the same way at every height."""
    rb = gait.cfg.robot
    pos, R = gait.sense.pose(ctx)
    s_front = pos + R @ np.array([rb.shoulder_x_m, 0.0, rb.shoulder_z_m])
    s_rear = pos + R @ np.array([-rb.shoulder_x_m, 0.0, rb.shoulder_z_m])
    z_goal = gait.H + gait.g.front_shoulder_over_step_m
    span = float(np.linalg.norm(s_front - s_rear))
    dz = z_goal - float(s_rear[2])
    if s_front[2] >= z_goal or abs(dz) >= span:
        return True
    ok = yield from tilt_to(gait, ctx, math.asin(dz / span), down=False)
    return ok


def raise_for_roll(gait, ctx):
    """Before whole_body's roll forward over the step's edge with the legs held (until
    the rear pods' front ends are ``backup_clearance_m`` short of the face): the body's
    pose in that roll is planned (:meth:`~.gait_plan.LegModel.roll_pose`: front pods on
    the top, rear pods on the ground); if its underside would come within ``near_m`` of
    the edge (:func:`~.gait_plan.belly_over_edge`; a body pitched nose-up lowers its
    belly onto the edge as it comes forward), the body is first raised until it would
    pass ``lift_clearance_m`` over it (a swinging pod's clearance), every pod kept where
    it stands; as large a part of the raise as the legs reach (quarters)."""
    g, sense, motion, model = gait.g, gait.sense, gait.motion, gait.model
    _, R = sense.pose(ctx)
    z, R_roll = model.roll_pose(motion.q_cmd, R, gait.H, gait.r)
    q = motion.q_cmd
    ankles = [
        model.pod_ends_world(x, q[4 * IDX[x] : 4 * IDX[x] + 4], np.zeros(3), R_roll)[0]
        for x in REAR
    ]
    rear_x = max(float(a[0]) for a in ankles)  # the rear ankle caps' centres, from the body
    x_end = sense.face_x - g.backup_clearance_m - gait.r - rear_x
    clear = belly_over_edge(gait.cfg.robot, np.array([x_end, 0.0, z]), R_roll, sense.face_x, gait.H)
    if clear >= g.near_m:
        return True
    yield from motion.touch_down(ctx)
    stance = sense.stance(ctx)
    for frac in (1.0, 0.75, 0.5, 0.25):
        shift = (0.0, 0.0, frac * (g.lift_clearance_m - clear))
        try:
            q1, com = motion.plan_q(ctx, {}, shift)
        except IKError:
            continue
        ok = yield from motion.execute(ctx, q1, sense.margin(ctx, com, stance))
        return ok
    return True


def pods_home(gait, ctx, legs):
    """Bring ``legs`` back to their home joint angles while their pods stand on the
    ground, rolling along with free belts (body kept); sideways the pods slide."""
    sense, motion = gait.sense, gait.motion
    yield from motion.touch_down(ctx)
    q1 = motion.q_cmd.copy()
    for leg in legs:
        k = IDX[leg]
        q1[4 * k : 4 * k + 4] = ctx.robot.home_q[4 * k : 4 * k + 4]
    pos, R = sense.pose(ctx)
    margin = sense.margin(ctx, gait.model.com(q1, pos, R), sense.stance(ctx))
    ok = yield from motion.execute(ctx, q1, margin, free=tuple(legs))
    return ok


def plan_retract(gait, ctx, dx_m: float):
    """Joint angles, predicted CoM and support offsets (leg -> xy) of rolling both front
    pods ``dx_m`` back along the top (free belts, body kept): their ankle ends - where
    they stand - come back under the centre of mass, pitched down to at most
    ``front_retract_pitch_deg`` so the tips stay clear of the shoulders' yaw axes, and
    pressed ``press_m`` into the top (a pod rolling back unpressed lifted off for 0.2 s
    at 3.8h: the robot stood on three pods).  None if the legs cannot reach."""
    sense = gait.sense
    _, R = sense.pose(ctx)
    hv = heading(R)
    ank, _ = sense.ends(ctx)
    e_max = math.radians(gait.g.front_retract_pitch_deg)
    targets = {}
    for leg in FRONT:
        e = min(sense.elevation_world(ctx, leg), e_max)
        side = sense.side_offset(ctx, leg)
        down = np.array([0.0, 0.0, gait.g.press_m])  # pressed: the pod keeps its load
        tip = tip_from_ankle(gait.a4, leg, hv, ank[IDX[leg]] - dx_m * hv - down, e, side)
        targets[leg] = (tip, e)
    try:
        q1, com = gait.motion.plan_q(ctx, targets)
    except IKError:
        return None
    return q1, com, {leg: -dx_m * hv[:2] for leg in FRONT}


def retract_front(gait, ctx, plan):
    """Execute a :func:`plan_retract` plan (its margin over the moved support)."""
    q1, com, moved = plan
    margin = support_margin(com[:2], gait.sense.support_moved(ctx, LEGS, moved))
    ok = yield from gait.motion.execute(ctx, q1, margin, free=FRONT)
    return ok


def plan_push(gait, ctx, dx_m: float, dz_m: float = 0.0):
    """The joint angles and predicted CoM of raising the body ``dz_m`` (every pod kept
    where it stands), then moving it ``dx_m`` forward along its heading over the rear
    pods (they stay where they stand, the rear legs stretch back), the front legs held:
    their pods roll along the top with the body (free belts).  Returns (raise angles,
    push angles, CoM, support offsets leg -> xy, body shift); None if the legs cannot
    reach.  The rear pod that lifts next then starts further behind its shoulder, and
    the CoM comes forward over the other rear pod's support.  A standing leg keeps its
    tip and its pod's pitch: a rear pod on the step, resting on its front (ankle) end on
    the edge, swings round its tip as the leg's yaw turns, and its support slides along
    the edge with that end (measured: 3 cm for a 0.18 rad turn): the offsets carry it."""
    sense, model = gait.sense, gait.model
    pos, R = sense.pose(ctx)
    rise = np.array([0.0, 0.0, dz_m])
    fwd = dx_m * heading(R)
    try:
        q_up, _ = model.plan(gait.motion.q_cmd, pos, R, {}, rise)
        q1, com = model.plan(q_up, pos + rise, R, {}, fwd, carried=FRONT)
    except IKError:
        return None
    moved = {leg: fwd[:2] for leg in FRONT}
    for leg in REAR:
        if sense.on_step(ctx, leg):
            k = IDX[leg]
            a0, _ = model.pod_ends_world(leg, q_up[4 * k : 4 * k + 4], pos + rise, R)
            a1, _ = model.pod_ends_world(leg, q1[4 * k : 4 * k + 4], pos + rise + fwd, R)
            moved[leg] = (a1 - a0)[:2]
    return q_up, q1, com, moved, rise + fwd


def push_body(gait, ctx, plan):
    """Execute a :func:`plan_push` plan: the raise (if any), then the push planned again
    from where the raise left the body (its margin over the moved support)."""
    sense, motion = gait.sense, gait.motion
    shift = plan[4]
    dz = float(shift[2])
    dx = float(np.hypot(shift[0], shift[1]))
    if dz > 0:
        try:
            q_up, com = motion.plan_q(ctx, {}, (0.0, 0.0, dz))
        except IKError:
            return False
        yield from motion.execute(ctx, q_up, sense.margin(ctx, com, sense.stance(ctx)))
        yield from motion.touch_down(ctx)
    again = plan_push(gait, ctx, dx)
    if again is None:
        return False
    _, q1, com, moved, _ = again
    margin = support_margin(com[:2], sense.support_moved(ctx, LEGS, moved))
    ok = yield from motion.execute(ctx, q1, margin, free=FRONT)
    yield from motion.touch_down(ctx)
    return ok


# ------------------------------------------------------------------ rolling pieces
def creep_forward(gait, ctx, leg: str, dx_m: float):
    """Drive all tracks forward (legs held) until the body has moved ``dx_m`` along its
    heading, or ``leg``'s pod (still on the ground) touches the face (its front end stops
    5 mm short of the face if the front cap clears the top).  The other rear pod, resting
    on the step edge, slides over it: its support stays at the edge while the body, the
    centre of mass and the front pods come forward, which turns the diagonal of the
    support triangle ``leg``'s lift stands on (that pod's edge contact to the opposite
    front pod) away from the centre of mass."""
    g, sense, r, H = gait.g, gait.sense, gait.r, gait.H
    pos0, R = sense.pose(ctx)
    hv = heading(R)
    k = IDX[leg]

    def there(c) -> bool:
        pos, _ = sense.pose(c)
        face_x = sense.face_x
        if face_x is not None:
            ank, _ = sense.ends(c)
            front = ank[k, 0] + r
            if ank[k, 2] - r > H + g.near_m:
                # its front cap clears the top: stop short of hanging over the face
                if front >= face_x - g.near_m:
                    return True
            else:
                # its front cap comes within near_m of the step (face or top edge), or
                # the pod touches it: stop before the edge pushes the pod up
                dxe = max(0.0, face_x - float(ank[k, 0]))
                dze = max(0.0, float(ank[k, 2]) - H)
                if math.hypot(dxe, dze) <= r + g.near_m or any(
                    float(p[0]) >= face_x - 0.003 for p in sense.pod_contacts(c)[leg]
                ):
                    return True
        return float((pos - pos0) @ hv) >= dx_m

    yield from gait.motion.roll_until(ctx, g.backup_speed_m_s, there, g.phase_timeout_s, keep=LEGS)
    yield from gait.motion.wait(ctx, g.settle_time_s, keep=False)
    return True
