"""The judge: success, the failure reasons and the stuck rule, applied at every sample of a
trial.  Pure: it reads numbers (the body's pose and velocity, the track tips) and the
controller's flags, never the simulation, so it is tested on synthetic traces."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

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
    on_top_x_m: float  # every track tip past this x (the course's success line) ...
    on_top_z_m: float  # ... and above this z (its top)
    diverge_speed_m_s: float
    diverge_rate_rad_s: float
    stuck_samples: int  # the stuck window, in samples
    stuck_progress_m: float  # less forward progress than this over the window: stuck
    max_steps: int  # timeout after this many engine steps

    @classmethod
    def of(cls, cfg, course) -> Rules:
        """The rules of a trial of ``cfg`` on ``course`` (:class:`model.course.Course`): on
        top means past its success line and above its top."""
        tr = cfg.trial
        return cls(
            tip_angle_deg=tr.tip_angle_deg,
            upright_tilt_deg=tr.upright_tilt_deg,
            on_top_x_m=course.success_x_m,
            on_top_z_m=course.rise_m + 0.5 * cfg.robot.track_tip_radius_m,
            diverge_speed_m_s=tr.diverge_speed_m_s,
            diverge_rate_rad_s=10 * tr.diverge_speed_m_s,
            stuck_samples=max(1, int(round(tr.stuck_window_s * cfg.sim.sample_rate_hz))),
            stuck_progress_m=tr.stuck_progress_m,
            max_steps=int(round(tr.max_duration_s / cfg.sim.dt_s)),
        )


def tilt_deg(orn) -> float:
    """Angle between the body's z axis and the world's vertical (quaternion x, y, z, w)."""
    x, y, z, w = orn
    return _tilt_of_czz(1 - 2 * (x * x + y * y))  # body z axis . world z


def _tilt_of_czz(czz: float) -> float:
    return math.degrees(math.acos(max(-1.0, min(1.0, czz))))


def _speed(vec) -> float:
    return math.hypot(*vec)


def _rows(fn, arr: np.ndarray) -> np.ndarray:
    """``fn`` of each row (or element) of ``arr``, by the same :mod:`math` call as one
    sample: numpy's vector loops differ from libm in the last bit on some CPUs."""
    return np.array([fn(a) for a in arr.tolist()], dtype=float)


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
            _speed(v) > r.diverge_speed_m_s or _speed(w) > r.diverge_rate_rad_s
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

    def block(self, n_steps, pos, orn, v, w, tips, ctrl, ctx=None) -> tuple[int, Verdict] | None:
        """The judge on a block of samples at once, for a controller whose flags and hooks
        do not change inside the block (``Controller.commands_constant``): arrays with one
        row per sample (``tips`` (S, 4, 3)).  Returns (sample index, verdict) of the first
        sample with a verdict, else None; ``xs`` gains the samples judged.  The same checks
        in the same order as :meth:`__call__` sample by sample (tested)."""
        r = self.rules
        S = len(n_steps)
        pos, orn, v, w = (np.asarray(a, dtype=float) for a in (pos, orn, v, w))
        tips = np.asarray(tips, dtype=float)
        xs0 = len(self.xs)
        self.xs.extend(pos[:, 0].tolist())
        if self._quiet(n_steps, pos, orn, v, w, tips, ctrl, ctx, xs0):
            return None
        checks: list[tuple[np.ndarray, Verdict]] = []
        finite = np.isfinite(pos).all(1) & np.isfinite(v).all(1) & np.isfinite(w).all(1)
        with np.errstate(invalid="ignore"):
            fast = (_rows(_speed, v) > r.diverge_speed_m_s) | (
                _rows(_speed, w) > r.diverge_rate_rad_s
            )
            czz = 1 - 2 * (orn[:, 0] * orn[:, 0] + orn[:, 1] * orn[:, 1])
            tilt = _rows(_tilt_of_czz, czz)
        checks.append((~finite | fast, Verdict(False, DIVERGED)))
        checks.append((tilt > r.tip_angle_deg, Verdict(False, TIPPED)))
        if ctrl.failure:
            checks.append((np.ones(S, bool), Verdict(False, ctrl.failure)))
        on_top = (tilt < r.upright_tilt_deg) & (
            (tips[:, :, 0] > r.on_top_x_m) & (tips[:, :, 2] > r.on_top_z_m)
        ).all(1)
        if ctrl.finished(ctx):
            checks.append((on_top, Verdict(True, None)))
        if ctrl.done:
            checks.append((~on_top, Verdict(False, STUCK)))
        if ctrl.expects_progress(ctx):
            checks.append((self._stuck(xs0, S), Verdict(False, STUCK)))
        checks.append((np.asarray(n_steps) >= r.max_steps, Verdict(False, TIMEOUT)))
        any_hit = np.zeros(S, bool)
        for hit, _ in checks:
            any_hit |= hit
        first = np.flatnonzero(any_hit)
        if not first.size:
            return None
        j = int(first[0])
        del self.xs[xs0 + j + 1 :]
        return j, next(verdict for hit, verdict in checks if hit[j])

    def _stuck(self, xs0: int, S: int) -> np.ndarray:
        """The stuck rule at each of the block's samples (``xs`` already has them)."""
        k, progress = self.rules.stuck_samples, self.rules.stuck_progress_m
        lo = max(0, xs0 - k)
        xs = np.asarray(self.xs[lo:])
        idx = xs0 - lo + np.arange(S)  # each sample's index in that tail
        back = idx - k
        ok = back >= 0
        stuck = np.zeros(S, bool)
        stuck[ok] = np.abs(xs[idx[ok]] - xs[back[ok]]) < progress
        return stuck

    def _quiet(self, n_steps, pos, orn, v, w, tips, ctrl, ctx, xs0: int) -> bool:
        """A few whole-block tests that, when they pass, show that no sample of the block
        has a verdict (each bound is a little inside its rule, so that rounding cannot
        hide one); False sends the block through every check."""
        r = self.rules
        slack = 1.0 - 1e-9
        if ctrl.failure or ctrl.done or n_steps[-1] >= r.max_steps:
            return False
        if not (np.isfinite(pos).all() and np.isfinite(orn).all()):
            return False
        # NaN speeds fail these comparisons: not quiet
        if not ((v * v).sum(1).max() < (slack * r.diverge_speed_m_s) ** 2):
            return False
        if not ((w * w).sum(1).max() < (slack * r.diverge_rate_rad_s) ** 2):
            return False
        czz = 1 - 2 * (orn[:, 0] * orn[:, 0] + orn[:, 1] * orn[:, 1])
        if not (czz.min() > math.cos(math.radians(r.tip_angle_deg)) + 1e-9):
            return False
        if tips[:, :, 0].min(axis=1).max() > r.on_top_x_m - 1e-9:
            return False  # some sample may have every tip past the line
        return not (ctrl.expects_progress(ctx) and self._stuck(xs0, len(n_steps)).any())
