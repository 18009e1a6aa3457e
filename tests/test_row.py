"""The result row model: docs/COLUMNS.md is current, failure markers, failed rows."""

from __future__ import annotations

from pathlib import Path

import pytest

from cricket_batch.study import row as rowmod

ROOT = Path(__file__).resolve().parent.parent


def test_columns_md_is_current():
    got = (ROOT / "docs" / "COLUMNS.md").read_text()
    assert got == rowmod.columns_markdown(), "docs/COLUMNS.md is stale: run `make columns`"


def test_columns_md_names_every_gait_and_every_row_field():
    text = rowmod.columns_markdown()
    from cricket_batch.control.registry import GAITS

    for g in (*GAITS, "transition"):
        assert f"| `{g}` |" in text
    for name in ("energy_gait_j", "failure_reason", "baseline_energy_j", "switch_gait"):
        assert f"`{name}`" in text


def test_error_and_crash_markers():
    reason = rowmod.error_reason(ValueError("bad\n  thing"))
    assert reason == "error: ValueError: bad thing"
    assert rowmod.is_error(reason) and rowmod.is_broken(reason)
    assert rowmod.error_reason(RuntimeError()) == "error: RuntimeError"
    assert rowmod.is_broken(rowmod.CRASHED) and not rowmod.is_error(rowmod.CRASHED)
    for physical in ("stuck", "tipped", None, float("nan")):
        assert not rowmod.is_broken(physical)
    assert len(rowmod.error_reason(ValueError("x" * 1000))) < 340


def test_failed_row_has_identity_reason_and_axes_only():
    ident = rowmod.identity(0.06, "abc", "t1", "rolling", 0.12, 3)
    got = rowmod.failed_row(ident, rowmod.CRASHED, (("world.ground_friction", 0.5),))
    assert got == {
        "trial_id": "t1",
        "gait": "rolling",
        "step_height_m": 0.12,
        "step_height_h": 2.0,
        "step_label": "2h",
        "seed": 3,
        "success": False,
        "failure_reason": "crashed",
        "config_hash": "abc",
        "world.ground_friction": 0.5,
    }


def test_row_spreads_energies_summary_and_axes_in_order():
    ident = rowmod.identity(0.06, "abc", "t1", "rolling", 0.06, 0)
    r = rowmod.TrialRow(
        **ident,
        success=True,
        failure_reason=None,
        duration_s=1.0,
        energies={"energy_fl_j": 1.0},
        summary={"keyframes": 3},
        axes={"k": 1},
    ).as_dict()
    keys = list(r)
    assert keys[:8] == [
        "trial_id",
        "gait",
        "step_height_m",
        "step_height_h",
        "step_label",
        "seed",
        "success",
        "failure_reason",
    ]
    assert keys[-4:] == ["config_hash", "energy_fl_j", "keyframes", "k"]
    assert "energy_total_j" not in r  # absent measurement: not written


def test_undeclared_summary_column_is_refused():
    with pytest.raises(ValueError, match="SUMMARY_COLUMNS"):
        rowmod.check_summary({"no_such_column": 1.0})
    assert rowmod.check_summary({"keyframes": 1}) == {"keyframes": 1}
