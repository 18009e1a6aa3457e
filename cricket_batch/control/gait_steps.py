"""The walking gaits' step procedures: lifting a pod onto the step and the common last
phase (the body and pod moves they use: :mod:`.gait_body`).  Each is a short
script (a generator) over a gait's parts: ``gait.sense`` (:mod:`.gait_sense`),
``gait.model`` (:mod:`.gait_plan`, pure) and ``gait.motion`` (:mod:`.gait_motion`).  A
step that cannot be made raises :class:`~.gait_motion.GaitFailure`."""

from __future__ import annotations

import math

import numpy as np

from ..model.config import LEGS
from ..model.kinematics import IKError
from .gait_body import (  # noqa: F401  (the body moves stay importable from here)
    creep_forward,
    level_body,
    plan_push,
    plan_retract,
    pods_home,
    push_body,
    raise_for_roll,
    raise_front,
    retract_front,
    tilt_to,
)
from .gait_motion import GaitFailure
from .gait_plan import (
    FRONT,
    IDX,
    LIFT_OVERHANG_FRACS,
    heading,
    step_clearance,
    step_on_keyframes,
    sway_grid,
    via_targets,
)

VIA_COUNTS = (2, 3, 4, 6)  # a swing move that would graze the step: split into this many
PUSH_FRACS = (0.25, 0.5, 0.75, 1.0)  # a push's lengths, in parts of rear_push_m
PUSH_ROUNDS = 3  # a rear lift still short of margin after a push: push again, this often at most


# ------------------------------------------------------------------ lift planning
def lift_keyframes(gait, ctx, leg: str, overhang_m: float, steep=False, on_line=True) -> list[dict]:
    """The keyframes of :func:`~.gait_plan.step_on_keyframes` for ``leg`` now; sideways,
    the swinging pod goes back to its home place (body frame): sways and drift may have
    moved it in or out.  A rear pod's tip goes onto its home line (``on_line``: its side
    offset from the ankle, b4 along the ankle axis, kept) or in line with its ankle."""
    sense, k = gait.sense, IDX[leg]
    ank, tip = sense.ends(ctx)
    lead, trail = (tip[k], ank[k]) if leg in FRONT else (ank[k], tip[k])
    pos, R = sense.pose(ctx)
    home_tip, _ = gait.model.leg_body(leg, ctx.robot.home_q[4 * k : 4 * k + 4])
    hv = heading(R)
    a = pos + R @ np.array([0.0, home_tip[1], 0.0])  # on the home side line of the tip
    y_home = float(a[1]) + (float(lead[0]) - float(a[0])) * float(hv[1]) / float(hv[0])
    y_lead = y_home + (float(lead[1]) - float(tip[k, 1]))  # lead vs tip offset
    side = None if leg in FRONT or not on_line else sense.side_offset(ctx, leg)
    return step_on_keyframes(
        gait.g, gait.H, gait.r, gait.a4, leg, lead, trail, hv, y_lead,
        sense.face_x, overhang_m, steep, side,
    )  # fmt: skip


def lift_options(gait, ctx, leg: str, overhang_m: float) -> list[list[dict]]:
    """The keyframe sets a lift chooses from (:func:`pick_option`), in order: the full
    overhang, then shorter ones (:data:`~.gait_plan.LIFT_OVERHANG_FRACS`); then the same
    again with a front pod's steep raise, or with a rear pod's tip in line with its
    ankle."""
    styles = ((False, True), (True, True)) if leg in FRONT else ((False, True), (False, False))
    return [
        lift_keyframes(gait, ctx, leg, f * overhang_m, steep=st, on_line=ol)
        for st, ol in styles
        for f in LIFT_OVERHANG_FRACS
    ]


def best_lift_shift(
    gait, ctx, leg, keys, prefer, n=9, lateral=True, q_base=None, moved=None, body_shift=None
):
    """The body shift (horizontally within ``sway_m``, up by 0, half or all of
    ``body_raise_m``) before a leg's keyframes ``keys`` that keeps every keyframe
    reachable and brings their least predicted margin over the other three pods to
    ``sway_target_margin_m`` (or as close as it gets); among shifts that reach the
    target, the one furthest along ``prefer``.  Returns (shift, least margin), or None
    when no shift makes the keyframes reachable.  ``q_base`` and ``moved`` plan from
    other joint angles than the commanded ones, with the pods of ``moved`` (leg -> xy
    offset) displaced, and the body translated by ``body_shift``: a lift after a planned
    move."""
    g, sense = gait.g, gait.sense
    moved = moved or {}
    pts_stay = sense.support_moved(ctx, [x for x in LEGS if x != leg], moved)
    pts_all = sense.support_moved(ctx, sense.stance(ctx), moved)
    pos, R = sense.pose(ctx)
    if body_shift is not None:
        pos = pos + np.asarray(body_shift, dtype=float)
    q0 = gait.motion.q_cmd if q_base is None else q_base
    grid = sway_grid(g.sway_m, n, lateral, g.body_raise_m)
    return gait.model.best_sway(
        q0, pos, R, keys, pts_stay, pts_all, prefer, grid, g.sway_target_margin_m
    )


def pick_option(gait, ctx, leg, options, prefer, lateral, q_base=None, moved=None, body_shift=None):
    """(index, (shift, least margin)) of the keyframe set of ``options`` a lift uses: the
    first that some sway (:func:`best_lift_shift`) reaches with at least the stability
    margin, else the reachable one with the largest margin; None if no sway reaches
    any."""
    best = None
    for j0, keys in enumerate(options):
        found = best_lift_shift(
            gait, ctx, leg, keys, prefer, lateral=lateral, q_base=q_base, moved=moved,
            body_shift=body_shift,
        )  # fmt: skip
        if found is None:
            continue
        if found[1] >= gait.g.stability_margin_m:
            return j0, found
        if best is None or found[1] > best[1][1]:
            best = (j0, found)
    return best


def _first_reachable(gait, ctx, leg, options, prefer, lateral):
    """:func:`pick_option`, or GaitFailure ``unreachable`` if no sway reaches any."""
    picked = pick_option(gait, ctx, leg, options, prefer, lateral)
    if picked is None:
        raise GaitFailure("unreachable", f"{ctx.phase}: no body shift within sway_m reaches")
    return picked


def _plan_lift_key(gait, ctx, leg, options, j, i, prefer, lateral):
    """Plan keyframe ``i`` of the lift, from option ``j`` on (the first that reaches);
    if it is out of reach or below the margin (the body did not end where the sway
    planned: compliant legs, braked pods creeping under load), sway again for the rest of
    the keyframes, of option ``j`` or a later one (:func:`pick_option`).  Returns
    (option used, (q1, margin))."""
    motion, stop = gait.motion, gait.g.stability_margin_m
    support = list(LEGS) if i == len(options[0]) - 1 else None
    planned, err = None, None
    for jj in range(j, len(options)):
        try:
            planned = motion.plan(ctx, options[jj][i], support=support)
            j = jj
            break
        except IKError as exc:
            err = exc
    if planned is None or planned[1] < stop:
        planned = None
        rest = [keys[i:] for keys in options[j:]]
        again = pick_option(gait, ctx, leg, rest, prefer, lateral)
        if again is not None and again[1][1] >= stop:
            j += again[0]
            yield from motion.sway(ctx, again[1][0])
            try:
                planned = motion.plan(ctx, options[j][i], support=support)
            except IKError as exc:
                err = exc
    if planned is None:
        reason = "unreachable" if err is not None else "unstable"
        raise GaitFailure(reason, f"{ctx.phase}: {err or 'no sway keeps the margin'}")
    return j, planned


def swing_vias(gait, ctx, leg: str, target: dict, q1, split=False) -> list[dict]:
    """The targets a lift keyframe (``target``, planned as ``q1``) passes through first
    so that the swinging pod keeps clear of the step block: a keyframe moves along a
    straight joint-space line, along which the pod can swing into the face (a flat
    front pod raised at a tall step bulges forward).  If the direct move's least
    :meth:`~.gait_plan.LegModel.path_clearance` falls below ``near_m`` (or the clearance
    at its ends, if less), it is split (:data:`VIA_COUNTS`) along straight lines of the
    pod's leading end (:func:`~.gait_plan.via_targets`); the fewest pieces that are
    reachable and clear win.  [] if the direct move is clear or no split clears it.
    ``split``: split even if the direct move is clear (at least in two)."""
    sense, model = gait.sense, gait.model
    pos, R = sense.pose(ctx)
    q0, k = gait.motion.q_cmd, IDX[leg]
    step = (sense.face_x, gait.H, gait.r)
    ank, tip = sense.ends(ctx)
    tol = min(
        gait.g.near_m,
        step_clearance(ank[k], tip[k], *step),
        model.path_clearance(leg, q1, q1, pos, R, step, n=1),
    )
    if not split and model.path_clearance(leg, q0, q1, pos, R, step) >= tol - 1e-9:
        return []
    start = (tip[k], sense.elevation_world(ctx, leg))
    for n in VIA_COUNTS:
        subs = via_targets(gait.a4, leg, heading(R), start, target[leg], n)
        q = q0
        try:
            for tg in subs:
                qn, _ = model.plan(q, pos, R, tg)
                if model.path_clearance(leg, q, qn, pos, R, step) < tol - 1e-9:
                    raise IKError("grazes the step")
                q = qn
        except IKError:
            continue
        return subs[:-1]
    return []


# ------------------------------------------------------------------ lifts
def lift_leg(gait, ctx, leg: str, overhang_m: float, prefer, sway_back=True, lateral=True):
    """Set ``leg``'s pod onto the step (:func:`lift_keyframes`): sway the body (the best
    shift for the keyframes), move the leg through them, then (``sway_back``) shift the
    body back as far as the legs reach.  First every pod is brought into contact
    (touch-down).  If no sway makes the keyframes reachable with ``overhang_m``, or a
    keyframe turns out of reach once the body has moved, shorter overhangs (3/4, 1/2)
    are tried."""
    motion = gait.motion
    yield from motion.touch_down(ctx)
    options = lift_options(gait, ctx, leg, overhang_m)
    j, (shift, m_min) = _first_reachable(gait, ctx, leg, options, prefer, lateral)
    if m_min < gait.g.stability_margin_m:
        motion.planned_margin_min_m = min(motion.planned_margin_min_m, m_min)
        raise GaitFailure("unstable", f"{ctx.phase}: best sway leaves margin {m_min:.4f} m")
    if np.any(shift):
        yield from motion.sway(ctx, shift)
    ok, last = True, len(options[0]) - 1
    for i in range(last + 1):
        j, planned = yield from _plan_lift_key(gait, ctx, leg, options, j, i, prefer, lateral)
        # a front pod's raise (the move that grazes the face of a tall step) is split at
        # every height: the same pieces whatever the step
        split = i == 0 and leg in FRONT
        vias = swing_vias(gait, ctx, leg, options[j][i], planned[0], split) if i < last else []
        for tg in vias:  # the pod is in the air: no settle between the pieces
            yield from motion.keyframe(ctx, tg, settle_s=0.0)
        if vias:  # plan the keyframe again from where the pieces left the body
            j, planned = yield from _plan_lift_key(gait, ctx, leg, options, j, i, prefer, lateral)
        ok = yield from motion.execute(ctx, *planned)
    if sway_back:
        ok = yield from motion.unsway(ctx)
    return ok


def lift_front_leg(gait, ctx, leg: str):
    """Put a front pod's tip ``stride_m`` onto the step top, swaying the body back over
    the other pods, and forward again after."""
    if gait.g.front_shoulder_over_step_m > 0:
        yield from raise_front(gait, ctx)
    ok = yield from lift_leg(gait, ctx, leg, gait.g.stride_m, prefer=(-1.0, 0.0))
    return ok


def _rear_lift_margin(gait, c, leg, q_base=None, moved=None, body_shift=None) -> float:
    """The margin of a rear lift as :func:`lift_leg` will make it (:func:`pick_option`
    over its keyframe sets)."""
    options = lift_options(gait, c, leg, gait.g.rear_on_step_m)
    picked = pick_option(gait, c, leg, options, (1.0, 0.0), False, q_base, moved, body_shift)
    return -math.inf if picked is None else float(picked[1][1])


def _best_retract(gait, ctx, leg, need, always=False):
    """The front retract (in quarters of ``front_retract_m``) before a rear lift: the
    shortest whose planned lift keeps ``need``, else the one keeping the largest margin.
    Returns (plan or None, the lift's planned margin with it); None if the lift keeps
    ``need`` without one (``always``: none is made only if no retract keeps ``need`` nor
    improves on none)."""
    m_best, best = _rear_lift_margin(gait, ctx, leg), None
    if m_best >= need and not always:
        return None, m_best
    for frac in (0.25, 0.5, 0.75, 1.0):
        plan = plan_retract(gait, ctx, frac * gait.g.front_retract_m)
        if plan is None:
            continue
        m = _rear_lift_margin(gait, ctx, leg, q_base=plan[0], moved=plan[2])
        if m >= need:
            return plan, m
        if m > m_best + 1e-3:
            m_best, best = m, plan
    return best, m_best


def _best_push(gait, ctx, leg):
    """The body push before a rear lift (:func:`plan_push`: a raise by 0, half or all of
    ``rear_push_raise_m``, then forward by :data:`PUSH_FRACS` of ``rear_push_m``) whose
    planned lift keeps the largest margin (of near-equal ones, within 1 mm, the shortest
    and lowest).  Not the shortest that keeps the threshold: the legs' compliance leaves
    the body 1-2 cm short of a push, and the lift's margin 1-3 cm below the planned one
    (measured at 4.5h), so the push that plans the most is the one that keeps enough.
    Returns (plan or None, its margin)."""
    g = gait.g
    best, m_best = None, -math.inf
    for frac in PUSH_FRACS:
        for rise in (0.0, 0.5, 1.0):
            plan = plan_push(gait, ctx, frac * g.rear_push_m, rise * g.rear_push_raise_m)
            if plan is None:
                continue
            m = _rear_lift_margin(gait, ctx, leg, plan[1], plan[3], plan[4])
            if m > m_best + 1e-3:
                m_best, best = m, plan
    return best, m_best


def lift_rear_leg(gait, ctx, leg: str):
    """Put a rear pod's front end ``rear_on_step_m`` onto the step top, swaying the body
    forward over the other pods.  If the best sway would leave less than the stability
    margin + ``retract_below_extra_m``: the body is levelled; for the second rear pod
    (the other one on the step), all tracks drive forward by up to ``rear_creep_m``
    (:func:`creep_forward`); if it still would, the front pods roll back by up to
    ``front_retract_m``.  The second rear lift rolls the front pods back at every step
    height (the shortest quarter that keeps that margin): one keyframe sequence for every
    height.  Where the lift's planned margin (retracted or not) is below the stability
    margin, so that it could not be made at all, and moving the body forward over the
    rear pods plans a larger one (:func:`_best_push`), that push is made instead of the
    retract, and again (with the retract tried after each) while the lift is short of the
    stability margin + ``retract_below_extra_m``, at most :data:`PUSH_ROUNDS` times: a
    planned margin test, as the retract's, not a height."""
    g, sense, motion = gait.g, gait.sense, gait.motion
    need = g.stability_margin_m + g.retract_below_extra_m

    def short(c) -> bool:
        return _rear_lift_margin(gait, c, leg) < need

    other = "rr" if leg == "rl" else "rl"
    yield from motion.touch_down(ctx)  # a pod just set down may hang a little
    if short(ctx):
        # a body pitched steeply nose-up (tall steps) carries its CoM back and its rear
        # shoulders low: level it first
        yield from level_body(gait, ctx)
    if g.rear_creep_m > 0 and sense.on_step(ctx, other) and short(ctx):
        yield from creep_forward(gait, ctx, leg, g.rear_creep_m)
    best, m = None, math.inf
    if g.front_retract_m > 0:
        yield from motion.touch_down(ctx)
        # the second rear lift (the other rear pod on the step) retracts at every height
        best, m = _best_retract(gait, ctx, leg, need, always=sense.on_step(ctx, other))
    elif g.rear_push_m > 0:
        m = _rear_lift_margin(gait, ctx, leg)
    # the push only where the lift could not be made at all (its planned margin short of
    # the stability margin); then again while it is short of the threshold
    rounds = PUSH_ROUNDS if g.rear_push_m > 0 and m < g.stability_margin_m else 0
    for _ in range(rounds):
        if m >= need:
            break
        # still short: the body forward over the rear pods instead, if that plans more;
        # again from where it ended (the legs' compliance leaves the body short of it)
        push, m_push = _best_push(gait, ctx, leg)
        if push is None or m_push <= m + 1e-3:
            break
        yield from push_body(gait, ctx, push)
        best, m = None, _rear_lift_margin(gait, ctx, leg)
        if m < need and g.front_retract_m > 0:
            # the front pods back under the body, now that it stands higher
            best, m = _best_retract(gait, ctx, leg, need)
            if best is not None:
                yield from retract_front(gait, ctx, best)
                best, m = None, _rear_lift_margin(gait, ctx, leg)
    if best is not None:
        yield from retract_front(gait, ctx, best)
    ok = yield from lift_leg(
        gait, ctx, leg, g.rear_on_step_m, prefer=(1.0, 0.0), sway_back=False, lateral=False
    )
    return ok


def back_up_and_lift_rears(gait, ctx):
    """The gaits' common last phase: back up until the rear pods' front ends are
    ``backup_clearance_m`` behind the step face, lift the rear legs onto the step (left
    first), then roll on until the judge ends the trial."""
    g, sense, motion = gait.g, gait.sense, gait.motion

    def clear(c):
        return sense.rear_front_x(c) <= sense.face_x - g.backup_clearance_m

    yield from motion.roll_until(ctx, -g.backup_speed_m_s, clear, g.phase_timeout_s)
    yield from motion.wait(ctx, g.settle_time_s)
    for leg in ("rl", "rr"):
        ctx.phase = f"lift_{leg}"
        yield from lift_rear_leg(gait, ctx, leg)
    ctx.phase = "finish"
    motion.moving = False
    while True:
        ctx.set_belts(g.track_speed_m_s)
        motion.ahead = ("open", False)
        yield
