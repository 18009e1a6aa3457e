"""The transition supervisor in simulation, with synthetic threshold tables: the switch
comes from the online energy crossing the table, and the chosen gait finishes the step."""

import pandas as pd
import pytest

from cricket_batch.model.config import load_config
from cricket_batch.study.table import build_table, write_table
from cricket_batch.study.trial import run_trial


def _cfg_with_table(tmp_path, t_rb_j, t_wb_j, heights=(0.06, 0.12, 0.18), cfg=None):
    cfg = load_config() if cfg is None else cfg
    recs = [
        dict(
            trial_id=f"{g}{h}",
            gait=g,
            step_height_m=h,
            seed=0,
            success=True,
            duration_s=10.0,
            energy_total_j=e,
            energy_gait_j=e,
        )
        for g, e in (("whole_body", t_wb_j), ("rear_body", t_rb_j))
        for h in heights
    ]
    path = write_table(
        tmp_path / "table.parquet",
        build_table(pd.DataFrame(recs), cfg.h_m),
        cfg.model_hash(),
        cfg.h_m,
        cfg,
    )
    return cfg.model_copy(
        update={"transition": cfg.transition.model_copy(update={"table": str(path)})}
    )


def test_high_thresholds_keep_rolling(tmp_path):
    cfg = _cfg_with_table(tmp_path, 1e4, 1e4)
    r = run_trial(cfg, "transition", 2 * cfg.h_m, 0)
    assert r.row["success"] and not r.row["switched"]
    assert abs(r.row["perceived_height_m"] - 2 * cfg.h_m) < 0.005
    assert set(r.series["mode"]) == {"rolling"}


def test_low_rear_threshold_switches_to_rear_body(tmp_path):
    cfg = _cfg_with_table(tmp_path, 10.0, 1e4)
    r = run_trial(cfg, "transition", 2 * cfg.h_m, 0)
    row = r.row
    assert row["switched"] and row["switch_gait"] == "rear_body"
    assert row["switch_reason"] == "E_Rr>T_rb" and row["threshold_j"] == pytest.approx(10.0)
    s = r.series
    at = s[s.t_s >= row["switch_time_s"]].iloc[0]
    assert at["E_Rr_j"] > 10.0  # the crossing is in the recorded trace
    assert "prepare" in set(s.phase)
    assert row["success"], row["failure_reason"]


def test_no_walking_alternative_is_rolling_judged_like_rolling(tmp_path):
    # a table of 1h only: at 2h there is no threshold; the robot rolls (not refused) and
    # the row says why it never switched
    cfg = _cfg_with_table(tmp_path, 10.0, 10.0, heights=(0.06,))
    r = run_trial(cfg, "transition", 2 * cfg.h_m, 0)
    assert not r.row["switched"] and r.row["switch_reason"] == "no walking alternative"
    assert r.row["success"]


def _slippery(tmp_path, t_rb_j, t_wb_j, max_s):
    """A table measured on the default floor (trials of ``max_s``), used at mu 0.5."""
    from cricket_batch.model.overrides import apply_overrides

    base = apply_overrides(load_config(), [("trial.max_duration_s", max_s)])
    cfg = _cfg_with_table(tmp_path, t_rb_j, t_wb_j, cfg=base)
    return apply_overrides(cfg, [("world.ground_friction", 0.5)])


def test_patient_supervisor_is_not_cut_short_by_the_stuck_judge(tmp_path):
    # mu 0.5 stalls rolling at the front of a 1h step: rolling alone is judged stuck;
    # with a threshold still ahead, the supervisor waits until the trial's time limit
    cfg = _slippery(tmp_path, 1e4, 1e4, 8.0)
    alone = run_trial(cfg, "rolling", cfg.h_m, 0)
    assert alone.row["failure_reason"] == "stuck" and alone.row["duration_s"] < 8.0
    r = run_trial(cfg, "transition", cfg.h_m, 0)
    assert not r.row["switched"] and r.row["failure_reason"] == "timeout"
    assert r.row["duration_s"] == pytest.approx(8.0, abs=0.01)


def test_switch_from_a_front_stall_backs_up_then_walks(tmp_path):
    cfg = _slippery(tmp_path, 1e4, 60.0, 12.0)
    r = run_trial(cfg, "transition", cfg.h_m, 0)
    row, s = r.row, r.series
    assert row["switched"] and row["switch_gait"] == "whole_body"
    prep = s[s.phase == "prepare"]
    assert len(prep) and prep.x_m.iloc[-1] < prep.x_m.iloc[0] - 0.02  # it backed up
    assert row["preparation_energy_j"] > 0 and row["preparation_time_s"] > 0
    after = s[s.t_s > prep.t_s.iloc[-1]]
    assert "lift_fr" in set(after.phase)  # the gait started from there
