"""Walking blocks (``engine/mujoco_replay.py``, ``study/walk_blocks.py``): a planned span of
engine steps in one call, the trial's loop replayed on its record, must give exactly the
trial that step-by-step stepping gives - rows and series, the controller's own reads
included - whether the plan holds (no rule fires) or the controller leaves it (a rule
fires: the block is redone up to there and the trial goes on step by step)."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("mujoco")

from cricket_batch.control.base import Controller  # noqa: E402
from cricket_batch.control.trajectory import Quintic  # noqa: E402
from cricket_batch.engine.mujoco_replay import Replay  # noqa: E402
from cricket_batch.study.trial import run_trial  # noqa: E402


def _mj(cfg, **mujoco):
    return cfg.model_copy(
        update={
            "sim": cfg.sim.model_copy(update={"engine": "mujoco"}),
            "mujoco": cfg.mujoco.model_copy(update=mujoco),
            "trial": cfg.trial.model_copy(update={"max_duration_s": 0.6}),
        }
    )


class Wiggle(Controller):
    """A short keyframe move of the front legs along a quintic, then a hold; it reads the
    engine at every step (pod contacts, tips, the CoM) and records what it read at every
    sample.  ``nudge_at``: from that step on it adds a small offset to its targets, which
    its plan does not know of (a feedback rule firing inside a block).  ``ray_at``: it casts
    a ray at that step (a read the block does not record).  ``push_at``: it applies a
    force at that step (a command the block does not know of)."""

    name = "wiggle"

    def __init__(self, cfg, nudge_at=None, ray_at=None, push_at=None):
        super().__init__(cfg)
        self.nudge_at, self.ray_at, self.push_at = nudge_at, ray_at, push_at
        self.dt = cfg.sim.dt_s

    def start(self, ctx):
        q0 = ctx.robot.q_target.copy()
        q1 = q0.copy()
        q1[1:3] += (0.15, -0.1)  # the front-left leg's shoulder 2 and knee
        q1[5:7] += (0.15, -0.1)
        tr = Quintic(q0, q1, 0.3)
        ts = [k * self.dt for k in range(400)]
        self.Q, self.QD = tr.eval_rows(ts)
        self.q1 = q1
        ctx.robot.hold(q0)

    def _k(self, ctx) -> int:
        return int(round(ctx.t_s / self.dt))

    def update(self, ctx):
        k = self._k(ctx)
        sim, rob = ctx.sim, ctx.robot
        cps = sim.link_contact_points(rob.pod_links)
        tips = sim.link_positions(rob.tip_links)
        if ctx.sample_due:
            pos, _ = sim.body_pose()
            com = sim.link_com_positions(list(range(20)))
            v, w = sim.body_velocity_raw()
            ctx.extra.update(
                contacts=float(sum(len(c) for c in cps)),
                tip_z_m=float(tips[0][2]),
                com_x_m=float(com[3, 0]),
                body_z_m=float(pos[2]),
                rate_y=float(w[1]),
            )
        if k == self.ray_at:
            pos, _ = sim.body_pose()
            ((hit, frac, _p),) = sim.ray_test([[pos[0], pos[1], 0.5]], [[pos[0], pos[1], -1]])
            ctx.extra["ray_frac"] = float(frac)
        if k == self.push_at:  # a command to the engine the block does not know of
            pos, _ = sim.body_pose()
            sim.apply_force(rob.pod_links[0], (0.0, 0.0, 30.0), pos.tolist())
        q, qd = self.Q[k], self.QD[k]
        if k == self.nudge_at:
            q = q + 0.002
        ctx.robot.hold(q, qd)
        ctx.set_belts(0.0)

    def command_plan(self, ctx, n_max):
        k = self._k(ctx)
        if k == self.nudge_at:
            return None  # not knowing what comes next: this step one at a time
        m = min(n_max, len(self.Q) - 1 - k)
        return (self.Q[k + 1 : k + 1 + m], self.QD[k + 1 : k + 1 + m]) if m > 0 else None

    def expects_progress(self, ctx):
        return False


def _same_trial(a, b) -> None:
    ra, rb = a.row, b.row
    diff = [k for k in ra if ra[k] != rb[k] and ra[k] == ra[k]]
    assert not diff, {k: (ra[k], rb[k]) for k in diff}
    sa, sb = a.series, b.series
    assert list(sa.columns) == list(sb.columns) and sa.shape == sb.shape
    bad = [c for c in sa.columns if not sa[c].equals(sb[c])]
    assert not bad, bad


def _count(monkeypatch) -> dict:
    seen = {"blocks": 0, "redone": 0}
    start, redo = Replay.start, Replay.redo

    def started(self):
        seen["blocks"] += 1
        start(self)

    def redone(self, i):
        seen["redone"] += 1
        redo(self, i)

    monkeypatch.setattr(Replay, "start", started)
    monkeypatch.setattr(Replay, "redo", redone)
    return seen


@pytest.mark.parametrize("k", [2, 1], ids=["2-physics-steps", "1-physics-step"])
@pytest.mark.parametrize(
    ("nudge_at", "ray_at", "push_at"),
    [(None, None, None), (37, None, None), (None, 52, None), (None, None, 61)],
    ids=["plan", "rule", "ray", "push"],
)
def test_walking_blocks_give_the_step_by_step_trial(cfg, monkeypatch, nudge_at, ray_at, push_at, k):
    """A move and a hold in blocks, at two and at one physics step per control step: the
    same row and series as step by step, when the plan holds (no block redone), when the
    controller leaves it at step 37 (a rule fires: that block is redone there), when it
    reads what the block does not record (a ray at step 52: the block redone there, the
    engine itself answers), and when it gives the engine a command (a force at step 61:
    likewise)."""
    h = 1.0 * cfg.h_m

    def wiggle():
        return Wiggle(cfg, nudge_at, ray_at, push_at)

    per_step = run_trial(
        _mj(cfg, block_samples=0, physics_substeps=k), "rolling", h, 0, controller=wiggle()
    )
    seen = _count(monkeypatch)
    blocks = run_trial(_mj(cfg, physics_substeps=k), "rolling", h, 0, controller=wiggle())
    assert seen["blocks"] > 1
    assert seen["redone"] == (0 if nudge_at is ray_at is push_at is None else 1)
    _same_trial(per_step, blocks)
    assert blocks.row["failure_reason"] == "timeout"  # a verdict inside a block
    ex = blocks.series
    assert ex["contacts"].max() > 0 and np.isfinite(ex["rate_y"]).all()
    if ray_at is not None:
        assert math.isfinite(ex["ray_frac"].dropna().iloc[0])


def test_a_walking_gait_in_blocks_gives_the_step_by_step_trial(cfg, monkeypatch):
    """The whole-body gait's first seconds (the approach roll, its end, the front pods
    flattened by a keyframe, the holds): its own plans (``Motion.plan_ahead``) in blocks,
    some left where a roll ends, and the same trial as step by step."""
    c = _mj(cfg)
    c = c.model_copy(update={"trial": c.trial.model_copy(update={"max_duration_s": 4.0})})
    per_step = run_trial(
        c.model_copy(update={"mujoco": c.mujoco.model_copy(update={"block_samples": 0})}),
        "whole_body",
        cfg.h_m,
        0,
    )
    seen = _count(monkeypatch)
    blocks = run_trial(c, "whole_body", cfg.h_m, 0)
    assert seen["blocks"] > 5 and seen["redone"] > 0
    _same_trial(per_step, blocks)
    assert set(blocks.series["phase"]) >= {"approach", "lift_fr"}
