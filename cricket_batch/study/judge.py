"""The judge: success, the failure reasons and the stuck rule, applied at every sample of a
trial.  Pure: it reads numbers (the body's pose and velocity, the track tips) and the
controller's flags, never the simulation, so it is tested on synthetic traces."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

# the judge's failure reasons (a controller may end a trial with its own: ``ctrl.failure``)
DIVERGED = "diverged"  # non-finite state, or the body faster than the diverge speeds
TIPPED = "tipped"  # body tilt past trial.tip_angle_deg
STUCK = "stuck"  # no forward progress over the stuck window, or the controller gave up
TIMEOUT = "timeout"  # trial.max_duration_s reached


class Verdict(NamedTuple):
    success: bool
    failure: str | None


@dataclass(frozen=True)
class Rules:
    tip_angle_deg: float  # tipped above this tilt
    upright_tilt_deg: float  # on top only below this tilt
    on_top_x_m: float  # every track tip past this x ...
    on_top_z_m: float  # ... and above this z
    diverge_speed_m_s: float
    diverge_rate_rad_s: float
    stuck_samples: int  # the stuck window, in samples
    stuck_progress_m: float  # less forward progress than this over the window: stuck
    max_steps: int  # timeout after this many engine steps

    @classmethod
    def of(cls, cfg, step_x_m: float, step_height_m: float) -> Rules:
        tr = cfg.trial
        return cls(
            tip_angle_deg=tr.tip_angle_deg,
            upright_tilt_deg=tr.upright_tilt_deg,
            on_top_x_m=step_x_m + tr.success_margin_m,
            on_top_z_m=step_height_m + 0.5 * cfg.robot.track_tip_radius_m,
            diverge_speed_m_s=tr.diverge_speed_m_s,
            diverge_rate_rad_s=10 * tr.diverge_speed_m_s,
            stuck_samples=max(1, int(round(tr.stuck_window_s * cfg.sim.sample_rate_hz))),
            stuck_progress_m=tr.stuck_progress_m,
            max_steps=int(round(tr.max_duration_s / cfg.sim.dt_s)),
        )


def tilt_deg(orn) -> float:
    """Angle between the body's z axis and the world's vertical (quaternion x, y, z, w)."""
    x, y, z, w = orn
    czz = 1 - 2 * (x * x + y * y)  # body z axis . world z
    return math.degrees(math.acos(max(-1.0, min(1.0, czz))))


class Judge:
    """Call once per sample, in order; returns a :class:`Verdict` when the trial ends,
    else None.  ``xs`` keeps the body's x at every sample (the stuck rule's trace).

    The checks, in order: diverged, tipped, the controller's failure, on top (success
    once the controller agrees it is finished), the controller done but not on top
    (stuck), no progress over the stuck window while the controller expects progress
    (stuck), timeout."""

    def __init__(self, rules: Rules):
        self.rules = rules
        self.xs: list[float] = []

    def __call__(
        self,
        n_steps: int,
        pos: Sequence[float],
        orn: Sequence[float],
        v: Sequence[float],
        w: Sequence[float],
        tips: Callable[[], Sequence[Sequence[float]]],
        ctrl,
        ctx=None,
    ) -> Verdict | None:
        r = self.rules
        xs = self.xs
        xs.append(pos[0])
        if not all(map(math.isfinite, (*pos, *v, *w))) or (
            math.hypot(*v) > r.diverge_speed_m_s or math.hypot(*w) > r.diverge_rate_rad_s
        ):
            return Verdict(False, DIVERGED)
        tilt = tilt_deg(orn)
        if tilt > r.tip_angle_deg:
            return Verdict(False, TIPPED)
        if ctrl.failure:
            return Verdict(False, ctrl.failure)
        on_top = tilt < r.upright_tilt_deg and all(
            tip[0] > r.on_top_x_m and tip[2] > r.on_top_z_m for tip in tips()
        )
        if on_top and ctrl.finished(ctx):
            return Verdict(True, None)
        if ctrl.done and not on_top:
            return Verdict(False, STUCK)
        k = r.stuck_samples
        if len(xs) > k and ctrl.expects_progress(ctx):
            if abs(xs[-1] - xs[-1 - k]) < r.stuck_progress_m:
                return Verdict(False, STUCK)
        if n_steps >= r.max_steps:
            return Verdict(False, TIMEOUT)
        return None
