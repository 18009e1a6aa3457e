"""Reach study: its geometry on hand-computed cases, the leg-reach test at the home pose
and at the edges of the workspace and the joint ranges, and the limit it finds."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cricket_batch.control.registry import REGISTRY
from cricket_batch.model import reach
from cricket_batch.model.kinematics import home_angles, joint_limits, leg_base_transform, leg_frames


def test_step_distance_by_hand():
    # step: x >= 1.0, z <= 0.5
    assert reach.step_distance((0.5, 0.2), 1.0, 0.5) == pytest.approx(0.5)  # the face
    assert reach.step_distance((1.5, 0.8), 1.0, 0.5) == pytest.approx(0.3)  # the top
    assert reach.step_distance((0.7, 0.9), 1.0, 0.5) == pytest.approx(0.5)  # the edge: 3-4-5
    assert reach.step_distance((1.2, 0.3), 1.0, 0.5) == pytest.approx(-0.2)  # inside
    assert reach.step_distance((1.1, 0.45), 1.0, 0.5) == pytest.approx(-0.05)


def test_segment_clear_by_hand():
    # horizontal, 0.4 over the top
    assert reach.segment_clear((0.0, 0.9), (2.0, 0.9), 1.0, 0.5, 0.4)
    assert not reach.segment_clear((0.0, 0.9), (2.0, 0.9), 1.0, 0.5, 0.41)
    # passes over the edge: nearest the corner, 0.5 / sqrt(13) = 0.1387 from it
    d = 0.5 / math.sqrt(13.0)
    assert reach.segment_clear((0.0, 0.0), (3.0, 2.0), 1.0, 0.5, d - 1e-6)
    assert not reach.segment_clear((0.0, 0.0), (3.0, 2.0), 1.0, 0.5, d + 1e-6)
    # cuts through the step below its edge (at the face z = 0.3): never clear, though
    # both ends and the corner are more than 0.1 away from it
    assert not reach.segment_clear((0.0, 0.0), (3.0, 0.9), 1.0, 0.5, 0.0)
    assert not reach.segment_clear((0.0, 0.0), (3.0, 0.9), 1.0, 0.5, 0.1)
    # wholly on the face's side
    assert reach.segment_clear((0.0, 0.0), (0.6, 0.2), 1.0, 0.5, 0.4)


def test_body_pose_by_hand():
    pose = reach.BodyPose(0.3, math.radians(30.0))
    p = pose.to_world((0.2, 0.1, 0.0))
    assert p == pytest.approx([0.2 * math.cos(math.radians(30)), 0.1, 0.3 + 0.1])
    assert pose.to_body(p) == pytest.approx([0.2, 0.1, 0.0])


def test_pod_from_lead_by_hand(cfg):
    a4 = cfg.robot.dh[3].a_m
    ank, tip = reach.pod_from_lead(cfg.robot, "fl", (1.0, 0.5), 0.0)
    assert ank == pytest.approx([1.0 - a4, 0.5]) and tip == pytest.approx([1.0, 0.5])
    ank, tip = reach.pod_from_lead(cfg.robot, "rl", (1.0, 0.5), math.radians(30.0))
    assert ank == pytest.approx([1.0, 0.5])
    assert tip == pytest.approx([1.0 - a4 * math.sqrt(3) / 2, 0.5 - a4 / 2])


def _world_ends(cfg, leg, q, pose):
    T = leg_base_transform(cfg.robot, leg)
    fr = leg_frames(cfg.robot, q)
    ank, tip = ((T @ fr[i])[:3, 3] for i in (3, 4))
    return [pose.to_world(p)[[0, 2]] for p in (ank, tip)]


@pytest.mark.parametrize("leg", ["fl", "fr", "rl", "rr"])
def test_planar_ik_reproduces_the_pose(cfg, leg):
    """Both elbows' angles put the ends back where forward kinematics had them."""
    pose = reach.BodyPose(0.27, 0.0)
    rng = np.random.default_rng(1)
    home = home_angles(cfg.robot, leg)
    for _ in range(5):
        q = home + np.r_[0.0, rng.uniform(-0.6, 0.6, 3)]
        ank, tip = _world_ends(cfg, leg, q, pose)
        d = tip - ank
        sign = 1.0 if leg[0] == "f" else -1.0
        tip_b = pose.to_body((tip[0], reach._home_tip_y(cfg.robot, leg), tip[1]))
        sols = reach.planar_ik(cfg.robot, leg, tip_b, math.atan2(d[1], sign * d[0]))
        assert len(sols) == 2
        assert any(np.allclose(s, q, atol=1e-9) for s in sols)
        for s in sols:
            a2, t2 = _world_ends(cfg, leg, s, pose)
            assert a2 == pytest.approx(ank, abs=1e-9) and t2 == pytest.approx(tip, abs=1e-9)


@pytest.mark.parametrize("leg", ["fl", "fr"])
def test_leg_reaches_home_and_the_edges_of_its_ranges(cfg, leg):
    """0.05 rad inside either end of the shoulder (j2) and ankle (j4) ranges: reachable;
    0.05 rad outside: not, because the other elbow would put the knee (j3, kept at home,
    80 deg) at -80 deg, outside its range of home -120/+120 deg (-40 deg at the least)."""
    pose = reach.BodyPose(0.27, 0.0)
    home = home_angles(cfg.robot, leg)
    assert reach.leg_reaches(cfg.robot, leg, pose, *_world_ends(cfg, leg, home, pose))
    lo, hi = joint_limits(cfg.robot, leg)
    for j in (1, 3):
        for end, inward in ((lo, 1.0), (hi, -1.0)):
            q = home.copy()
            q[j] = end[j] + inward * 0.05
            assert reach.leg_reaches(cfg.robot, leg, pose, *_world_ends(cfg, leg, q, pose))
            q[j] = end[j] - inward * 0.05
            assert not reach.leg_reaches(cfg.robot, leg, pose, *_world_ends(cfg, leg, q, pose))


def test_leg_reaches_no_further_than_a2_plus_a3(cfg):
    """The ankle a2 + a3 straight ahead of the shoulder (the leg stretched, pod flat):
    reachable just inside, not just outside (joint ranges aside)."""
    rb = cfg.robot
    wide = rb.model_copy(update={"joint_range_rad": (math.pi,) * 4})
    reach._home_tip_y_cached.cache_clear()
    pose = reach.BodyPose(0.27, 0.0)
    a23, a4 = rb.dh[1].a_m + rb.dh[2].a_m, rb.dh[3].a_m
    s = pose.to_world(reach.leg_base_position(rb, "fl"))
    for d, ok in ((a23 - 1e-4, True), (a23 + 1e-4, False)):
        ank = np.array([s[0] + d * math.cos(0.3), s[2] - d * math.sin(0.3)])
        tip = ank + np.array([a4, 0.0])
        assert reach.leg_reaches(wide, "fl", pose, ank, tip) is ok


def test_the_default_robot_reaches_4h_and_not_a_metre(cfg):
    h = cfg.h_m
    for lift in [reach.Lift(*x) for x in REGISTRY["whole_body"].lifts]:
        found = reach.lift_feasible(cfg, lift, 4 * h)
        assert found is not None, lift
        assert reach.body_clear(cfg.robot, found.body, found.face_x_m, 4 * h)
    assert reach.lift_feasible(cfg, reach.Lift("rl", ("fl", "fr")), 1.0) is None


@pytest.mark.slow
def test_reach_cli_prints_each_gait(root):
    import subprocess
    import sys

    r = subprocess.run(
        [sys.executable, "-m", "cricket_batch.cli", "reach"],
        cwd=root,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    for gait in ("whole_body", "rear_body"):
        assert f"{gait}: kinematic" in r.stdout, r.stdout
    assert r.stdout.count("statically stable") == 2
    assert "searched the rr lift (4/4)" in r.stderr


def test_reach_cli_refuses_a_bad_height_before_searching(capsys):
    from cricket_batch.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["reach", "--pose-at", "tall"])
    err = capsys.readouterr().err
    assert exc.value.code == 2
    assert len(err.splitlines()) == 1 and err.startswith("error:"), err
