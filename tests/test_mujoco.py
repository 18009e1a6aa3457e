"""MuJoCo engine: the generated model's kinematics and masses, belts (speed, hold, DC-motor
overload onto the motor's line), and determinism.  Short deterministic runs."""

from __future__ import annotations

import math

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

from cricket_batch.engine.mujoco_model import belt_geoms, robot_spec  # noqa: E402
from cricket_batch.model.config import LEGS  # noqa: E402
from cricket_batch.model.kinematics import (  # noqa: E402
    joint_limits,
    leg_base_transform,
    leg_frames,
)
from cricket_batch.robot.robot import make_tracks  # noqa: E402
from cricket_batch.study.trial import setup  # noqa: E402


def _mj(cfg):
    return cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": "mujoco"})})


class _Rig:
    """A MuJoCo trial's set-up (robot at home in front of a step), its belts driven."""

    def __init__(self, cfg, step_height_m=0.06, distance_m=None):
        cfg = _mj(cfg)
        if distance_m is not None:
            w = cfg.world.model_copy(update={"step_distance_m": distance_m})
            cfg = cfg.model_copy(update={"world": w})
        self.sim, self.robot, self.world, _ = setup(cfg, step_height_m, 0)
        self.tracks = make_tracks(self.robot, self.world.surface_friction)
        self.belts = self.sim._belts
        self.d = self.sim.d
        self.body_id = self.sim._link_body[-1]
        self.cmd = [0.0] * 4

    def step(self):
        self.robot.servo_step()
        self.tracks.apply(self.cmd)
        self.sim.step()

    def body_pose(self):
        return self.sim.body_pose()


def _sim(cfg, step_height_m=0.06, distance_m=2.0) -> _Rig:
    return _Rig(cfg, step_height_m, distance_m)


def test_fk_of_model_equals_dh_table(cfg):
    """Every leg body's frame, and the track tip, where the D-H chain puts them."""
    m = robot_spec(cfg).compile()
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = np.concatenate(
            [
                (lambda lo, hi: lo + rng.uniform(0, 1, 4) * (hi - lo))(
                    *joint_limits(cfg.robot, leg)
                )
                for leg in LEGS
            ]
        )
        d.qpos[:] = 0.0
        d.qpos[3] = 1.0  # body at the origin, unrotated
        d.qpos[7:23] = q
        mujoco.mj_kinematics(m, d)
        for k, leg in enumerate(LEGS):
            T0 = leg_base_transform(cfg.robot, leg)
            frames = leg_frames(cfg.robot, q[4 * k : 4 * k + 4])
            for i in range(1, 5):
                # body {leg}_l{i} turns with joint j{i} about z of D-H frame i
                # (frames[i-1]): its frame is frame i turned by theta_i
                c, s = math.cos(q[4 * k + i - 1]), math.sin(q[4 * k + i - 1])
                T = (
                    T0
                    @ frames[i - 1]
                    @ np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
                )
                b = m.body(f"{leg}_l{i}").id
                # the URDF carries 9 significant digits (its rpy of pi/2)
                np.testing.assert_allclose(d.xpos[b], T[:3, 3], atol=1e-7)
                np.testing.assert_allclose(d.xmat[b].reshape(3, 3), T[:3, :3], atol=1e-7)
            tip = (T0 @ frames[4])[:3, 3]
            np.testing.assert_allclose(d.xpos[m.body(f"{leg}_track_tip").id], tip, atol=1e-7)


def test_model_mass_and_limits_from_config(cfg):
    m = robot_spec(cfg).compile()
    rb = cfg.robot
    total = rb.body_mass_kg + 4 * (
        rb.link1_mass_kg + rb.link2.mass_kg + rb.link3.mass_kg + rb.track_mass_kg
    )
    assert m.body_mass.sum() == pytest.approx(total, abs=1e-3)
    for leg in LEGS:
        lo, hi = joint_limits(rb, leg)
        for i in range(4):
            j = m.joint(f"{leg}_j{i + 1}")
            np.testing.assert_allclose(j.range, [lo[i], hi[i]], atol=1e-9)
    bg = belt_geoms(m)
    assert len(bg.geom_ids) == 16  # bottom run, top run, two ends, per pod


def test_rolls_at_belt_speed(cfg):
    sim = _sim(cfg)
    for _ in range(250):
        sim.step()
    sim.cmd = [0.2] * 4
    x0 = None
    for n in range(1000):
        sim.step()
        if n == 499:
            x0 = sim.body_pose()[0][0]
    x1 = sim.body_pose()[0][0]
    assert (x1 - x0) / 1.0 == pytest.approx(0.2, rel=0.03)


def test_braked_belts_hold_against_a_push(cfg):
    sim = _sim(cfg)
    for _ in range(250):
        sim.step()
    sim.d.xfrc_applied[sim.body_id, 0] = 30.0  # N, forward: well below mu m g
    for _ in range(250):
        sim.step()  # the legs' servos give a little (PD compliance), then all holds
    x0 = sim.body_pose()[0][0]
    for _ in range(500):
        sim.step()
    assert abs(sim.body_pose()[0][0] - x0) < 5e-4


def test_overloaded_dc_belt_slows_onto_the_motor_line(cfg):
    """A 60 N pull backward on the body: a weak DC drive cannot give that traction at the
    commanded belt speed, so the belts slow until their forces are on the motor's line,
    and the robot rolls at that speed."""
    tr = cfg.motors.track.model_copy(
        update={"drive": "dc_motor", "supply_voltage_v": 20.0, "ra_ohm": 40.0}
    )
    weak = cfg.model_copy(update={"motors": cfg.motors.model_copy(update={"track": tr})})
    sim = _sim(weak)
    b = sim.belts
    cmd, pull = 0.2, 60.0
    assert 4 * b.force_per_speed * (b.v_noload - cmd) < pull  # overloaded at the command
    for _ in range(250):
        sim.step()
    sim.cmd = [cmd] * 4
    sim.d.xfrc_applied[sim.body_id, 0] = -pull
    v_hist, f_hist, x = [], [], []
    for n in range(1500):
        sim.step()
        x.append(sim.body_pose()[0][0])
        if n >= 1000:
            v_hist.append(b.speed.copy())
            f_hist.append(b.force.copy())
    v, f = np.mean(v_hist, axis=0), np.mean(f_hist, axis=0)
    assert np.all(v < cmd - 0.02), v
    np.testing.assert_allclose(f, b.force_per_speed * (b.v_noload - v), rtol=0.02)
    assert f.sum() == pytest.approx(pull, rel=0.05)
    assert (x[-1] - x[-501]) == pytest.approx(v.mean(), rel=0.05)  # rolls at that speed


def test_speed_source_belt_holds_its_command_within_the_torque_limit(cfg):
    sim = _sim(cfg)
    for _ in range(250):
        sim.step()
    sim.cmd = [0.2] * 4
    sim.d.xfrc_applied[sim.body_id, 0] = -60.0
    for _ in range(750):
        sim.step()
    assert np.array_equal(sim.belts.speed, np.full(4, 0.2))
    assert sim.belts.force.sum() == pytest.approx(60.0, rel=0.05)


def test_two_runs_are_bit_identical(cfg):
    def run():
        sim = _sim(cfg, step_height_m=0.12, distance_m=0.15)
        sim.cmd = [0.2] * 4
        acc = np.zeros(4)
        for _ in range(1500):
            sim.step()
            acc += sim.belts.force
        sim.sim.close()
        return sim.d.qpos.copy(), acc

    (q1, f1), (q2, f2) = run(), run()
    assert np.array_equal(q1, q2) and np.array_equal(f1, f2)
    assert math.isfinite(float(f1.sum()))


def test_servo_law_is_the_pybullet_one(cfg):
    """Native position actuators give ``clip(kp (q* - q) + kd (qd* - qd))``, and no torque
    that speeds up a joint past the speed limit (``Robot.servo_step``)."""
    sim = _sim(cfg)
    sv, d = sim.sim._servos, sim.d
    rng = np.random.default_rng(1)
    q = d.qpos[sv.qs] + rng.uniform(-0.3, 0.3, 16)
    qd = rng.uniform(-3.0, 3.0, 16)
    qd[5] = sv.vmax + 0.5  # past the limit ...
    qd[9] = -(sv.vmax + 0.5)
    qt = q + rng.uniform(-0.2, 0.2, 16)
    qt[5], qt[9] = q[5] + 0.1, q[9] + 0.1  # ... pushed further (5) and braked (9)
    qdt = rng.uniform(-1.0, 1.0, 16)
    d.qpos[sv.qs], d.qvel[sv.vs] = q, qd
    sv.hold(qt, qdt)
    sv.before_step()
    mujoco.mj_forward(sim.sim.m, d)
    want = np.clip(sv.kp * (qt - q) + sv.kd * (qdt - qd), -sv.tau_max, sv.tau_max)
    want[(np.abs(qd) > sv.vmax) & (want * qd > 0)] = 0.0
    assert want[5] == 0.0 and want[9] != 0.0
    np.testing.assert_allclose(d.actuator_force[:16], want, atol=1e-9)


def _short(cfg, seconds: float):
    t = cfg.trial.model_copy(update={"max_duration_s": seconds})
    return _mj(cfg).model_copy(update={"trial": t})


def test_mujoco_trial_energies_are_bit_identical(cfg):
    from cricket_batch.study.trial import run_trial

    c = _short(cfg, 1.5)
    a, b = run_trial(c, "rolling", 0.12, 1), run_trial(c, "rolling", 0.12, 1)
    keys = [k for k in a.row if k.startswith("energy_")]
    assert keys and all(a.row[k] == b.row[k] for k in keys)
    assert a.series.equals(b.series)
    assert a.row["engine"] == "mujoco" and a.meta["engine"].startswith("mujoco")


def test_mujoco_rolling_climbs_1h_and_rows_record_the_engine(cfg):
    from cricket_batch.study.trial import run_trial

    r = run_trial(_mj(cfg), "rolling", cfg.h_m, 0)
    assert r.row["success"], r.row["failure_reason"]
    assert r.row["energy_tracks_j"] > 0 and r.row["energy_joints_j"] > 0
    assert r.row["engine"] == "mujoco"
    assert r.row["config_hash"] != cfg.hash()  # the engine is part of the hash


def test_mujoco_rear_body_gait_climbs_1h(cfg):
    """The walking gait's code, unchanged, on MuJoCo's contacts and rays."""
    from cricket_batch.study.trial import run_trial

    r = run_trial(_mj(cfg), "rear_body", cfg.h_m, 0)
    assert r.row["success"], r.row["failure_reason"]
    assert r.row["stability_margin_min_m"] > 0


def test_rays_see_ground_and_step_not_the_robot(cfg):
    rig = _sim(cfg, step_height_m=0.12, distance_m=0.15)
    sim, w = rig.sim, rig.world
    o = [0.0, 0.0, 0.05]  # inside the robot's legs: the rays pass through the robot
    fan = sim.ray_test([o] * 2, [[0.0, 0.0, -1.0], [5.0, 0.0, 0.05]])
    one = sim.ray_test([o], [[5.0, 0.0, 0.05]])
    assert fan[0][0] == w.ground and fan[0][2][2] == pytest.approx(0.0, abs=1e-9)
    assert fan[1][0] == w.step and fan[1][2][0] == pytest.approx(w.step_x_m, abs=1e-9)
    assert one[0][0] == w.step and np.allclose(one[0][2], fan[1][2])
    assert sim.ray_test([o], [[0.0, 0.0, 0.5]])[0][0] == -1  # up: nothing


def test_reused_data_gives_the_fresh_data_trial(cfg, monkeypatch):
    """A trial whose MjData comes back from an earlier trial (another seed and height, so
    a different state in every buffer) gives the rows and series of one on fresh data."""
    from cricket_batch.engine import mujoco as mj_engine
    from cricket_batch.study.trial import run_trial

    c = _short(cfg, 1.0)
    made = []
    real = mj_engine.mujoco.MjData
    monkeypatch.setattr(mj_engine.mujoco, "MjData", lambda m: made.append(1) or real(m))
    monkeypatch.setattr(mj_engine, "_DATA", mj_engine.DataPool())
    fresh = run_trial(c, "rolling", 0.06, 0)
    assert len(made) == 2  # the trial's own, and mj_setConst's scratch (a payload)
    run_trial(c, "rolling", 0.09, 3)  # takes both back from the pool and dirties them
    assert len(made) == 2
    again = run_trial(c, "rolling", 0.06, 0)
    assert len(made) == 2
    assert again.row == fresh.row
    assert again.series.equals(fresh.series)


def test_pooled_data_comes_back_as_fresh_data(cfg):
    """The pool's MjData, stepped and pushed around, comes back equal to a new one in
    every array and number it has."""
    from cricket_batch.engine.mujoco_cache import DataPool as _DataPool

    sim = _sim(cfg)
    m = sim.sim.m
    pool = _DataPool()
    d = pool.take(m)
    d.xfrc_applied[:], d.qfrc_applied[:], d.ctrl[:], d.qacc_warmstart[:] = 3.0, 7.0, 0.5, 1e3
    for _ in range(20):
        mujoco.mj_step(m, d)
    pool.give(m, d)
    again, fresh = pool.take(m), mujoco.MjData(m)
    assert again is d
    checked = 0
    for name in dir(fresh):
        if name.startswith("_"):
            continue
        a, b = getattr(again, name), getattr(fresh, name)
        if isinstance(b, np.ndarray):
            assert np.array_equal(a, b), name
            checked += 1
        elif isinstance(b, int | float):
            assert a == b, name
    assert checked > 50
    sim.sim.close()


def _model_arrays_differ(a, b, skip=()) -> list[str]:
    out = []
    for name in dir(b):
        if name.startswith("_") or name in skip:
            continue
        x, y = getattr(a, name), getattr(b, name)
        if isinstance(y, np.ndarray):
            if x.shape != y.shape or not np.array_equal(x, y, equal_nan=True):
                out.append(name)
        elif isinstance(y, int | float) and x != y:
            out.append(name)
    return out


@pytest.mark.parametrize("height_m, seed", [(0.06, 0), (0.21, 1), (0.12, 3), (0.3, 4)])
def test_world_slots_give_the_model_a_compile_gives(cfg, height_m, seed):
    """A trial's model is a copy of the robot compiled with the world's slots; the ground
    and the step set their fields (and a payload the masses' constants) instead of a new
    compile.  Every array of it equals a compile of the same spec, the seeds' payloads and
    start offsets included (the belts' surface speeds are the run's, set after).  MuJoCo's
    ``stat`` (extent, mean inertia) stays the template's: simulation does not read it."""
    c = _mj(cfg)
    sim, robot, world, pert = setup(c, height_m, seed)
    make_tracks(robot, world.surface_friction)
    assert not sim._spare and not sim._needs_compile  # both slots claimed, no compile
    assert seed == 0 or pert.payload_kg > 0
    compiled = sim.spec.compile()
    assert _model_arrays_differ(sim.m, compiled, skip={"geom_surfacevel"}) == []
    assert np.array_equal(sim.m.body_mass, compiled.body_mass)
    sim.close()


def test_a_world_without_slots_is_compiled(cfg):
    """A geom the model has no slot for (a second box, a box behind the plane's origin)
    makes the engine compile the spec, as before slots existed."""
    c = _mj(cfg)
    for place in ((3.0, 0.0, 0.05), (-3.0, 0.0, 0.05)):
        sim, robot, world, _ = setup(c, 0.06, 0)
        if place[0] > 0:
            sim.add_box((0.1, 0.1, 0.05), place, 0.8)  # a third world geom
        else:  # the step's slot taken by a box behind the origin
            sim2 = type(sim)(c.sim.dt_s)
            sim2.load_model(c, (0.0, 0.0, 1.0))
            sim2.add_ground(0.8)
            sim2.add_box((0.1, 0.1, 0.05), place, 0.8)
            sim.close()
            sim = sim2
        assert sim._needs_compile
        m = sim.m
        assert not sim._needs_compile
        assert _model_arrays_differ(m, sim.spec.compile(), skip={"geom_surfacevel"}) == []
        assert m.geom(f"box{sim._next_body - 1}").pos[0] == place[0]
        sim.close()


def test_unclaimed_slots_touch_nothing(cfg):
    """A robot loaded with no world: its model's spare ground and box are there, switched
    off: no contacts as it falls, no ray hits them."""
    from cricket_batch.engine import make_sim

    c = _mj(cfg)
    sim = make_sim(c)
    sim.load_model(c, (0.0, 0.0, 0.5))
    assert [s[0] for s in sim._spare] == ["ground", "box2"]
    for _ in range(400):  # 0.8 s: from 0.5 m it would have landed on a ground
        sim.step()
    assert sim.d.ncon == 0 and sim.d.qpos[2] < -0.5
    assert sim.ray_test([[0.0, 0.0, 5.0]], [[0.0, 0.0, -50.0]])[0][0] == -1
    sim.close()


def test_euler_rows_are_euler_of_each_row():
    """The block's angles in arrays give libm's numbers, bit for bit, row by row."""
    from cricket_batch.engine.mujoco_query import _euler, euler_rows

    rng = np.random.default_rng(7)
    q = rng.normal(size=(5000, 4))
    q[:100] = [0.0, 0.0, 0.0, 1.0] + 1e-6 * q[:100]  # near upright, as a trial is
    q[100:110] = [0.0, 0.7071067811865476, 0.0, 0.7071067811865476]  # pitch 90 deg
    q /= np.linalg.norm(q, axis=1)[:, None]
    got = euler_rows(q)
    want = np.array([_euler(*row) for row in q.tolist()])
    assert got.shape == (5000, 3) and np.array_equal(got, want)
