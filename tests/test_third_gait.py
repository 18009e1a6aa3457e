"""A third walking gait is one register call: the table, the transition (criterion and
supervisor), the oracle and the report take it with no other edit.  The gait here is a
variant of the whole-body gait with another sway."""

from __future__ import annotations

import math

import pandas as pd
import pytest

from cricket_batch.control.criteria import EnergyCriterion
from cricket_batch.control.gaits import WholeBody
from cricket_batch.control.registry import (
    GAITS,
    WALKING,
    WALKING_REVISION,
    Gait,
    make_controller,
    register,
    unregister,
)
from cricket_batch.model.config import load_config
from cricket_batch.study.decision import judge, mode_columns
from cricket_batch.study.row import check_summary, summary_columns
from cricket_batch.study.sweep import make_grid
from cricket_batch.study.table import THRESHOLD_GAIT, Thresholds, build_table, write_table
from cricket_batch.study.transitions import alone_gaits, merge_baseline, with_table

NAME = "wide_sway"


def _wide(cfg, step_height_m=None):
    gait = cfg.gait.model_copy(update={"sway_m": cfg.gait.sway_m * 1.5})
    return WholeBody(cfg.model_copy(update={"gait": gait}), step_height_m)


@pytest.fixture()
def third():
    g = register(
        Gait(
            NAME,
            "wide-sway gait",
            True,
            "the whole trial's energy (= energy_total_j)",
            _wide,
            revision=WALKING_REVISION,
            threshold="T_ws",
            threshold_source="energy_mean_j",
            reads="total",
            front_up_first=False,
            short="S",
            color="#9467bd",
        )
    )
    yield g
    unregister(NAME)
    assert NAME not in GAITS


def _rows(gaits: dict[str, float]) -> pd.DataFrame:
    recs = []
    for gait, base in gaits.items():
        for k in (1, 2, 3):
            recs.append(
                dict(
                    trial_id=f"{gait}{k}",
                    gait=gait,
                    step_height_m=0.06 * k,
                    seed=0,
                    success=True,
                    energy_total_j=base + k,
                    energy_gait_j=base / 2 + k,
                    duration_s=10.0,
                )
            )
    return pd.DataFrame(recs)


def test_the_registry_lists_it_everywhere(third):
    assert NAME in GAITS and NAME in WALKING and NAME in alone_gaits()
    assert THRESHOLD_GAIT["T_ws"] == (NAME, "energy_mean_j")
    assert mode_columns()[NAME] == (f"{NAME}_success", f"{NAME}_energy_j")
    assert "T_ws_j" in summary_columns()
    check_summary({"T_ws_j": 1.0})  # a declared column of the transition's row
    cfg = load_config(None)
    assert make_grid(cfg, "1h", f"rolling,{NAME}", 1).gaits == ("rolling", NAME)
    assert isinstance(make_controller(NAME, cfg, 0.06), WholeBody)


def test_the_table_gives_its_threshold(third):
    rows = _rows({"whole_body": 300.0, "rear_body": 100.0, NAME: 200.0})
    th = Thresholds(build_table(rows, 0.06), 0.06)
    at = th.at(0.12)
    assert set(at) == {"T_wb", "T_rb", "T_ws"}
    assert at["T_ws"] == pytest.approx(202.0)


def test_the_criterion_picks_it(third):
    c = EnergyCriterion({"T_wb": 1e9, "T_rb": 1e9, "T_ws": 50.0})
    d = None
    for i in range(100):
        d = c.update(i * 0.01, {"total": float(i), "rear": 0.0}, False)
        if d:
            break
    assert d.gait == NAME and d.reason == "E_Rw>T_ws" and d.threshold_j == 50.0


def test_the_oracle_and_the_report_take_it(third):
    row = {
        "success": True,
        "switched": True,
        "energy_total_j": 150.0,
        "preparation_energy_j": 0.0,
        "baseline_success": False,
        "baseline_energy_j": 90.0,
        "whole_body_success": True,
        "whole_body_energy_j": 300.0,
        "rear_body_success": True,
        "rear_body_energy_j": 200.0,
        f"{NAME}_success": True,
        f"{NAME}_energy_j": 120.0,
    }
    j = judge(row)
    assert j["oracle_gait"] == NAME and j["decision"] == "right"
    assert j["competitive_bound_j"] == pytest.approx(240.0)
    from cricket_batch.report.switch import switch_section

    alone = _rows({"rolling": 90.0, "whole_body": 300.0, "rear_body": 200.0, NAME: 120.0})
    tr = pd.DataFrame(
        [
            dict(
                gait="transition",
                step_height_m=0.06 * k,
                step_height_h=float(k),
                seed=0,
                success=True,
                energy_total_j=150.0,
                duration_s=12.0,
                switched=True,
                switch_gait=NAME,
                switch_time_s=3.0,
                switch_reason="E_Rw>T_ws",
                preparation_energy_j=0.0,
                failure_reason=None,
                threshold_j=50.0,
                negotiation_start_energy_j=10.0,
                switch_energy_j=50.0,
            )
            for k in (1, 2, 3)
        ]
    )
    rows = pd.concat([tr, alone], ignore_index=True)
    rows["failure_reason"] = None
    merged = merge_baseline(rows)
    assert f"{NAME}_energy_j" in merged
    from cricket_batch.study.decision import add_decisions

    text = "\n".join(switch_section(add_decisions(merged), load_config(None)))
    assert "wide-sway alone" in text and "five times" in text
    assert "the wide-sway gait" in text


def test_a_transition_switches_to_it(third, tmp_path):
    """End to end: a table with only the third gait's threshold (tiny); the transition
    trial senses the step, its criterion fires for the third gait, the row says so."""
    cfg = load_config(None)
    cfg = cfg.model_copy(update={"trial": cfg.trial.model_copy(update={"max_duration_s": 4.0})})
    rows = _rows({NAME: 1.0})
    table = build_table(rows, cfg.h_m)
    path = write_table(tmp_path / "t.parquet", table, cfg.model_hash(), cfg.h_m, cfg)
    from cricket_batch.study.trial import run_trial

    res = run_trial(with_table(cfg, path), "transition", 0.06, 0)
    row = res.row
    assert row["switch_gait"] == NAME and row["switch_reason"] == "E_Rw>T_ws", row
    assert row["T_ws_j"] == pytest.approx(1.0 + 1.0, rel=0.5)
    assert math.isnan(row["T_wb_j"]) and math.isnan(row["T_rb_j"])
    assert "T_ws_j" in res.series
