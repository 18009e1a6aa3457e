"""The rollers track model (see urdf/cricket/TRACK_MODELS.md) loads and drives forward."""

from __future__ import annotations

from pathlib import Path

from cricket_batch.config import load_config
from cricket_batch.robot import RollerTracks, make_tracks
from cricket_batch.trial import run_trial, setup

ROOT = Path(__file__).resolve().parent.parent


def test_rollers_urdf_loads_and_a_1s_rolling_trial_moves_forward():
    cfg = load_config(ROOT / "configs" / "track_rollers8.toml")
    assert cfg.urdf_path == (ROOT / "urdf" / "cricket" / "cricket_rollers8.urdf").resolve()
    sim, robot, world, _ = setup(cfg, cfg.h_m, 0)
    try:
        assert robot.track_model == "rollers"
        assert [len(r) for r in robot.rollers] == [8, 8, 8, 8]
        assert isinstance(make_tracks(robot, world.surface_friction), RollerTracks)
    finally:
        sim.close()

    short = cfg.model_copy(update={"trial": cfg.trial.model_copy(update={"max_duration_s": 1.0})})
    row = run_trial(short, "rolling", cfg.h_m, 0).row
    assert row["failure_reason"] == "timeout"  # ran its whole second
    # belt at 0.2 m/s for 1 s: well over half of that is made good on the flat
    assert row["final_x_m"] > 0.12
    assert row["energy_tracks_j"] > 0.0
