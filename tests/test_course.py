"""The course: a one-step course is today's step (geometry, success line, rise, no new
columns); a flight of several steps is built in both engines (rays see every top) and
rolling climbs it; the walking gaits and the transition supervisor refuse it with one
line."""

from __future__ import annotations

import math

import pytest

from cricket_batch.control.base import GaitUnavailable
from cricket_batch.control.registry import make_controller, walking_gaits
from cricket_batch.model.config import ConfigError
from cricket_batch.model.course import Course, Step, flight_refusal
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.judge import Rules
from cricket_batch.study.trial import run_trial, setup

ENGINES = ["pybullet", "mujoco"]  # a few seconds each


def _flight(cfg, n=3, tread_h=5.0, engine=None):
    sets = [("world.steps", n), ("world.tread_m", tread_h * cfg.h_m)]
    if engine is not None:
        sets.append(("sim.engine", engine))
    return apply_overrides(cfg, sets)


def test_one_step_course_is_the_step(cfg):
    c = Course.of(cfg, 0.12, 0.5, 0.8)
    w, tr = cfg.world, cfg.trial
    assert c.n_steps == 1 and c.steps == (Step(0.12, w.step_depth_m, 0.8),)
    assert c.boxes() == [
        ((w.step_depth_m / 2, w.step_width_m / 2, 0.12 / 2), (0.5 + w.step_depth_m / 2, 0, 0.06))
    ]
    assert c.success_x_m == 0.5 + tr.success_margin_m and c.rise_m == 0.12
    assert c.columns() == {} and flight_refusal("whole_body gait", cfg) is None


def test_a_flight_from_the_config(cfg):
    f = _flight(cfg, n=3, tread_h=6.0)
    c = Course.of(f, 0.09, 1.0, 0.9)
    t = 6.0 * cfg.h_m
    assert c.faces_x_m == pytest.approx((1.0, 1.0 + t, 1.0 + 2 * t))
    assert c.tops_z_m == pytest.approx((0.09, 0.18, 0.27))
    assert [s.tread_m for s in c.steps] == pytest.approx([t, t, cfg.world.step_depth_m])
    assert c.success_x_m == pytest.approx(1.0 + 2 * t + cfg.trial.success_margin_m)
    assert c.columns() == {"course_steps": 3, "course_rise_m": pytest.approx(0.27)}
    assert c.riser_heights_m == (0.09,) * 3
    r = Rules.of(f, c)  # the judge: past the last riser, above the top
    assert r.on_top_x_m == c.success_x_m
    assert r.on_top_z_m == pytest.approx(0.27 + 0.5 * cfg.robot.track_tip_radius_m)
    # each box from the ground to its top, the boxes side by side
    for (half, centre), x, z in zip(c.boxes(), c.faces_x_m, c.tops_z_m, strict=True):
        assert centre[0] - half[0] == pytest.approx(x) and 2 * half[2] == pytest.approx(z)


def test_a_flight_without_a_tread_has_treads_of_the_top(cfg):
    c = Course.of(apply_overrides(cfg, [("world.steps", 2)]), 0.06, 1.0, 0.9)
    assert [s.tread_m for s in c.steps] == [cfg.world.step_depth_m] * 2
    for bad in (0, 51, 1.5):
        with pytest.raises(ConfigError, match="world.steps"):
            apply_overrides(cfg, [("world.steps", bad)])


@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
def test_the_world_builds_every_step(cfg, engine):
    """Rays straight down at the middle of each tread hit that step's top."""
    f = _flight(cfg, n=3, tread_h=5.0, engine=engine)
    sim, _, world, _ = setup(f, 1.5 * cfg.h_m, 0)
    try:
        c = world.course
        assert len(world.steps) == 3 and world.step == world.steps[0]
        assert set(world.surface_friction) == {world.ground, *world.steps}
        mids = [x + s.tread_m / 2 for x, s in zip(c.faces_x_m, c.steps, strict=True)]
        hits = sim.ray_test([[x, 0.3, 1.0] for x in mids], [[x, 0.3, -0.5] for x in mids])
        assert [h[0] for h in hits] == list(world.steps)
        assert [h[2][2] for h in hits] == pytest.approx(c.tops_z_m, abs=1e-6)
    finally:
        sim.close()


@pytest.mark.parametrize("engine", ENGINES)
def test_rolling_climbs_a_flight_of_three(cfg, engine):
    """Three risers of 1.5h, treads of 5h: rolling reaches the top of the flight."""
    f = _flight(cfg, n=3, tread_h=5.0, engine=engine)
    h = 1.5 * cfg.h_m
    row = run_trial(f, "rolling", h, 0).row
    assert row["success"], row["failure_reason"]
    assert row["course_steps"] == 3 and row["course_rise_m"] == pytest.approx(3 * h)
    assert row["step_height_m"] == h
    g = 9.81
    assert row["cot_vertical"] == pytest.approx(
        row["energy_total_j"] / (row["robot_mass_kg"] * g * 3 * h), rel=1e-3
    )
    sim, _, world, _ = setup(f, h, 0)
    sim.close()
    assert row["final_x_m"] > world.course.faces_x_m[-1]  # the body past the last riser
    assert math.isfinite(row["energy_total_j"]) and row["engine"] == engine


def test_walking_gaits_and_the_supervisor_refuse_a_flight(cfg):
    f = _flight(cfg, n=3)
    for g in walking_gaits():
        with pytest.raises(
            GaitUnavailable, match=f"the {g.name} gait climbs one step; this course has 3"
        ):
            make_controller(g.name, f, cfg.h_m)
    from cricket_batch.control.supervisor import TransitionSupervisor

    with pytest.raises(GaitUnavailable, match="transition supervisor climbs one step"):
        TransitionSupervisor(f, lambda h: {})


@pytest.mark.parametrize(
    "args, who",
    [
        (["trial", "--gait", "whole-body", "--height", "1h"], "the whole_body gait"),
        (["sweep", "--heights", "1h", "--gaits", "rear_body", "--seeds", "1"],
         "the rear_body gait"),
        (["run-transition", "--table", "no_table.parquet", "--heights", "1h"],
         "the transition supervisor"),
    ],
)  # fmt: skip
def test_the_cli_refuses_a_flight_for_walking(cfg, cricket_exe, tmp_path, args, who):
    import subprocess

    out = tmp_path / "out"
    sets = ["--set", "world.steps=3", "--set", f"world.tread_m={5 * cfg.h_m}"]
    res = subprocess.run(
        [str(cricket_exe), *args, "--out", str(out), *sets],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert res.returncode == 2, (res.stdout, res.stderr)
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and "Traceback" not in res.stderr, res.stderr
    assert f"{who} climbs one step; this course has 3" in lines[0]
    assert not out.exists()
