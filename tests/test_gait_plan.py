"""The walking gaits' planning (control/gait_plan.py) without a simulation: a lift's
heights and keyframes over a step, the tip of a pod from its ankle, the sway grid and
score, the keyframe planner (a sway keeps the pods in place and moves the CoM less than
the body), the tilt pivot; and the runner turning a GaitFailure into the failure."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from cricket_batch.control.gait_motion import GaitFailure
from cricket_batch.control.gait_plan import (
    IDX,
    LegModel,
    belly_over_edge,
    lift_heights,
    nose_up,
    pivot_shift,
    raise_pitch,
    step_clearance,
    step_on_keyframes,
    sway_grid,
    sway_score,
    tilted,
    tip_from_ankle,
    via_targets,
)
from cricket_batch.control.registry import make_controller as make_gait
from cricket_batch.model.config import LEGS
from cricket_batch.model.kinematics import home_angles

X = np.array([1.0, 0.0, 0.0])


def _g(**kw):
    base = dict(lift_clearance_m=0.04, land_pitch_deg=0.0, press_m=0.01, raise_pitch_max_deg=70.0)
    base.update(kw)
    return SimpleNamespace(**base)


# ----------------------------------------------------------------- lift heights
def test_flat_landing_heights_are_step_plus_radius():
    # land pitch 0: the cap centre lands one radius over the top, clears it by the clearance
    z_clear, z_land, lam = lift_heights(_g(), H=0.1, r=0.02, a4=0.2, overhang_m=0.05, trail_min=0)
    assert z_clear == pytest.approx(0.16)
    assert z_land == pytest.approx(0.12)
    assert lam == 0.0


def test_lift_amplitude_grows_one_for_one_with_the_step_height():
    g = _g(land_pitch_deg=20.0)
    lo = lift_heights(g, H=0.06, r=0.02, a4=0.2, overhang_m=0.05, trail_min=-1.0)
    hi = lift_heights(g, H=0.18, r=0.02, a4=0.2, overhang_m=0.05, trail_min=-1.0)
    assert hi[0] - lo[0] == pytest.approx(0.12)
    assert hi[1] - lo[1] == pytest.approx(0.12)
    # the trailing end far below: the full land pitch, z_land = H + r/cos + d tan
    lam = math.radians(20.0)
    assert lo[2] == pytest.approx(lam)
    assert lo[1] == pytest.approx(0.06 + 0.02 / math.cos(lam) + 0.05 * math.tan(lam))


def test_land_pitch_is_cut_when_the_trailing_end_would_touch():
    # trailing end may come no lower than the landing height: the pod lands level
    g = _g(land_pitch_deg=20.0)
    _, z_land, lam = lift_heights(g, H=0.1, r=0.02, a4=0.2, overhang_m=0.0, trail_min=0.2)
    # the pitch that keeps the trailing end at trail_min for the landing height
    assert lam == pytest.approx(math.asin((z_land - 0.2) / 0.2))
    assert lam < 0  # the leading end lower than the trailing one
    assert z_land > 0.12  # a tilted pod: its cap centre more than r over the top


def test_raise_pitch_steep_front_is_capped():
    g = _g(raise_pitch_max_deg=30.0)
    # lam_low = asin((0.3 - 0.1) / 0.2) = 90 deg: capped at 30 deg (steep) or the land pitch
    assert raise_pitch(g, 0.0, 0.1, 0.3, 0.1, 0.2, steep_front=True) == pytest.approx(
        math.radians(30)
    )
    assert raise_pitch(g, 0.0, 0.1, 0.3, 0.1, 0.2, steep_front=False) == pytest.approx(0.1)
    assert raise_pitch(g, 0.2, 0.1, 0.3, 0.1, 0.2, steep_front=False) == pytest.approx(0.2)


# ----------------------------------------------------------------- keyframes
def test_front_lift_keyframes_by_hand():
    g = _g()
    lead = np.array([0.30, 0.10, 0.02])  # tip cap, pod lying flat on the ground
    trail = np.array([0.10, 0.10, 0.02])
    keys = step_on_keyframes(g, 0.1, 0.02, 0.2, "fl", lead, trail, X, 0.11, 0.4, 0.05)
    (p1, l1), (p2, l2), (p3, l3) = (k["fl"] for k in keys)
    assert p1 == pytest.approx([0.30, 0.11, 0.16])  # up over the edge, home y
    assert p2 == pytest.approx([0.45, 0.11, 0.16])  # overhang past the face at 0.4
    assert p3 == pytest.approx([0.45, 0.11, 0.11])  # down by clearance + press
    assert (l1, l2, l3) == (0.0, 0.0, 0.0)


def test_rear_lift_keyframes_are_tips_behind_the_ankle_targets():
    g = _g()
    lead = np.array([-0.30, -0.10, 0.02])  # rear pod: the ankle leads
    trail = np.array([-0.50, -0.10, 0.02])
    front = step_on_keyframes(g, 0.1, 0.02, 0.2, "fl", lead, trail, X, -0.1, 0.4, 0.05)
    rear = step_on_keyframes(g, 0.1, 0.02, 0.2, "rl", lead, trail, X, -0.1, 0.4, 0.05)
    for kf, kr in zip(front, rear, strict=True):
        p_ank, _ = kf["fl"]
        p_tip, lam = kr["rl"]
        assert lam == 0.0
        assert p_tip == pytest.approx(p_ank - np.array([0.2, 0.0, 0.0]))  # a4 behind


def test_a_yawed_body_carries_its_pod_along_its_heading():
    g = _g()
    a = math.radians(10.0)
    hv = np.array([math.cos(a), math.sin(a), 0.0])
    lead = np.array([0.30, 0.10, 0.02])
    trail = lead - 0.2 * hv
    keys = step_on_keyframes(g, 0.1, 0.02, 0.2, "fl", lead, trail, hv, 0.11, 0.4, 0.05)
    (p1, _), (p2, _), (p3, _) = (k["fl"] for k in keys)
    assert p1[:2] == pytest.approx([0.30, 0.11])
    assert p2[:2] == pytest.approx([0.45, 0.11 + 0.15 * math.tan(a)])
    assert p3[:2] == pytest.approx(p2[:2])


def test_rear_lift_keyframes_keep_the_pods_side_offset():
    g = _g()
    lead = np.array([-0.30, -0.10, 0.02])
    trail = np.array([-0.50, -0.10, 0.02])
    plain = step_on_keyframes(g, 0.1, 0.02, 0.2, "rl", lead, trail, X, -0.1, 0.4, 0.05)
    side = step_on_keyframes(g, 0.1, 0.02, 0.2, "rl", lead, trail, X, -0.1, 0.4, 0.05, False, 0.03)
    for kp, ks in zip(plain, side, strict=True):
        assert ks["rl"][0] == pytest.approx(kp["rl"][0] + np.array([0.0, 0.03, 0.0]))
        assert ks["rl"][1] == kp["rl"][1]


# ----------------------------------------------------------------- swing paths
def test_step_clearance_by_hand():
    # step block x >= 1, z <= 0.5; pod radius 0.1
    flat = step_clearance([0.2, 0, 0.1], [0.6, 0, 0.1], 1.0, 0.5, 0.1)
    assert flat == pytest.approx(0.3)  # the tip cap centre 0.4 short of the face
    above = step_clearance([1.2, 0, 0.9], [1.6, 0, 0.9], 1.0, 0.5, 0.1)
    assert above == pytest.approx(0.3)  # over the top, 0.4 above it
    corner = step_clearance([0.0, 0, 1.3], [0.7, 0, 0.9], 1.0, 0.5, 0.1, n=2)
    assert corner == pytest.approx(0.5 - 0.1)  # the tip end (0.7, 0.9): 0.3-0.4-0.5 triangle
    inside = step_clearance([0.5, 0, 0.1], [1.05, 0, 0.1], 1.0, 0.5, 0.1, n=12)
    assert inside == pytest.approx(-0.05 - 0.1)  # the tip 0.05 into the face


def test_via_targets_front_moves_the_tip_in_equal_steps():
    p0, p1 = np.array([0.4, 0.1, 0.03]), np.array([0.4, 0.1, 0.33])
    vias = via_targets(0.2, "fr", X, (p0, 0.0), (p1, 0.3), 3)
    assert len(vias) == 3
    assert [v["fr"][1] for v in vias] == pytest.approx([0.1, 0.2, 0.3])
    assert vias[0]["fr"][0] == pytest.approx([0.4, 0.1, 0.13])
    assert vias[-1]["fr"][0] == pytest.approx(p1)


def test_via_targets_rear_moves_the_ankle_along_a_line():
    a0, a1 = np.array([-0.3, 0.1, 0.03]), np.array([-0.1, 0.1, 0.23])
    t0, t1 = tip_from_ankle(0.2, "rl", X, a0, 0.0), tip_from_ankle(0.2, "rl", X, a1, -0.4)
    vias = via_targets(0.2, "rl", X, (t0, 0.0), (t1, -0.4), 2)
    tip, e = vias[0]["rl"]
    assert e == pytest.approx(-0.2)
    assert tip == pytest.approx(tip_from_ankle(0.2, "rl", X, 0.5 * (a0 + a1), -0.2))
    assert vias[1]["rl"][0] == pytest.approx(t1)


def test_path_clearance_of_a_still_leg_is_its_pods(cfg):
    model = LegModel(cfg)
    q, pos, R = _home(cfg), np.array([0.0, 0.0, 0.27]), np.eye(3)
    ank, tip = model.pod_ends_world("fr", q[4:8], pos, R)
    step = (float(tip[0]) + 0.1, 0.1, cfg.robot.track_tip_radius_m)
    expect = step_clearance(ank, tip, *step)
    assert model.path_clearance("fr", q, q, pos, R, step) == pytest.approx(expect)
    # the fr tip swung forward 0.15 in the body frame: its path comes closer to the face
    tip_b, pitch = model.leg_body("fr", q[4:8])
    q1 = q.copy()
    q1[4:8] = model.ik("fr", tip_b + np.array([0.15, 0.0, 0.0]), pitch, q[4:8])
    moved = model.path_clearance("fr", q, q1, pos, R, step)
    assert moved < expect - 0.05
    assert moved <= model.path_clearance("fr", q1, q1, pos, R, step) + 1e-12


def test_tip_from_ankle():
    h = np.array([0.0, 1.0, 0.0])  # heading +y
    a = np.array([1.0, 2.0, 3.0])
    assert tip_from_ankle(0.2, "fr", h, a, 0.0) == pytest.approx([1.0, 2.2, 3.0])
    assert tip_from_ankle(0.2, "rr", h, a, 0.0) == pytest.approx([1.0, 1.8, 3.0])
    up = tip_from_ankle(0.2, "fr", h, a, math.pi / 2)
    assert up == pytest.approx([1.0, 2.0, 3.2])
    # sideways: to the body's left, heading +y -> left is -x
    assert tip_from_ankle(0.2, "fr", h, a, 0.0, 0.05) == pytest.approx([0.95, 2.2, 3.0])


# ----------------------------------------------------------------- sways
def test_sway_grid_counts():
    assert len(sway_grid(0.02, 3, True, 0.0)) == 5  # the plus sign inside the circle
    assert len(sway_grid(0.02, 3, True, 0.01)) == 15  # three raise levels
    along = sway_grid(0.02, 3, False, 0.0)
    assert [s[0] for s in along] == pytest.approx([-0.02, -0.01, 0.0, 0.01, 0.02])
    assert all(s[1] == 0 and s[2] == 0 for s in along)
    assert all(math.hypot(dx, dy) <= 0.08 + 1e-12 for dx, dy, _ in sway_grid(0.08, 9, True, 0))


def test_sway_score():
    prefer = (1.0, 0.0)
    # the margin counts up to the target; along +0.2, across -0.2, up -0.1 per metre
    assert sway_score(0.05, 0.03, 0.01, 0.0, 0.0, prefer) == pytest.approx(0.032)
    assert sway_score(0.01, 0.03, 0.0, 0.01, 0.02, prefer) == pytest.approx(0.01 - 0.002 - 0.002)


def _home(cfg):
    return np.concatenate([home_angles(cfg.robot, leg) for leg in LEGS])


def test_a_sway_keeps_the_pods_and_moves_the_com_less_than_the_body(cfg):
    model = LegModel(cfg)
    q0, pos, R = _home(cfg), np.array([0.0, 0.0, 0.2]), np.eye(3)
    shift = np.array([-0.03, 0.01, 0.0])
    q1, com1 = model.plan(q0, pos, R, {}, shift)
    _, com0 = model.plan(q0, pos, R)
    for leg in LEGS:
        k = slice(4 * IDX[leg], 4 * IDX[leg] + 4)
        tip0 = pos + R @ model.leg_body(leg, q0[k])[0]
        tip1 = pos + shift + R @ model.leg_body(leg, q1[k])[0]
        assert tip1 == pytest.approx(tip0, abs=1e-6)  # the pods stay put
    assert com1 == pytest.approx(model.com(q1, pos + shift, R))
    d = com1 - com0
    rb = cfg.robot
    leg_kg = rb.link1_mass_kg + rb.link2.mass_kg + rb.link3.mass_kg + rb.track_mass_kg
    body_frac = rb.body_mass_kg / (rb.body_mass_kg + 4 * leg_kg)
    # the body moves by the shift; the legs less (their pods not at all)
    assert body_frac * 0.03 - 1e-9 <= -d[0] <= 0.03
    assert body_frac * 0.01 - 1e-9 <= d[1] <= 0.01
    heavy = LegModel(cfg, payload_kg=100.0)  # a payload at the body origin moves with it
    _, c0 = heavy.plan(q0, pos, R)
    _, c1 = heavy.plan(q0, pos, R, {}, shift)
    assert abs(c1[0] - c0[0]) > abs(d[0])


def test_a_push_carries_the_front_pods_and_keeps_the_rear_ones(cfg):
    # plan(carried=FRONT): the body forward over the rear pods, the front legs held
    model = LegModel(cfg)
    q0, pos, R = _home(cfg), np.array([0.0, 0.0, 0.2]), np.eye(3)
    shift = np.array([0.04, 0.0, 0.0])
    q1, com1 = model.plan(q0, pos, R, {}, shift, carried=("fl", "fr"))
    for leg in LEGS:
        k = slice(4 * IDX[leg], 4 * IDX[leg] + 4)
        tip0 = pos + R @ model.leg_body(leg, q0[k])[0]
        tip1 = pos + shift + R @ model.leg_body(leg, q1[k])[0]
        if leg in ("fl", "fr"):
            assert np.array_equal(q1[k], q0[k])  # joints held: exactly
            assert tip1 == pytest.approx(tip0 + shift, abs=1e-12)  # the pod rolls along
        else:
            assert tip1 == pytest.approx(tip0, abs=1e-6)  # the rear pods stay put
    assert com1 == pytest.approx(model.com(q1, pos + shift, R))
    _, com_sway = model.plan(q0, pos, R, {}, shift)
    # the CoM comes further forward than in a sway of the same shift (front legs carried)
    assert com_sway[0] < com1[0] < pos[0] + shift[0] + model.com(q0, np.zeros(3), R)[0] + 1e-12
    # a target overrides carried
    tg = {"fl": (pos + R @ model.leg_body("fl", q0[0:4])[0], 0.0)}
    q2, _ = model.plan(q0, pos, R, tg, shift, carried=("fl", "fr"))
    assert not np.array_equal(q2[0:4], q0[0:4])


def test_tilt_pivot_stays_put():
    R = tilted(np.eye(3), 0.2)
    p = np.array([-0.15, 0.0, 0.05])
    t = -0.1
    shift = pivot_shift(R, p, t)
    assert shift + tilted(R, t) @ p == pytest.approx(R @ p)
    assert nose_up(tilted(R, t)) == pytest.approx(0.1)


def test_ik_round_trip(cfg):
    model = LegModel(cfg)
    for leg in LEGS:
        q = home_angles(cfg.robot, leg)
        tip, pitch = model.leg_body(leg, q)
        assert model.ik(leg, tip, pitch, q) == pytest.approx(q, abs=1e-6)


def test_belly_over_edge_by_hand(cfg):
    rb = cfg.robot  # body 0.46 m long, 0.10 m high
    pos = np.array([0.0, 0.0, 0.30])
    # level: the underside is 0.25 m up wherever it is past the face
    assert belly_over_edge(rb, pos, np.eye(3), 0.0, 0.20) == pytest.approx(0.05)
    assert belly_over_edge(rb, pos, np.eye(3), 0.3, 0.20) == math.inf  # nothing past it
    # nose-up by th: the lowest point past the face is the one at the face
    th = 0.2
    R = tilted(np.eye(3), th)
    z_face = 0.30 - 0.05 / math.cos(th)  # underside height above x = 0
    grid = 0.46 / 20 * math.sin(th)  # the points are 1/20 of the length apart
    m = belly_over_edge(rb, pos, R, 0.0, 0.20)
    assert z_face - 0.20 <= m <= z_face - 0.20 + grid


def test_roll_pose_puts_the_front_pods_on_the_top(cfg):
    model = LegModel(cfg)
    q = np.concatenate([home_angles(cfg.robot, leg) for leg in LEGS])
    r = cfg.robot.track_tip_radius_m
    pitches = []
    for H in (0.0, 0.1, 0.2):
        z, R = model.roll_pose(q, np.eye(3), H, r)
        lows = {}
        for leg in LEGS:
            a, t = model.pod_ends_world(leg, q[4 * IDX[leg] : 4 * IDX[leg] + 4], [0, 0, z], R)
            lows[leg] = min(a[2], t[2]) - r
        assert min(lows["rl"], lows["rr"]) == pytest.approx(0.0, abs=1e-9)
        assert min(lows["fl"], lows["fr"]) == pytest.approx(H, abs=1e-6)
        pitches.append(nose_up(R))
    assert pitches[0] < pitches[1] < pitches[2]  # a taller top pitches it more nose-up


# ----------------------------------------------------------------- the runner
def test_a_gait_failure_becomes_the_failure_and_its_detail(cfg):
    gait = make_gait("rear_body", cfg, 0.1)
    gait.sense.remember_contacts = lambda ctx: None

    def script():
        yield
        raise GaitFailure("unreachable", "lift_rl: out of reach")

    gait._script = script()
    ctx = SimpleNamespace(sample_due=False, t_s=0.0)
    gait.update(ctx)
    assert not gait.failure
    gait.update(ctx)
    assert (gait.failure, gait.failure_detail) == ("unreachable", "lift_rl: out of reach")
    gait.update(ctx)  # the script has ended: nothing more happens
    assert gait.failure == "unreachable" and not gait.done
