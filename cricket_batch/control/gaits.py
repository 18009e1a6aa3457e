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
for a while): it is lowered until it touches again (:meth:`WalkingGait._reach_down`), in
keyframe moves, holds, waits for contact and the rear creep.  A pod that has
to move along the ground (legs back to home after the sways) gets free belts: its belt
speed follows the pod's own speed at the contact, so it rolls without traction.

Everything the gaits need to know about the step comes from the robot's own state: the
step height is given (the trial passes the true one, the transition supervisor a sensed
one) and the step face is found with a forward ray cast at half the step height along the
body's centre line, where no part of the robot hangs.  Lengths come from ``[gait]`` in the
config and from the model's dimensions (pod length a4, pod radius h/2).

A gait is a script (a generator) advanced once per simulation step; each phase names
itself in ``ctx.phase``.  A script may be started mid-trial (by the transition
supervisor): its phases test the robot's state, not the clock.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.config import LEGS, Config
from ..model.kinematics import IKError, ik_tip_body, joint_limits, leg_base_transform, leg_frames
from ..model.stability import MeasuredCoM, com_body_model, pod_support_points, support_margin
from .base import Controller, GaitUnavailable
from .trajectory import Quintic

FRONT = ("fl", "fr")
LIFT_OVERHANG_FRACS = (1.0, 0.75, 0.5)  # a lift's overhang, shortened if out of reach
REAR = ("rl", "rr")
_IDX = {leg: k for k, leg in enumerate(LEGS)}
_FWD = {"fl": 1.0, "fr": 1.0, "rl": -1.0, "rr": -1.0}  # which way a pod's tip points


def tilted(R, tilt_rad: float) -> np.ndarray:
    """Body rotation ``R`` pitched a further ``tilt_rad`` nose-up about the body's
    horizontal lateral axis (Rodrigues)."""
    h = np.array([R[0, 0], R[1, 0], 0.0])
    h /= np.linalg.norm(h)
    axis = np.array([h[1], -h[0], 0.0])  # right-hand: x -> +z is a rotation about -y
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    c, s = math.cos(tilt_rad), math.sin(tilt_rad)
    return (np.eye(3) + s * K + (1 - c) * K @ K) @ R


def _wrap_near(q, ref):
    return ref + (np.asarray(q) - ref + math.pi) % (2 * math.pi) - math.pi


class WalkingGait(Controller):
    """Keyframe engine shared by the walking gaits (see the module docstring)."""

    name = "walking"
    phase_after_contact = "climb_front"

    def __init__(self, cfg: Config, step_height_m: float | None):
        super().__init__(cfg)
        if step_height_m is None or not step_height_m > 0:
            raise GaitUnavailable(f"gait '{self.name}' needs the step height")
        self.H = float(step_height_m)
        self.g = cfg.gait
        rb = cfg.robot
        self.r = rb.track_tip_radius_m
        self.a4 = rb.dh[3].a_m
        self.limits = {leg: joint_limits(rb, leg) for leg in LEGS}
        self.moving = False
        self.face_x: float | None = None
        self.planned_margin_min_m = math.inf
        self.e_gait0: float | None = None
        self.keyframes = 0
        self.ik_error_max_m = 0.0
        self.failure_detail = ""
        self._still_t = -math.inf
        self.sway_offset = np.zeros(3)
        self._pending: dict = {}
        self._contact_mem: dict = {}
        self._slot: dict | None = None  # pod link -> leg
        self._step_cache: dict = {}  # name -> (engine step, value): read once per step
        self._reach: dict = {}  # standing leg -> [lost since (s) or None, lowered (m)]
        self._reach_t = 0.0
        self._reach_base = None
        self.tracking: list[tuple[str, str, bool, float, float]] = []
        self._script = None

    # ------------------------------------------------------------------ controller API
    def start(self, ctx) -> None:
        self.q_cmd = ctx.robot.q_target.copy()
        ctx.robot.hold(self.q_cmd)
        self.com = MeasuredCoM(ctx.sim)
        self.payload_kg = max(0.0, ctx.robot.mass_kg - self._model_mass())
        self._still_t = ctx.t_s  # the runner's stuck window starts with the gait
        self._script = self.script(ctx)

    def update(self, ctx) -> None:
        if ctx.sample_due:  # the measured margin is recorded at the sample rate only
            m = self.measured_margin(ctx)
            ctx.extra["support_margin_m"] = m
            ctx.extra["stability_margin_m"] = m if self.moving else math.nan
        else:
            self._remember_contacts(ctx)
        if self.moving:
            self._still_t = ctx.t_s
        if self._script is None or self.done or self.failure:
            return
        try:
            next(self._script)
        except StopIteration:
            self._script = None
            self.done = True

    def finished(self, ctx) -> bool:
        return ctx.phase == "finish"

    def expects_progress(self, ctx) -> bool:
        """Not during leg moves, nor until a whole stuck window of rolling has passed
        since the last one (the runner's window would otherwise span the leg moves)."""
        if self.moving:
            return False
        return ctx.t_s - self._still_t > self.cfg.trial.stuck_window_s

    def gait_energy_j(self, ctx) -> float:
        return ctx.meter.total_j

    def summary(self, ctx) -> dict:
        pm = self.planned_margin_min_m
        return {
            "planned_margin_min_m": float(pm) if math.isfinite(pm) else math.nan,
            "keyframes": int(self.keyframes),
            "sensed_step_x_m": float(self.face_x) if self.face_x is not None else math.nan,
            "failure_detail": self.failure_detail,
            "tip_error_air_max_m": self._track_max(in_contact=False),
            "tip_error_contact_max_m": self._track_max(in_contact=True),
        }

    def _track_max(self, in_contact: bool) -> float:
        """Largest body-frame tip error after a keyframe, for tips in the air (the swing
        phase) or touching (landing, pressed by ``press_m`` into the surface)."""
        errs = [e for _, _, c, e, _ in self.tracking if c == in_contact]
        return float(max(errs)) if errs else math.nan

    def script(self, ctx):  # pragma: no cover - overridden
        yield

    # ------------------------------------------------------------------ state
    def _model_mass(self) -> float:
        rb = self.cfg.robot
        leg = rb.link1_mass_kg + rb.link2.mass_kg + rb.link3.mass_kg + rb.track_mass_kg
        return rb.body_mass_kg + 4 * leg

    def pose(self, ctx):
        pos, orn = ctx.sim.body_pose()
        return pos, ctx.sim.rotation(orn)

    @staticmethod
    def nose_up(R) -> float:
        return math.atan2(R[2, 0], math.hypot(R[0, 0], R[1, 0]))

    def ends(self, ctx) -> tuple[np.ndarray, np.ndarray]:
        """World centres of each pod's ankle (frame 4) and tip (frame 5) caps (4x3 each).
        Read once per simulation step (the state does not change within one)."""
        hit = self._step_cache.get("ends")
        if hit is not None and hit[0] == ctx.sim.steps:
            return hit[1]
        rob = ctx.robot
        both = np.array(ctx.sim.link_positions(rob.pod_links + rob.tip_links))
        both.flags.writeable = False  # shared by every caller within the step
        out = (both[:4], both[4:])
        self._step_cache["ends"] = (ctx.sim.steps, out)
        return out

    def pod_contacts(self, ctx) -> dict[str, list[np.ndarray]]:
        """Contact points (world) of each pod with the world, read once per step."""
        hit = self._step_cache.get("contacts")
        if hit is not None and hit[0] == ctx.sim.steps:
            return hit[1]
        out = self._read_pod_contacts(ctx)
        self._step_cache["contacts"] = (ctx.sim.steps, out)
        return out

    def _read_pod_contacts(self, ctx) -> dict[str, list[np.ndarray]]:
        slot = self._slot
        if slot is None:
            slot = self._slot = dict(zip(ctx.robot.pod_links, LEGS, strict=True))
        out: dict[str, list[np.ndarray]] = {leg: [] for leg in LEGS}
        for c in ctx.sim.contacts():
            if c.link in slot and c.other_body != ctx.sim.robot:
                out[slot[c.link]].append(np.asarray(c.position_m))
        return out

    def _remember_contacts(self, ctx) -> None:
        """Refresh the contact memory of :meth:`support_points` for every pod (what a
        :meth:`support_points` call over all legs does, without the polygon)."""
        cps = self.pod_contacts(ctx)
        if not any(cps.values()):
            return
        ank, tip = self.ends(ctx)
        both = np.stack([ank, tip], axis=1)  # pod k's ends: both[k]
        for leg in LEGS:
            if cps[leg]:
                self._contact_mem[leg] = (ctx.t_s, cps[leg], both[_IDX[leg]])

    def support_points(self, ctx, legs) -> np.ndarray:
        """Ground points of the pods of ``legs`` in contact.  A pod that lost contact
        less than ``gait.contact_memory_s`` ago without moving (its ends by less than
        ``gait.contact_memory_move_m``) still counts with its last contacts: a pod resting
        on an edge chatters in and out of contact."""
        ank, tip = self.ends(ctx)
        cps = self.pod_contacts(ctx)
        pts = []
        for leg in legs:
            k = _IDX[leg]
            ends = np.stack([ank[k], tip[k]])
            c = cps[leg]
            if c:
                self._contact_mem[leg] = (ctx.t_s, c, ends)
            else:
                mem = self._contact_mem.get(leg)
                if (
                    mem is not None
                    and ctx.t_s - mem[0] <= self.g.contact_memory_s
                    and np.max(np.linalg.norm(mem[2] - ends, axis=1)) < self.g.contact_memory_move_m
                ):
                    c = mem[1]
            p = pod_support_points(ends, c, self.r)
            if len(p):
                pts.append(p)
        return np.concatenate(pts) if pts else np.zeros((0, 2))

    def measured_margin(self, ctx) -> float:
        return support_margin(self.com.world()[:2], self.support_points(ctx, LEGS))

    def elevation_world(self, ctx, leg) -> float:
        """World pitch of a pod: elevation of its tip end over its ankle end (rad)."""
        ank, tip = self.ends(ctx)
        pos, R = self.pose(ctx)
        h = np.array([R[0, 0], R[1, 0], 0.0])
        h /= np.linalg.norm(h)
        d = tip[_IDX[leg]] - ank[_IDX[leg]]
        return math.atan2(d[2], _FWD[leg] * float(d @ h))

    def sense_face(self, ctx) -> float | None:
        """x of the step face, from a forward ray along the body's centre line at half the
        step height; None if nothing is hit within the range."""
        pos, _ = self.pose(ctx)
        z = 0.5 * self.H
        x0 = pos[0] - self.g.face_ray_back_m
        for _ in range(4):
            ((hit, frac, p),) = ctx.sim.ray_test(
                [[x0, pos[1], z]], [[x0 + self.g.face_ray_range_m, pos[1], z]]
            )
            if hit < 0:
                return None
            if hit != ctx.sim.robot:
                return float(p[0])
            x0 = float(p[0]) + 0.01
        return None

    # ------------------------------------------------------------------ planning
    def _leg_body(self, leg: str, q4) -> tuple[np.ndarray, float]:
        """Body-frame tip position and pod pitch (tip end raised) of a leg at ``q4``."""
        rb = self.cfg.robot
        T = leg_base_transform(rb, leg)
        fr = leg_frames(rb, q4)
        ank = (T @ fr[3])[:3, 3]
        tip = (T @ fr[4])[:3, 3]
        d = tip - ank
        return tip, math.atan2(d[2], _FWD[leg] * d[0])

    def _ik(self, leg: str, p_body, pitch_body: float, q_ref) -> np.ndarray:
        q = ik_tip_body(self.cfg.robot, leg, p_body, pitch_body)
        q = _wrap_near(q, q_ref)
        lo, hi = self.limits[leg]
        if np.any(q < lo - 1e-9) or np.any(q > hi + 1e-9):
            raise IKError(f"{leg}: joint angles {np.round(q, 3)} outside the joint limits")
        dj1 = abs(float(q[0] - q_ref[0]))
        if dj1 > self.g.max_yaw_step_rad:
            # the tip passes near the shoulder's yaw axis, where theta1 flips: the pod would
            # swing round (sliding its standing end sideways), treat as out of reach
            raise IKError(f"{leg}: theta1 would jump by {dj1:.2f} rad")
        tip, _ = self._leg_body(leg, q)
        self.ik_error_max_m = max(self.ik_error_max_m, float(np.linalg.norm(tip - p_body)))
        return q

    def plan_q(
        self, ctx, targets: dict | None = None, shift=(0.0, 0.0, 0.0), base=None, tilt_rad=0.0
    ):
        """Joint angles and predicted world CoM of a keyframe.

        ``targets``: leg -> (tip world position, pod world elevation rad) for moving legs;
        ``shift``: a world translation of the body, the other legs' pods staying put;
        ``tilt_rad``: a nose-up rotation of the body about its lateral axis (through its
        origin, after the shift), the other legs' pods staying put;
        ``base``: (joint angles, body position, body rotation) to plan from, for
        keyframes further ahead (default: the commanded angles and the body now)."""
        targets = targets or {}
        if base is None:
            q_base = self.q_cmd
            pos, R = self.pose(ctx)
        else:
            q_base, pos, R = base
        shift = np.asarray(shift, dtype=float)
        pos_new = pos + shift
        R_new = tilted(R, tilt_rad) if tilt_rad else R
        theta = self.nose_up(R_new)
        q1 = np.array(q_base, dtype=float)
        for leg in LEGS:
            k = _IDX[leg]
            if leg in targets:
                p_w, elev = targets[leg]
                p_b = R_new.T @ (np.asarray(p_w, float) - pos_new)
                pitch_b = elev - _FWD[leg] * theta
            elif tilt_rad:
                tip_b, pitch_b = self._leg_body(leg, q1[4 * k : 4 * k + 4])
                p_b = R_new.T @ (pos + R @ tip_b - pos_new)
                pitch_b = pitch_b - _FWD[leg] * tilt_rad
            elif np.any(shift != 0):
                tip_b, pitch_b = self._leg_body(leg, q1[4 * k : 4 * k + 4])
                p_b = tip_b - R.T @ shift
            else:
                continue
            q1[4 * k : 4 * k + 4] = self._ik(leg, p_b, pitch_b, q1[4 * k : 4 * k + 4])
        com = pos_new + R_new @ com_body_model(self.cfg.robot, q1, self.payload_kg)
        return q1, com

    def plan(self, ctx, targets: dict | None = None, shift=(0.0, 0.0, 0.0), support=None):
        """Joint angles of a keyframe and its predicted stability margin over the pods of
        ``support`` (default: the legs not in ``targets``), where they are now."""
        targets = targets or {}
        q1, com = self.plan_q(ctx, targets, shift)
        # what the moving legs' tips should reach: for the tracking record of execute()
        self._pending = {
            leg: (
                self._leg_body(leg, q1[4 * _IDX[leg] : 4 * _IDX[leg] + 4])[0],
                np.asarray(tg[0], dtype=float),
            )
            for leg, tg in targets.items()
        }
        if support is None:
            support = [leg for leg in LEGS if leg not in targets]
        return q1, support_margin(com[:2], self.support_points(ctx, support))

    def unsway(self, ctx, belts=0.0):
        """Shift the body back by the sway accumulated since the last unsway (or by as
        large a part of it as the legs reach)."""
        if not np.any(self.sway_offset):
            return True
        stance = [leg for leg in LEGS if self.pod_contacts(ctx)[leg]]
        for frac in (1.0, 0.75, 0.5, 0.25):
            shift = -frac * self.sway_offset
            try:
                q1, margin = self.plan(ctx, shift=shift, support=stance)
            except IKError:
                continue
            ok = yield from self.execute(ctx, q1, margin, belts)
            if ok:
                self.sway_offset = self.sway_offset + shift
            return ok
        return True

    # ------------------------------------------------------------------ script pieces
    def wait(self, ctx, seconds: float, belts=0.0, keep=None):
        """Hold the legs for ``seconds`` (belts at ``belts``); the standing pods of
        ``keep`` (default: all pods touching now) reach down (:meth:`_reach_down`)."""
        t0 = ctx.t_s
        self.moving = True
        if keep is None:
            self._reach_start(ctx, self._touching(ctx))
        elif keep is not False:
            self._reach_start(ctx, keep)
        while ctx.t_s - t0 < seconds - 1e-9:
            self._hold_reaching(ctx)
            ctx.set_belts(belts)
            yield
        self.moving = False

    # ------------------------------------------------------------------ standing pods
    def _touching(self, ctx) -> list[str]:
        """Legs whose pods touch now, or touched less than ``gait.contact_memory_s`` ago (the
        contact memory of :meth:`support_points`)."""
        self.support_points(ctx, LEGS)  # refreshes the memory
        cps = self.pod_contacts(ctx)
        return [x for x in LEGS if cps[x] or self._remembered(ctx, x)]

    def _remembered(self, ctx, leg) -> bool:
        mem = self._contact_mem.get(leg)
        return mem is not None and ctx.t_s - mem[0] <= self.g.contact_memory_s

    def _reach_start(self, ctx, legs) -> None:
        """Start a reach-down session for ``legs`` from the commanded angles."""
        self._reach = {leg: [None, 0.0] for leg in legs}
        self._reach_t = ctx.t_s
        self._reach_base = self.q_cmd.copy()

    def _reach_down(self, ctx, q) -> np.ndarray:
        """``q`` with the standing legs' pods lowered by how far each has reached down.

        Stiff legs on four pods (the ground and a step, or pods resting on edges) leave
        the body rocking across a diagonal as the centre of mass moves: the pod on the
        side the load shifts to can hang a few millimetres off while the robot tips
        towards it.  A standing pod that has been out of contact for ``gait.reach_delay_s``
        is lowered (world vertical, its pitch kept) at ``gait.reach_speed_m_s`` until it
        touches again, by at most 2 ``press_m`` per move, so that all standing pods keep
        carrying load."""
        if not self._reach:
            return q
        dt = ctx.t_s - self._reach_t
        self._reach_t = ctx.t_s
        cps = self.pod_contacts(ctx)
        _, R = self.pose(ctx)
        dz_max = 2.0 * self.g.press_m
        q = np.array(q, dtype=float)
        for leg, st in self._reach.items():
            if cps[leg]:
                st[0] = None
            elif st[0] is None:
                st[0] = ctx.t_s
            elif ctx.t_s - st[0] >= self.g.reach_delay_s - 1e-9:
                st[1] = min(dz_max, st[1] + self.g.reach_speed_m_s * dt)
            if st[1] <= 0:
                continue
            k = _IDX[leg]
            qk = q[4 * k : 4 * k + 4]
            tip_b, pitch_b = self._leg_body(leg, qk)
            try:
                down = R.T @ np.array([0.0, 0.0, st[1]])
                qn = ik_tip_body(self.cfg.robot, leg, tip_b - down, pitch_b)
            except IKError:
                continue
            qn = _wrap_near(qn, qk)
            lo, hi = self.limits[leg]
            if np.any(qn < lo) or np.any(qn > hi) or abs(float(qn[0] - qk[0])) > 0.1:
                continue
            q[4 * k : 4 * k + 4] = qn
        return q

    def _hold_reaching(self, ctx) -> None:
        """Hold the session's base angles with the standing pods reaching down."""
        if not self._reach:
            return
        q = self._reach_down(ctx, self._reach_base)
        if np.any(q != self.q_cmd):
            self.q_cmd = q
            ctx.robot.hold(self.q_cmd)

    def roll_until(self, ctx, belts, cond, max_s: float, fail: str = "stuck", keep=()):
        """Drive the belts until ``cond(ctx)``; fail with ``fail`` after ``max_s``.  A
        rolling phase: the runner's stuck judge applies, no walking margin is recorded.
        The pods of ``keep`` stand (they reach down if they lose contact)."""
        t0 = ctx.t_s
        self.moving = False
        if keep:
            self._reach_start(ctx, keep)
        while not cond(ctx):
            if ctx.t_s - t0 > max_s:
                self.failure = fail
                yield
                return False
            if keep:
                self._hold_reaching(ctx)
            ctx.set_belts(belts)
            yield
        return True

    def execute(
        self,
        ctx,
        q1,
        margin: float,
        belts=0.0,
        duration_s: float | None = None,
        settle_s: float | None = None,
        free=(),
        keep=None,
    ):
        """Move to keyframe ``q1`` along a quintic (zero velocity and acceleration at both
        ends), after checking its planned stability margin.  The belts of the legs in
        ``free`` follow their pods (belt speed = the pod's measured speed along the
        heading, so the belt rolls on the ground without slip and without traction):
        a standing pod can then be moved along its length by its leg.  The pods of
        ``keep`` (default: those touching, less the legs the keyframe moves to targets)
        stand: they reach down if they lose contact (:meth:`_reach_down`)."""
        self.keyframes += 1
        self.planned_margin_min_m = min(self.planned_margin_min_m, margin)
        if math.isfinite(margin):
            ctx.extra["planned_margin_m"] = margin
        if margin < self.g.stability_margin_m:
            self.failure = "unstable"
            self.failure_detail = f"{ctx.phase}: planned margin {margin:.4f} m"
            yield
            return False
        q0 = self.q_cmd.copy()
        T = self.g.move_time_s if duration_s is None else duration_s
        # stretch the move so that no joint exceeds half its speed limit (peak 15/8 dq/T)
        vmax = 0.5 * self.cfg.motors.leg.speed_limit_rad_s
        T = max(T, 15 / 8 * float(np.max(np.abs(q1 - q0))) / vmax)
        tr = Quintic(q0, q1, T)
        t0 = ctx.t_s
        self.moving = True
        if keep is None:
            keep = [x for x in self._touching(ctx) if x not in self._pending]
        self._reach_start(ctx, keep)
        while True:
            t = ctx.t_s - t0
            q, qd, _ = tr.eval(t)
            ctx.robot.hold(self._reach_down(ctx, q), qd)
            ctx.set_belts(self._free_belts(ctx, belts, free) if free else belts)
            if t >= T:
                break
            yield
        self._reach_base = np.asarray(q1, dtype=float).copy()
        self.q_cmd = self._reach_down(ctx, self._reach_base)
        ctx.robot.hold(self.q_cmd)
        settle = self.g.settle_time_s if settle_s is None else settle_s
        yield from self.wait(ctx, settle, belts, keep=False)
        self.moving = True
        self._record_tracking(ctx)
        return True

    def _record_tracking(self, ctx) -> None:
        """After a keyframe: how far each moved tip is from its target, in the body frame
        (IK and servo tracking) and in the world (also the body's own sag)."""
        pending, self._pending = self._pending, {}
        if not pending:
            return
        pos, R = self.pose(ctx)
        tips = ctx.robot.tip_positions()
        cps = self.pod_contacts(ctx)
        for leg, (p_b, p_w) in pending.items():
            tip_w = tips[_IDX[leg]]
            err_b = float(np.linalg.norm(R.T @ (tip_w - pos) - p_b))
            err_w = float(np.linalg.norm(tip_w - p_w))
            self.tracking.append((ctx.phase, leg, bool(cps[leg]), err_b, err_w))

    def _free_belts(self, ctx, belts, free) -> list[float]:
        """Belt speeds with the ``free`` legs' belts matching their pods' motion at the
        contact (the pod's velocity at its mean contact point, along the heading)."""
        out = [float(belts)] * 4 if isinstance(belts, int | float) else list(belts)
        _, R = self.pose(ctx)
        hv = np.array([R[0, 0], R[1, 0], 0.0])
        hv /= np.linalg.norm(hv)
        cps = self.pod_contacts(ctx)
        kin = ctx.sim.link_kinematics([ctx.robot.pod_links[_IDX[leg]] for leg in free])
        for leg, st in zip(free, kin, strict=True):
            v, w = np.asarray(st.linear_velocity_m_s), np.asarray(st.angular_velocity_rad_s)
            if cps[leg]:
                rel = np.mean(cps[leg], axis=0) - np.asarray(st.com_position_m)
                v = v + np.cross(w, rel)
            out[_IDX[leg]] = float(v @ hv)
        return out

    def keyframe(
        self, ctx, targets=None, shift=(0.0, 0.0, 0.0), support=None, belts=0.0, duration_s=None
    ):
        """Plan and execute one keyframe; False (with ``failure`` set) if it cannot."""
        try:
            q1, margin = self.plan(ctx, targets, shift, support)
        except IKError as exc:
            self.failure = "unreachable"
            self.failure_detail = f"{ctx.phase}: {exc}"
            yield
            return False
        if margin < self.g.stability_margin_m:
            self.failure_detail = f"{ctx.phase}: planned margin {margin:.4f} m"
        ok = yield from self.execute(ctx, q1, margin, belts, duration_s)
        return ok

    # ------------------------------------------------------------------ conditions
    def front_up(self, ctx, hanging_ok: bool = False) -> bool:
        """Both front pods on the step top: their contacts all above the top, and the
        pods past the face.  ``hanging_ok``: a front pod without contact also counts if
        its lowest point is over the top (the other three pods carry the body and leave
        it just off the surface: :meth:`touch_down` sets it down)."""
        ank, tip = self.ends(ctx)
        cps = self.pod_contacts(ctx)
        for leg in FRONT:
            k = _IDX[leg]
            if not cps[leg]:
                low = min(float(ank[k, 2]), float(tip[k, 2])) - self.r
                if not hanging_ok or low < self.H - self.g.surface_tol_m:
                    return False
            elif min(float(c[2]) for c in cps[leg]) < self.H - self.g.surface_tol_m:
                return False
            if self.face_x is not None and ank[k, 0] < self.face_x + 0.5 * self.r:
                return False
        return True

    def rear_front_x(self, ctx) -> float:
        """Foremost x of the rear pods (their ankle caps)."""
        ank, _ = self.ends(ctx)
        return float(max(ank[_IDX[leg], 0] for leg in REAR) + self.r)

    def rear_touching_step(self, ctx) -> bool:
        cps = self.pod_contacts(ctx)
        for leg in REAR:
            for c in cps[leg]:
                if c[2] > self.g.surface_tol_m:
                    return True
        return self.face_x is not None and self.rear_front_x(ctx) >= self.face_x - self.g.near_m

    # ------------------------------------------------------------------ rear legs up
    def tip_from_ankle(self, ctx, leg: str, ankle_w, elev: float, lateral: bool = False):
        """World track-tip position of a pod with its ankle cap centre at ``ankle_w`` and
        world pitch ``elev`` (tip end raised positive), in the body's heading plane
        (``lateral``: plus the tip's sideways offset from the ankle, D-H b4)."""
        _, R = self.pose(ctx)
        h = np.array([R[0, 0], R[1, 0], 0.0])
        h /= np.linalg.norm(h)
        d = self.a4 * (_FWD[leg] * math.cos(elev) * h + np.array([0.0, 0.0, math.sin(elev)]))
        if lateral:
            side = np.array([-h[1], h[0], 0.0])  # body's left, horizontal
            ank, tip = self.ends(ctx)
            k = _IDX[leg]
            d = d + float((tip[k] - ank[k]) @ side) * side
        return np.asarray(ankle_w, dtype=float) + d

    def step_on_keyframes(
        self, ctx, leg: str, overhang_m: float, steep: bool = False
    ) -> list[dict]:
        """World keyframes that put a pod's leading end (the tip of a front pod, the
        ankle of a rear pod) onto the step top.

        1. raise the leading end ``lift_clearance_m`` over the top edge, the trailing end
           just off the ground (half the clearance);
        2. carry the leading end ``overhang_m`` past the face, the pod's leading end up
           by ``land_pitch_deg`` (less if the trailing end would touch the ground), its
           cap ``lift_clearance_m`` higher than where it will land;
        3. lower it until the pod's axis passes one pod radius (less ``press_m``) over
           the step's edge: the pod rests on the edge and presses its leading end down.
        """
        g = self.g
        k = _IDX[leg]
        front = leg in FRONT
        ank, tip = self.ends(ctx)
        lead, trail = (tip[k], ank[k]) if front else (ank[k], tip[k])
        _, R = self.pose(ctx)
        hv = np.array([R[0, 0], R[1, 0], 0.0])
        hv /= np.linalg.norm(hv)
        lam0 = math.atan2(lead[2] - trail[2], abs(float((lead - trail) @ hv)))
        ground_z = float(trail[2]) - self.r  # the pod stands on its trailing end now
        trail_min = ground_z + self.r + 0.5 * g.lift_clearance_m
        z_clear = self.H + self.r + g.lift_clearance_m
        d = overhang_m
        lam = math.radians(g.land_pitch_deg)
        for _ in range(3):
            z_land = self.H + self.r / math.cos(lam) + max(0.0, d * math.tan(lam))
            lam = min(
                math.radians(g.land_pitch_deg),
                math.asin(max(-1.0, min(1.0, (z_land - trail_min) / self.a4))),
            )
        # raise: the leading end rises over the edge, the pod at least at its landing
        # pitch and its trailing end off the ground.  ``steep`` (front pods, tall steps,
        # where that raise folds the leg into its shoulder): the pod turns as steep as
        # keeping its ankle just off the ground needs, up to raise_pitch_max_deg
        lam_low = math.asin(max(-1.0, min(1.0, (z_clear - trail_min) / self.a4)))
        if front and steep:
            lam1 = min(lam_low, math.radians(g.raise_pitch_max_deg))
        else:
            lam1 = min(max(lam0, lam), lam_low)
        # sideways, the swinging pod goes back to its home place (body frame): sways and
        # drift may have moved it in or out
        pos, R = self.pose(ctx)
        home_tip, _ = self._leg_body(leg, ctx.robot.home_q[4 * k : 4 * k + 4])
        y_home = float((pos + R @ np.array([0.0, home_tip[1], 0.0]))[1])
        y_lead = y_home + (float(lead[1]) - float(tip[k, 1]))  # lead vs tip offset
        p1 = np.array([lead[0], y_lead, z_clear])
        p2 = np.array([self.face_x + d, y_lead, z_land + g.lift_clearance_m])
        p3 = p2 - np.array([0.0, 0.0, g.lift_clearance_m + g.press_m])
        keys = []
        for p, la in ((p1, lam1), (p2, lam), (p3, lam)):
            if front:
                keys.append({leg: (p, la)})
            else:
                keys.append({leg: (self.tip_from_ankle(ctx, leg, p, -la), -la)})
        return keys

    def _support_moved(self, ctx, legs, moved) -> np.ndarray:
        """Support points of ``legs`` with those of the legs in ``moved`` (leg -> world
        xy offset) displaced: the support after a planned move of those pods."""
        pts = []
        for x in legs:
            p = self.support_points(ctx, [x])
            if len(p):
                pts.append(p + np.asarray(moved.get(x, (0.0, 0.0))))
        return np.concatenate(pts) if pts else np.zeros((0, 2))

    def best_lift_shift(
        self,
        ctx,
        leg: str,
        keys: list[dict],
        prefer,
        n: int = 9,
        lateral: bool = True,
        q_base=None,
        moved=None,
    ):
        """The body shift (horizontally within ``sway_m``, up by 0, half or all of
        ``body_raise_m``) before a leg's keyframes ``keys`` that keeps
        every keyframe reachable and brings their least predicted margin over the other
        three pods to ``sway_target_margin_m`` (or as close as it gets); among shifts
        that reach the target, the one furthest along ``prefer``.  Returns (shift,
        least margin), or None when no shift makes the keyframes reachable.  ``q_base``
        and ``moved`` plan from other joint angles than the commanded ones, with the
        pods of ``moved`` (leg -> xy offset) displaced: a lift after a planned move."""
        radius, target = self.g.sway_m, self.g.sway_target_margin_m
        moved = moved or {}
        stay = [x for x in LEGS if x != leg]
        pts_stay = self._support_moved(ctx, stay, moved)
        touching = [x for x in LEGS if self.pod_contacts(ctx)[x]]
        pts_all = self._support_moved(ctx, touching, moved)
        pos, R = self.pose(ctx)
        q0 = self.q_cmd if q_base is None else q_base
        pv = np.asarray(prefer, dtype=float)
        best, best_score = None, -np.inf
        dys = np.linspace(-radius, radius, n) if lateral else np.zeros(1)
        up = self.g.body_raise_m
        dzs = (0.0, 0.5 * up, up) if up > 0 else (0.0,)
        grid = [
            (dx, dy, dz)
            for dz in dzs
            for dx in np.linspace(-radius, radius, 2 * n - 1 if not lateral else n)
            for dy in dys
            if math.hypot(dx, dy) <= radius + 1e-12
        ]
        for dx, dy, dz in grid:
            shift = np.array([dx, dy, dz])
            try:
                q, com = self.plan_q(ctx, {}, shift, base=(q0, pos, R))
                m_min = support_margin(com[:2], pts_all)
                for tg in keys:
                    q, com = self.plan_q(ctx, tg, base=(q, pos + shift, R))
                    m_min = min(m_min, support_margin(com[:2], pts_stay))
            except IKError:
                continue
            along = dx * pv[0] + dy * pv[1]
            across = abs(dx * pv[1] - dy * pv[0])
            score = min(m_min, target) + 0.2 * along - 0.2 * across - 0.1 * dz
            if score > best_score:
                best, best_score = (shift, m_min), score
        return best

    def lift_options(self, ctx, leg: str, overhang_m: float) -> list[list[dict]]:
        """The keyframe sets a lift tries in turn: the full overhang, then shorter ones
        (:data:`LIFT_OVERHANG_FRACS`); for a front pod the same again with the steep
        raise."""
        styles = (False, True) if leg in FRONT else (False,)
        return [
            self.step_on_keyframes(ctx, leg, f * overhang_m, steep=st)
            for st in styles
            for f in LIFT_OVERHANG_FRACS
        ]

    def lift_reachable(self, ctx, leg: str, overhang_m: float, prefer, lateral=True) -> bool:
        """Whether some sway makes one of the lift's keyframe sets reachable."""
        return any(
            self.best_lift_shift(ctx, leg, keys, prefer, lateral=lateral) is not None
            for keys in self.lift_options(ctx, leg, overhang_m)
        )

    def lift_leg(
        self, ctx, leg: str, overhang_m: float, prefer, sway_back: bool = True, lateral: bool = True
    ):
        """Set ``leg``'s pod onto the step (:meth:`step_on_keyframes`): sway the body
        (the best shift for the keyframes), move the leg through them, then
        (``sway_back``) shift the body back as far as the legs reach.  First every pod is
        brought into contact (:meth:`touch_down`).  If no sway makes the keyframes
        reachable with ``overhang_m``, or a keyframe turns out of reach once the body has
        moved, shorter overhangs (3/4, 1/2) are tried."""
        yield from self.touch_down(ctx)
        options = self.lift_options(ctx, leg, overhang_m)
        found, j0 = None, 0
        for j0 in range(len(options)):  # noqa: B007 - j0 is the option used below
            found = self.best_lift_shift(ctx, leg, options[j0], prefer, lateral=lateral)
            if found is not None:
                break
        if found is None:
            self.failure = "unreachable"
            self.failure_detail = f"{ctx.phase}: no body shift within sway_m reaches"
            yield
            return False
        shift, m_min = found
        if m_min < self.g.stability_margin_m:
            self.planned_margin_min_m = min(self.planned_margin_min_m, m_min)
            self.failure = "unstable"
            self.failure_detail = f"{ctx.phase}: best sway leaves margin {m_min:.4f} m"
            yield
            return False
        if np.any(shift):
            stance = [x for x in LEGS if self.pod_contacts(ctx)[x]]
            ok = yield from self.keyframe(ctx, shift=shift, support=stance)
            if not ok:
                return False
            self.sway_offset = self.sway_offset + shift
        j = j0
        for i in range(len(options[0])):
            support = list(LEGS) if i == len(options[0]) - 1 else None
            planned, err = None, None
            for jj in range(j, len(options)):
                try:
                    planned = self.plan(ctx, options[jj][i], support=support)
                    j = jj
                    break
                except IKError as exc:
                    err = exc
            if planned is None or planned[1] < self.g.stability_margin_m:
                # the body did not end where the sway planned (compliant legs): sway
                # again for the rest of the keyframes
                planned = None
                again = self.best_lift_shift(ctx, leg, options[j][i:], prefer, lateral=lateral)
                if again is not None and again[1] >= self.g.stability_margin_m:
                    stance = [x for x in LEGS if self.pod_contacts(ctx)[x]]
                    ok = yield from self.keyframe(ctx, shift=again[0], support=stance)
                    if not ok:
                        return False
                    self.sway_offset = self.sway_offset + again[0]
                    try:
                        planned = self.plan(ctx, options[j][i], support=support)
                    except IKError as exc:
                        err = exc
            if planned is None:
                self.failure = "unreachable" if err is not None else "unstable"
                self.failure_detail = f"{ctx.phase}: {err or 'no sway keeps the margin'}"
                yield
                return False
            ok = yield from self.execute(ctx, *planned)
            if not ok:
                return False
        if sway_back:
            ok = yield from self.unsway(ctx)
        return ok

    def touch_down(self, ctx, max_m: float = 0.05, step_m: float = 0.01):
        """Bring every pod into contact: wait (up to ``settle_max_s``), then lower a pod
        that still hangs (stiff legs on a step and the ground can leave one pod just off
        its surface) by ``step_m`` at a time, at most ``max_m``."""
        t0 = ctx.t_s
        self.moving = True
        self._reach_start(ctx, LEGS)
        while not all(self.pod_contacts(ctx).values()) and ctx.t_s - t0 < self.g.settle_max_s:
            self._hold_reaching(ctx)
            ctx.set_belts(0.0)
            yield
        for _ in range(int(round(max_m / step_m))):
            cps = self.pod_contacts(ctx)
            missing = [leg for leg in LEGS if not cps[leg]]
            if not missing:
                return True
            _, tip = self.ends(ctx)
            targets = {
                leg: (tip[_IDX[leg]] - np.array([0.0, 0.0, step_m]), self.elevation_world(ctx, leg))
                for leg in missing
            }
            try:
                q1, _ = self.plan(ctx, targets)
            except IKError:
                return False
            # lowering a pod only adds support: no margin to check
            yield from self.execute(ctx, q1, math.inf, duration_s=0.25)
        return all(self.pod_contacts(ctx).values())

    def pods_home(self, ctx, legs):
        """Bring ``legs`` back to their home joint angles while their pods stand on the
        ground, rolling along with free belts (body kept); sideways the pods slide."""
        yield from self.touch_down(ctx)
        q1 = self.q_cmd.copy()
        try:
            for leg in legs:
                k = _IDX[leg]
                q1[4 * k : 4 * k + 4] = ctx.robot.home_q[4 * k : 4 * k + 4]
        except IKError as exc:
            self.failure = "unreachable"
            self.failure_detail = f"{ctx.phase}: {exc}"
            yield
            return False
        pos, R = self.pose(ctx)
        com = pos + R @ com_body_model(self.cfg.robot, q1, self.payload_kg)
        stance = [x for x in LEGS if self.pod_contacts(ctx)[x]]
        margin = support_margin(com[:2], self.support_points(ctx, stance))
        ok = yield from self.execute(ctx, q1, margin, free=tuple(legs))
        return ok

    def plan_retract(self, ctx, dx_m: float):
        """Joint angles, predicted CoM and support offsets (leg -> xy) of rolling both
        front pods ``dx_m`` back along the top (free belts, body kept): their ankle ends
        - where they stand - come back under the centre of mass, pitched down to at most
        ``front_retract_pitch_deg`` so the tips stay clear of the shoulders' yaw axes.
        None if the legs cannot reach."""
        _, R = self.pose(ctx)
        hv = np.array([R[0, 0], R[1, 0], 0.0])
        hv /= np.linalg.norm(hv)
        ank, _ = self.ends(ctx)
        e_max = math.radians(self.g.front_retract_pitch_deg)
        targets = {}
        for leg in FRONT:
            e = min(self.elevation_world(ctx, leg), e_max)
            tip = self.tip_from_ankle(ctx, leg, ank[_IDX[leg]] - dx_m * hv, e, lateral=True)
            targets[leg] = (tip, e)
        try:
            q1, com = self.plan_q(ctx, targets)
        except IKError:
            return None
        return q1, com, {leg: -dx_m * hv[:2] for leg in FRONT}

    def retract_front(self, ctx, plan):
        """Execute a :meth:`plan_retract` plan (its margin over the moved support)."""
        q1, com, moved = plan
        margin = support_margin(com[:2], self._support_moved(ctx, LEGS, moved))
        ok = yield from self.execute(ctx, q1, margin, free=FRONT)
        return ok

    def on_step(self, ctx, leg: str) -> bool:
        """A pod stands on the step: it touches the top or the edge (contacts at step
        height), none of them on the ground below."""
        c = self.pod_contacts(ctx)[leg]
        return bool(c) and min(float(p[2]) for p in c) > self.H - self.g.surface_tol_m

    def creep_forward(self, ctx, leg: str, dx_m: float):
        """Drive all tracks forward (legs held) until the body has moved ``dx_m`` along
        its heading, or ``leg``'s pod (still on the ground) touches the face (its front
        end stops 5 mm short of the face if the front cap clears the top).  The other
        rear pod, resting on the step edge, slides over it: its support stays at the edge
        while the body, the centre of mass and the front pods come forward, which turns
        the diagonal of the support triangle ``leg``'s lift stands on (that pod's edge
        contact to the opposite front pod) away from the centre of mass."""
        pos0, R = self.pose(ctx)
        hv = np.array([R[0, 0], R[1, 0], 0.0])
        hv /= np.linalg.norm(hv)
        k = _IDX[leg]

        def there(c) -> bool:
            pos, _ = self.pose(c)
            if self.face_x is not None:
                ank, _ = self.ends(c)
                front = ank[k, 0] + self.r
                if ank[k, 2] - self.r > self.H + self.g.near_m:
                    # its front cap clears the top: stop short of hanging over the face
                    if front >= self.face_x - self.g.near_m:
                        return True
                else:
                    # its front cap comes within near_m of the step (face or top edge), or
                    # the pod touches it: stop before the edge pushes the pod up
                    dxe = max(0.0, self.face_x - float(ank[k, 0]))
                    dze = max(0.0, float(ank[k, 2]) - self.H)
                    if math.hypot(dxe, dze) <= self.r + self.g.near_m or any(
                        float(p[0]) >= self.face_x - 0.003 for p in self.pod_contacts(c)[leg]
                    ):
                        return True
            return float((pos - pos0) @ hv) >= dx_m

        ok = yield from self.roll_until(
            ctx, self.g.backup_speed_m_s, there, self.g.phase_timeout_s, keep=LEGS
        )
        if not ok:
            return False
        yield from self.wait(ctx, self.g.settle_time_s, keep=False)
        return True

    def lift_rear_leg(self, ctx, leg: str):
        """Put a rear pod's front end ``rear_on_step_m`` onto the step top (see
        :meth:`step_on_keyframes`), swaying the body forward over the other pods.  If the
        best sway would leave less than the stability margin + ``retract_below_extra_m``:
        for the second rear pod (the other one on the step), all tracks first drive
        forward by up to ``rear_creep_m`` (:meth:`creep_forward`); if it still would, the
        front pods roll back by ``front_retract_m``."""
        g = self.g
        need = g.stability_margin_m + g.retract_below_extra_m

        def lift_margin(c, q_base=None, moved=None) -> float:
            # the margin of the lift as lift_leg will make it: the first overhang (of the
            # same fractions) whose keyframes some sway reaches
            for keys in self.lift_options(c, leg, g.rear_on_step_m):
                found = self.best_lift_shift(
                    c, leg, keys, (1.0, 0.0), lateral=False, q_base=q_base, moved=moved
                )
                if found is not None:
                    return float(found[1])
            return -math.inf

        def short(c) -> bool:
            return lift_margin(c) < need

        other = "rr" if leg == "rl" else "rl"
        yield from self.touch_down(ctx)  # a pod just set down may hang a little
        if short(ctx):
            # a body pitched steeply nose-up (tall steps) carries its CoM back and its rear
            # shoulders low: level it first
            ok = yield from self.level_body(ctx)
            if not ok:
                return False
        if g.rear_creep_m > 0 and self.on_step(ctx, other):
            if short(ctx):
                ok = yield from self.creep_forward(ctx, leg, g.rear_creep_m)
                if not ok:
                    return False
        if g.front_retract_m > 0:
            yield from self.touch_down(ctx)
            m_best, best = lift_margin(ctx), None
            if m_best < need:
                # the retract (in quarters of front_retract_m) whose planned lift keeps
                # the largest margin; the shortest of those that reach ``need``
                for frac in (0.25, 0.5, 0.75, 1.0):
                    plan = self.plan_retract(ctx, frac * g.front_retract_m)
                    if plan is None:
                        continue
                    m = lift_margin(ctx, q_base=plan[0], moved=plan[2])
                    if m > m_best + 1e-3:
                        m_best, best = m, plan
                    if m_best >= need:
                        break
            if best is not None:
                ok = yield from self.retract_front(ctx, best)
                if self.failure:
                    return False
        ok = yield from self.lift_leg(
            ctx, leg, g.rear_on_step_m, prefer=(1.0, 0.0), sway_back=False, lateral=False
        )
        return ok

    def level_body(self, ctx):
        """Tilt a body pitched nose-up more than ``level_pitch_deg`` down to it, about its
        rear shoulders (their midpoint stays put), every pod kept where it stands; as
        large a part of the tilt as the legs reach (quarters)."""
        ok = yield from self.tilt_to(ctx, math.radians(self.g.level_pitch_deg), down=True)
        return ok

    def tilt_to(self, ctx, pitch_rad: float, down: bool, pivot_x_m: float | None = None):
        """Tilt the body down (``down``) or up to ``pitch_rad`` if it is pitched beyond
        it, about a lateral axis through body x ``pivot_x_m`` (default: the rear
        shoulders); see :meth:`level_body`."""
        pos, R = self.pose(ctx)
        if (self.nose_up(R) - pitch_rad) * (1 if down else -1) <= 0:
            return True
        yield from self.touch_down(ctx)
        pos, R = self.pose(ctx)
        excess = self.nose_up(R) - pitch_rad
        if excess * (1 if down else -1) <= 0:
            return True
        if pivot_x_m is None:
            pivot_x_m = -self.cfg.robot.shoulder_x_m
        s_rear = np.array([pivot_x_m, 0.0, self.cfg.robot.shoulder_z_m])
        stance = [x for x in LEGS if self.pod_contacts(ctx)[x]]
        for frac in (1.0, 0.75, 0.5, 0.25):
            tilt = -frac * excess
            shift = R @ s_rear - tilted(R, tilt) @ s_rear
            try:
                q1, com = self.plan_q(ctx, {}, shift, tilt_rad=tilt)
            except IKError:
                continue
            margin = support_margin(com[:2], self.support_points(ctx, stance))
            ok = yield from self.execute(ctx, q1, margin)
            return ok
        return True

    def raise_front(self, ctx):
        """Before a front lift: tilt the body nose-up about its rear shoulders until the
        front shoulders are ``front_shoulder_over_step_m`` above the step top (if they
        are lower): the lifting leg then reaches over the edge the same way at every
        height."""
        rb = self.cfg.robot
        pos, R = self.pose(ctx)
        s_front = pos + R @ np.array([rb.shoulder_x_m, 0.0, rb.shoulder_z_m])
        s_rear = pos + R @ np.array([-rb.shoulder_x_m, 0.0, rb.shoulder_z_m])
        z_goal = self.H + self.g.front_shoulder_over_step_m
        span = float(np.linalg.norm(s_front - s_rear))
        dz = z_goal - float(s_rear[2])
        if s_front[2] >= z_goal or abs(dz) >= span:
            return True
        ok = yield from self.tilt_to(ctx, math.asin(dz / span), down=False)
        return ok

    def lift_front_leg(self, ctx, leg: str):
        """Put a front pod's tip ``stride_m`` onto the step top (see
        :meth:`step_on_keyframes`), swaying the body back over the other pods, and
        forward again after."""
        g = self.g
        if g.front_shoulder_over_step_m > 0:
            ok = yield from self.raise_front(ctx)
            if not ok:
                return False
        ok = yield from self.lift_leg(ctx, leg, g.stride_m, prefer=(-1.0, 0.0), sway_back=True)
        return ok

    def back_up_and_lift_rears(self, ctx):
        """The gaits' common last phase: back up until the rear pods' front ends are
        ``backup_clearance_m`` behind the step face, lift the rear legs onto the step (left
        first), then roll on until the judge ends the trial."""
        g = self.g

        def clear(c):
            return self.rear_front_x(c) <= self.face_x - g.backup_clearance_m

        ok = yield from self.roll_until(ctx, -g.backup_speed_m_s, clear, g.phase_timeout_s)
        if not ok:
            return
        yield from self.wait(ctx, g.settle_time_s)
        for leg in ("rl", "rr"):
            ctx.phase = f"lift_{leg}"
            ok = yield from self.lift_rear_leg(ctx, leg)
            if not ok:
                return
        ctx.phase = "finish"
        self.moving = False
        while True:
            ctx.set_belts(g.track_speed_m_s)
            yield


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
        g = self.g
        v = g.track_speed_m_s
        self.face_x = self.sense_face(ctx)
        if self.face_x is None:
            self.failure = "no_step"
            yield
            return
        if not self.front_up(ctx):
            if ctx.phase not in ("approach", "climb_front"):
                ctx.phase = "climb_front"
            ok = yield from self.roll_until(ctx, v, self.front_up, g.phase_timeout_s)
            if not ok:
                return
        ctx.phase = "climb_front"
        ok = yield from self.roll_until(ctx, v, self.rear_touching_step, g.phase_timeout_s)
        if not ok:
            return
        # ---- back up until the rear pods are clear of the face
        ctx.phase = "prepare"
        self.e_gait0 = ctx.meter.total_j
        face = self.sense_face(ctx)
        if face is not None:
            self.face_x = face

        yield from self.back_up_and_lift_rears(ctx)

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

    def front_x(self, ctx) -> float:
        _, tip = self.ends(ctx)
        return float(tip[:2, 0].max() + self.r)

    def front_touching(self, ctx) -> bool:
        cps = self.pod_contacts(ctx)
        return any(float(c[0]) > self.face_x - self.g.near_m for leg in FRONT for c in cps[leg])

    def script(self, ctx):
        g = self.g
        v = g.track_speed_m_s
        self.face_x = self.sense_face(ctx)
        if self.face_x is None:
            self.failure = "no_step"
            yield
            return
        if not self.front_up(ctx):
            ctx.phase = "approach"
            # front pods down flat on the ground (ankles kept): both their ends support,
            # which widens the triangles the front-leg lifts stand on.  Flattening moves
            # the tips forward: if the robot is already at the face (started by the
            # transition supervisor) it backs up first.
            ank, tip = self.ends(ctx)
            reach = max(self.a4 - float(tip[k, 0] - ank[k, 0]) for k in (_IDX["fl"], _IDX["fr"]))

            def room(c):
                return self.front_x(c) + reach <= self.face_x - g.approach_gap_m

            if not room(ctx):
                ok = yield from self.roll_until(ctx, -g.backup_speed_m_s, room, g.phase_timeout_s)
                if not ok:
                    return
                yield from self.wait(ctx, g.settle_time_s)
            ank, _ = self.ends(ctx)
            flat = {leg: (self.tip_from_ankle(ctx, leg, ank[_IDX[leg]], 0.0), 0.0) for leg in FRONT}
            ok = yield from self.keyframe(ctx, flat, support=list(LEGS))
            if not ok:
                return

            def near(c):
                return self.front_x(c) >= self.face_x - g.approach_gap_m or self.front_touching(c)

            ok = yield from self.roll_until(ctx, v, near, g.phase_timeout_s)
            if not ok:
                return
            yield from self.wait(ctx, g.settle_time_s)
            for leg in ("fr", "fl"):
                ctx.phase = f"lift_{leg}"
                ok = yield from self.lift_front_leg(ctx, leg)
                if not ok:
                    return
        ctx.phase = "forward"

        def ready(c):
            return self.front_up(c, hanging_ok=True) and (
                self.rear_front_x(c) >= self.face_x - g.backup_clearance_m
                or self.rear_touching_step(c)
            )

        ok = yield from self.roll_until(ctx, v, ready, g.phase_timeout_s)
        if not ok:
            return
        yield from self.wait(ctx, g.settle_time_s)
        # all legs back to their home places (pods rolling along): the sways of phase 1
        # moved them; then back up until the rear pods are clear of the face again
        ok = yield from self.pods_home(ctx, LEGS)
        if not ok:
            return
        self.moving = False

        yield from self.back_up_and_lift_rears(ctx)


def make_gait(gait: str, cfg: Config, step_height_m: float | None = None):
    if gait == "rear_body":
        return RearBody(cfg, step_height_m)
    if gait == "whole_body":
        return WholeBody(cfg, step_height_m)
    raise GaitUnavailable(f"gait '{gait}' is not available yet")
