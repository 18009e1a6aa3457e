"""The "Tuned gaits" section on synthetic rows (no simulation), and `cricket tuned`'s bad
input."""

from __future__ import annotations

import pandas as pd
import pytest

from cricket_batch.report.tuned import (
    SECTION,
    energy_table,
    existing_section,
    grid_table,
    results_section,
    section,
    splice,
    transition_table,
)
from cricket_batch.study.tuned import TunedRows

H = 0.06


def _sweep(scale: float, fail_at=None, short_at=None) -> pd.DataFrame:
    rows = []
    for gait, base in (("rolling", 50.0), ("whole_body", 200.0), ("rear_body", 80.0)):
        for k in (1.0, 2.0, 3.0):
            for seed in (0, 1):
                s = 1.0 if gait == "rolling" else scale
                ok = not (gait != "rolling" and fail_at == (k, seed))
                rows.append(
                    {
                        "gait": gait, "step_height_h": k, "step_height_m": k * H,
                        "seed": seed, "success": ok,
                        "failure_reason": None if ok else "unstable",
                        "energy_total_j": base * s + 10 * k + seed,
                        "energy_gait_j": 0.5 * (base * s + 10 * k + seed),
                        "duration_s": 10.0 * s,
                        "stability_margin_min_m": 0.01 if short_at == k else 0.03,
                    }
                )  # fmt: skip
    return pd.DataFrame(rows)


def _trans(switch: bool) -> pd.DataFrame:
    rows = []
    for k in (2.0, 3.0):
        for seed in (0, 1):
            rows.append(
                {
                    "gait": "transition", "step_height_h": k, "seed": seed, "success": True,
                    "switched": switch and k == 3.0,
                    "switch_gait": "rear_body" if switch and k == 3.0 else None,
                    "energy_ratio_to_oracle": 1.2 if switch and k == 3.0 else 1.0,
                    "T_rb_j": 40.0, "E_Rr_final_j": 45.0,
                }
            )  # fmt: skip
    return pd.DataFrame(rows)


def _rows(**tuned_kw) -> TunedRows:
    mj = pd.DataFrame(
        [
            {"gait": g, "step_height_h": 1.0, "seed": 0, "success": True,
             "failure_reason": None, "energy_total_j": 100.0, "energy_gait_j": 50.0}
            for g in ("whole_body", "rear_body")
        ]
    )  # fmt: skip
    return TunedRows(
        {"hand": _sweep(1.0), "tuned": _sweep(0.6, **tuned_kw)},
        {"hand": _trans(False), "tuned": _trans(True)},
        {"hand": mj, "tuned": mj},
    )


def test_energy_table_compares_each_threshold_over_the_seeds_that_climbed():
    e = energy_table(_rows(fail_at=(2.0, 1))).set_index(["gait", "step_height_h"])
    # T_wb is the whole trial: (200 * 0.6 + 10 + 0.5) / (200 + 10 + 0.5) - 1 at 1h
    assert e.loc[("whole_body", 1.0), "change_frac"] == pytest.approx(130.5 / 210.5 - 1)
    # T_rb is the gait phase; at 2h only seed 0 of the tuned gait climbed
    assert e.loc[("rear_body", 2.0), "tuned_j"] == pytest.approx(0.5 * (48 + 20))
    assert e.loc[("rear_body", 2.0), "tuned_n"] == "1/2"


def test_grid_table_names_failed_and_short_heights():
    g = grid_table(_rows(fail_at=(2.0, 1), short_at=3.0), 0.015)
    t = g[(g.config == "tuned") & (g.gait == "rear_body")].iloc[0]
    assert t.climbed == 5 and t.trials == 6 and t.short_h == [2.0, 3.0]
    assert t.margin_min_m == pytest.approx(0.01)
    h = g[(g.config == "hand") & (g.gait == "rear_body")].iloc[0]
    assert h.short_h == [] and h.climbed == 6


def test_transition_table_says_where_the_robot_switches():
    t = transition_table(_rows()).set_index("step_height_h")
    assert t.loc[2.0, "tuned"] == "rolled 2; 2/2 up, 1.00x"
    assert t.loc[3.0, "tuned"] == "B 2; 2/2 up, 1.20x"
    assert t.loc[3.0, "hand"].startswith("rolled 2")


def test_section_splices_into_a_report_and_is_kept_without_its_study(tmp_path):
    lines = section(_rows(), H, 0.015, "gallery/tuned_gaits.png")
    assert lines[1] == SECTION and "![Tuned gaits](gallery/tuned_gaits.png)" in lines
    report = "# R\n\n## A\n\ntext\n\n## Time step\n\nt\n"
    once = splice(report, lines)
    assert once.count(SECTION) == 1 and once.startswith("# R")
    assert splice(once, lines) == once  # replaced in place, not appended twice
    path = tmp_path / "RESULTS.md"
    path.write_text(once)
    assert results_section(tmp_path / "no_results", H, path) == existing_section(once)
    assert results_section(tmp_path / "no_results", H, None) == []


@pytest.mark.parametrize(
    "extra, words",
    [
        (["--tuned", "configs/default.toml"], "nothing to compare"),
        (["--tuned", "no/such.toml"], "not found"),
        (["--seeds", "0"], "--seeds"),
        (["--heights", "2x"], "height"),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(extra, words, tmp_path, capsys):
    from cricket_batch.cli import main

    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        main(["tuned", "--out", str(out), *extra])
    err = capsys.readouterr().err.strip().splitlines()
    assert exc.value.code == 2 and len(err) == 1 and words in err[0], err
    assert not out.exists()


def test_a_gait_the_tuned_config_leaves_as_it_was_is_marked_not_tuned(tmp_path):
    from cricket_batch.report.tuned import figure, untuned

    rows = _rows()
    assert not untuned(rows, "rear_body")
    same = TunedRows({"hand": _sweep(1.0), "tuned": _sweep(1.0)}, rows.transition, rows.mujoco)
    assert untuned(same, "rear_body") and untuned(same, "whole_body")
    assert energy_table(same).untuned.all() and not energy_table(rows).untuned.any()
    assert figure(same, tmp_path)[0].stat().st_size > 1000
