"""Short physics runs of the terrain-aware criteria: the friction estimate on a slippery
floor, and the stall rule stopping where its table gives no gait (PyBullet, a few
simulated seconds each)."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from cricket_batch.control.registry import walking_gaits
from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.table import build_table, write_table
from cricket_batch.study.transitions import with_table
from cricket_batch.study.trial import run_trial


def _table(tmp_path, cfg, walking_ok: bool, rolling_ok: bool):
    """A synthetic table at 1h-2h: the walking gaits' energies far out of reach (or
    failing), rolling climbing or not."""
    rows = [
        dict(gait=g.name, step_height_m=0.06 * k, seed=0, success=walking_ok,
             energy_total_j=1e6, energy_gait_j=1e6, duration_s=10.0)
        for g in walking_gaits() for k in (1, 2)
    ]  # fmt: skip
    rows += [
        dict(gait="rolling", step_height_m=0.06 * k, seed=0, success=rolling_ok,
             energy_total_j=50.0, energy_gait_j=50.0, duration_s=5.0)
        for k in (1, 2)
    ]  # fmt: skip
    table = build_table(pd.DataFrame(rows), cfg.h_m)
    return write_table(tmp_path / "t.parquet", table, cfg.model_hash(), cfg.h_m, cfg)


@pytest.fixture(scope="module")
def slippery():
    cfg = load_config(None)
    return apply_overrides(cfg, [("world.ground_friction", 0.5), ("trial.max_duration_s", 3.0)])


def test_the_robot_estimates_a_slippery_floor_from_its_own_signals(slippery, tmp_path):
    path = _table(tmp_path, slippery, walking_ok=True, rolling_ok=True)
    row = run_trial(with_table(slippery, path), "transition", 0.06, 0).row
    assert not row["switched"]  # thresholds out of reach: it only rolls and senses
    est = row["friction_estimate"]
    assert math.isfinite(est) and abs(est - row["ground_friction"]) < 0.05
    assert 0.0 < row["friction_estimate_time_s"] < 3.0


def test_the_stall_rule_stops_where_the_table_gives_no_gait(slippery, tmp_path):
    cfg = apply_overrides(slippery, [("transition.criterion", "stall")])
    path = _table(tmp_path, cfg, walking_ok=False, rolling_ok=False)
    row = run_trial(with_table(cfg, path), "transition", 0.06, 0).row
    assert row["switch_gait"] == "stop" and row["failure_reason"] == "stopped"
    assert not row["success"] and row["duration_s"] < 3.0
