"""Walking gaits: the support-polygon margin on hand-made polygons, the CoM model against
the simulated links, short smoke runs of both gaits at 1h (IK keyframe targets reached in
simulation within a stated tolerance), and their failure reasons."""

from __future__ import annotations

import math

import numpy as np
import pytest

from cricket_batch.control.base import GaitUnavailable
from cricket_batch.control.registry import make_controller
from cricket_batch.model.stability import (
    MeasuredCoM,
    com_body_model,
    convex_hull,
    pod_support_points,
    support_margin,
)
from cricket_batch.study.trial import run_trial, setup

# A swinging track tip (in the air) ends a keyframe within this distance of its IK target,
# in the body frame: the PD servos' tracking error under the leg's weight.
TIP_TOLERANCE_AIR_M = 0.02
# A pod set down is pressed press_m into the surface, which stops it: it ends within
# press_m plus the air tolerance of its target.
TIP_TOLERANCE_CONTACT_EXTRA_M = 0.02


# ----------------------------------------------------------------- stability margin
def test_margin_of_a_square():
    sq = [(0, 0), (1, 0), (1, 1), (0, 1)]
    assert support_margin((0.5, 0.5), sq) == pytest.approx(0.5)
    assert support_margin((0.2, 0.5), sq) == pytest.approx(0.2)
    assert support_margin((1.5, 0.5), sq) == pytest.approx(-0.5)
    assert support_margin((2.0, 2.0), sq) == pytest.approx(-math.sqrt(2))
    assert support_margin((1.0, 0.3), sq) == pytest.approx(0.0, abs=1e-12)


def test_margin_of_a_triangle_peaks_at_the_incentre():
    tri = [(0, 0), (4, 0), (0, 3)]  # 3-4-5 triangle: inradius 1 at (1, 1)
    assert support_margin((1, 1), tri) == pytest.approx(1.0)
    for p in [(0.9, 1.0), (1.1, 1.0), (1.0, 0.9), (1.0, 1.1)]:
        assert support_margin(p, tri) < 1.0
    # beyond the hypotenuse (3x + 4y = 12): distance (3*2 + 4*2 - 12) / 5 outside
    assert support_margin((2, 2), tri) == pytest.approx(-0.4)


def test_hull_drops_inner_and_collinear_points_and_orders_ccw():
    pts = [(0, 0), (2, 0), (1, 0), (2, 2), (0, 2), (1, 1), (0.5, 0.5)]
    hull = convex_hull(pts)
    assert len(hull) == 4
    area = 0.5 * sum(
        hull[i][0] * hull[(i + 1) % 4][1] - hull[(i + 1) % 4][0] * hull[i][1] for i in range(4)
    )
    assert area == pytest.approx(4.0)  # positive: counter-clockwise
    assert support_margin((1, 1), pts) == pytest.approx(1.0)


def test_degenerate_supports_are_never_stable():
    assert support_margin((0, 1), [(-1, 0), (1, 0)]) == pytest.approx(-1.0)
    assert support_margin((0, 0), [(-1, 0), (1, 0)]) == pytest.approx(0.0, abs=1e-12)
    assert support_margin((3, 4), [(0, 0)]) == pytest.approx(-5.0)
    assert support_margin((0, 0), []) == -math.inf


def test_pod_support_points_use_the_touching_ends():
    r = 0.03
    ends = np.array([[0.0, 0.2, r], [0.22, 0.2, r]])  # flat pod: both ends on the ground
    cps = [np.array([0.0, 0.2, 0.0]), np.array([0.22, 0.2, 0.0])]
    pts = pod_support_points(ends, cps, r)
    assert {tuple(np.round(p, 6)) for p in pts} == {(0.0, 0.2), (0.22, 0.2)}
    # tilted pod resting on its first end: the raised end is not support
    tilted = np.array([[0.0, 0.2, r], [0.17, 0.2, r + 0.14]])
    pts = pod_support_points(tilted, [np.array([0.0, 0.2, 0.0])], r)
    assert np.allclose(pts, [[0.0, 0.2]] * 2)
    # pod lying across an edge, neither end touching: its contact points only
    pts = pod_support_points(tilted, [np.array([0.1, 0.2, 0.1])], r)
    assert np.allclose(pts, [[0.1, 0.2]])
    assert len(pod_support_points(ends, [], r)) == 0


def test_com_model_matches_the_simulated_links(cfg):
    sim, robot, _, _ = setup(cfg, 0.06, 0)
    try:
        rng = np.random.default_rng(0)
        for _ in range(3):
            q = robot.home_q + rng.uniform(-0.3, 0.3, 16)
            robot.reset_pose(q)
            pos, orn = sim.body_pose()
            model = pos + sim.rotation(orn) @ com_body_model(cfg.robot, q)
            assert np.allclose(MeasuredCoM(sim).world(), model, atol=1e-4)
    finally:
        sim.close()


# ----------------------------------------------------------------- gaits in simulation
def _check_success(res, cfg, height_m):
    row = res.row
    assert row["success"], (row["failure_reason"], row.get("failure_detail"))
    assert row["energy_mech_j"] >= 0.9 * row["robot_mass_kg"] * 9.81 * height_m
    assert row["energy_mech_j"] + row["energy_heat_j"] == pytest.approx(row["energy_total_j"])
    assert row["stability_margin_min_m"] > 0.0  # statically stable whenever walking
    assert row["planned_margin_min_m"] >= cfg.gait.stability_margin_m
    assert row["tip_error_air_max_m"] < TIP_TOLERANCE_AIR_M
    assert row["tip_error_contact_max_m"] < cfg.gait.press_m + TIP_TOLERANCE_CONTACT_EXTRA_M
    assert "stability_margin_m" in res.series.columns
    # cost of transport: E / (m g d) over the body's net travel along x, E / (m g H)
    x = res.series["x_m"].to_numpy()
    m_g = row["robot_mass_kg"] * 9.81
    assert row["distance_m"] == pytest.approx(abs(x[-1] - x[0]))
    assert row["cot_total"] == pytest.approx(row["energy_total_j"] / (m_g * row["distance_m"]))
    assert row["cot_vertical"] == pytest.approx(row["energy_total_j"] / (m_g * height_m))


def test_rear_body_smoke_1h(cfg):
    h = cfg.h_m
    res = run_trial(cfg, "rear_body", h, 0)
    _check_success(res, cfg, h)
    row = res.row
    phases = list(dict.fromkeys(res.series["phase"]))
    assert phases == ["approach", "climb_front", "prepare", "lift_rl", "lift_rr", "finish"]
    # the gait's energy runs from the start of the back-up to the end
    t_prep = res.series.loc[res.series["phase"] == "prepare", "t_s"].min()
    e_before = res.series.loc[res.series["t_s"] < t_prep, "energy_total_j"].max()
    assert row["energy_gait_j"] == pytest.approx(row["energy_total_j"] - e_before, rel=0.05)
    assert 0 < row["energy_gait_j"] < row["energy_total_j"]


@pytest.fixture(scope="module")
def whole_body_1h(cfg):
    """Whole-body 1h seed 0, run once for the smoke test and the revision pin."""
    return run_trial(cfg, "whole_body", cfg.h_m, 0)


def test_whole_body_smoke_1h(cfg, whole_body_1h):
    h = cfg.h_m
    res = whole_body_1h
    _check_success(res, cfg, h)
    phases = list(dict.fromkeys(res.series["phase"]))
    assert phases == ["approach", "lift_fr", "lift_fl", "forward", "lift_rl", "lift_rr", "finish"]
    assert res.row["energy_gait_j"] == pytest.approx(res.row["energy_total_j"])


@pytest.mark.slow  # a whole walking trial to its first lift
def test_unkeepable_margin_fails_unstable(cfg):
    strict = cfg.model_copy(
        update={"gait": cfg.gait.model_copy(update={"stability_margin_m": 0.5})}
    )
    res = run_trial(strict, "rear_body", cfg.h_m, 0)
    assert not res.row["success"]
    assert res.row["failure_reason"] == "unstable"


def test_gaits_need_a_step_height(cfg):
    with pytest.raises(GaitUnavailable):
        make_controller("rear_body", cfg)
    assert make_controller("whole_body", cfg, 0.12).name == "whole_body"


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["rear_body", "whole_body"])
@pytest.mark.parametrize("k", [2])
def test_gaits_climb_2h(cfg, gait, k):
    res = run_trial(cfg, gait, k * cfg.h_m, 0)
    _check_success(res, cfg, k * cfg.h_m)


@pytest.mark.slow
@pytest.mark.parametrize(("gait", "seed"), [("whole_body", 1), ("rear_body", 2)])
def test_gaits_climb_3h_perturbed(cfg, gait, seed):
    """Seeds that once failed at 3h: whole_body's front pod left hanging just over the top
    at the end of ``forward``; rear_body's second rear lift needing a longer front
    retract than the fixed one.  The measured margin stays positive too (it once dipped
    below zero at 3h: pods hanging off while the body rocked across a diagonal)."""
    res = run_trial(cfg, gait, 3 * cfg.h_m, seed)
    _check_success(res, cfg, 3 * cfg.h_m)


@pytest.mark.slow
def test_rear_body_climbs_4h(cfg):
    """Above rolling's limit (it stalls from 3.5h): the body levels before the rear lifts."""
    res = run_trial(cfg, "rear_body", 4 * cfg.h_m, 0)
    _check_success(res, cfg, 4 * cfg.h_m)


@pytest.mark.slow
def test_whole_body_climbs_3_5h(cfg):
    """The body tilts nose-up before the front lifts (front shoulders 0.12 m over the
    top)."""
    res = run_trial(cfg, "whole_body", 3.5 * cfg.h_m, 0)
    _check_success(res, cfg, 3.5 * cfg.h_m)


@pytest.mark.slow
def test_whole_body_climbs_4h(cfg):
    """The raise of the first front pod at 4h would swing it into the face along the
    straight joint-space path: the move is split into straight pieces of its tip."""
    res = run_trial(cfg, "whole_body", 4 * cfg.h_m, 0)
    _check_success(res, cfg, 4 * cfg.h_m)


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["rear_body", "whole_body"])
def test_gaits_climb_4_5h(cfg, gait):
    """At 4.5h the second rear lift could not be made (planned margin below the stability
    margin after the retract; walking revision 9): the body is first raised and moved
    forward over the rear pods, the front pods rolling along the top.  Whole-body also
    rolls over the edge without its belly catching it (``stuck``, revision 8)."""
    res = run_trial(cfg, gait, 4.5 * cfg.h_m, 0)
    _check_success(res, cfg, 4.5 * cfg.h_m)


def test_tilted_pitches_the_body_about_its_lateral_axis():
    """Pure planning geometry (no simulation): a tilt adds nose-up pitch about the body's
    horizontal lateral axis, keeps the heading and the rotation orthonormal, and two
    tilts compose."""
    from cricket_batch.control.gaits import WalkingGait, tilted

    c, s = math.cos(0.7), math.sin(0.7)
    R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # yawed 0.7 rad
    Rt = tilted(R, 0.3)
    assert np.allclose(Rt @ Rt.T, np.eye(3))
    assert WalkingGait.nose_up(Rt) == pytest.approx(0.3)
    assert math.atan2(Rt[1, 0], Rt[0, 0]) == pytest.approx(0.7)  # heading kept
    assert Rt[:, 1] == pytest.approx(R[:, 1])  # the lateral axis is the rotation axis
    assert tilted(tilted(R, 0.1), 0.2) == pytest.approx(tilted(R, 0.3))
    assert tilted(R, 0.0) == pytest.approx(R)


# Pins of whole walking trials (PyBullet, default config, seed 0).  When a change to the gait
# code moves them, the walking gaits behave differently: raise WALKING_REVISION in
# cricket_batch/control/registry.py (so that old results folders rerun their walking
# trials instead of keeping rows of the old gaits), then update the pins.
# The pins are numbers of one BLAS kernel set (``cricket_batch.BLAS_CORETYPE``, set on
# import): with a machine's own kernels they moved (revision 9 on an earlier machine gave
# 214.59634679010293 and 137.9020766983705, the same code).  Revision 10 changes neither
# trial (its push acts only where a rear lift could not be made).  The pins moved, the
# gaits did not, with PyBullet's track traction at every 1 ms physics step
# (``pybullet.traction_substeps = 2``; was 214.52067225418202 and 136.17986771121775 with
# the traction once per 2 ms step): a physics change, carried by the config hash.
WALKING_PINS = {("whole_body", 1.0): 168.8833987069239, ("rear_body", 3.0): 122.59070751621968}
PINNED_REVISION = 10


@pytest.mark.parametrize(("gait", "height_h"), list(WALKING_PINS))
def test_walking_trials_are_the_pinned_revision(cfg, request, gait, height_h):
    from cricket_batch.control.registry import WALKING_REVISION

    if (gait, height_h) == ("whole_body", 1.0):
        res = request.getfixturevalue("whole_body_1h")
    else:
        res = run_trial(cfg, gait, height_h * cfg.h_m, 0)
    assert res.row["success"], res.row["failure_reason"]
    assert WALKING_REVISION == PINNED_REVISION, "update the pins for the new revision"
    assert res.row["energy_total_j"] == WALKING_PINS[(gait, height_h)], (
        "the walking gaits changed: raise WALKING_REVISION in control/registry.py and "
        "update WALKING_PINS and PINNED_REVISION here"
    )


def test_walking_trial_ids_carry_the_revision_and_rolling_ids_do_not(monkeypatch):
    import dataclasses

    from cricket_batch.control import registry
    from cricket_batch.study.row import trial_id

    ids = {g: trial_id("abc", g, 0.12, 0) for g in ("rolling", "whole_body", "transition")}
    wb = registry.REGISTRY["whole_body"]  # a gait's revision is a field of its entry
    monkeypatch.setitem(
        registry.REGISTRY, "whole_body", dataclasses.replace(wb, revision=wb.revision + 1)
    )
    assert trial_id("abc", "rolling", 0.12, 0) == ids["rolling"]
    assert trial_id("abc", "whole_body", 0.12, 0) != ids["whole_body"]
    assert trial_id("abc", "transition", 0.12, 0) != ids["transition"]
