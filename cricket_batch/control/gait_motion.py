"""Execution for the walking gaits: keyframe moves along quintics, holds, rolling
phases and touch-down waits, as generators advanced once per simulation step.

A move that cannot be made raises :class:`GaitFailure` (reason, detail); the gait's
runner (:meth:`~cricket_batch.control.gaits.WalkingGait.update`) turns it into the
controller's ``failure`` and ``failure_detail``.  Standing legs hold their track tips
still while the body moves over them, and reach down if their pod loses contact
(:meth:`Motion.reach_down`).
"""

from __future__ import annotations

import math

import numpy as np

from ..model.config import LEGS, Config
from ..model.kinematics import IKError
from .gait_plan import IDX, LegModel, heading
from .gait_sense import PodSense
from .trajectory import Quintic


class GaitFailure(Exception):
    """A gait cannot go on: ``reason`` (the trial's failure reason) and ``detail`` (what
    it was doing; None: leave ``failure_detail`` as it is)."""

    def __init__(self, reason: str, detail: str | None = None):
        super().__init__(reason if detail is None else f"{reason}: {detail}")
        self.reason = reason
        self.detail = detail


class Motion:
    """The commanded joint angles and the moves that change them; the keyframe record
    (count, least planned margin, tip tracking) and the accumulated body sway."""

    def __init__(self, cfg: Config, sense: PodSense, model: LegModel):
        self.cfg = cfg
        self.g = cfg.gait
        self.sense = sense
        self.model = model
        self.q_cmd = None
        self.moving = False
        self.keyframes = 0
        self.planned_margin_min_m = math.inf
        self.sway_offset = np.zeros(3)
        self.tracking: list[tuple[str, str, bool, float, float]] = []
        self._pending: dict = {}
        self._reach: dict = {}  # standing leg -> [lost since (s) or None, lowered (m)]
        self._reach_t = 0.0
        self._reach_base = None
        # what the script waiting for the next step does next (:meth:`plan_ahead`): set
        # where it yields, cleared before each step's update
        self.ahead: tuple | None = None

    # ------------------------------------------------------------------ planning from now
    def plan_q(self, ctx, targets=None, shift=(0.0, 0.0, 0.0), base=None, tilt_rad=0.0):
        """:meth:`LegModel.plan` from ``base`` (joint angles, body position, rotation;
        default: the commanded angles and the body now)."""
        if base is None:
            pos, R = self.sense.pose(ctx)
            base = (self.q_cmd, pos, R)
        return self.model.plan(*base, targets, shift, tilt_rad)

    def plan(self, ctx, targets: dict | None = None, shift=(0.0, 0.0, 0.0), support=None):
        """Joint angles of a keyframe and its predicted stability margin over the pods of
        ``support`` (default: the legs not in ``targets``), where they are now."""
        targets = targets or {}
        q1, com = self.plan_q(ctx, targets, shift)
        # what the moving legs' tips should reach: for the tracking record of execute()
        self._pending = {
            leg: (
                self.model.leg_body(leg, q1[4 * IDX[leg] : 4 * IDX[leg] + 4])[0],
                np.asarray(tg[0], dtype=float),
            )
            for leg, tg in targets.items()
        }
        if support is None:
            support = [leg for leg in LEGS if leg not in targets]
        return q1, self.sense.margin(ctx, com, support)

    # ------------------------------------------------------------------ standing pods
    def reach_start(self, ctx, legs) -> None:
        """Start a reach-down session for ``legs`` from the commanded angles."""
        self._reach = {leg: [None, 0.0] for leg in legs}
        self._reach_t = ctx.t_s
        self._reach_base = self.q_cmd.copy()

    def reach_down(self, ctx, q) -> np.ndarray:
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
        cps = self.sense.pod_contacts(ctx)
        R = None  # the body's rotation, read only if a pod is lowered
        dz_max = 2.0 * self.g.press_m
        out = None  # q copied only when a pod is lowered (else q itself, not to be changed)
        for leg, st in self._reach.items():
            if cps[leg]:
                st[0] = None
            elif st[0] is None:
                st[0] = ctx.t_s
            elif ctx.t_s - st[0] >= self.g.reach_delay_s - 1e-9:
                st[1] = min(dz_max, st[1] + self.g.reach_speed_m_s * dt)
            if st[1] <= 0:
                continue
            if out is None:
                out = np.array(q, dtype=float)
            k = IDX[leg]
            if R is None:
                R = self.sense.pose(ctx)[1]
            qn = self.model.lowered(leg, out[4 * k : 4 * k + 4], R, st[1])
            if qn is not None:
                out[4 * k : 4 * k + 4] = qn
        return np.asarray(q, dtype=float) if out is None else out

    def hold_reaching(self, ctx) -> None:
        """Hold the session's base angles with the standing pods reaching down."""
        if not self._reach:
            return
        q = self.reach_down(ctx, self._reach_base)
        if np.any(q != self.q_cmd):
            self.q_cmd = q.copy()
            ctx.robot.hold(self.q_cmd)

    # ------------------------------------------------------------------ holds and rolling
    def wait(self, ctx, seconds: float, belts=0.0, keep=None):
        """Hold the legs for ``seconds`` (belts at ``belts``); the standing pods of
        ``keep`` (default: all pods touching now) reach down (:meth:`reach_down`)."""
        t0 = ctx.t_s
        self.moving = True
        if keep is None:
            self.reach_start(ctx, self.sense.touching(ctx))
        elif keep is not False:
            self.reach_start(ctx, keep)
        while ctx.t_s - t0 < seconds - 1e-9:
            self.hold_reaching(ctx)
            ctx.set_belts(belts)
            self.ahead = ("hold", True, t0, seconds)
            yield
        self.moving = False

    def roll_until(self, ctx, belts, cond, max_s: float, fail: str = "stuck", keep=()):
        """Drive the belts until ``cond(ctx)``; fail with ``fail`` after ``max_s``.  A
        rolling phase: the runner's stuck judge applies, no walking margin is recorded.
        The pods of ``keep`` stand (they reach down if they lose contact)."""
        t0 = ctx.t_s
        self.moving = False
        if keep:
            self.reach_start(ctx, keep)
        while not cond(ctx):
            if ctx.t_s - t0 > max_s:
                raise GaitFailure(fail)
            if keep:
                self.hold_reaching(ctx)
            ctx.set_belts(belts)
            self.ahead = ("open", bool(keep))
            yield
        return True

    # ------------------------------------------------------------------ keyframe moves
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
        stand: they reach down if they lose contact (:meth:`reach_down`)."""
        self.keyframes += 1
        self.planned_margin_min_m = min(self.planned_margin_min_m, margin)
        if math.isfinite(margin):
            ctx.extra["planned_margin_m"] = margin
        if margin < self.g.stability_margin_m:
            raise GaitFailure("unstable", f"{ctx.phase}: planned margin {margin:.4f} m")
        q0 = self.q_cmd.copy()
        T = self.move_duration(q1 - q0) if duration_s is None else duration_s
        tr = Quintic(q0, q1, T)
        t0 = ctx.t_s
        self.moving = True
        if keep is None:
            keep = [x for x in self.sense.touching(ctx) if x not in self._pending]
        self.reach_start(ctx, keep)
        ts, Q, QD = self._move_table(tr, t0)
        k_stop = next(j for j, t in enumerate(ts) if t >= T)  # the row that ends the move
        k = 0
        while True:
            t = ctx.t_s - t0
            if k < len(ts) and ts[k] == t:  # the step the table was made for (always)
                q, qd = Q[k], QD[k]
            else:
                q, qd, _ = tr.eval(t)
            k += 1
            ctx.robot.hold(self.reach_down(ctx, q), qd)
            ctx.set_belts(self._free_belts(ctx, belts, free) if free else belts)
            if t >= T:
                break
            self.ahead = None if free else ("move", True, Q, QD, k, k_stop)
            yield
        self._reach_base = np.asarray(q1, dtype=float).copy()
        self.q_cmd = self.reach_down(ctx, self._reach_base).copy()
        ctx.robot.hold(self.q_cmd)
        settle = self.g.settle_time_s if settle_s is None else settle_s
        yield from self.wait(ctx, settle, belts, keep=False)
        self.moving = True
        self._record_tracking(ctx)
        return True

    def plan_ahead(self, ctx, n_max: int):
        """The servo targets at the next steps (at most ``n_max``) if nothing but the clock
        changes them: the rest of a keyframe move's table (to the step before the one
        that ends it), or the targets as they are in a hold (to its end), a roll or a
        touch-down wait; ``(q, qd)`` (rows of 16), or None (free belts follow the pods; a
        standing pod being lowered moves with the body).  A guess: the trial checks it
        step by step (``Controller.command_plan``)."""
        a = self.ahead
        if a is None or n_max < 1:
            return None
        kind, reaching = a[0], a[1]
        if reaching and any(st[1] > 0 for st in self._reach.values()):
            return None
        if kind == "move":
            Q, QD, k, k_stop = a[2:]
            m = min(k_stop - k, n_max)
            return (Q[k : k + m], QD[k : k + m]) if m > 0 else None
        m = n_max
        if kind == "hold":
            t0, seconds = a[2:]
            dt = self.cfg.sim.dt_s
            n = int(round(ctx.t_s / dt))
            m = 0
            while m < n_max and (n + m + 1) * dt - t0 < seconds - 1e-9:
                m += 1
            if m == 0:
                return None
        q, qd = ctx.robot.q_target, ctx.robot.qd_target
        return np.broadcast_to(q, (m, q.size)), np.broadcast_to(qd, (m, qd.size))

    def _move_table(self, tr: Quintic, t0: float):
        """The move's targets at each step it will take, computed once (``tr.eval_rows``:
        the same numbers as ``tr.eval`` at each step): (times from the start, q, qd)."""
        dt = self.cfg.sim.dt_s
        n0 = round(t0 / dt)
        ts = [(n0 + k) * dt - t0 for k in range(int(math.ceil(tr.duration_s / dt)) + 2)]
        Q, QD = tr.eval_rows(ts)
        return ts, Q, QD

    def move_duration(self, dq) -> float:
        """Duration of a keyframe move by ``dq`` (joint angles)."""
        g = self.g
        d = float(np.max(np.abs(dq)))
        vmax = g.joint_speed_frac * self.cfg.motors.leg.speed_limit_rad_s
        T_v = 15 / 8 * d / vmax  # quintic peak speed 15/8 dq/T
        if g.joint_accel_rad_s2 > 0:
            T_a = math.sqrt(10 / math.sqrt(3) * d / g.joint_accel_rad_s2)  # peak accel
            return max(g.move_time_s, T_a, T_v)
        return max(g.move_time_s, T_v)

    def _record_tracking(self, ctx) -> None:
        """After a keyframe: how far each moved tip is from its target, in the body frame
        (IK and servo tracking) and in the world (also the body's own sag)."""
        pending, self._pending = self._pending, {}
        if not pending:
            return
        pos, R = self.sense.pose(ctx)
        tips = ctx.robot.tip_positions()
        cps = self.sense.pod_contacts(ctx)
        for leg, (p_b, p_w) in pending.items():
            tip_w = tips[IDX[leg]]
            err_b = float(np.linalg.norm(R.T @ (tip_w - pos) - p_b))
            err_w = float(np.linalg.norm(tip_w - p_w))
            self.tracking.append((ctx.phase, leg, bool(cps[leg]), err_b, err_w))

    def _free_belts(self, ctx, belts, free) -> list[float]:
        """Belt speeds with the ``free`` legs' belts matching their pods' motion at the
        contact (the pod's velocity at its mean contact point, along the heading)."""
        out = [float(belts)] * 4 if isinstance(belts, int | float) else list(belts)
        _, R = self.sense.pose(ctx)
        hv = heading(R)
        cps = self.sense.pod_contacts(ctx)
        kin = ctx.sim.link_kinematics([ctx.robot.pod_links[IDX[leg]] for leg in free])
        for leg, st in zip(free, kin, strict=True):
            v = np.asarray(st.linear_velocity_m_s)
            if cps[leg]:
                rel = np.mean(cps[leg], axis=0) - np.asarray(st.com_position_m)
                v = v + _cross(st.angular_velocity_rad_s, rel.tolist())
            out[IDX[leg]] = float(v @ hv)
        return out

    def keyframe(
        self,
        ctx,
        targets=None,
        shift=(0.0, 0.0, 0.0),
        support=None,
        belts=0.0,
        duration_s=None,
        settle_s=None,
    ):
        """Plan and execute one keyframe (GaitFailure ``unreachable`` if it cannot be
        planned, ``unstable`` if its margin is too small)."""
        try:
            q1, margin = self.plan(ctx, targets, shift, support)
        except IKError as exc:
            raise GaitFailure("unreachable", f"{ctx.phase}: {exc}") from None
        ok = yield from self.execute(ctx, q1, margin, belts, duration_s, settle_s)
        return ok

    def sway(self, ctx, shift):
        """A keyframe shifting the body by ``shift`` over the pods touching now, added to
        the sway offset that :meth:`unsway` takes back."""
        yield from self.keyframe(ctx, shift=shift, support=self.sense.stance(ctx))
        self.sway_offset = self.sway_offset + shift

    def unsway(self, ctx, belts=0.0):
        """Shift the body back by the sway accumulated since the last unsway (or by as
        large a part of it as the legs reach)."""
        if not np.any(self.sway_offset):
            return True
        stance = self.sense.stance(ctx)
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

    def touch_down(self, ctx, max_m: float = 0.05, step_m: float = 0.01):
        """Bring every pod into contact: wait (up to ``settle_max_s``), then lower a pod
        that still hangs (stiff legs on a step and the ground can leave one pod just off
        its surface) by ``step_m`` at a time, at most ``max_m``."""
        t0 = ctx.t_s
        self.moving = True
        self.reach_start(ctx, LEGS)
        sense = self.sense
        while not all(sense.pod_contacts(ctx).values()) and ctx.t_s - t0 < self.g.settle_max_s:
            self.hold_reaching(ctx)
            ctx.set_belts(0.0)
            self.ahead = ("open", True)
            yield
        for _ in range(int(round(max_m / step_m))):
            cps = sense.pod_contacts(ctx)
            missing = [leg for leg in LEGS if not cps[leg]]
            if not missing:
                return True
            _, tip = sense.ends(ctx)
            down = np.array([0.0, 0.0, step_m])
            targets = {
                leg: (tip[IDX[leg]] - down, sense.elevation_world(ctx, leg)) for leg in missing
            }
            try:
                q1, _ = self.plan(ctx, targets)
            except IKError:
                return False
            # lowering a pod only adds support: no margin to check
            yield from self.execute(ctx, q1, math.inf, duration_s=0.25)
        return all(sense.pod_contacts(ctx).values())


def _cross(a, b) -> np.ndarray:
    """``np.cross(a, b)`` of two 3-vectors given as floats, the same products and
    differences (``a1 b2 - a2 b1``, ...) without numpy's general machinery."""
    a0, a1, a2 = a
    b0, b1, b2 = b
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
