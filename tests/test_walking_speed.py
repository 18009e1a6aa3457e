"""The walking hot path's faster forms give the very numbers of the plain ones (bit for
bit): remembered kinematics, the move tables, plain-float margins, the engines' one-call
queries, the remembered plans."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cricket_batch.control.gait_plan import LegModel
from cricket_batch.control.trajectory import Quintic
from cricket_batch.model import kinematics as kin
from cricket_batch.model import stability as stab
from cricket_batch.model.config import LEGS, load_config
from cricket_batch.model.kinematics import IKError


@pytest.fixture(scope="module")
def cfg():
    return load_config(None)


# --------------------------------------------------------------- the plain forms (before)
def _dh_plain(theta, b, a, alpha):
    ct, st = math.cos(theta), math.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    return np.array(
        [
            [ct, -st * ca, st * sa, a * ct],
            [st, ct * ca, -ct * sa, a * st],
            [0.0, sa, ca, b],
            [0.0, 0.0, 0.0, 1.0],
        ]
    )


def _frames_plain(robot, q):
    frames = [np.eye(4)]
    T = np.eye(4)
    for theta, r in zip(q, robot.dh, strict=True):
        T = T @ _dh_plain(theta, r.b_m, r.a_m, r.alpha_rad)
        frames.append(T)
    return frames


def _coms_plain(robot, leg, q):
    T0 = np.eye(4)
    T0[:3, :3] = kin.leg_base_rotation(leg)
    T0[:3, 3] = kin.leg_base_position(robot, leg)
    frames = _frames_plain(robot, q)
    out = [(robot.link1_mass_kg, T0[:3, 3].copy())]
    masses = {2: robot.link2.mass_kg, 3: robot.link3.mass_kg, 4: robot.track_mass_kg}
    for k, m in masses.items():
        row = robot.dh[k - 1]
        link = frames[k - 1] @ _dh_plain(q[k - 1], 0.0, 0.0, 0.0)
        out.append((m, (T0 @ link @ np.array([row.a_m / 2, 0.0, row.b_m, 1.0]))[:3]))
    return out


def _segment_plain(p, a, b):
    ab = b - a
    L2 = float(ab @ ab)
    t = 0.0 if L2 == 0 else min(1.0, max(0.0, float((p - a) @ ab) / L2))
    return float(np.linalg.norm(p - (a + t * ab)))


def _margin_plain(com_xy, points_xy):
    p = np.asarray(com_xy, dtype=float)[:2]
    pts = sorted({(float(x), float(y)) for x, y in np.asarray(points_xy, float).reshape(-1, 2)})
    hull = stab.convex_hull(np.array(pts).reshape(-1, 2))
    if len(hull) == 0:
        return -np.inf
    if len(hull) == 1:
        return -float(np.linalg.norm(p - hull[0]))
    n = len(hull)
    edges = [(hull[i], hull[(i + 1) % n]) for i in range(n if n > 2 else 1)]
    dist = min(_segment_plain(p, a, b) for a, b in edges)
    if n < 3:
        return -dist
    inside = all(
        (b[0] - a[0]) * (p[1] - a[1]) - (b[1] - a[1]) * (p[0] - a[0]) >= 0 for a, b in edges
    )
    return dist if inside else -dist


def _pod_points_plain(ends, contacts, r, tol=0.012):
    if len(contacts) == 0:
        return np.zeros((0, 2))
    cps = np.asarray(contacts, dtype=float).reshape(-1, 3)
    out = [e[:2] for e in np.asarray(ends) if np.min(np.linalg.norm(cps - e, axis=1)) <= r + tol]
    out.extend(cps[:, :2])
    return np.array(out)


def _angles(rng, n):
    q = rng.uniform(-math.pi, math.pi, (n, 4))
    q[::7] = 0.0
    q[3::11, 1] = -0.0  # the sign of a zero angle is part of the input
    return q


# --------------------------------------------------------------- kinematics
def test_remembered_frames_and_link_coms_are_the_plain_ones(cfg):
    rb = cfg.robot
    rng = np.random.default_rng(3)
    for q in _angles(rng, 300):
        for _ in range(2):  # computed, then remembered
            for F, G in zip(kin.leg_frames(rb, q), _frames_plain(rb, q), strict=True):
                assert F.tobytes() == G.tobytes()
            for leg in LEGS:
                got = stab.leg_link_coms(rb, leg, q)
                want = _coms_plain(rb, leg, q)
                for (m1, c1), (m2, c2) in zip(got, want, strict=True):
                    assert m1 == m2 and c1.tobytes() == c2.tobytes()
    # the remembered arrays cannot be changed by a caller
    with pytest.raises(ValueError):
        kin.leg_frames_shared(rb, q)[2][0, 0] = 1.0
    # leg_frames still hands out copies a caller may change
    kin.leg_frames(rb, q)[2][0, 0] = 1.0
    assert kin.leg_frames(rb, q)[2].tobytes() == _frames_plain(rb, q)[2].tobytes()


def test_remembered_frames_tell_robot_configs_apart(cfg):
    other = cfg.robot.model_copy(
        update={
            "dh": [
                cfg.robot.dh[0],
                *(r.model_copy(update={"a_m": 2 * r.a_m}) for r in cfg.robot.dh[1:]),
            ]
        }
    )
    q = np.array([0.1, 0.2, -0.3, 0.4])
    a, b = kin.fk_tip(cfg.robot, q), kin.fk_tip(other, q)
    assert a.tobytes() == _frames_plain(cfg.robot, q)[-1].tobytes()
    assert b.tobytes() == _frames_plain(other, q)[-1].tobytes()
    assert not np.array_equal(a, b)


def test_quintic_rows_are_its_steps():
    rng = np.random.default_rng(0)
    for _ in range(50):
        q0, q1 = rng.standard_normal(16), rng.standard_normal(16)
        tr = Quintic(q0, q1, float(rng.uniform(0.2, 3.0)))
        n0, dt = int(rng.integers(0, 9000)), 0.002
        t0 = n0 * dt
        ts = [(n0 + k) * dt - t0 for k in range(int(tr.duration_s / dt) + 3)]
        Q, QD = tr.eval_rows(ts)
        for k, t in enumerate(ts):
            q, qd, _ = tr.eval(t)
            assert q.tobytes() == Q[k].tobytes() and qd.tobytes() == QD[k].tobytes()


# --------------------------------------------------------------- support
def test_margin_and_pod_points_are_the_plain_ones():
    rng = np.random.default_rng(1)
    for i in range(3000):
        n = int(rng.integers(0, 10))
        pts = rng.standard_normal((n, 2)) * 0.2
        if n > 1 and i % 3 == 0:
            pts[-1] = pts[0]  # repeated and collinear points
        com = rng.standard_normal(2) * 0.1
        got, want = stab.support_margin(com, pts), _margin_plain(com, pts)
        assert got == want or (math.isinf(got) and math.isinf(want) and got < 0)
        ends = rng.standard_normal((2, 3)) * 0.1
        cps = [ends[k % 2] + rng.standard_normal(3) * 0.02 for k in range(int(rng.integers(0, 5)))]
        a, b = stab.pod_support_points(ends, cps, 0.03), _pod_points_plain(ends, cps, 0.03)
        assert a.shape == b.shape and a.tobytes() == b.tobytes()


# --------------------------------------------------------------- plans
def test_remembered_plans_are_copies_and_raise_again(cfg):
    model = LegModel(cfg)
    q0 = np.concatenate([kin.home_angles(cfg.robot, leg) for leg in LEGS])
    pos, R = np.array([0.0, 0.0, 0.2]), np.eye(3)
    q1, com1 = model.plan(q0, pos, R, {}, (0.01, 0.0, 0.0))
    fresh = LegModel(cfg)._plan(q0, pos, R, {}, (0.01, 0.0, 0.0), 0.0, ())
    q1[:] = 0.0  # a caller's change does not reach the memory
    q2, com2 = model.plan(q0, pos, R, {}, (0.01, 0.0, 0.0))
    assert q2.tobytes() == fresh[0].tobytes() and com2.tobytes() == com1.tobytes()
    far = {"fl": (np.array([5.0, 0.0, 0.0]), 0.0)}
    for _ in range(2):
        with pytest.raises(IKError, match="out of reach|outside|inside"):
            model.plan(q0, pos, R, far)


# --------------------------------------------------------------- engine queries
@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_one_call_queries_are_the_per_contact_ones(cfg, engine):
    from cricket_batch.study.trial import setup

    c = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": engine})})
    sim, robot, _world, _ = setup(c, 2 * c.h_m, 0)
    try:
        links = sorted(j.link for j in sim.joints.values())
        seen = 0
        for i in range(120):
            robot.servo_step()
            sim.step()
            if i % 10:
                continue
            want = {k: [] for k in robot.pod_links}
            for ct in sim.contacts():
                if ct.link in want and ct.other_body != sim.robot:
                    want[ct.link].append(np.asarray(ct.position_m))
            got = sim.link_contact_points(robot.pod_links)
            for k, pts in zip(robot.pod_links, got, strict=True):
                assert [np.asarray(p).tobytes() for p in pts] == [p.tobytes() for p in want[k]]
                seen += len(pts)
            coms = np.array([s.com_position_m for s in sim.link_kinematics(links)])
            assert sim.link_com_positions(links).tobytes() == coms.tobytes()
        assert seen > 0  # the pods stand on the ground
    finally:
        sim.close()
