"""The autonomous rolling-to-walking transition (the paper's contribution).

Three separate parts:

* :class:`StepSensor` - a simulated range sensor on the body (a fan of ray casts ahead and
  down) that estimates the step height and the distance to its face.  The supervisor
  never reads the world's configured height.
* a :class:`~cricket_batch.control.criteria.Criterion` - the decision logic, pure and
  unit-tested on synthetic traces, chosen by ``transition.criterion``; the default is the
  paper's energy rule (:class:`~cricket_batch.control.criteria.EnergyCriterion`).
* :class:`TransitionSupervisor` - a controller: rolls, senses, accumulates energy from the
  start of the step negotiation, and hands over to a walking gait when the criterion says.
  It is patient: while a threshold is still ahead, rolling without progress is not a
  failure (the criterion, not a stuck time-out, decides when to stop rolling; the trial's
  time limit still holds).  Before the whole-body gait it backs up from a stalled front
  (``prepare``) until no pod touches the step and it has backed ``prepare_clearance_m``
  further, so the gait starts from a pose it starts from at rest.
"""

from __future__ import annotations

import math

import numpy as np

from ..model.config import Config
from ..model.course import flight_refusal
from .base import Controller, GaitUnavailable, Rolling
from .criteria import STOP, Criterion, Decision, EnergyCriterion, make_criterion
from .registry import REGISTRY, make_controller, walking_gaits
from .rolling_signals import RollingSignals

__all__ = ["Decision", "EnergyCriterion", "StepSensor", "TransitionSupervisor"]


class StepSensor:
    """A fan of rays from a sensor at the body's front, pitched down at the terrain ahead.

    Returns the step height (top hits minus ground hits, medians) and the distance from the
    sensor to the step face along x, or ``None`` where no step is seen."""

    def __init__(self, cfg: Config):
        tr = cfg.transition
        self.range_m = tr.sensor_range_m
        # just ahead of the body's front face, at its top edge
        self.mount = np.array(
            [cfg.robot.body_length_m / 2 + tr.sensor_ahead_m, 0.0, cfg.robot.body_height_m / 2]
        )
        # rays hit the ground plane between 0.05 m and range ahead of the sensor
        self.n = tr.sensor_rays
        self.tip_links: list[int] | None = None

    def sense(self, sim) -> tuple[float, float] | None:
        if self.tip_links is None:
            self.tip_links = [
                sim.link_index(f"{leg}_track_tip") for leg in ("fl", "fr", "rl", "rr")
            ]
        pos, orn = sim.body_pose()
        R = sim.rotation(orn)
        origin = pos + R @ self.mount
        yaw = math.atan2(R[1, 0], R[0, 0])
        fwd = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        # aim each ray at the robot's own support plane (from its track tips: proprioception)
        # d metres ahead, and extend it 3x so raised terrain is hit too
        r = sim_support_z(sim, self.tip_links)
        drop = max(origin[2] - r, 0.05)
        starts, ends = [], []
        for d in np.linspace(0.05, self.range_m, self.n):
            target = origin + 3.0 * (d * fwd + np.array([0.0, 0.0, -drop]))
            starts.append(origin.tolist())
            ends.append(target.tolist())
        hits = sim.ray_test(starts, ends)
        pts = np.array([h[2] for h in hits if h[0] >= 0 and h[0] != sim.robot])
        if len(pts) < 4:
            return None
        z = pts[:, 2]
        ground = np.median(z[z < z.min() + 0.005])
        top = z > z.max() - 0.005  # the step's top surface (face hits lie between)
        height = float(np.median(z[top]) - ground)
        if height < 0.01:
            return None
        dist = float(np.min((pts[top] - origin) @ fwd))
        self.face_x_m = float(origin[0] + dist * fwd[0])  # where the face is (world x)
        return height, dist


def sim_support_z(sim, tip_links) -> float:
    """Lowest track-tip height of the robot (its own support plane, roughly)."""
    frames = sim.link_frames(tip_links)
    return float(min(f[0][2] for f in frames))


class TransitionSupervisor(Controller):
    """Roll; sense the step; accumulate E_Rw, E_Rr from the start of the negotiation; switch
    to walking when the criterion (``transition.criterion``) fires; else rolling finishes
    the step.

    ``lookup(height_m, terrain=None) -> {"T_wb": J, "T_rb": J, ...}`` (one threshold per
    registered walking gait) comes from the threshold table, at the table's own terrain or
    at ``terrain`` (``{"ground_friction": mu}``, the robot's estimate); ``whole(height_m,
    terrain=None) -> {gait: J}`` gives each walking gait's whole-trial energy (for
    criteria that weigh a gait started from scratch); ``success(height_m, terrain=None) ->
    {mode: share}`` each mode's share of the table's trials that climbed there;
    ``explain(height_m, terrain) -> terrain`` the terrain that explains a stall on the
    estimated one (``Thresholds.stall_terrain``; None: the estimate itself)."""

    name = "transition"

    def __init__(self, cfg: Config, lookup, whole=None, success=None, explain=None):
        if (why := flight_refusal("transition supervisor", cfg)) is not None:
            raise GaitUnavailable(why)
        super().__init__(cfg)
        self.lookup = lookup
        self.whole = whole
        self.success = success
        self.explain = explain
        self.terrain_used: dict | None = None  # the terrain of the criterion's table outlook
        self._terrain_key: tuple | None = None  # (estimate, stalled) it was worked out for
        self.signals = RollingSignals(cfg)
        self.friction_estimate: float | None = None
        self.friction_estimate_time_s = math.nan
        self.sensor = StepSensor(cfg)
        self.rolling = Rolling(cfg)
        self.active: Controller = self.rolling
        self.perceived_height_m: float | None = None
        self.thresholds = {g.threshold: math.nan for g in walking_gaits()}
        self.criterion: Criterion | None = None
        self.e0_total = self.e0_rear = None
        self.decision: Decision | None = None
        self.gait: Controller | None = None  # the gait chosen, started after preparing
        self.preparing = False
        self._free_x: float | None = None  # body x where the pods left the step
        self.prep_start_j = self.prep_end_j = math.nan
        self.prep_time_s = math.nan
        self._prep_t0 = math.nan
        self._prep_last_j: float | None = None
        self.prep_energy_j = 0.0  # every "prepare" phase after the switch (the gait's too)
        self._n = 0
        self._sense_every = max(1, int(round(cfg.transition.sense_period_s / cfg.sim.dt_s)))

    def start(self, ctx) -> None:
        self.rolling.start(ctx)
        ctx.phase = "approach"

    @property
    def phase_after_contact(self) -> str:  # the runner's hint on first contact
        return "rolling" if self.decision is None else self.active.phase_after_contact

    def update(self, ctx) -> None:
        self._n += 1
        if self.decision is not None:
            if self.decision.gait == STOP:
                pass  # stopped where it stands (the runner ends the trial)
            elif self.preparing:
                self._prepare(ctx)
            else:
                self.active.update(ctx)
                self.done, self.failure = self.active.done, self.active.failure
            if ctx.sample_due:
                self._meter_preparation(ctx)
            self._record(ctx, *self._energies(ctx))
            return
        if self.criterion is None and self._n % self._sense_every == 0:
            seen = self.sensor.sense(ctx.sim)
            if seen is not None:
                h, dist = seen
                self.perceived_height_m = h
                if dist < self.cfg.transition.sense_distance_m:
                    self.thresholds = self.lookup(h)
                    self.criterion = make_criterion(
                        self.cfg.transition.criterion, self.thresholds, self.cfg, ctx.seed
                    )
                    self._retable(h, None)
                    self.signals.face_x_m = self.sensor.face_x_m
                    self.e0_total = ctx.meter.total_j
                    self.e0_rear = ctx.meter.group_j("rear")
                    ctx.phase = "rolling"
        e_rw = e_rr = 0.0
        if self.criterion is not None:
            e_rw, e_rr = self._energies(ctx)
            energies = {"total": e_rw, "rear": e_rr}
            if ctx.sample_due:
                self._sense_rolling(ctx)
            # where is the front? only asked when it matters (a threshold passed)
            front_up = self.criterion.needs_front(energies) and self._front_up(ctx)
            d = self.criterion.update(ctx.t_s, energies, front_up)
            if d is not None and d.gait == STOP:
                self.decision = d
                self.prep_start_j = ctx.meter.total_j
                self._prep_t0 = ctx.t_s
                ctx.set_belts(0.0)
                ctx.phase = "stopped"
                self.done, self.failure = True, "stopped"
            elif d is not None:
                self.decision = d
                self.gait = make_controller(d.gait, self.cfg, self.perceived_height_m)
                self.prep_start_j = ctx.meter.total_j
                self._prep_t0 = ctx.t_s
                if not front_up and (not REGISTRY[d.gait].front_up_first or d.from_scratch):
                    self.preparing = True
                    ctx.phase = "prepare"
                    ctx.set_belts(-self.cfg.for_gait(d.gait).gait.backup_speed_m_s)
                else:
                    self._start_gait(ctx)
        self._record(ctx, e_rw, e_rr)

    def _sense_rolling(self, ctx) -> None:
        """The rolling signals at this sample; once the floor's friction is estimated, a
        criterion that uses the terrain gets the table's values there (while rolling
        stalls: at the terrain that explains the stall, ``explain``).  The table is asked
        again only when the estimate or the stall changes."""
        sig = self.signals.sample(ctx, ctx.t_s)
        sense = getattr(self.criterion, "sense", None)  # optional (see Criterion)
        if sense is not None:
            sense(sig)
        if sig.friction is not None and self.friction_estimate is None:
            self.friction_estimate = sig.friction
            self.friction_estimate_time_s = ctx.t_s
        if self.friction_estimate is None or not getattr(self.criterion, "uses_terrain", False):
            return  # optional (see Criterion)
        key = (self.friction_estimate, bool(sig.stalled))
        if key == self._terrain_key:
            return
        self._terrain_key = key
        terrain = {"ground_friction": self.friction_estimate}
        if sig.stalled and self.explain is not None:
            terrain = self.explain(self.perceived_height_m, terrain) or terrain
        if terrain != self.terrain_used:
            self.terrain_used = terrain
            self.thresholds = self.lookup(self.perceived_height_m, terrain)
            self._retable(self.perceived_height_m, terrain)

    def _retable(self, h: float, terrain) -> None:
        """Hand the criterion the table's outlook at ``h`` (and ``terrain``)."""
        whole = self.whole(h, terrain) if self.whole is not None else None
        ok = self.success(h, terrain) if self.success is not None else None
        retable = getattr(self.criterion, "retable", None)  # optional (see Criterion)
        if retable is not None:
            retable(self.thresholds, whole, ok)

    def _start_gait(self, ctx) -> None:
        self.preparing = False
        self.prep_end_j = ctx.meter.total_j
        self.prep_time_s = ctx.t_s - self._prep_t0
        self.active = self.gait
        ctx.set_belts(0.0)
        self.active.start(ctx)

    def _prepare(self, ctx) -> None:
        """Back up, legs at home, until no pod touches the step and the body has backed
        ``prepare_clearance_m`` further (the pose the whole-body gait starts from at rest:
        on the ground in front of the step); checked at the sample rate."""
        if not ctx.sample_due:
            return
        x = float(ctx.sim.body_pose_raw()[0][0])
        if self._free_x is None:
            if not ctx.sim.contacts(ctx.world.step):
                self._free_x = x
            return
        if x <= self._free_x - self.cfg.transition.prepare_clearance_m:
            self._start_gait(ctx)

    def _meter_preparation(self, ctx) -> None:
        """Energy of every ``prepare`` phase after the switch (ours and the gait's)."""
        e = ctx.meter.total_j
        if ctx.phase == "prepare":
            if self._prep_last_j is not None:
                self.prep_energy_j += e - self._prep_last_j
            self._prep_last_j = e
        else:
            self._prep_last_j = None

    def _front_up(self, ctx) -> bool:
        """Are the front pods up the step? Their lowest (ankle) ends above the robot's
        rear support by most of the sensed height (proprioception only)."""
        rob = ctx.robot
        ankles = ctx.sim.link_frames(rob.pod_links[:2])
        ground = float(rob.tip_positions()[2:, 2].min())
        lowest = min(f[0][2] for f in ankles)
        frac = self.cfg.transition.front_up_frac
        return lowest - ground > frac * (self.perceived_height_m or 0.0)

    def _energies(self, ctx) -> tuple[float, float]:
        """E_Rw and E_Rr since the start of the negotiation (0 before it)."""
        if self.criterion is None:
            return 0.0, 0.0
        return (ctx.meter.total_j - self.e0_total, ctx.meter.group_j("rear") - self.e0_rear)

    def _record(self, ctx, e_rw: float, e_rr: float) -> None:
        ctx.extra["E_Rw_j"] = e_rw
        ctx.extra["E_Rr_j"] = e_rr
        for g in walking_gaits():
            ctx.extra[g.threshold_column] = self.thresholds.get(g.threshold, math.nan)
        ctx.extra["mode"] = "rolling" if self.decision is None else self.decision.gait

    def command_plan(self, ctx, n_max: int):
        """The walking gait's plan once it runs (nothing else reads the engine then);
        none while rolling, preparing or stopped."""
        d = self.decision
        if d is None or d.gait == STOP or self.preparing:
            return None
        return self.active.command_plan(ctx, n_max)

    def finished(self, ctx) -> bool:
        return self.active.finished(ctx)

    def expects_progress(self, ctx) -> bool:
        """Patient: before the switch, no progress is no failure while a threshold is
        still ahead (once both are passed the criterion fires at its next update: a
        passed threshold fires for one front state or the other); with no threshold here
        (no walking alternative), rolling is judged like rolling alone."""
        if self.decision is None and self.criterion is not None and self.criterion.alternatives:
            return False
        if self.preparing:  # the stuck window starts with the preparation
            return ctx.t_s - self._prep_t0 > self.cfg.trial.stuck_window_s
        return self.active.expects_progress(ctx)

    def gait_energy_j(self, ctx) -> float:
        return ctx.meter.total_j

    def summary(self, ctx) -> dict:
        d = self.decision
        if d is not None:
            reason = d.reason
        elif self.criterion is not None and not self.criterion.alternatives:
            reason = "no walking alternative"
        else:
            reason = None
        if self.preparing:  # the trial ended while backing up
            self.prep_end_j = ctx.meter.total_j
            self.prep_time_s = ctx.t_s - self._prep_t0
        if d is not None:
            self._meter_preparation(ctx)
        return {
            "perceived_height_m": (
                float(self.perceived_height_m) if self.perceived_height_m is not None else math.nan
            ),
            "switched": d is not None,
            "switch_gait": d.gait if d else None,
            "switch_reason": reason,
            "negotiation_start_energy_j": (
                float(self.e0_total) if self.e0_total is not None else math.nan
            ),
            "switch_energy_j": float(self.prep_start_j - self.e0_total) if d else math.nan,
            "preparation_energy_j": float(self.prep_energy_j) if d else math.nan,
            "preparation_time_s": float(self.prep_time_s) if d else math.nan,
            "switch_time_s": float(d.t_s) if d else math.nan,
            "threshold_j": float(d.threshold_j) if d else math.nan,
            **{
                g.threshold_column: float(self.thresholds.get(g.threshold, math.nan))
                for g in walking_gaits()
            },
            "friction_estimate": (
                float(self.friction_estimate) if self.friction_estimate is not None else math.nan
            ),
            "friction_estimate_time_s": float(self.friction_estimate_time_s),
            "decision_ground_friction": float(
                (self.terrain_used or {}).get("ground_friction", math.nan)
            ),
            "stall_time_s": float(self.signals.stall_time_s),
            "E_Rw_final_j": float(ctx.extra.get("E_Rw_j", math.nan)),
            "E_Rr_final_j": float(ctx.extra.get("E_Rr_j", math.nan)),
        }
