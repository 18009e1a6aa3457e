"""The report's "Criteria side by side" on synthetic judged rows (no simulation)."""

from __future__ import annotations

import pandas as pd
import pytest

from cricket_batch.report.criteria import (
    best_criterion,
    criteria_section,
    fig_decision_maps,
    fig_ratio_ecdf,
    summary,
    terrain_label,
)
from cricket_batch.study.decision import CRITERION_COLUMN, by_criterion


def _rows():
    recs = []
    for crit, ratio in (("energy", 2.0), ("stall", 1.1)):
        for k, (oracle, ok) in enumerate(
            (("rolling", True), ("whole_body", True), ("stop", False), ("whole_body", False))
        ):
            e = 100.0 * (ratio if oracle == "whole_body" else 1.0)
            recs.append(
                {
                    CRITERION_COLUMN: crit,
                    "world.ground_friction": 0.5 if k % 2 else 0.9,
                    "step_height_h": 1.0 + k,
                    "step_height_m": 0.06 * (1 + k),
                    "seed": 0,
                    "success": ok,
                    "switched": oracle != "rolling",
                    "switch_gait": "stop" if oracle == "stop" and crit == "stall" else None,
                    "switch_time_s": 2.0,
                    "switch_reason": "x",
                    "energy_total_j": e if ok else 40.0,
                    "oracle_gait": oracle,
                    "oracle_energy_j": 20.0 if oracle == "stop" else 100.0,
                    "energy_ratio_to_oracle": (e / 100.0)
                    if ok
                    else (2.0 if oracle == "stop" else None),
                    "baseline_stall_energy_j": 20.0,
                    "within_bound": True if ok else None,
                    "decision": "right" if ok else "switched too late",
                    "friction_estimate": 0.52 if k % 2 else float("nan"),
                    "ground_friction": 0.5 if k % 2 else 0.9,
                    "friction_estimate_time_s": 1.5,
                }
            )
    return pd.DataFrame(recs)


def test_each_criterion_is_summarised_apart():
    t = _rows()
    groups = by_criterion(t)
    assert set(groups) == {"energy", "stall"}
    s = summary(groups["stall"])
    assert (s["climbable"], s["climbed"]) == (3, 2)
    assert s["ratio_worst"] == pytest.approx(1.1) and s["no_mode"] == 1
    assert s["stop_ratio_worst"] == pytest.approx(2.0) and s["wasted_mean_j"] == pytest.approx(20.0)
    sums = {n: summary(g) for n, g in groups.items()}
    assert best_criterion(sums) == "stall"  # meets more targets (cheaper)


def test_the_section_names_every_criterion_its_bound_and_the_estimate():
    text = "\n".join(criteria_section(_rows()))
    assert "| `energy` | 2x |" in text and "| `stall` |" in text
    assert "The best criterion here is `stall`" in text
    assert "within 0.1 in 2 of 2" in text
    # the condition where no mode climbs, with what the best criterion chose there
    line = "- no mode climbs: 3h, floor 0.9, seed 0: 2.00x (40 J against stopping's 20 J"
    assert line + "; chose stop: x)" in text


def test_a_terrain_is_named_by_its_axis_value():
    assert terrain_label({"world.ground_friction": 0.5}) == "floor 0.5"
    assert terrain_label({"world.ground_friction": 0.9, "world.step_friction": 0.3}) == (
        "wet step 0.3"
    )


def test_the_figures_are_drawn(tmp_path):
    t = _rows()
    assert [p.suffix for p in fig_ratio_ecdf(t, tmp_path)] == [".png", ".pdf"]
    assert [p.suffix for p in fig_decision_maps(t, tmp_path)] == [".png", ".pdf"]
