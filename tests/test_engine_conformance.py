"""One conformance suite for every engine of ``engine.ENGINES``: each method of the
protocol (``engine.base.Engine``) called on a small world (the robot at home in front of a
step, settled for a short while), checked for the project's types and for basic physical
sense.  A new engine passes this suite before a trial runs on it."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from cricket_batch.engine import (
    BASE_LINK,
    ENGINES,
    Engine,
    JointInfo,
    JointKind,
    JointStates,
    LinkDynamics,
    LinkState,
    RayHit,
    SimError,
    engine_class,
    make_sim,
)
from cricket_batch.engine.base import StepBlock, missing_members, protocol_members
from cricket_batch.model.config import LEGS
from cricket_batch.robot.robot import make_tracks
from cricket_batch.study.trial import setup

# MuJoCo picks its GL backend when it is first imported: a headless one, as `cricket
# replay` does, where this module imports it first
os.environ.setdefault("MUJOCO_GL", "egl")

pytestmark = pytest.mark.parametrize("engine", sorted(ENGINES))

SETTLE_STEPS = 150  # 0.3 s at 2 ms: the pods on the ground, the body at rest


def _cfg(cfg, engine):
    return cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": engine})})


class _Rig:
    """A trial's set-up on ``engine`` (robot at home 0.15 m before a 2h step) and the
    per-step loop of a trial: servos, tracks, one engine step."""

    def __init__(self, cfg, engine, step_height_m=0.12):
        self.cfg = _cfg(cfg, engine)
        self.sim, self.robot, self.world, _ = setup(self.cfg, step_height_m, 0)
        self.tracks = make_tracks(self.robot, self.world.surface_friction)

    def run(self, steps: int, belt_m_s: float = 0.0) -> None:
        for _ in range(steps):
            self.robot.servo_step()
            self.tracks.apply([belt_m_s] * 4)
            self.sim.step()


@pytest.fixture
def rig(cfg, engine):
    r = _Rig(cfg, engine)
    r.run(SETTLE_STEPS)
    yield r
    r.sim.close()


def _finite(*arrays) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)


def test_the_class_and_an_instance_have_every_protocol_member(cfg, engine):
    assert missing_members(engine_class(engine)) == []
    sim = make_sim(_cfg(cfg, engine))
    try:
        assert missing_members(sim) == []
        assert sim.robot is None and sim.steps == 0 and sim.gui is False
        assert sim.dt_s == cfg.sim.dt_s
        assert isinstance(sim.supports_blocks, bool)
        assert sim.engine_version().startswith(engine)
    finally:
        sim.close()
    # the check sees a missing method
    assert "ray_test" in protocol_members()

    class Partial:
        def step(self): ...

    assert "ray_test" in missing_members(Partial)


def test_joints_and_links_are_named_in_the_projects_numbering(cfg, engine):
    sim = make_sim(_cfg(cfg, engine))
    try:
        body = sim.load_model(_cfg(cfg, engine), (0.0, 0.0, 1.0))
        assert body == sim.robot
        assert sim.links["body"] == BASE_LINK == sim.link_index("body")
        for k, (name, j) in enumerate(sim.joints.items()):
            assert isinstance(j, JointInfo) and isinstance(j.kind, JointKind)
            assert j.index == k == sim.joint_index(name)  # the URDF's joint order
            assert sim.links[j.link_name] == j.link  # the child link, by name
        for leg in LEGS:
            for i in range(1, 5):
                j = sim.joints[f"{leg}_j{i}"]
                assert j.kind is JointKind.REVOLUTE and j.lower < j.upper
                assert j.max_effort == pytest.approx(cfg.motors.leg.torque_limit_nm)
            assert sim.joints[f"{leg}_track_tip_joint"].kind is JointKind.FIXED
        with pytest.raises(SimError, match="no joint named 'nope'"):
            sim.joint_index("nope")
        with pytest.raises(SimError, match="no link named 'nope'"):
            sim.link_index("nope")
    finally:
        sim.close()


def test_numbering_is_the_trees_whatever_the_file_order(cfg, engine, tmp_path):
    """The URDF with each leg's joints written child before parent (the same tree): each
    engine numbers the joints depth first from the root, each link's joints in file
    order, so the numbering is that of the file written parents first."""
    import xml.etree.ElementTree as ET

    tree = ET.parse(cfg.urdf_path)
    root = tree.getroot()
    joints = list(root.iter("joint"))
    for el in joints:
        root.remove(el)
    for leg in LEGS:  # each leg's chain backwards, the legs in their order
        for el in reversed([el for el in joints if el.get("name").startswith(leg)]):
            root.append(el)
    assert [el.get("name") for el in root.iter("joint")] != [el.get("name") for el in joints]
    mixed = tmp_path / "children_first.urdf"
    tree.write(mixed)

    def numbering(urdf):
        c = _cfg(cfg, engine)
        c = c.model_copy(update={"robot": c.robot.model_copy(update={"urdf": str(urdf)})})
        sim = make_sim(c)
        try:
            sim.load_model(c, (0.0, 0.0, 1.0))
            return {n: (j.index, j.link) for n, j in sim.joints.items()}, dict(sim.links)
        finally:
            sim.close()

    in_file = numbering(cfg.urdf_path)
    assert numbering(mixed) == in_file
    names_by_index = [n for n, _ in sorted(in_file[0].items(), key=lambda kv: kv[1])]
    assert names_by_index == [el.get("name") for el in joints]  # urdfgen: parents first


def test_world_bodies_and_masses(cfg, engine):
    sim = make_sim(_cfg(cfg, engine))
    try:
        sim.load_model(_cfg(cfg, engine), (0.0, 0.0, 1.0))
        ground = sim.add_ground(0.9)
        box = sim.add_box((0.2, 0.5, 0.05), (1.0, 0.0, 0.05), 0.8)
        assert len({ground, box, sim.robot}) == 3  # body ids apart
        total = sim.total_mass_kg()
        base = sim.link_mass_kg(BASE_LINK)
        links = sum(sim.link_mass_kg(j.link) for j in sim.joints.values())
        assert total == pytest.approx(base + links, rel=1e-12) and base > 0
        sim.set_link_mass_kg(BASE_LINK, base + 1.5)
        assert sim.link_mass_kg(BASE_LINK) == pytest.approx(base + 1.5)
        assert sim.total_mass_kg() == pytest.approx(total + 1.5)
        # the seam's own dynamics words (the values the robot layer sets)
        pod = sim.joints["fl_j4"].link
        sim.set_link_dynamics(pod, LinkDynamics(friction=0.5, anisotropic_friction=(0.1, 0.1, 1)))
        sim.set_link_dynamics(BASE_LINK, LinkDynamics(friction=0.7, linear_damping_1_s=0.0))
        sim.set_link_dynamics(BASE_LINK, LinkDynamics())  # nothing asked: nothing changes
        sim.set_link_friction(BASE_LINK, 0.6)
        sim.step()
        pos, orn = sim.body_pose()
        assert _finite(pos, orn) and sim.steps == 1
    finally:
        sim.close()


def test_state_reads_are_project_types(rig):
    sim, robot = rig.sim, rig.robot
    js = sim.joint_states(robot.leg_joints)
    assert isinstance(js, JointStates) and isinstance(js.position_rad, np.ndarray)
    lists = sim.joint_states_lists(robot.leg_joints)
    assert isinstance(lists, JointStates)
    assert all(type(v) is float for v in [*lists.position_rad, *lists.velocity_rad_s])
    np.testing.assert_array_equal(js.position_rad, lists.position_rad)
    np.testing.assert_array_equal(js.velocity_rad_s, lists.velocity_rad_s)
    # the servos hold home: every leg joint within 0.05 rad of it after settling
    np.testing.assert_allclose(js.position_rad, robot.home_q, atol=0.05)
    pos, orn = sim.body_pose()
    raw_pos, raw_orn = sim.body_pose_raw()
    np.testing.assert_array_equal(pos, raw_pos)
    np.testing.assert_array_equal(orn, raw_orn)
    assert abs(np.linalg.norm(orn) - 1.0) < 1e-9 and 0.0 < pos[2] < 0.5
    v, w = sim.body_velocity()
    raw_v, raw_w = sim.body_velocity_raw()
    np.testing.assert_array_equal(v, raw_v)
    np.testing.assert_array_equal(w, raw_w)
    assert np.linalg.norm(v) < 0.2 and np.linalg.norm(w) < 1.0  # settling, not flying
    tips = robot.tip_links
    frames = sim.link_frames(tips)
    points = sim.link_positions(tips)
    kin = sim.link_kinematics(tips)
    coms = sim.link_com_positions(tips)
    assert len(frames) == len(points) == len(kin) == len(coms) == 4
    for (p, q), pt, st, com in zip(frames, points, kin, coms, strict=True):
        assert isinstance(st, LinkState) and _finite(p, q, *st)
        np.testing.assert_allclose(p, pt, atol=1e-12)
        np.testing.assert_allclose(st.frame_position_m, pt, atol=1e-12)
        np.testing.assert_allclose(st.com_position_m, com, atol=1e-12)
        assert abs(np.linalg.norm(q) - 1.0) < 1e-6
    # the named links where the legs are: front tips ahead of the body, left tips left
    x = {leg: points[k][0] - pos[0] for k, leg in enumerate(LEGS)}
    y = {leg: points[k][1] - pos[1] for k, leg in enumerate(LEGS)}
    assert x["fl"] > 0 > x["rl"] and x["fr"] > 0 > x["rr"]
    assert y["fl"] > 0 > y["fr"] and y["rl"] > 0 > y["rr"]


def test_rotations_in_the_projects_conventions(rig):
    sim = rig.sim
    rpy = np.array([0.1, -0.3, 0.7])
    q = sim.quaternion(rpy)
    np.testing.assert_allclose(sim.euler(q), rpy, atol=1e-12)
    np.testing.assert_allclose(np.asarray(sim.euler_rows(np.array([q, q]))), [rpy, rpy], atol=1e-12)
    r = sim.rotation(q)
    c, s = math.cos(0.7), math.sin(0.7)
    yaw_only = sim.rotation(sim.quaternion((0.0, 0.0, 0.7)))
    np.testing.assert_allclose(yaw_only, [[c, -s, 0], [s, c, 0], [0, 0, 1]], atol=1e-12)
    np.testing.assert_allclose(r @ r.T, np.eye(3), atol=1e-12)


def test_contacts_on_the_ground_after_settling(rig):
    sim, world, robot = rig.sim, rig.world, rig.robot
    cps = sim.contacts()
    assert cps and all(c.other_body in (world.ground, world.step) for c in cps)
    ground = sim.contacts(world.ground)
    assert ground and not sim.contacts(world.step)  # in front of the step, not on it
    weight = robot.mass_kg * 9.81
    assert 0.5 * weight < sum(c.normal_force_n for c in ground) < 2.0 * weight
    for c in ground:
        assert c.normal_force_n >= 0.0 and c.normal[2] > 0.99  # the ground pushes up
        assert abs(c.position_m[2]) < 0.01 and c.link in robot.pod_links
    per_pod = sim.link_contact_points(robot.pod_links)
    assert len(per_pod) == 4 and all(len(p) > 0 for p in per_pod)  # every pod stands
    for k, pod in enumerate(robot.pod_links):
        mine = [c.position_m for c in ground if c.link == pod]
        np.testing.assert_allclose(np.array(per_pod[k]), np.array(mine), atol=1e-12)


def test_ray_test_hits_the_step(rig):
    sim, w = rig.sim, rig.world
    z = w.step_height_m / 2
    start = (w.step_x_m - 0.5, 0.3, z)
    hits = sim.ray_test([start, start], [(w.step_x_m + 0.5, 0.3, z), (w.step_x_m - 0.5, 0.3, 3)])
    assert all(isinstance(h, RayHit) for h in hits)
    face, up = hits
    assert face.body == w.step and face.fraction == pytest.approx(0.5, abs=1e-6)
    np.testing.assert_allclose(face.position_m, (w.step_x_m, 0.3, z), atol=1e-6)
    assert up.body == -1 and up.fraction == 1.0


def test_commands_move_the_robot(rig):
    sim, robot = rig.sim, rig.robot
    x0 = sim.body_pose()[0][0]
    rig.run(100, belt_m_s=0.2)  # the tracks drive the robot forward
    x1 = sim.body_pose()[0][0]
    assert 0.005 < x1 - x0 < 0.2 * 100 * sim.dt_s * 1.5
    # a push on the base (one step) speeds it up along the push, against no push
    v0 = sim.body_velocity()[0][1]
    pos, _ = sim.body_pose()
    for _ in range(5):
        sim.apply_force(BASE_LINK, (0.0, 400.0, 0.0), tuple(pos))
        rig.run(1)
    assert sim.body_velocity()[0][1] > v0 + 0.01
    # torque commands (the Python servo path) hold the joints for a few steps
    for _ in range(10):
        tau, _ = robot.servo_step()
        sim.torque_control(robot.leg_joints, tau)
        sim.step()
    assert _finite(sim.joint_states(robot.leg_joints).position_rad, sim.body_pose()[0])


def test_motor_and_reset_calls(rig):
    sim, robot = rig.sim, rig.robot
    sim.disable_default_motors(robot.leg_joints)
    q = robot.home_q + 0.05
    sim.reset_joints(robot.leg_joints, q)
    np.testing.assert_allclose(sim.joint_states(robot.leg_joints).position_rad, q, atol=1e-12)
    sim.reset_base((0.1, 0.2, 0.5), (0.0, 0.0, 0.0, 1.0))
    pos, orn = sim.body_pose()
    np.testing.assert_allclose(pos, (0.1, 0.2, 0.5), atol=1e-12)
    np.testing.assert_allclose(orn, (0, 0, 0, 1), atol=1e-12)
    # an engine either runs a command or says in one line that it has no such motor
    n = len(robot.leg_joints)
    for call in (
        lambda: sim.velocity_control(robot.leg_joints, [0.0] * n, [1.0] * n),
        lambda: sim.position_control(robot.leg_joints, list(q), [1.0] * n, kp=0.2, kd=1.0),
    ):
        try:
            call()
        except SimError as exc:
            assert "\n" not in str(exc)
    sim.set_physics_substeps(2)
    sim.step()
    sim.step()
    assert _finite(*sim.body_pose(), *sim.body_velocity())


def test_blocks_or_none(rig):
    sim = rig.sim
    rig.robot.hold(rig.robot.home_q)
    block = sim.run_block(4, 2)
    if not sim.supports_blocks:
        assert block is None
        with pytest.raises(SimError):
            sim.end_block(0)
        return
    assert isinstance(block, StepBlock) and block.steps == 4
    assert block.torque_nm.shape == (4, 20) and block.body_pos_m.shape == (2, 3)
    assert block.tip_pos_m.shape == (2, 4, 3) and _finite(block.body_pos_m)
    sim.end_block(3)
    np.testing.assert_allclose(sim.body_pose()[0], block.body_pos_m[-1], atol=1e-12)


@pytest.mark.filterwarnings("ignore::Warning")  # glfw's, where no display and no EGL
def test_render_and_recolour(rig):
    sim, w = rig.sim, rig.world
    eye, target = (w.step_x_m - 0.3, -1.5, 0.4), (w.step_x_m - 0.3, 0.0, 0.1)

    def recolour():
        for pod in rig.robot.pod_links:
            sim.set_link_rgba(pod, (0.0, 1.0, 0.0, 1.0))

    try:
        before = sim.render_rgb(eye, target, width=120, height=80)
    except SimError as exc:
        recolour()  # drawing only: needs no renderer
        pytest.skip(f"no OpenGL context here: {exc}")
    recolour()
    after = sim.render_rgb(eye, target, width=120, height=80)
    assert before.shape == after.shape == (80, 120, 3) and before.dtype == np.uint8
    green = (after[:, :, 1] > 150) & (after[:, :, 0] < 80) & (after[:, :, 2] < 80)
    was = (before[:, :, 1] > 150) & (before[:, :, 0] < 80) & (before[:, :, 2] < 80)
    assert green.sum() > was.sum() + 20  # the pods are drawn in their new colour


def test_close_is_final_and_idempotent(cfg, engine):
    sim = make_sim(_cfg(cfg, engine))
    sim.load_model(_cfg(cfg, engine), (0.0, 0.0, 1.0))
    sim.close()
    sim.close()
    assert isinstance(Engine, type)
