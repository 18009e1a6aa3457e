"""The judge on synthetic traces: no simulation."""

from __future__ import annotations

import math

import pytest

from cricket_batch.study.judge import (
    DIVERGED,
    STUCK,
    TIMEOUT,
    TIPPED,
    Judge,
    Rules,
    Verdict,
    tilt_deg,
)

RULES = Rules(
    tip_angle_deg=60.0,
    upright_tilt_deg=20.0,
    on_top_x_m=1.0,
    on_top_z_m=0.2,
    diverge_speed_m_s=5.0,
    diverge_rate_rad_s=50.0,
    stuck_samples=3,
    stuck_progress_m=0.01,
    max_steps=1000,
)
LEVEL = (0.0, 0.0, 0.0, 1.0)
STILL = (0.0, 0.0, 0.0)
BELOW = [(0.5, 0.0, 0.0)] * 4  # tips in front of the step, on the ground
ON_TOP = [(1.1, 0.0, 0.25)] * 4


class Ctrl:
    """A controller's flags as the judge reads them."""

    def __init__(self, failure=None, done=False, finished=True, progress=True):
        self.failure, self.done = failure, done
        self._finished, self._progress = finished, progress
        self.asked_finished = 0

    def finished(self, ctx):
        self.asked_finished += 1
        return self._finished

    def expects_progress(self, ctx):
        return self._progress


def quat_about_x(deg: float):
    a = math.radians(deg) / 2
    return (math.sin(a), 0.0, 0.0, math.cos(a))


def run(judge, xs, ctrl, tips=BELOW, orn=LEVEL, v=STILL, w=STILL, step0=10, dstep=10):
    """Feed one sample per x; the first verdict and the sample it came at."""
    for i, x in enumerate(xs):
        out = judge(step0 + i * dstep, (x, 0.0, 0.1), orn, v, w, lambda: tips, ctrl)
        if out is not None:
            return out, i
    return None, len(xs)


def test_tilt_of_quaternions():
    assert tilt_deg(LEVEL) == 0.0
    assert tilt_deg(quat_about_x(30.0)) == pytest.approx(30.0, abs=1e-9)
    assert tilt_deg(quat_about_x(180.0)) == pytest.approx(180.0, abs=1e-6)


def test_moving_forward_below_the_top_goes_on():
    verdict, i = run(Judge(RULES), [0.0, 0.1, 0.2, 0.3, 0.4, 0.5], Ctrl())
    assert verdict is None and i == 6


def test_on_top_and_finished_is_success():
    verdict, i = run(Judge(RULES), [0.0, 0.1], Ctrl(), tips=ON_TOP)
    assert verdict == Verdict(True, None) and i == 0


def test_on_top_but_controller_not_finished_goes_on():
    ctrl = Ctrl(finished=False)
    verdict, _ = run(Judge(RULES), [0.0, 0.1, 0.2], ctrl, tips=ON_TOP)
    assert verdict is None and ctrl.asked_finished == 3


def test_one_tip_short_of_the_top_is_not_success():
    tips = [*ON_TOP[:3], (1.1, 0.0, 0.19)]  # the last tip 1 cm below the top threshold
    verdict, _ = run(Judge(RULES), [0.0, 0.1], Ctrl(), tips=tips)
    assert verdict is None


def test_tilted_on_top_is_not_success_and_finished_is_not_asked():
    ctrl = Ctrl()
    verdict, _ = run(Judge(RULES), [0.0, 0.1], ctrl, tips=ON_TOP, orn=quat_about_x(25.0))
    assert verdict is None and ctrl.asked_finished == 0


def test_tipped_past_the_angle():
    verdict, i = run(Judge(RULES), [0.0], Ctrl(), orn=quat_about_x(61.0))
    assert verdict == Verdict(False, TIPPED) and i == 0


def test_diverged_on_speed_on_rate_and_on_nan():
    assert run(Judge(RULES), [0.0], Ctrl(), v=(5.1, 0.0, 0.0))[0] == Verdict(False, DIVERGED)
    assert run(Judge(RULES), [0.0], Ctrl(), w=(0.0, 0.0, 50.1))[0] == Verdict(False, DIVERGED)
    assert run(Judge(RULES), [math.nan], Ctrl())[0] == Verdict(False, DIVERGED)
    assert run(Judge(RULES), [0.0], Ctrl(), v=(4.9, 0.0, 0.0))[0] is None


def test_divergence_is_judged_before_tipping():
    verdict, _ = run(Judge(RULES), [0.0], Ctrl(), orn=quat_about_x(90.0), v=(9.0, 0.0, 0.0))
    assert verdict.failure == DIVERGED


def test_the_controllers_failure_ends_the_trial_with_its_reason():
    verdict, _ = run(Judge(RULES), [0.0], Ctrl(failure="unreachable"), tips=ON_TOP)
    assert verdict == Verdict(False, "unreachable")


def test_controller_done_below_the_top_is_stuck():
    verdict, i = run(Judge(RULES), [0.0, 0.1], Ctrl(done=True))
    assert verdict == Verdict(False, STUCK) and i == 0


def test_no_progress_over_the_window_is_stuck():
    # the window is 3 samples: the 4th sample compares with the 1st
    verdict, i = run(Judge(RULES), [0.0, 0.003, 0.006, 0.009, 0.012], Ctrl())
    assert verdict == Verdict(False, STUCK) and i == 3


def test_just_enough_progress_is_not_stuck():
    verdict, _ = run(Judge(RULES), [0.0, 0.004, 0.008, 0.012, 0.016, 0.020], Ctrl())
    assert verdict is None


def test_no_progress_is_fine_when_the_controller_expects_none():
    verdict, _ = run(Judge(RULES), [0.0] * 10, Ctrl(progress=False))
    assert verdict is None


def test_timeout_at_the_step_limit():
    verdict, i = run(Judge(RULES), [0.1 * k for k in range(20)], Ctrl(), step0=0, dstep=100)
    assert verdict == Verdict(False, TIMEOUT) and i == 10


def test_rules_from_the_config():
    from cricket_batch.model.config import load_config
    from cricket_batch.model.course import Course

    cfg = load_config(None)
    r = Rules.of(cfg, Course.of(cfg, 0.12, 0.5, 0.9))
    tr = cfg.trial
    assert r.on_top_x_m == 0.5 + tr.success_margin_m
    assert r.on_top_z_m == 0.12 + 0.5 * cfg.robot.track_tip_radius_m
    assert r.diverge_rate_rad_s == 10 * tr.diverge_speed_m_s
    assert r.max_steps == round(tr.max_duration_s / cfg.sim.dt_s)
    assert r.stuck_samples == round(tr.stuck_window_s * cfg.sim.sample_rate_hz)


# ---- the judge on a block of samples at once (Judge.block) equals it sample by sample

from hypothesis import given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


@st.composite
def traces(draw):
    """A synthetic trace: per sample the body's x, tilt, speeds and the tips' heights."""
    n = draw(st.integers(1, 30))
    xs = draw(st.lists(st.floats(0.0, 1.5), min_size=n, max_size=n))
    tilt = draw(st.lists(st.sampled_from([0.0, 10.0, 30.0, 70.0]), min_size=n, max_size=n))
    speed = draw(st.lists(st.sampled_from([0.0, 0.2, 6.0, math.nan]), min_size=n, max_size=n))
    up = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    flags = draw(
        st.fixed_dictionaries(
            {
                "failure": st.sampled_from([None, "unreachable"]),
                "done": st.booleans(),
                "finished": st.booleans(),
                "progress": st.booleans(),
            }
        )
    )
    first = draw(st.integers(0, 5))
    return xs, tilt, speed, up, flags, first


@settings(max_examples=200, deadline=None)
@given(traces())
def test_block_judge_equals_the_judge_sample_by_sample(trace):
    import numpy as np

    xs, tilt, speed, up, flags, first = trace
    n = len(xs)
    steps = [1000 - 10 * (n - i) + 10 * first for i in range(n)]  # some reach the timeout
    orn = [quat_about_x(a) for a in tilt]
    v = [(s, 0.0, 0.0) for s in speed]
    tips = [ON_TOP if u else BELOW for u in up]
    pos = [(x, 0.0, 0.1) for x in xs]
    history = [0.3, 0.31][: first % 3]  # samples judged before the block

    one = Judge(RULES)
    one.xs.extend(history)
    want = None
    for i in range(n):
        out = one(steps[i], pos[i], orn[i], v[i], STILL, lambda i=i: tips[i], Ctrl(**flags))
        if out is not None:
            want = (i, out)
            break
    blk = Judge(RULES)
    blk.xs.extend(history)
    got = blk.block(
        np.array(steps), np.array(pos), np.array(orn), np.array(v), np.zeros((n, 3)),
        np.array(tips), Ctrl(**flags),
    )  # fmt: skip
    assert got == want
    assert blk.xs == one.xs
