"""The cross-engine section's figures from synthetic rows (hand-checked)."""

from __future__ import annotations

import math

import pandas as pd

from cricket_batch.report.crossengine import rolling_limit


def _rows(table):
    rows = []
    for k, oks in table.items():
        for seed, ok in enumerate(oks):
            rows.append({"gait": "rolling", "step_height_m": k * 0.06, "seed": seed, "success": ok})
    return pd.DataFrame(rows)


def test_rolling_limit_all_some_first_failure():
    rows = _rows({1: [1, 1, 1], 2: [1, 1, 1], 3: [1, 0, 1], 3.25: [0, 1, 0], 3.5: [0, 0, 0]})
    assert rolling_limit(rows, 0.06) == (2.0, 3.25, 3.0)


def test_rolling_limit_every_height_climbed_and_none():
    assert rolling_limit(_rows({1: [1], 2: [1]}), 0.06)[:2] == (2.0, 2.0)
    assert math.isnan(rolling_limit(_rows({1: [1], 2: [1]}), 0.06)[2])
    top_all, top_any, first = rolling_limit(_rows({1: [0, 0]}), 0.06)
    assert math.isnan(top_all) and math.isnan(top_any) and first == 1.0
    assert all(math.isnan(v) for v in rolling_limit(None, 0.06))


def test_nominal_rows_keep_the_configs_axis_values(cfg):
    from cricket_batch.report.crossengine import _nominal

    f0 = cfg.world.ground_friction
    rows = pd.DataFrame({"seed": [0, 0, 0], "world.ground_friction": [0.5, f0, 0.7]})
    assert _nominal(rows, cfg)["world.ground_friction"].tolist() == [f0]
    plain = pd.DataFrame({"seed": [0, 1]})
    assert len(_nominal(plain, cfg)) == 2 and _nominal(None, cfg) is None
    # a study over terrain and criteria: the config's criterion, and a step friction the
    # config leaves unset (a wet step's rows are not the nominal terrain's)
    study = pd.DataFrame(
        {
            "seed": [0, 0, 0, 0],
            "world.ground_friction": [f0] * 4,
            "world.step_friction": [float("nan"), 0.3, float("nan"), float("nan")],
            "transition.criterion": [cfg.transition.criterion, cfg.transition.criterion,
                                     "stall", cfg.transition.criterion],
        }
    )  # fmt: skip
    assert _nominal(study, cfg).index.tolist() == [0, 3]
