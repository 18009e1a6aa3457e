"""The transition supervisor in simulation, with synthetic threshold tables: the switch
comes from the online energy crossing the table, and the chosen gait finishes the step."""

import pandas as pd
import pytest

from cricket_batch.model.config import load_config
from cricket_batch.study.table import build_table, write_table
from cricket_batch.study.trial import run_trial


def _cfg_with_table(tmp_path, t_rb_j, t_wb_j):
    cfg = load_config()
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
        for h in (0.06, 0.12, 0.18)
    ]
    path = write_table(
        tmp_path / "table.parquet",
        build_table(pd.DataFrame(recs), cfg.h_m),
        cfg.model_hash(),
        cfg.h_m,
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
