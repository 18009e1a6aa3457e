"""Bring your own robot: another robot (here the Cricket scaled to 0.8 of its size, 0.51 of
its mass) is a config plus a URDF generated from it; the CLI runs it with no code change."""

from __future__ import annotations

import subprocess
from pathlib import Path

import pandas as pd
import pytest

from cricket_batch.model.config import load_config, parse_height
from cricket_batch.model.urdfgen import main as urdfgen_main
from cricket_batch.study.trial import run_trial

ROOT = Path(__file__).resolve().parent.parent
SCALE = 0.8


def _scaled_config(tmp: Path) -> Path:
    """A config that extends the default and scales every length by SCALE and every mass
    by SCALE^3 (joint angles, hence the home pose, stay as they are)."""
    s, ms = SCALE, SCALE**3
    r = load_config(None).robot
    dh = ", ".join(
        f"{{ b_m = {d.b_m * s!r}, a_m = {d.a_m * s!r}, alpha_rad = {d.alpha_rad!r} }}" for d in r.dh
    )

    def link(k):
        return (
            f"{{ mass_kg = {k.mass_kg * ms!r}, width_m = {k.width_m * s!r}, "
            f"thickness_m = {k.thickness_m * s!r} }}"
        )

    path = tmp / "small.toml"
    path.write_text(
        f'extends = "{(ROOT / "configs" / "default.toml").as_posix()}"\n'
        "[robot]\n"
        f'urdf = "{(tmp / "small.urdf").as_posix()}"\n'
        f"dh = [{dh}]\n"
        f"body_length_m = {r.body_length_m * s!r}\n"
        f"body_width_m = {r.body_width_m * s!r}\n"
        f"body_height_m = {r.body_height_m * s!r}\n"
        f"body_mass_kg = {r.body_mass_kg * ms!r}\n"
        f"shoulder_x_m = {r.shoulder_x_m * s!r}\n"
        f"shoulder_y_m = {r.shoulder_y_m * s!r}\n"
        f"link1_mass_kg = {r.link1_mass_kg * ms!r}\n"
        f"link2 = {link(r.link2)}\n"
        f"link3 = {link(r.link3)}\n"
        f"track_mass_kg = {r.track_mass_kg * ms!r}\n"
        f"track_height_m = {r.track_height_m * s!r}\n"
        f"track_width_m = {r.track_width_m * s!r}\n"
    )
    return path


@pytest.fixture(scope="module")
def small(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("own_robot")
    cfg_path = _scaled_config(tmp)
    urdfgen_main(["--config", str(cfg_path)])  # writes the config's robot.urdf
    assert (tmp / "small.urdf").is_file()
    return cfg_path


def test_own_robot_config_loads_with_its_own_geometry(small):
    cfg = load_config(small)
    base = load_config(None)
    assert cfg.h_m == pytest.approx(SCALE * base.h_m)
    assert cfg.model_hash() != base.model_hash()


def test_own_robot_rolls_up_a_step_of_its_own_track_height(small):
    cfg = load_config(small)
    row = run_trial(cfg, "rolling", parse_height("1h", cfg.h_m), 0).row
    assert row["success"], row["failure_reason"]
    assert row["step_height_m"] == pytest.approx(SCALE * 0.06)
    assert row["energy_total_j"] > 0.0


def test_own_robot_runs_from_the_cli(small, cricket_exe, tmp_path):
    out = tmp_path / "trial"
    res = subprocess.run(
        [str(cricket_exe), "trial", "--config", str(small), "--gait", "rear_body"]
        + ["--height", "1h", "--out", str(out)],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert res.returncode == 0, res.stderr
    row = pd.read_parquet(out / "trials.parquet").iloc[0]
    assert bool(row["success"]), row["failure_reason"]
    assert row["step_height_m"] == pytest.approx(SCALE * 0.06)


@pytest.mark.slow
@pytest.mark.parametrize("gait", ["rear_body", "whole_body"])
def test_tune_finds_gait_parameters_for_own_robot(small, gait, tmp_path):
    """`cricket tune` on the small robot: a few evaluations at 1h and 2h find a parameter
    set that climbs both (seed 0) with the margin kept and costs no more than the config's
    own, written as a config that works as --config."""
    from cricket_batch.study.tune import TUNED_FILE, TuneSettings, tune
    from cricket_batch.study.tune_params import parse_params

    cfg = load_config(small)
    hs = (parse_height("1h", cfg.h_m), parse_height("2h", cfg.h_m))
    s = TuneSettings(
        gait=gait, heights_m=hs, seeds=1, budget=9, keys=parse_params(gait, None), seed=0,
        sigma0=0.15, popsize=4, penalty_j=1000.0,
    )  # fmt: skip
    out = tmp_path / "tune"
    res = tune(cfg, s, out, config_path=small, jobs=2)
    assert res.best is not None and res.best["feasible"]
    assert res.best["energy_mean_j"] <= res.reference["energy_mean_j"]
    tuned = load_config(out / TUNED_FILE)
    assert set(tuned.gaits) == {gait} and tuned.h_m == cfg.h_m
    for h in hs:
        row = run_trial(tuned, gait, h, 0).row
        assert row["success"], (h, row["failure_reason"])
        assert row["stability_margin_min_m"] >= cfg.gait.stability_margin_m
