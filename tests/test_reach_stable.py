"""Reach with static stability (model/reach_stable.py): its forward kinematics and mass
model against the kinematics and stability modules, the step clearance and the support
polygon's edge distances by hand, the margin of a pose (inside and outside), that a
height found stable is stable lower down, and that the stable limit never exceeds the
kinematic one."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cricket_batch.control.registry import REGISTRY
from cricket_batch.model import reach_problem as rp
from cricket_batch.model import reach_stable as rs
from cricket_batch.model.config import LEGS
from cricket_batch.model.kinematics import home_angles, leg_base_transform, leg_frames
from cricket_batch.model.reach import BodyPose, Lift
from cricket_batch.model.stability import com_body_model, support_margin

FR_LIFT = Lift(*REGISTRY["whole_body"].lifts[0])  # fr; fl, rl and rr on the ground
RR_LIFT = Lift(*REGISTRY["rear_body"].lifts[1])  # rr; fl, fr and rl on the top


def test_leg_geometry_is_the_dh_chain_and_the_mass_model(cfg):
    rb = cfg.robot
    rng = np.random.default_rng(3)
    q16 = np.concatenate([home_angles(rb, x) + rng.uniform(-0.7, 0.7, 4) for x in LEGS])
    acc, mass = np.zeros(3), rb.body_mass_kg + 0.8
    for k, leg in enumerate(LEGS):
        g = rs.LegGeometry(rb, leg)
        q = q16[4 * k : 4 * k + 4]
        ank, tip, mc, knee = g.points(q)
        T, fr = leg_base_transform(rb, leg), leg_frames(rb, q)
        for got, i in ((knee, 2), (ank, 3), (tip, 4)):
            assert got == pytest.approx((T @ fr[i])[:3, 3], abs=1e-12)
        acc += mc
        mass += g.mass_kg
    assert acc / mass == pytest.approx(com_body_model(rb, q16, 0.8), abs=1e-12)


def test_pod_step_clearance_by_hand():
    # step: x >= 1.0, z <= 0.5
    assert rs.pod_step_clearance((0.0, 0.9), (2.0, 0.9), 1.0, 0.5) == pytest.approx(0.4)
    d = 0.5 / math.sqrt(13.0)  # over the edge: nearest the corner
    assert rs.pod_step_clearance((0.0, 0.0), (3.0, 2.0), 1.0, 0.5) == pytest.approx(d)
    # cuts through below the edge (at the face z = 0.3): minus its distance from the edge
    dc = rs.pod_step_clearance((0.0, 0.0), (3.0, 0.9), 1.0, 0.5)
    assert dc < 0
    assert dc == pytest.approx(-abs(0.9 * 1.0 - 3.0 * 0.5) / math.hypot(3.0, 0.9))
    assert rs.pod_step_clearance((1.2, 0.3), (1.4, 0.3), 1.0, 0.5) == pytest.approx(-0.2)
    assert rs.pod_step_clearance((0.0, 0.0), (0.6, 0.2), 1.0, 0.5) == pytest.approx(0.4)


def test_edge_distances_by_hand():
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])  # counter-clockwise
    d = rp._edge_distances(np.array([0.2, 0.2]), tri)
    assert d[:3] == pytest.approx([0.2, 0.6 / math.sqrt(2.0), 0.2])
    assert d[3:] == pytest.approx([0.6 / math.sqrt(2.0)] * 3)  # padded with the largest
    assert min(d) == pytest.approx(support_margin((0.2, 0.2), tri))
    assert min(rp._edge_distances(np.array([1.0, 1.0]), tri)) < 0  # outside


def _home_u(cfg, prob, z, pitch=0.0, face=1.0):
    legs = [home_angles(cfg.robot, x) for x in prob.stand] + [
        home_angles(cfg.robot, prob.lift.leg)
    ] * 3
    head = [0.1] * prob.n0 + [z, pitch, face]
    return np.concatenate([head] + legs)


def _independent_margin(cfg, prob, u, phase):
    """The margin from kinematics.leg_frames and stability.com_body_model."""
    H, z, th, face, q, *lift_q = prob.split(u)
    ql = dict(zip(rs.PHASES, lift_q, strict=True))[phase]
    q16 = np.concatenate([q[x] if x in q else ql for x in LEGS])
    R = BodyPose(z, th).rotation()
    o = np.array([0.0, 0.0, z])
    com = o + R @ com_body_model(cfg.robot, q16, 0.0)
    pts = []
    for x in prob.stand:
        T, fr = leg_base_transform(cfg.robot, x), leg_frames(cfg.robot, q[x])
        ank, tip = (o + R @ (T @ fr[i])[:3, 3] for i in (3, 4))
        trail = ank if x[0] == "f" else tip
        pts += [ank[:2], tip[:2]] if prob.flat[x] else [trail[:2]]
    return support_margin(com[:2], pts), com, pts


def test_home_pose_cannot_lift_a_front_leg(cfg):
    """At home (front pods on their ankles, rear pods on their tips, the body level), the
    centre of mass lies ahead of the fl-ankle / rr-tip diagonal: lifting fr there would
    tip the robot.  The problem's margin is the independent one, negative, and the
    check at the stability margin refuses it."""
    prob = rs.Problem(cfg, FR_LIFT, dict.fromkeys(("fl", "rl", "rr"), False), 0.1)
    u = _home_u(cfg, prob, z=0.27)
    m = prob.margins(u)
    want, com, pts = _independent_margin(cfg, prob, u, "off")
    assert m[0] == pytest.approx(want, abs=1e-12)
    assert com[1] == pytest.approx(0.0, abs=1e-12)  # left-right symmetric
    # by hand: the diagonal from the fl ankle to the rr tip crosses y = 0 at x0; the
    # CoM lies x_c - x0 ahead of it, at sin(angle) of that from the line
    (ax, ay), (bx, by) = pts[0], pts[2]
    x0 = ax + (bx - ax) * ay / (ay - by)
    assert com[0] > x0
    dist = (com[0] - x0) * abs(ay - by) / math.hypot(bx - ax, by - ay)
    assert m[0] == pytest.approx(-dist, abs=1e-12)
    assert not prob.check(u, cfg.gait.stability_margin_m)


def test_flat_pods_give_both_ends(cfg):
    """The same pose with the standing pods counted flat: both ends support (the check
    then fails on the pods not lying flat, not on the margin's arithmetic)."""
    prob = rs.Problem(cfg, FR_LIFT, dict.fromkeys(("fl", "rl", "rr"), True), 0.1)
    u = _home_u(cfg, prob, z=0.27)
    want, _, pts = _independent_margin(cfg, prob, u, "over")
    assert len(pts) == 6
    assert prob.margins(u)[1] == pytest.approx(want, abs=1e-12)
    assert not prob.check(u)  # tilted pods are not flat: an equality is violated


@pytest.fixture(scope="module")
def rr_climb(cfg):
    """One climb of the rr lift with the standing pods flat, with the stability margin."""
    prob = rs.Problem(cfg, RR_LIFT, dict.fromkeys(("fl", "fr", "rl"), True), None)
    m = cfg.gait.stability_margin_m
    first = rs._first_pose(prob, m, 0.5 * cfg.h_m)
    assert first is not None
    return prob, rs.climb(prob, first, m, 2.0 * cfg.h_m)


def test_the_climb_ends_in_a_checked_stable_pose_above_4h(cfg, rr_climb):
    prob, u = rr_climb
    assert prob.check(u, cfg.gait.stability_margin_m)
    p = prob.pose(u)
    assert p.height_m > 4.0 * cfg.h_m
    assert min(p.margins.values()) >= cfg.gait.stability_margin_m - 1e-6
    # the pose's margins are the independent ones
    for phase in rs.PHASES:
        want, _, _ = _independent_margin(cfg, prob, u, phase)
        assert p.margins[phase] == pytest.approx(want, abs=1e-12), phase


@pytest.mark.parametrize("frac", [0.3, 0.6, 0.9])
def test_a_stable_height_is_stable_lower_down(cfg, rr_climb, frac):
    """Monotone on a few points: from the highest pose, a lower step (same lift, same
    choice of flat pods) has a pose with the stability margin."""
    prob, u = rr_climb
    p = prob.pose(u)
    H = frac * p.height_m
    low = rs.best_margin_pose(cfg, RR_LIFT, H, starts_from=[p])
    assert low is not None and low.height_m == pytest.approx(H)
    assert low.margin_m >= cfg.gait.stability_margin_m


@pytest.mark.slow  # a whole search of one lift (the arithmetic's tests stay fast)
def test_the_stable_limit_never_exceeds_the_kinematic(cfg):
    r = rs.lift_reach(cfg, Lift("fl", ("fr",)))
    assert r.stable_pose is not None and r.kinematic_pose is not None
    assert 0 < r.stable_m <= r.kinematic_m
    assert r.kinematic_pose.height_m == r.kinematic_m
    assert r.stable_pose.margin_m >= cfg.gait.stability_margin_m - 1e-6
    assert all(p.margin_m >= cfg.gait.stability_margin_m - 1e-6 for p in r.path)


def test_sagittal_legs_keep_the_centre_of_mass_on_the_centre_line(cfg):
    """theta1 held at 0: every leg in its sagittal plane, so the links' lateral places
    are fixed and mirror each other: the CoM stays on the body's centre line (y = 0)
    whatever the pose, and no lateral shift over the pods is possible."""
    prob = rs.Problem(cfg, RR_LIFT, dict.fromkeys(("fl", "fr", "rl"), True), None, 0.0, 0.0)
    u = rs._first_pose(prob, cfg.gait.stability_margin_m, 0.5 * cfg.h_m)
    assert u is not None
    p = prob.pose(u)
    assert all(q[0] == 0.0 for q in [*p.q.values(), *p.q_lift.values()])
    coms, _ = prob._eval(u)[3]
    assert all(c[1] == pytest.approx(0.0, abs=1e-12) for c in coms)


def test_the_search_is_deterministic(cfg):
    """Fixed starts, no randomness: the same pose, bit for bit, twice."""
    runs = []
    for _ in range(2):
        prob = rs.Problem(cfg, FR_LIFT, dict.fromkeys(("fl", "rl", "rr"), True), None)
        runs.append(rs._first_pose(prob, cfg.gait.stability_margin_m, 0.5 * cfg.h_m))
    assert runs[0] is not None
    assert runs[0].tobytes() == runs[1].tobytes()
