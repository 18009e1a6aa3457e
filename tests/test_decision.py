"""The decision against the oracle, on synthetic rows (hand-computed cases)."""

import math

import pandas as pd
import pytest

from cricket_batch.study.decision import (
    DECISIONS,
    add_decisions,
    competitive_bound_j,
    decision,
    energy_ratio,
    judge,
    oracle,
    some_mode_climbs_share,
)


def test_oracle_is_the_cheapest_mode_that_climbed():
    assert oracle({"rolling": (True, 50.0), "whole_body": (True, 200.0)}) == ("rolling", 50.0)
    assert oracle({"rolling": (False, 20.0), "whole_body": (True, 200.0)}) == (
        "whole_body",
        200.0,
    )
    assert oracle(
        {"rolling": (False, 9.0), "whole_body": (True, 200.0), "rear_body": (True, 150.0)}
    ) == ("rear_body", 150.0)
    # a failed mode is no candidate however cheap; a climb of unknown energy neither
    assert oracle({"rolling": (True, math.nan), "rear_body": (True, 80.0)}) == ("rear_body", 80.0)
    g, e = oracle({"rolling": (False, 1.0), "whole_body": (pd.NA, 1.0), "rear_body": (None, 1.0)})
    assert g is None and math.isnan(e)
    # a tie goes to rolling (no switch needed)
    assert oracle({"whole_body": (True, 100.0), "rolling": (True, 100.0)})[0] == "rolling"


@pytest.mark.parametrize(
    "switched, climbed, oracle_gait, label",
    [
        (False, True, "rolling", "right"),
        (False, False, "rolling", "right"),  # the choice was right; the outcome is success
        (True, True, "rolling", "switched needlessly"),
        (True, False, "rolling", "switched needlessly"),
        (False, False, "whole_body", "should have switched"),
        (False, True, "rear_body", "should have switched"),  # rolling climbed, a gait cheaper
        (True, True, "whole_body", "right"),
        (True, True, "rear_body", "right"),  # whatever gait it switched to
        (True, False, "whole_body", "switched too late"),
        (True, True, None, "none works"),
        (False, False, None, "none works"),
    ],
)
def test_decision_labels(switched, climbed, oracle_gait, label):
    assert decision(switched, climbed, oracle_gait) == label
    assert label in DECISIONS


def test_decision_refuses_an_unknown_mode():
    with pytest.raises(ValueError, match="unknown oracle mode"):
        decision(True, True, "hopping")


def test_energy_ratio_only_for_a_climb_against_an_oracle():
    assert energy_ratio(300.0, True, 150.0) == pytest.approx(2.0)
    assert math.isnan(energy_ratio(300.0, False, 150.0))
    assert math.isnan(energy_ratio(300.0, True, math.nan))
    assert math.isnan(energy_ratio(300.0, True, 0.0))


def test_competitive_bound_is_twice_the_oracle_plus_preparation():
    assert competitive_bound_j(150.0, 12.0) == pytest.approx(312.0)
    assert competitive_bound_j(150.0, math.nan) == pytest.approx(300.0)
    assert math.isnan(competitive_bound_j(math.nan, 12.0))


def _row(**kw):
    base = dict(
        success=True,
        switched=True,
        energy_total_j=316.0,
        preparation_energy_j=10.0,
        baseline_success=False,
        baseline_energy_j=60.0,
        whole_body_success=True,
        whole_body_energy_j=155.0,
        rear_body_success=False,
        rear_body_energy_j=40.0,
    )
    base.update(kw)
    return base


def test_judge_a_switch_on_a_slippery_floor():
    # measured shape at mu 0.5, 1h: rolling alone stuck, whole-body from the start 155 J,
    # the robot switched at the stall and climbed for 316 J
    j = judge(_row())
    assert j["oracle_gait"] == "whole_body" and j["oracle_energy_j"] == 155.0
    assert j["energy_ratio_to_oracle"] == pytest.approx(316.0 / 155.0)
    assert j["decision"] == "right"
    assert j["competitive_bound_j"] == pytest.approx(320.0) and j["within_bound"] is True
    over = judge(_row(energy_total_j=321.0))
    assert over["within_bound"] is False
    assert judge(_row(success=False))["within_bound"] is None


def test_judge_without_the_gaits_run_has_rolling_as_the_only_candidate():
    row = _row(switched=False, baseline_success=True)
    for c in ("whole_body_success", "whole_body_energy_j", "rear_body_success"):
        del row[c]
    j = judge(row)  # rear_body_energy_j alone (no success column) is not a mode
    assert j["oracle_gait"] == "rolling" and j["decision"] == "right"


def test_add_decisions_and_the_climb_share():
    df = pd.DataFrame(
        [
            _row(),  # right, climbed
            _row(switched=False, success=False, energy_total_j=60.0),  # should have switched
            _row(whole_body_success=False, success=False),  # none works (not counted)
            _row(baseline_success=True, switched=False, energy_total_j=60.0),  # right
        ]
    )
    out = add_decisions(df)
    assert list(out["decision"]) == ["right", "should have switched", "none works", "right"]
    og = out["oracle_gait"]
    assert list(og[[0, 1, 3]]) == ["whole_body", "whole_body", "rolling"] and og.isna()[2]
    assert out["energy_ratio_to_oracle"].iloc[3] == pytest.approx(1.0)
    assert math.isnan(out["energy_ratio_to_oracle"].iloc[1])
    assert some_mode_climbs_share(out) == (2, 3)
    assert "decision" not in df  # a copy
