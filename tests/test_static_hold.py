"""A static hold against gravity meters the torque that statics predicts.

The body rests on a narrow pedestal high above the floor, so the four legs hang free in the
air, held in a pose by the leg servos.  Once settled nothing moves, and the torque at joint
i of a leg is the moment of the distal links' weights about the joint's axis:

    tau_i = - sum_{k >= i} ((c_k - o_i) x m_k g) . z_i

with the link COMs ``c_k`` from the D-H frames (``urdfgen``: link k's COM at
(a_k / 2, 0, b_k) in its own frame, the track-tip marker at frame 5) and the masses from
the config.  The torque compared is the one the trial's energy meter integrates.
"""

from __future__ import annotations

from contextlib import contextmanager

import numpy as np
import pytest

from cricket_batch.engine.bullet import BulletEngine
from cricket_batch.model.config import LEGS
from cricket_batch.model.kinematics import dh_transform, home_angles, leg_base_transform, leg_frames
from cricket_batch.robot.energy import EnergyMeter
from cricket_batch.robot.robot import Robot

G = np.array([0.0, 0.0, -9.81])
TIP_MARKER_KG = 1e-4  # urdfgen's {leg}_track_tip inertial
PEDESTAL_Z_M = 1.0
SETTLE_S = 0.6
MEASURE_S = 0.2


def _step_metered(sim: BulletEngine, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    """One simulation step with the leg servos on, through the same ``Robot.servo_step``
    that ``trial._run`` uses; returns the torque the energy meter integrates for the 16 leg
    joints (the PD servo's commanded torque: under torque control PyBullet's
    ``appliedJointMotorTorque`` reads 0) and the joint speeds."""
    tau, qd = robot.servo_step()
    sim.step()
    return tau, qd


def _link_coms(cfg, q) -> list[tuple[int, float, np.ndarray]]:
    """(link index k, mass, COM in frame 1) of links 2..4 and the tip marker."""
    rb = cfg.robot
    frames = leg_frames(rb, q)
    masses = {2: rb.link2.mass_kg, 3: rb.link3.mass_kg, 4: rb.track_mass_kg}
    out = []
    for k, m in masses.items():
        row = rb.dh[k - 1]
        link = frames[k - 1] @ dh_transform(q[k - 1], 0.0, 0.0, 0.0)  # link k's URDF frame
        out.append((k, m, (link @ np.array([row.a_m / 2, 0.0, row.b_m, 1.0]))[:3]))
    out.append((5, TIP_MARKER_KG, frames[4][:3, 3]))
    return out


def static_torques(cfg, leg: str, q, body_T: np.ndarray) -> np.ndarray:
    """Motor torques at j1..j4 holding ``leg`` still against gravity (N m)."""
    T = body_T @ leg_base_transform(cfg.robot, leg)
    frames = leg_frames(cfg.robot, q)
    coms = [(k, m, (T @ np.append(c, 1.0))[:3]) for k, m, c in _link_coms(cfg, q)]
    tau = np.zeros(4)
    for j in range(1, 5):
        F = T @ frames[j - 1]
        o, z = F[:3, 3], F[:3, 2]
        moment = sum(np.cross(c - o, m * G) @ z for k, m, c in coms if k >= j)
        tau[j - 1] = -moment
    return tau


def _poses(cfg):
    homes = np.concatenate([home_angles(cfg.robot, leg) for leg in LEGS])
    # the same offsets on every leg, with the leg's sign on theta2..4 (mirror images)
    off = []
    for leg in LEGS:
        s = 1.0 if leg in ("fl", "rr") else -1.0
        off.append([0.15, -0.35 * s, 0.3 * s, 0.4 * s])
    return {"home": homes, "stretched": homes + np.concatenate(off)}


@contextmanager
def hang(cfg, pose: str):
    """Settled hold of a pose, the body on a pedestal, the legs in the air."""
    sim = BulletEngine(cfg.sim.dt_s, cfg.sim.solver_iterations)
    try:
        pedestal = sim.add_box((0.12, 0.05, PEDESTAL_Z_M / 2), (0.0, 0.0, PEDESTAL_Z_M / 2), 1.0)
        z = PEDESTAL_Z_M + cfg.robot.body_height_m / 2 + 1e-4
        sim.load_robot(str(cfg.urdf_path), (0.0, 0.0, z))
        robot = Robot(sim, cfg)
        q0 = _poses(cfg)[pose]
        robot.reset_pose(q0)
        robot.hold(q0)
        for _ in range(int(round(SETTLE_S / cfg.sim.dt_s))):
            _step_metered(sim, robot)
        yield sim, robot, pedestal
    finally:
        sim.close()


@pytest.mark.parametrize("pose", ["home", "stretched"])
def test_static_hold_meters_the_static_torque(cfg, pose):
    with hang(cfg, pose) as (sim, robot, pedestal):
        _check_static_hold(cfg, sim, robot, pedestal, pose)


def _check_static_hold(cfg, sim, robot, pedestal, pose):
    dt = cfg.sim.dt_s
    mot = cfg.motors.leg
    names = [f"{leg}_j{i}" for leg in LEGS for i in range(1, 5)]
    meter = EnergyMeter(names, [mot.kt_joint_nm_per_a] * 16, [mot.ra_ohm] * 16)
    n = int(round(MEASURE_S / dt))
    taus = []
    for _ in range(n):
        tau, qd = _step_metered(sim, robot)
        meter.add(tau, qd, dt)
        taus.append(tau)
    tau_meas = np.mean(taus, axis=0)

    # the world is as intended: only the body touches anything (the pedestal), at rest
    cps = sim.contacts()
    assert cps and all(c.link == -1 and c.other_body == pedestal for c in cps)
    q, qd, applied = robot.leg_state()
    assert np.abs(qd).max() < 1e-2
    # torque mode: the engine reports no motor torque, so the meter must use the command
    assert np.all(applied == 0.0)
    v, w = sim.body_velocity()
    assert np.linalg.norm(v) < 1e-2 and np.linalg.norm(w) < 1e-2

    pos, orn = sim.body_pose()
    body_T = np.eye(4)
    body_T[:3, :3] = BulletEngine.rotation(orn)
    body_T[:3, 3] = pos
    pred = np.concatenate(
        [static_torques(cfg, leg, q[4 * k : 4 * k + 4], body_T) for k, leg in enumerate(LEGS)]
    )
    assert np.abs(pred).max() > 0.5, "the pose should load the joints"
    tol = 0.02 * np.abs(pred) + 2e-3
    bad = np.abs(tau_meas - pred) > tol
    assert not bad.any(), (
        f"{pose}: joints {[names[i] for i in np.flatnonzero(bad)]}: "
        f"measured {np.round(tau_meas[bad], 4)} vs statics {np.round(pred[bad], 4)}"
    )

    # the meter: heat (tau / Kt)^2 Ra T as statics predicts, and little mechanical work
    # (only what the servo's residual jitter rectifies: max(tau * omega, 0) > 0)
    T = n * dt
    heat_pred = (pred / mot.kt_joint_nm_per_a) ** 2 * mot.ra_ohm * T
    np.testing.assert_allclose(meter.heat_j, heat_pred, rtol=0.05, atol=1e-4)
    assert meter.mech_j.sum() < 0.1 * meter.heat_j.sum()


def test_mirrored_legs_hold_mirrored_torques(cfg):
    """fl/fr and rl/rr are mirror images: equal static torque magnitudes at home."""
    with hang(cfg, "home") as (sim, robot, _):
        tau = np.mean([_step_metered(sim, robot)[0] for _ in range(50)], axis=0)
    tau = tau.reshape(4, 4)
    np.testing.assert_allclose(np.abs(tau[0]), np.abs(tau[1]), rtol=0.02, atol=2e-3)
    np.testing.assert_allclose(np.abs(tau[2]), np.abs(tau[3]), rtol=0.02, atol=2e-3)
