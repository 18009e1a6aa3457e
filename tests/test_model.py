"""The robot model: URDFs load and step, masses and inertias are consistent, the committed
URDF is what the generator makes from the config, and the naming convention holds."""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

from cricket_batch.engine import JointKind
from cricket_batch.model.config import LEGS
from cricket_batch.model.urdfgen import build_urdf

ROOT = Path(__file__).resolve().parent.parent
URDFS = sorted((ROOT / "urdf").rglob("*.urdf"))


def _inertials(urdf_text: str) -> dict[str, tuple[float, dict[str, float]]]:
    """link name -> (mass, inertia attributes) from a URDF's text."""
    out = {}
    for link in ET.fromstring(urdf_text).iter("link"):
        inert = link.find("inertial")
        if inert is None:
            continue
        mass = float(inert.find("mass").get("value"))
        J = {k: float(v) for k, v in inert.find("inertia").attrib.items()}
        out[link.get("name")] = (mass, J)
    return out


def _config_mass(cfg) -> tuple[float, float]:
    """(total, legs) mass from the config, kg."""
    rb = cfg.robot
    leg = rb.link1_mass_kg + rb.link2.mass_kg + rb.link3.mass_kg + rb.track_mass_kg
    return rb.body_mass_kg + 4 * leg, 4 * leg


def test_there_are_urdfs():
    assert URDFS, "no URDF under urdf/"


@pytest.mark.parametrize("urdf", URDFS, ids=lambda p: str(p.relative_to(ROOT)))
def test_urdf_loads_and_steps_without_nan(make_sim, urdf):
    sim = make_sim(0.002)
    sim.add_ground(0.9)
    sim.load_robot(str(urdf), (0.0, 0.0, 0.6))
    joints = [j.index for j in sim.joints.values() if j.kind != JointKind.FIXED]
    for _ in range(200):
        sim.step()
    pos, orn = sim.body_pose()
    v, w = sim.body_velocity()
    assert np.all(np.isfinite(pos)) and np.all(np.isfinite(orn))
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(w))
    assert np.linalg.norm(v) < 20.0
    q, qd, tau = sim.joint_states(joints)
    assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(tau))
    frames = sim.link_frames(list(range(len(sim.joints))))
    assert all(np.all(np.isfinite(p)) for p, _ in frames)
    assert pos[2] > -0.05, "the robot fell through the ground"


def test_total_mass_of_config_equals_urdf(cfg, urdf_path, make_sim):
    total_cfg, _ = _config_mass(cfg)
    inert = _inertials(Path(urdf_path).read_text())
    markers = sum(m for name, (m, _) in inert.items() if name.endswith("_track_tip"))
    assert markers < 1e-3
    total_urdf = sum(m for m, _ in inert.values())
    assert total_urdf == pytest.approx(total_cfg + markers, abs=1e-9)
    assert total_urdf == pytest.approx(total_cfg, abs=1e-3)
    sim = make_sim()
    sim.load_robot(str(urdf_path), (0.0, 0.0, 1.0))
    assert sim.total_mass_kg() == pytest.approx(total_urdf, rel=1e-6)


def test_legs_weigh_more_than_60_percent(cfg, urdf_path):
    total_cfg, legs_cfg = _config_mass(cfg)
    assert legs_cfg / total_cfg > 0.60
    inert = _inertials(Path(urdf_path).read_text())
    total = sum(m for m, _ in inert.values())
    legs = sum(m for name, (m, _) in inert.items() if name[:3] in {f"{leg}_" for leg in LEGS})
    assert legs / total > 0.60


@pytest.mark.parametrize("urdf", URDFS, ids=lambda p: str(p.relative_to(ROOT)))
def test_inertias_positive_and_physical(urdf):
    inert = _inertials(urdf.read_text())
    assert inert
    for name, (m, J) in inert.items():
        assert m > 0, name
        M = np.array(
            [
                [J["ixx"], J.get("ixy", 0.0), J.get("ixz", 0.0)],
                [J.get("ixy", 0.0), J["iyy"], J.get("iyz", 0.0)],
                [J.get("ixz", 0.0), J.get("iyz", 0.0), J["izz"]],
            ]
        )
        ev = np.linalg.eigvalsh(M)
        assert np.all(ev > 0), (name, ev)
        a, b, c = sorted(ev)
        assert a + b >= c * (1 - 1e-9), (name, ev)  # triangle inequality
        for x, y, z in (
            (J["ixx"], J["iyy"], J["izz"]),
            (J["iyy"], J["izz"], J["ixx"]),
            (J["izz"], J["ixx"], J["iyy"]),
        ):
            assert x + y >= z * (1 - 1e-9), name


def test_inertias_come_from_the_geometry(cfg, urdf_path):
    """Not placeholders: the links' inertias are those of their boxes (the body is a
    solid box of the configured size and mass)."""
    rb = cfg.robot
    inert = _inertials(Path(urdf_path).read_text())
    m, J = inert["body"]
    x, y, z = rb.body_length_m, rb.body_width_m, rb.body_height_m
    assert m == pytest.approx(rb.body_mass_kg)
    assert J["ixx"] == pytest.approx(m * (y * y + z * z) / 12, rel=1e-6)
    assert J["iyy"] == pytest.approx(m * (x * x + z * z) / 12, rel=1e-6)
    assert J["izz"] == pytest.approx(m * (x * x + y * y) / 12, rel=1e-6)
    for leg in LEGS:
        for k, lm in ((2, rb.link2), (3, rb.link3)):
            mk, Ik = inert[f"{leg}_l{k}"]
            a = rb.dh[k - 1].a_m
            assert mk == pytest.approx(lm.mass_kg)
            # a beam of length a along x (thickness t along y): Iyy - Ixx = m (a^2 - t^2) / 12
            # (difference taken so that a motor rotor added about z, the joint axis, as a
            # thin disc - J/2 on x and y - does not matter)
            t = lm.thickness_m
            assert Ik["iyy"] - Ik["ixx"] == pytest.approx(mk * (a * a - t * t) / 12, rel=1e-6)


def test_committed_urdf_is_up_to_date_with_the_generator(cfg, urdf_path):
    built = build_urdf(cfg)
    committed = Path(urdf_path).read_text()
    assert built == committed, (
        f"{urdf_path} is stale: regenerate it with `make urdf` "
        "(python -m cricket_batch.model.urdfgen --config configs/default.toml)"
    )


def test_joint_and_link_names(cfg, urdf_path, make_sim):
    sim = make_sim()
    sim.load_robot(str(urdf_path), (0.0, 0.0, 1.0))
    for leg in LEGS:
        for i in range(1, 5):
            j = sim.joints[f"{leg}_j{i}"]
            assert j.kind == JointKind.REVOLUTE
            assert j.lower < j.upper
        assert f"{leg}_track_tip" in sim.links
        tip_joint = sim.joints[f"{leg}_track_tip_joint"]
        assert tip_joint.kind == JointKind.FIXED
    revolute = [n for n, j in sim.joints.items() if j.kind == JointKind.REVOLUTE]
    assert sorted(revolute) == sorted(f"{leg}_j{i}" for leg in LEGS for i in range(1, 5))


def test_urdf_joint_limits_are_the_configs(cfg, urdf_path, make_sim):
    from cricket_batch.model.kinematics import joint_limits

    sim = make_sim()
    sim.load_robot(str(urdf_path), (0.0, 0.0, 1.0))
    for leg in LEGS:
        lo, hi = joint_limits(cfg.robot, leg)
        for i in range(4):
            j = sim.joints[f"{leg}_j{i + 1}"]
            assert j.lower == pytest.approx(lo[i], abs=1e-8)
            assert j.upper == pytest.approx(hi[i], abs=1e-8)
            assert j.max_effort == pytest.approx(cfg.motors.leg.torque_limit_nm)


def test_dh_table_is_the_published_one(cfg):
    """Paper Table 1 / AIM 2016 Table I, front-left leg (metres, radians)."""
    published = [
        (0.0, 0.0, math.pi / 2),
        (0.1020, 0.1330, 0.0),
        (0.0185, 0.1850, 0.0),
        (0.0285, 0.2196, 0.0),
    ]
    for row, (b, a, alpha) in zip(cfg.robot.dh, published, strict=True):
        assert (row.b_m, row.a_m) == pytest.approx((b, a), abs=1e-12)
        assert row.alpha_rad == pytest.approx(alpha, abs=1e-12)


def test_track_height_is_declared(cfg):
    assert cfg.h_m == cfg.robot.track_height_m > 0
