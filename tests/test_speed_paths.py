"""The per-step paths made faster for walking give the very numbers of the forms they
replace (bit for bit): the belt traction's one-pass form, the two-substep report, the
MuJoCo belts' plain-Python drive forces, PyBullet's kept link states, the support
polygon as a list, and the sway search that drops shifts which cannot win."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cricket_batch.control.gait_plan import LegModel, sway_grid, sway_score
from cricket_batch.model import kinematics as kin
from cricket_batch.model import stability as stab
from cricket_batch.model.config import LEGS, load_config
from cricket_batch.model.kinematics import IKError
from cricket_batch.robot import robot as robmod


@pytest.fixture(scope="module")
def cfg():
    return load_config(None)


def _engine_cfg(cfg, engine):
    return cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": engine})})


def _walk(sim, robot, tracks, steps, belts=0.2):
    for _ in range(steps):
        robot.servo_step()
        tracks.apply([belts] * 4)
        sim.step()


# --------------------------------------------------------------- PyBullet traction
@pytest.mark.parametrize("f_max", [None, 5.0])  # the drive's own limit; a low one: clipped
def test_one_pass_traction_is_the_general_one(cfg, f_max):
    from cricket_batch.study.trial import setup

    sim, robot, world, _ = setup(_engine_cfg(cfg, "pybullet"), 2 * cfg.h_m, 0)
    try:
        tracks = robmod.make_tracks(robot, world.surface_friction)
        assert isinstance(tracks, robmod.TractionTracks)
        if f_max is not None:
            tracks.f_max = f_max
        applied: list = []
        real = sim.apply_forces
        sim.apply_forces = lambda items: applied.append(list(items))
        seen = 0
        for i in range(6):
            sim.apply_forces = real
            _walk(sim, robot, tracks, 40)
            sim.apply_forces = lambda items: applied.append(list(items))
            belts = [0.2, -0.1, 0.0, 0.3] if i % 2 else [0.2] * 4
            got = tracks.traction(belts)
            cps = [c for c in sim.contacts() if c.link in tracks.slot]
            want = tracks._traction_general(belts, cps, sim.link_kinematics(tracks.links))
            assert repr(got) == repr(want)
            assert repr(applied[-2]) == repr(applied[-1]) and applied[-1]
            seen += len(applied[-1])
        assert seen > 0
    finally:
        sim.close()


def test_two_substep_report_is_the_general_one():
    def plain(tau_rows, omega_rows):  # substep_report before its two-row form
        n = len(tau_rows)
        taus, speeds = [], []
        for k in range(len(tau_rows[0])):
            sq = pos = 0.0
            for tau, om in zip(tau_rows, omega_rows, strict=True):
                t = tau[k]
                sq += t * t
                pw = t * om[k]
                if pw > 0.0:
                    pos += pw
            rms = math.sqrt(sq / n)
            taus.append(rms)
            speeds.append(pos / n / rms if rms > 0.0 else omega_rows[0][k])
        return taus, speeds

    rng = np.random.default_rng(5)
    for i in range(500):
        tau = rng.standard_normal((2, 4)).tolist()
        om = rng.standard_normal((2, 4)).tolist()
        if i % 5 == 0:
            tau[0][1] = tau[1][1] = 0.0  # no torque: the first row's speed
        assert repr(robmod.substep_report(tau, om)) == repr(plain(tau, om))


# --------------------------------------------------------------- MuJoCo belts
def test_mujoco_drive_forces_are_the_array_ones(cfg):
    from cricket_batch.engine.mujoco_drives import MujocoBelts
    from cricket_batch.study.trial import setup

    sim, robot, world, _ = setup(_engine_cfg(cfg, "mujoco"), 2 * cfg.h_m, 0)
    try:
        tracks = robmod.make_tracks(robot, world.surface_friction)
        belts = sim._belts
        assert isinstance(belts, MujocoBelts)
        nonzero = 0
        for _ in range(150):
            _walk(sim, robot, tracks, 1)
            belts.after_step_arrays()
            want = belts.force.copy()
            belts.after_step()
            assert belts.force.tobytes() == want.tobytes()
            nonzero += bool(np.any(want))
        assert nonzero > 0
    finally:
        sim.close()


# --------------------------------------------------------------- PyBullet link states
def test_kept_link_states_are_fresh_ones(cfg):
    import pybullet as p

    from cricket_batch.study.trial import setup

    sim, robot, world, _ = setup(_engine_cfg(cfg, "pybullet"), 2 * cfg.h_m, 0)
    try:
        tracks = robmod.make_tracks(robot, world.surface_friction)
        ends = robot.pod_links + robot.tip_links
        for _ in range(3):
            _walk(sim, robot, tracks, 30)
            pos = sim.link_positions(ends)  # kept with the velocities ...
            kept = sim.link_kinematics(robot.pod_links)  # ... and taken from there
            bare = p.getLinkStates(sim.robot, ends, physicsClientId=sim.client)
            assert pos == [s[4] for s in bare]
            fresh = p.getLinkStates(
                sim.robot, robot.pod_links, computeLinkVelocity=1, physicsClientId=sim.client
            )
            assert [tuple(s) for s in kept] == [tuple(s) for s in fresh]
            sim.step()  # a new step: queried afresh
            after = p.getLinkStates(
                sim.robot, robot.pod_links, computeLinkVelocity=1, physicsClientId=sim.client
            )
            assert [tuple(s) for s in sim.link_kinematics(robot.pod_links)] == [
                tuple(s) for s in after
            ]
    finally:
        sim.close()


# --------------------------------------------------------------- support polygon
def test_support_as_a_list_is_the_array_one():
    rng = np.random.default_rng(2)
    for _ in range(2000):
        ends = rng.standard_normal((2, 3)) * 0.1
        cps = [ends[k % 2] + rng.standard_normal(3) * 0.02 for k in range(int(rng.integers(0, 5)))]
        rows = stab.pod_support_rows([tuple(e) for e in ends.tolist()], [tuple(c) for c in
                                     np.asarray(cps).reshape(-1, 3).tolist()], 0.03)  # fmt: skip
        arr = stab.pod_support_points(ends, cps, 0.03)
        assert np.array(rows).reshape(-1, 2).tobytes() == arr.tobytes()
        com = rng.standard_normal(2) * 0.05
        if rows:
            assert stab.support_margin(com, rows) == stab.support_margin(com, arr)


# --------------------------------------------------------------- sway search
def _best_sway_plain(model, q0, pos, R, keys, pts_stay, pts_all, prefer, grid, target):
    """best_sway before it dropped shifts that cannot win: every shift planned."""
    pv = np.asarray(prefer, dtype=float)
    best, best_score = None, -np.inf
    for dx, dy, dz in grid:
        shift = np.array([dx, dy, dz])
        try:
            q, com = model.plan(q0, pos, R, {}, shift)
            m_min = stab.support_margin(com[:2], pts_all)
            for tg in keys:
                q, com = model.plan(q, pos + shift, R, tg)
                m_min = min(m_min, stab.support_margin(com[:2], pts_stay))
        except IKError:
            continue
        score = sway_score(m_min, target, dx, dy, dz, pv)
        if score > best_score:
            best, best_score = (shift, m_min), score
    return best


@pytest.mark.parametrize("leg", ["fr", "rl"])
def test_sway_search_drops_only_shifts_that_cannot_win(cfg, leg):
    q0 = np.concatenate([kin.home_angles(cfg.robot, x) for x in LEGS])
    pos, R = np.array([0.0, 0.0, 0.27]), np.eye(3)
    model = LegModel(cfg)
    ends = {x: model.pod_ends_world(x, q0[4 * i : 4 * i + 4], pos, R) for i, x in enumerate(LEGS)}
    pts = {x: np.array([e[0][:2], e[1][:2]]) for x, e in ends.items()}
    stay = np.concatenate([pts[x] for x in LEGS if x != leg])
    every = np.concatenate([pts[x] for x in LEGS])
    tip = ends[leg][1]
    keys = [{leg: (tip + np.array([0.0, 0.0, dz]), 0.2)} for dz in (0.03, 0.06)]
    prefer = (-1.0, 0.0) if leg == "fr" else (1.0, 0.0)
    g = cfg.gait
    for target in (g.sway_target_margin_m, 0.5):  # 0.5: no shift reaches it, none dropped
        grid = sway_grid(g.sway_m, 5, True, g.body_raise_m)
        got = LegModel(cfg).best_sway(q0, pos, R, keys, stay, every, prefer, grid, target)
        want = _best_sway_plain(LegModel(cfg), q0, pos, R, keys, stay, every, prefer, grid, target)
        assert want is not None
        assert got[0].tobytes() == want[0].tobytes() and got[1] == want[1]


def test_written_out_cross_product_is_numpys():
    from cricket_batch.control.gait_motion import _cross

    rng = np.random.default_rng(7)
    for _ in range(5000):
        a = rng.standard_normal(3) * 10 ** rng.uniform(-4, 4)
        b = rng.standard_normal(3) * 10 ** rng.uniform(-4, 4)
        assert _cross(tuple(a.tolist()), b.tolist()).tobytes() == np.cross(a, b).tobytes()
