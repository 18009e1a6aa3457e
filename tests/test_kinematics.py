"""Kinematics: the D-H chain, eq. (1), PyBullet's link frames, IK and mirror symmetry."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from cricket_batch.engine.bullet import BulletEngine
from cricket_batch.model.config import LEGS
from cricket_batch.model.kinematics import (
    IKError,
    dh_transform,
    fk_tip,
    fk_tip_closed_form,
    home_angles,
    ik_tip,
    ik_tip_body,
    joint_limits,
    leg_angle_sign,
    leg_base_transform,
    leg_frames,
    tip_in_body,
)

ANGLE = st.floats(-2 * math.pi, 2 * math.pi, allow_nan=False, allow_infinity=False)
UNIT = st.floats(0.0, 1.0, allow_nan=False, allow_infinity=False)
MIRROR = {  # body-frame mirror taking fl's geometry to each leg's
    "fl": np.diag([1.0, 1.0, 1.0]),
    "fr": np.diag([1.0, -1.0, 1.0]),
    "rl": np.diag([-1.0, 1.0, 1.0]),
    "rr": np.diag([-1.0, -1.0, 1.0]),
}


def _in_limits(cfg, leg, u) -> np.ndarray:
    """Joint angles within ``leg``'s limits from four numbers in [0, 1]."""
    lo, hi = joint_limits(cfg.robot, leg)
    return lo + np.asarray(u, dtype=float) * (hi - lo)


def _reach(cfg, q) -> float:
    """In-plane reach of the track tip from the j1 axis (a2 c2 + a3 c23 + a4 c234)."""
    a2, a3, a4 = (cfg.robot.dh[i].a_m for i in (1, 2, 3))
    return a2 * math.cos(q[1]) + a3 * math.cos(q[1] + q[2]) + a4 * math.cos(q[1] + q[2] + q[3])


def _wrap(x):
    return (np.asarray(x) + math.pi) % (2 * math.pi) - math.pi


# --------------------------------------------------------------------------- eq. (1)
@given(q=st.tuples(ANGLE, ANGLE, ANGLE, ANGLE))
def test_dh_chain_equals_closed_form_eq1(cfg, q):
    chain = fk_tip(cfg.robot, q)
    closed = fk_tip_closed_form(cfg.robot, q)
    np.testing.assert_allclose(chain, closed, rtol=0, atol=1e-12)
    # the typo fix: the third rotation row is (s234, c234, 0)
    s234, c234 = math.sin(q[1] + q[2] + q[3]), math.cos(q[1] + q[2] + q[3])
    np.testing.assert_allclose(chain[2, :3], [s234, c234, 0.0], rtol=0, atol=1e-12)


@given(
    q=st.tuples(ANGLE, ANGLE, ANGLE, ANGLE),
    lengths=st.lists(st.floats(0.0, 0.5, allow_nan=False), min_size=6, max_size=6),
)
def test_closed_form_holds_for_any_link_lengths(cfg, q, lengths):
    b2, a2, b3, a3, b4, a4 = lengths
    dh = list(cfg.robot.dh)
    dh[1] = dh[1].model_copy(update={"b_m": b2, "a_m": a2})
    dh[2] = dh[2].model_copy(update={"b_m": b3, "a_m": a3})
    dh[3] = dh[3].model_copy(update={"b_m": b4, "a_m": a4})
    rb = cfg.robot.model_copy(update={"dh": tuple(dh)})
    np.testing.assert_allclose(fk_tip(rb, q), fk_tip_closed_form(rb, q), rtol=0, atol=1e-12)


def test_leg_frames_chain_the_dh_transforms(cfg):
    q = [0.3, -0.7, 1.1, 0.4]
    frames = leg_frames(cfg.robot, q)
    assert len(frames) == 5
    np.testing.assert_array_equal(frames[0], np.eye(4))
    for i in range(4):
        r = cfg.robot.dh[i]
        step = dh_transform(q[i], r.b_m, r.a_m, r.alpha_rad)
        np.testing.assert_allclose(frames[i + 1], frames[i] @ step, atol=1e-15)
        R = frames[i + 1][:3, :3]
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)


# --------------------------------------------------------------------------- PyBullet
@pytest.fixture(scope="module")
def loaded_sim(cfg):
    """The URDF loaded with its body at the world origin, identity orientation."""
    sim = BulletEngine(cfg.sim.dt_s)
    sim.load_robot(str(cfg.urdf_path), (0.0, 0.0, 0.0))
    yield sim
    sim.close()


def _pose(sim, leg, q):
    sim.reset_joints([sim.joint_index(f"{leg}_j{i}") for i in range(1, 5)], q)


@pytest.mark.parametrize("leg", LEGS)
@settings(max_examples=40)
@given(u=st.tuples(UNIT, UNIT, UNIT, UNIT))
def test_fk_matches_pybullet_link_frames(cfg, loaded_sim, leg, u):
    sim = loaded_sim
    q = _in_limits(cfg, leg, u)
    _pose(sim, leg, q)
    base = leg_base_transform(cfg.robot, leg)
    frames = leg_frames(cfg.robot, q)

    ((tip_pos, tip_orn),) = sim.link_frames([sim.link_index(f"{leg}_track_tip")])
    np.testing.assert_allclose(tip_pos, (base @ fk_tip(cfg.robot, q))[:3, 3], rtol=0, atol=1e-6)

    # {leg}_j{i}'s child link frame sits at D-H frame i, turned by theta_i about its z axis
    for i in (1, 2, 3, 4):
        ((pos, orn),) = sim.link_frames([sim.joint_index(f"{leg}_j{i}")])
        F = base @ frames[i - 1]
        np.testing.assert_allclose(pos, F[:3, 3], rtol=0, atol=1e-6, err_msg=f"{leg}_j{i}")
        R_link = (F @ dh_transform(q[i - 1], 0.0, 0.0, 0.0))[:3, :3]
        np.testing.assert_allclose(
            BulletEngine.rotation(orn), R_link, rtol=0, atol=1e-6, err_msg=f"{leg}_j{i} rotation"
        )
    # the track-tip frame is D-H frame 5 (same orientation as frame 5)
    np.testing.assert_allclose(
        BulletEngine.rotation(tip_orn), (base @ frames[4])[:3, :3], rtol=0, atol=1e-6
    )


@pytest.mark.parametrize("leg", LEGS)
def test_urdf_joint_axes_and_positions_are_the_dh_ones(cfg, loaded_sim, leg):
    """The URDF joint position is the D-H theta_i: turning joint i alone by d turns every
    distal frame by d about frame i's z axis."""
    sim = loaded_sim
    q = home_angles(cfg.robot, leg)
    for i in range(4):
        q2 = q.copy()
        q2[i] += 0.25
        _pose(sim, leg, q2)
        ((tip, _),) = sim.link_frames([sim.link_index(f"{leg}_track_tip")])
        expected = (leg_base_transform(cfg.robot, leg) @ fk_tip(cfg.robot, q2))[:3, 3]
        np.testing.assert_allclose(tip, expected, rtol=0, atol=1e-6)


@pytest.mark.parametrize("leg", LEGS)
@settings(max_examples=40)
@given(u=st.tuples(UNIT, UNIT, UNIT, UNIT))
def test_shoulder_to_tip_distance_urdf_equals_dh(cfg, loaded_sim, leg, u):
    sim = loaded_sim
    q = _in_limits(cfg, leg, u)
    _pose(sim, leg, q)
    (shoulder, _), (tip, _) = sim.link_frames(
        [sim.joint_index(f"{leg}_j1"), sim.link_index(f"{leg}_track_tip")]
    )
    d_urdf = float(np.linalg.norm(tip - shoulder))
    d_dh = float(np.linalg.norm(fk_tip(cfg.robot, q)[:3, 3]))
    assert abs(d_urdf - d_dh) < 1e-3
    # the j1 frame is the D-H frame 1 (the shoulder)
    np.testing.assert_allclose(
        shoulder, leg_base_transform(cfg.robot, leg)[:3, 3], rtol=0, atol=1e-6
    )


# --------------------------------------------------------------------------- IK
@pytest.mark.parametrize("leg", LEGS)
@settings(max_examples=80)
@given(u=st.tuples(UNIT, UNIT, UNIT, UNIT), elbow=st.sampled_from([1.0, -1.0]))
def test_ik_round_trip(cfg, leg, u, elbow):
    """Targets made by FK of joint angles within the limits (tip ahead of the j1 axis):
    both elbow solutions put the tip back on the target, and the matching elbow recovers
    the original angles."""
    rb = cfg.robot
    q = _in_limits(cfg, leg, u)
    assume(_reach(cfg, q) > 1e-3)
    p = fk_tip(rb, q)[:3, 3]
    phi = float(q[1] + q[2] + q[3])
    qi = ik_tip(rb, p, phi, elbow=elbow)
    T = fk_tip(rb, qi)
    np.testing.assert_allclose(T[:3, 3], p, rtol=0, atol=1e-9)
    # the outer segment keeps its angle phi in the leg plane
    assert abs(_wrap(qi[1] + qi[2] + qi[3] - phi)) < 1e-9
    q3 = float(_wrap(q[2]))  # the elbow branch is the sign of theta3 in (-pi, pi]
    if abs(q3) > 1e-3 and np.sign(q3) == elbow:
        np.testing.assert_allclose(_wrap(qi - q), 0.0, atol=1e-7)


@settings(derandomize=True, max_examples=200)
@given(u=st.tuples(UNIT, UNIT, UNIT, UNIT))
def test_ik_reaches_every_pose_within_the_limits(cfg, u):
    rb = cfg.robot
    q = _in_limits(cfg, "fl", u)
    p = fk_tip(rb, q)[:3, 3]
    qi = ik_tip(rb, p, float(q[1] + q[2] + q[3]), elbow=float(np.sign(_wrap(q[2])) or 1.0))
    np.testing.assert_allclose(fk_tip(rb, qi)[:3, 3], p, rtol=0, atol=1e-9)


def _tip_ahead(cfg, leg, u) -> tuple[np.ndarray, bool]:
    """Joint angles within the limits with the tip ahead of the j1 axis, and whether they
    are on the home pose's elbow branch (the one ``ik_tip_body`` picks)."""
    q = _in_limits(cfg, leg, u)
    assume(_reach(cfg, q) > 1e-2)
    home3 = home_angles(cfg.robot, leg)[2]
    q3 = float(_wrap(q[2]))  # the elbow branch is the sign of theta3 in (-pi, pi]
    return q, bool(np.sign(q3) == np.sign(home3) and abs(q3) > 1e-2)


@pytest.mark.parametrize("leg", LEGS)
@settings(max_examples=80)
@given(u=st.tuples(UNIT, UNIT, UNIT, UNIT))
def test_ik_tip_body_round_trip(cfg, leg, u):
    rb = cfg.robot
    q, home_branch = _tip_ahead(cfg, leg, u)
    p_body = tip_in_body(rb, leg, q)
    # ik_tip_body's pitch: positive raises the tip end, for every leg
    pitch = -leg_angle_sign(leg) * float(q[1] + q[2] + q[3])
    qi = ik_tip_body(rb, leg, p_body, pitch)
    np.testing.assert_allclose(tip_in_body(rb, leg, qi), p_body, rtol=0, atol=1e-9)
    if home_branch:
        np.testing.assert_allclose(_wrap(qi - q), 0.0, atol=1e-7)


@pytest.mark.parametrize("leg", LEGS)
@pytest.mark.parametrize("pitch_deg", [-30.0, 0.0, 20.0, 40.0])
def test_ik_tip_body_pitch_raises_the_tip_end(cfg, leg, pitch_deg):
    """Positive pitch raises the tip end: the outer segment (frame 5's x axis, from the
    ankle toward the tip) climbs by ``pitch`` in the body frame."""
    rb = cfg.robot
    pitch = math.radians(pitch_deg)
    q = home_angles(rb, leg)  # home with the ankle turned to give that pitch: reachable
    q[3] = -leg_angle_sign(leg) * pitch - q[1] - q[2]
    p_body = tip_in_body(rb, leg, q)
    qi = ik_tip_body(rb, leg, p_body, pitch)
    np.testing.assert_allclose(tip_in_body(rb, leg, qi), p_body, rtol=0, atol=1e-9)
    x5 = (leg_base_transform(rb, leg) @ fk_tip(rb, qi))[:3, 0]
    assert math.degrees(math.asin(x5[2])) == pytest.approx(pitch_deg, abs=1e-6)


def test_home_pose_matches_the_configured_pitch(cfg):
    rb = cfg.robot
    for leg in LEGS:
        q = home_angles(rb, leg)
        pitch = -leg_angle_sign(leg) * float(q[1] + q[2] + q[3])
        qi = ik_tip_body(rb, leg, tip_in_body(rb, leg, q), pitch)
        np.testing.assert_allclose(_wrap(qi - q), 0.0, atol=1e-9, err_msg=leg)


@settings(derandomize=True, max_examples=200)
@given(leg=st.sampled_from(LEGS), u=st.tuples(UNIT, UNIT, UNIT, UNIT))
def test_ik_tip_body_stays_within_joint_limits(cfg, leg, u):
    rb = cfg.robot
    q, home_branch = _tip_ahead(cfg, leg, u)
    assume(home_branch)
    pitch = -leg_angle_sign(leg) * float(q[1] + q[2] + q[3])
    qi = ik_tip_body(rb, leg, tip_in_body(rb, leg, q), pitch)
    lo, hi = joint_limits(rb, leg)
    assert np.all(qi >= lo - 1e-9) and np.all(qi <= hi + 1e-9), (qi, lo, hi)


@pytest.mark.parametrize(
    "p", [(2.0, 0.0, 0.0), (0.0, 0.0, 1.0), (0.5, 0.3, -0.4), (0.0, 0.0, 0.0), (0.05, 0.05, 0)]
)
def test_ik_out_of_reach_raises(cfg, p):
    with pytest.raises(IKError):
        ik_tip(cfg.robot, p, 0.0)


def test_ik_tip_body_out_of_reach_raises(cfg):
    with pytest.raises(IKError):
        ik_tip_body(cfg.robot, "fl", (1.5, 0.5, -1.0), 0.0)
    assert issubclass(IKError, ValueError)


# --------------------------------------------------------------------------- mirrors
def _mirror_signs(leg) -> np.ndarray:
    """Per-joint signs taking fl's D-H angles to the mirrored leg's URDF angles: theta1
    keeps its sign (its axis flips with the mirror), theta2..4 take the leg's sign."""
    s = leg_angle_sign(leg)
    return np.array([1.0, s, s, s])


@pytest.mark.parametrize("leg", LEGS)
@given(q=st.tuples(ANGLE, ANGLE, ANGLE, ANGLE))
def test_legs_mirror_fl_with_signs_only(cfg, leg, q):
    """fl's D-H angles with per-joint signs give fl's frames, mirrored, on every leg."""
    rb = cfg.robot
    q = np.asarray(q)
    M = MIRROR[leg]
    fl = [leg_base_transform(rb, "fl") @ F for F in leg_frames(rb, q)]
    other = [leg_base_transform(rb, leg) @ F for F in leg_frames(rb, _mirror_signs(leg) * q)]
    for F_fl, F_leg in zip(fl, other, strict=True):
        np.testing.assert_allclose(F_leg[:3, 3], M @ F_fl[:3, 3], rtol=0, atol=1e-12)


def test_home_with_splayed_shoulders_is_still_mirrored(cfg):
    rb = cfg.robot.model_copy(
        update={
            "home_front_rad": (0.2, *cfg.robot.home_front_rad[1:]),
            "home_rear_rad": (0.2, *cfg.robot.home_rear_rad[1:]),
        }
    )
    tip = {leg: tip_in_body(rb, leg, home_angles(rb, leg)) for leg in LEGS}
    Y = np.diag([1.0, -1.0, 1.0])
    np.testing.assert_allclose(tip["fr"], Y @ tip["fl"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(tip["rr"], Y @ tip["rl"], rtol=0, atol=1e-9)


def test_home_tips_are_mirror_images(cfg):
    rb = cfg.robot
    tip = {leg: tip_in_body(rb, leg, home_angles(rb, leg)) for leg in LEGS}
    Y = np.diag([1.0, -1.0, 1.0])
    np.testing.assert_allclose(tip["fr"], Y @ tip["fl"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(tip["rr"], Y @ tip["rl"], rtol=0, atol=1e-12)
    if tuple(rb.home_front_rad) == tuple(rb.home_rear_rad):
        X = np.diag([-1.0, 1.0, 1.0])
        np.testing.assert_allclose(tip["rl"], X @ tip["fl"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(tip["rr"], X @ Y @ tip["fl"], rtol=0, atol=1e-12)
    # left legs reach out to +y, right legs to -y; front legs ahead of rear legs
    assert tip["fl"][1] > 0 and tip["rl"][1] > 0
    assert tip["fr"][1] < 0 and tip["rr"][1] < 0


def test_joint_limits_are_centred_on_home(cfg):
    rb = cfg.robot
    half = np.asarray(rb.joint_range_rad)
    for leg in LEGS:
        lo, hi = joint_limits(rb, leg)
        h = home_angles(rb, leg)
        np.testing.assert_allclose((lo + hi) / 2, h, atol=1e-15)
        np.testing.assert_allclose(hi - lo, 2 * half, atol=1e-15)
        assert np.all(hi - lo < 2 * math.pi)
