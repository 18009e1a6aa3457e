"""Walking gaits over a step: ``rear_body`` and ``whole_body``.

The gait engine (:class:`WalkingGait`) moves the legs from keyframe to keyframe along
quintic joint trajectories (:mod:`~cricket_batch.trajectory`).  A keyframe is given in
track-tip space - the world position of a leg's track tip and the world pitch of its pod,
or a shift of the body with the standing pods kept where they are - and inverse
kinematics (:func:`~cricket_batch.kinematics.ik_tip_body`) turns it into joint angles.
Before a keyframe is executed the engine predicts the centre of mass there (the config's
mass model at the planned joint angles and body pose) and checks it against the support
polygon of the pods that stay on the ground (:mod:`~cricket_batch.stability`); a keyframe
closer to the polygon's edge than ``gait.stability_margin_m`` ends the trial as
``unstable``.  A keyframe out of the legs' reach or joint range ends it as
``unreachable``.  Before a leg lifts, the body sway (a shift, possibly with a raise, the
standing pods held) is chosen by planning the whole lift ahead: the shift that keeps every
keyframe reachable and maximises the least predicted margin.  The measured margin
(simulated links' CoM against the pods in contact) is recorded at every sample as
``support_margin_m``, and as ``stability_margin_m`` while the gait walks (keyframe moves
and holds; NaN while it rolls), so the trial's ``stability_margin_min_m`` is the least
margin of the walking phases.

Standing legs hold their track tips still while the body moves over them, and reach down
if their pod loses contact (stiff legs on four pods let the body rock across a diagonal
as the centre of mass moves; the pod the load shifts to could hang a few millimetres off
for a while): it is lowered until it touches again
(:meth:`~.gait_motion.Motion.reach_down`), in keyframe moves, holds, waits for contact
and the rear creep.  A pod that has to move along the ground (legs back to home after
the sways) gets free belts: its belt speed follows the pod's own speed at the contact,
so it rolls without traction.

Everything the gaits need to know about the step comes from the robot's own state: the
step height is given (the trial passes the true one, the transition supervisor a sensed
one) and the step face is found with a forward ray cast at half the step height along the
body's centre line, where no part of the robot hangs.  Lengths come from ``[gait]`` in the
config and from the model's dimensions (pod length a4, pod radius h/2).

A gait is a script (a generator) advanced once per simulation step; each phase names
itself in ``ctx.phase``.  A script may be started mid-trial (by the transition
supervisor): its phases test the robot's state, not the clock.

The parts: sensing (:mod:`.gait_sense`: contacts, support, the step face), planning
(:mod:`.gait_plan`: keyframes and sways, pure functions), execution (:mod:`.gait_motion`:
moves, holds, touch-down waits; :class:`~.gait_motion.GaitFailure`) and the step
procedures (:mod:`.gait_steps`).  This module holds the controller (the runner that turns
a GaitFailure into ``failure``) and the two gaits' scripts.
"""

from __future__ import annotations

import math

from ..model.config import LEGS, Config
from ..model.course import flight_refusal
from ..model.stability import MeasuredCoM, support_margin
from . import gait_steps as steps
from .base import Controller, GaitUnavailable
from .gait_motion import GaitFailure, Motion
from .gait_plan import (
    FRONT,
    IDX,
    LIFT_OVERHANG_FRACS,
    REAR,
    LegModel,
    heading,
    nose_up,
    tilted,
    tip_from_ankle,
)
from .gait_sense import PodSense

# the names other modules and tests import from here
__all__ = [
    "FRONT",
    "LIFT_OVERHANG_FRACS",
    "REAR",
    "GaitFailure",
    "RearBody",
    "WalkingGait",
    "WholeBody",
    "tilted",
]


class WalkingGait(Controller):
    """The controller shared by the walking gaits: it owns the parts (``sense``,
    ``model``, ``motion``), runs the gait's :meth:`script` once per step and records the
    walking margins (see the module docstring)."""

    name = "walking"
    phase_after_contact = "climb_front"
    nose_up = staticmethod(nose_up)

    def __init__(self, cfg: Config, step_height_m: float | None):
        super().__init__(cfg)
        if (why := flight_refusal(f"{self.name} gait", cfg)) is not None:
            raise GaitUnavailable(why)
        if step_height_m is None or not step_height_m > 0:
            raise GaitUnavailable(f"gait '{self.name}' needs the step height")
        self.H = float(step_height_m)
        self.g = cfg.gait
        self.r = cfg.robot.track_tip_radius_m
        self.a4 = cfg.robot.dh[3].a_m
        self.sense = PodSense(cfg, self.H)
        self.model = LegModel(cfg)
        self.motion = Motion(cfg, self.sense, self.model)
        self.e_gait0: float | None = None
        self.failure_detail = ""
        self._still_t = -math.inf
        self._script = None

    @property
    def face_x(self) -> float | None:
        return self.sense.face_x

    # ------------------------------------------------------------------ controller API
    def start(self, ctx) -> None:
        self.motion.q_cmd = ctx.robot.q_target.copy()
        ctx.robot.hold(self.motion.q_cmd)
        self.com = MeasuredCoM(ctx.sim)
        self.model.payload_kg = max(0.0, ctx.robot.mass_kg - self._model_mass())
        self._still_t = ctx.t_s  # the runner's stuck window starts with the gait
        self._script = self.script(ctx)

    def update(self, ctx) -> None:
        moving = self.motion.moving
        if ctx.sample_due:  # the measured margin is recorded at the sample rate only
            m = self.measured_margin(ctx)
            ctx.extra["support_margin_m"] = m
            ctx.extra["stability_margin_m"] = m if moving else math.nan
        else:
            self.sense.remember_contacts(ctx)
        if moving:
            self._still_t = ctx.t_s
        self.motion.ahead = None  # set again where the script waits for the next step
        if self._script is None or self.done or self.failure:
            return
        try:
            next(self._script)
        except StopIteration:
            self._script = None
            self.done = True
        except GaitFailure as f:
            self._script = None
            self.failure = f.reason
            if f.detail is not None:
                self.failure_detail = f.detail

    def command_plan(self, ctx, n_max: int):
        """The targets of the move or hold the script is in (:meth:`Motion.plan_ahead`)."""
        return self.motion.plan_ahead(ctx, n_max)

    def finished(self, ctx) -> bool:
        return ctx.phase == "finish"

    def expects_progress(self, ctx) -> bool:
        """Not during leg moves, nor until a whole stuck window of rolling has passed
        since the last one (the runner's window would otherwise span the leg moves)."""
        if self.motion.moving:
            return False
        return ctx.t_s - self._still_t > self.cfg.trial.stuck_window_s

    def gait_energy_j(self, ctx) -> float:
        return ctx.meter.total_j

    def summary(self, ctx) -> dict:
        pm = self.motion.planned_margin_min_m
        return {
            "planned_margin_min_m": float(pm) if math.isfinite(pm) else math.nan,
            "keyframes": int(self.motion.keyframes),
            "sensed_step_x_m": float(self.face_x) if self.face_x is not None else math.nan,
            "failure_detail": self.failure_detail,
            "tip_error_air_max_m": self._track_max(in_contact=False),
            "tip_error_contact_max_m": self._track_max(in_contact=True),
        }

    def _track_max(self, in_contact: bool) -> float:
        """Largest body-frame tip error after a keyframe, for tips in the air (the swing
        phase) or touching (landing, pressed by ``press_m`` into the surface)."""
        errs = [e for _, _, c, e, _ in self.motion.tracking if c == in_contact]
        return float(max(errs)) if errs else math.nan

    def script(self, ctx):  # pragma: no cover - overridden
        yield

    def _model_mass(self) -> float:
        rb = self.cfg.robot
        leg = rb.link1_mass_kg + rb.link2.mass_kg + rb.link3.mass_kg + rb.track_mass_kg
        return rb.body_mass_kg + 4 * leg

    def measured_margin(self, ctx) -> float:
        return support_margin(self.com.world()[:2], self.sense.support_list(ctx, LEGS))

    def sense_step(self, ctx) -> None:
        """Find the step face (``face_x``); GaitFailure ``no_step`` if there is none."""
        self.sense.face_x = self.sense.sense_face(ctx)
        if self.sense.face_x is None:
            raise GaitFailure("no_step")


class RearBody(WalkingGait):
    """Rear-body gait: roll the front legs and body up the step, back up until the rear
    tracks are clear of the step face by ``backup_clearance_m``, lift the rear legs onto
    the step one at a time (left first), then roll on until the robot is on top.

    Phases: ``approach`` (rolling to the step), ``climb_front`` (rolling, front pods
    climbing, until they are on the top and the rear pods reach the face), ``prepare``
    (backing up), ``lift_rl``, ``lift_rr`` (keyframed leg moves, belts braked),
    ``finish`` (rolling).  ``energy_gait_j`` is the energy from the start of the back-up
    to the end."""

    name = "rear_body"

    def script(self, ctx):
        g, sense, motion = self.g, self.sense, self.motion
        v = g.track_speed_m_s
        self.sense_step(ctx)
        if not sense.front_up(ctx):
            if ctx.phase not in ("approach", "climb_front"):
                ctx.phase = "climb_front"
            yield from motion.roll_until(ctx, v, sense.front_up, g.phase_timeout_s)
        ctx.phase = "climb_front"
        yield from motion.roll_until(ctx, v, sense.rear_touching_step, g.phase_timeout_s)
        # ---- back up until the rear pods are clear of the face
        ctx.phase = "prepare"
        self.e_gait0 = ctx.meter.total_j
        face = sense.sense_face(ctx)
        if face is not None:
            sense.face_x = face
        yield from steps.back_up_and_lift_rears(self, ctx)

    def gait_energy_j(self, ctx) -> float:
        e0 = self.e_gait0 if self.e_gait0 is not None else ctx.meter.total_j
        return ctx.meter.total_j - e0


class WholeBody(WalkingGait):
    """Whole-body gait, in the three phases of AIM 2016 with its stepping order.

    1. front legs up (``lift_fr`` then ``lift_fl``): for each, the whole body sways
       back (and sideways, as the support triangle asks) over the three standing pods,
       the leg lifts its pod over the edge and sets its tip on the step top, and the
       body sways forward again;
    2. forward on the step (``forward``): the tracks drive - this gait rolls between its
       leg moves - until the front pods are on the top and the rear pods' front ends are
       ``backup_clearance_m`` short of the face;
    3. rear legs up (``lift_rl`` then ``lift_rr``): the body sways forward over the
       standing pods and each rear pod is set onto the step;
    then ``finish`` rolls on until the robot is on top.  Before phase 1 the robot rolls
    from rest (``approach``) until its front pods are ``approach_gap_m`` short of the
    face.  ``energy_gait_j`` is the trial total."""

    name = "whole_body"
    phase_after_contact = "approach"

    def script(self, ctx):
        g, sense, motion = self.g, self.sense, self.motion
        self.sense_step(ctx)
        if not sense.front_up(ctx):
            ctx.phase = "approach"
            yield from self.approach(ctx)
            for leg in ("fr", "fl"):
                ctx.phase = f"lift_{leg}"
                yield from steps.lift_front_leg(self, ctx, leg)
        ctx.phase = "forward"

        def ready(c):
            return sense.front_up(c, hanging_ok=True) and (
                sense.rear_front_x(c) >= sense.face_x - g.backup_clearance_m
                or sense.rear_touching_step(c)
            )

        # the body clear of the edge for the roll, then roll with the legs held
        yield from steps.raise_for_roll(self, ctx)
        yield from motion.roll_until(ctx, g.track_speed_m_s, ready, g.phase_timeout_s, keep=LEGS)
        yield from motion.wait(ctx, g.settle_time_s)
        # all legs back to their home places (pods rolling along): the sways of phase 1
        # moved them; then back up until the rear pods are clear of the face again
        yield from steps.pods_home(self, ctx, LEGS)
        motion.moving = False
        yield from steps.back_up_and_lift_rears(self, ctx)

    def approach(self, ctx):
        """Front pods down flat on the ground (ankles kept): both their ends support,
        which widens the triangles the front-leg lifts stand on.  Flattening moves the
        tips forward: if the robot is already at the face (started by the transition
        supervisor) it backs up first.  Then roll until the front pods are
        ``approach_gap_m`` short of the face (or touch it)."""
        g, sense, motion = self.g, self.sense, self.motion
        ank, tip = sense.ends(ctx)
        reach = max(self.a4 - float(tip[k, 0] - ank[k, 0]) for k in (IDX["fl"], IDX["fr"]))

        def room(c):
            return sense.front_x(c) + reach <= sense.face_x - g.approach_gap_m

        if not room(ctx):
            yield from motion.roll_until(ctx, -g.backup_speed_m_s, room, g.phase_timeout_s)
            yield from motion.wait(ctx, g.settle_time_s)
        ank, _ = sense.ends(ctx)
        _, R = sense.pose(ctx)
        hv = heading(R)
        flat = {leg: (tip_from_ankle(self.a4, leg, hv, ank[IDX[leg]], 0.0), 0.0) for leg in FRONT}
        yield from motion.keyframe(ctx, flat, support=list(LEGS))

        def near(c):
            return sense.front_x(c) >= sense.face_x - g.approach_gap_m or sense.front_touching(c)

        yield from motion.roll_until(ctx, g.track_speed_m_s, near, g.phase_timeout_s)
        yield from motion.wait(ctx, g.settle_time_s)
