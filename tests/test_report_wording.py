"""RESULTS.md's "how high does a gait climb" sentence, for every pattern of successes."""

from __future__ import annotations

import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cricket_batch.report.results import _highest

H = 0.06


def _rows(pattern: dict[float, list[bool]]) -> pd.DataFrame:
    return pd.DataFrame(
        [
            dict(gait="rolling", step_height_m=k * H, success=ok)
            for k, oks in pattern.items()
            for ok in oks
        ]
    )


@pytest.mark.parametrize(
    ("pattern", "text"),
    [
        ({1: [1, 1], 2: [1, 1], 3: [0, 0]}, "every seed up to 2h; first failure at 3h"),
        (
            {1: [1, 1], 2: [1, 0], 3: [0, 0]},
            "every seed up to 1h; some seeds up to 2h; first failure at 2h",
        ),
        ({1: [1], 2: [1]}, "every seed at every height of the grid (1h-2h; no failure)"),
        ({3: [1, 1]}, "every seed at every height of the grid (3h; no failure)"),
        ({1: [0], 2: [0]}, "no seed at any height of the grid (1h-2h)"),
        ({1: [1, 0], 2: [1, 1]}, "not every seed at 1h; some seeds up to 2h; first failure at 1h"),
        ({1: [1], 2: [0], 3: [1]}, "every seed up to 1h; some seeds up to 3h; first failure at 2h"),
    ],
)
def test_highest_step_wording(pattern, text):
    pattern = {k: [bool(v) for v in vs] for k, vs in pattern.items()}
    assert _highest(_rows(pattern), "rolling", H) == text


@given(
    st.dictionaries(st.integers(1, 14), st.lists(st.booleans(), min_size=1, max_size=3), min_size=1)
)
def test_highest_step_never_repeats_itself_or_says_none(pattern):
    text = _highest(_rows({k / 4: v for k, v in pattern.items()}), "rolling", H)
    assert "none" not in text and "None" not in text
    parts = text.split("; ")
    assert len(parts) == len(set(parts))
    if "every seed up to" in text and "some seeds up to" in text:
        assert parts[0].split()[-1] != parts[1].split()[-1]
    assert _highest(_rows({1: [True]}), "whole_body", H) == "not run"
