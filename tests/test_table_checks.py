"""The threshold-table validator against any table, whoever wrote it: every valid table
built from trial rows passes; one bad value anywhere (non-finite, negative, wrong type,
inconsistent counts) is refused with one line naming the row and the column, and never
reaches scipy.  Lookup messages give heights in metres and in h, and say when a threshold
rests on fewer than all seeds."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given
from hypothesis import strategies as st

from cricket_batch.io import write_parquet
from cricket_batch.study.table import (
    OutOfRange,
    TableError,
    Thresholds,
    build_table,
    built_table_notes,
    check_table,
    read_table,
    table_meta,
)

H = 0.06
GAITS = ("rolling", "whole_body", "rear_body")


@st.composite
def trial_rows(draw, gaits=GAITS):
    """Trial rows of a sweep: some heights x gaits x seeds, any success pattern, finite
    positive energies (a threshold of 0 J is refused)."""
    ks = draw(st.lists(st.integers(1, 14), min_size=1, max_size=5, unique=True))
    seeds = draw(st.integers(1, 3))
    energy = st.floats(1e-3, 2000, allow_nan=False)
    recs = []
    for g in gaits:
        for k in ks:
            for s in range(seeds):
                ok = draw(st.booleans())
                e = draw(energy)
                recs.append(
                    dict(
                        trial_id=f"{g}-{k}-{s}",
                        gait=g,
                        step_height_m=round(0.25 * k * H, 9),
                        seed=s,
                        success=ok,
                        energy_total_j=e,
                        energy_gait_j=draw(st.floats(1e-3, 1, allow_nan=False)) * e,
                        duration_s=draw(st.floats(0.5, 60, allow_nan=False)),
                    )
                )
    return pd.DataFrame(recs)


@given(trial_rows())
def test_every_table_built_from_trial_rows_passes_and_reads_back(tmp_path_factory, rows):
    t = build_table(rows, H)
    meta = table_meta("abc", H)
    check_table(t, meta)
    p = tmp_path_factory.mktemp("t") / "t.parquet"
    write_parquet(p, t, meta)
    back, _ = read_table(p, "abc")
    assert back.equals(t)
    assert (t["n_success"] <= t["n_trials"]).all()


def _valid_table() -> pd.DataFrame:
    recs = []
    for g, base in (("rolling", 60.0), ("whole_body", 300.0), ("rear_body", 120.0)):
        for k in (1, 2, 3):
            for s in range(3):
                recs.append(
                    dict(
                        trial_id=f"{g}{k}{s}",
                        gait=g,
                        step_height_m=k * H,
                        seed=s,
                        success=not (g == "rolling" and k == 3),
                        energy_total_j=base + 10 * k + s,
                        energy_gait_j=base / 2 + 10 * k + s,
                        duration_s=10.0 + k,
                    )
                )
    return build_table(pd.DataFrame(recs), H)


NUMERIC_BAD = [math.nan, math.inf, -math.inf, -1.0, "12", None, True]
# (column, bad values, the rows where they are bad: "usable" or "any")
CORRUPTIONS = {
    "step_height_m": ([math.nan, math.inf, -math.inf, -0.06, 0.0, "0.06", None], "any"),
    "step_height_h": ([math.nan, math.inf, -1.0, 7.0, "1h", None], "any"),
    "n_trials": ([0, -3, 2.5, math.nan, math.inf, "3", None], "any"),
    "n_success": ([-1, 4, 1.5, math.nan, math.inf, "3", None], "any"),
    "success_rate": ([math.nan, -0.5, 1.5, 0.123, math.inf, "1", None], "any"),
    "energy_mean_j": (NUMERIC_BAD, "usable"),
    "energy_std_j": (NUMERIC_BAD, "usable"),
    "energy_gait_mean_j": (NUMERIC_BAD, "usable"),
    "energy_gait_std_j": (NUMERIC_BAD, "usable"),
    "duration_mean_s": ([math.nan, math.inf, 0.0, -5.0, "10", None], "usable"),
    "usable": (["yes", 1.0, None, math.nan], "any"),
    "gait": (["", "   ", None, 3.0], "any"),
}


@st.composite
def corrupted(draw):
    t = _valid_table().astype(object)
    col = draw(st.sampled_from(sorted(CORRUPTIONS)))
    values, where = CORRUPTIONS[col]
    rows = [i for i in range(len(t)) if where == "any" or t.loc[i, "usable"]]
    i = draw(st.sampled_from(rows))
    v = draw(st.sampled_from(values))
    if col == "n_success" and v == 4 and t.loc[i, "n_trials"] != 3:  # pragma: no cover
        v = -1
    t.loc[i, col] = v
    return t, col, i, v


@given(corrupted())
def test_any_bad_value_is_refused_in_one_line_naming_the_column(case):
    t, col, i, v = case
    with pytest.raises(TableError) as exc:
        check_table(t, table_meta("abc", H))
    msg = str(exc.value)
    assert "\n" not in msg
    assert col in msg or "sorted" in msg or "duplicate" in msg, (col, v, msg)


@given(corrupted())
def test_a_bad_table_written_by_another_tool_is_refused_on_read(tmp_path_factory, case):
    t, col, i, v = case
    p = tmp_path_factory.mktemp("bad") / "t.parquet"
    try:  # a tool writing Parquet stores the values as it can (mixed columns as text)
        df = t.infer_objects()
        write_parquet(p, df, table_meta("abc", H))
    except Exception:  # noqa: BLE001 - arrow cannot store this mix: store it as text
        write_parquet(p, t.astype(str), table_meta("abc", H))
    survives = isinstance(v, float) and not math.isfinite(v)  # NaN and inf stay floats
    try:
        read_table(p, "abc")
    except TableError as exc:  # the only exception a table file may raise
        assert "\n" not in str(exc)
    else:
        assert not survives, (col, v)  # (True may be stored as 1.0, "12" as 12, ...)


@pytest.mark.parametrize(
    "meta",
    [
        {},
        {"kind": "threshold_table", "schema_version": "1"},
        {"kind": "threshold_table", "schema_version": "1", "track_height_m": "nan"},
        {"kind": "threshold_table", "schema_version": "1", "track_height_m": "-0.06"},
        {"kind": "threshold_table", "schema_version": "1", "track_height_m": "six"},
        {"kind": "threshold_table", "schema_version": "9", "track_height_m": "0.06"},
    ],
)
def test_bad_metadata_is_refused(meta):
    with pytest.raises(TableError):
        check_table(_valid_table(), meta)


def test_an_empty_table_is_refused():
    with pytest.raises(TableError, match="no rows"):
        check_table(_valid_table().iloc[:0], table_meta("abc", H))


@pytest.mark.parametrize("k", [0.5, 3.5, 10.0])
def test_outside_the_table_names_metres_and_h_and_how_to_extend(k):
    th = Thresholds(_valid_table(), H)
    with pytest.raises(OutOfRange) as exc:
        th.value("T_wb", k * H)
    msg = str(exc.value)
    assert f"{k * H:.4f} m ({k:g}h)" in msg
    assert "0.0600-0.1800 m, 1h-3h" in msg
    assert "cricket sweep" in msg and "build-table" in msg


@pytest.mark.parametrize("h", [math.nan, math.inf, -math.inf])
def test_a_non_finite_lookup_height_is_out_of_range(h):
    with pytest.raises(OutOfRange):
        Thresholds(_valid_table(), H).value("T_rb", h)


@pytest.mark.parametrize(
    ("failed", "k", "expect"),
    [
        ({}, 2.0, None),
        ({(2, 1), (2, 2)}, 2.0, "0.1200 m (2h): 1 of 3 seeds"),
        ({(2, 1)}, 1.5, "0.1200 m (2h): 2 of 3 seeds"),  # bracketed by 1h and 2h
        ({(3, 0)}, 1.5, None),  # 3h is not used between 1h and 2h
    ],
)
def test_lookup_says_when_a_threshold_rests_on_fewer_than_all_seeds(failed, k, expect):
    recs = []
    for kk in (1, 2, 3):
        for s in range(3):
            recs.append(
                dict(
                    trial_id=f"{kk}{s}",
                    gait="whole_body",
                    step_height_m=kk * H,
                    seed=s,
                    success=(kk, s) not in failed,
                    energy_total_j=200.0 + kk,
                    energy_gait_j=100.0,
                    duration_s=20.0,
                )
            )
    th = Thresholds(build_table(pd.DataFrame(recs), H), H)
    assert np.isfinite(th.value("T_wb", k * H))
    note = th.thin_note("T_wb", k * H)
    if expect is None:
        assert note is None
    else:
        assert expect in note and "T_wb" in note


@pytest.mark.parametrize(
    ("gaits", "missing"),
    [
        (("rolling",), {"T_wb", "T_rb"}),
        (("rolling", "whole_body"), {"T_rb"}),
        (("rear_body",), {"T_wb"}),
        (GAITS, set()),
    ],
)
def test_build_table_notes_name_the_missing_walking_gaits(gaits, missing):
    rows = pd.DataFrame(
        [
            dict(
                trial_id=f"{g}",
                gait=g,
                step_height_m=H,
                seed=0,
                success=True,
                energy_total_j=1.0,
                energy_gait_j=1.0,
                duration_s=1.0,
            )
            for g in gaits
        ]
    )
    notes = built_table_notes(build_table(rows, H))
    said = {n for n in ("T_wb", "T_rb") if any(n in line for line in notes)}
    assert said == missing


@pytest.mark.parametrize(
    ("col", "value"),
    [
        ("energy_mean_j", math.inf),
        pytest.param("energy_mean_j", math.nan, marks=pytest.mark.slow),
        pytest.param("energy_gait_mean_j", -math.inf, marks=pytest.mark.slow),
        pytest.param("energy_gait_std_j", -2.0, marks=pytest.mark.slow),
        pytest.param("n_success", 7, marks=pytest.mark.slow),
        pytest.param("step_height_m", math.nan, marks=pytest.mark.slow),
    ],
)
def test_lookup_and_run_transition_refuse_a_bad_table_in_one_line(
    tmp_path, cricket_exe, col, value
):
    import subprocess

    from cricket_batch.model.config import load_config

    t = _valid_table()
    t.loc[6, col] = value  # a whole_body row, usable
    p = tmp_path / "bad.parquet"
    write_parquet(p, t, table_meta(load_config().model_hash(), H))
    for args in (
        ["lookup", "--table", str(p), "--height", "2h"],
        ["run-transition", "--table", str(p), "--heights", "2h", "--out", str(tmp_path / "o")],
    ):
        r = subprocess.run([str(cricket_exe), *args], capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, r.stderr
        lines = r.stderr.splitlines()
        assert len(lines) == 1 and col in lines[0], r.stderr
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("gaits", "said"),
    [(("rolling",), {"T_wb", "T_rb"}), (("rolling", "rear_body"), {"T_wb"}), (GAITS, set())],
)
def test_build_table_says_when_a_walking_gait_is_missing(tmp_path, cricket_exe, gaits, said):
    import subprocess

    from cricket_batch.model.config import load_config

    rows = pd.DataFrame(
        [
            dict(
                trial_id=f"{g}{k}",
                gait=g,
                step_height_m=k * H,
                step_height_h=float(k),
                seed=0,
                success=True,
                failure_reason=None,
                energy_total_j=100.0 + k,
                energy_gait_j=50.0,
                duration_s=10.0,
            )
            for g in gaits
            for k in (1, 2)
        ]
    )
    write_parquet(
        tmp_path / "s" / "trials.parquet",
        rows,
        {"config_hash": load_config().model_hash(), "schema_version": "1"},
    )
    r = subprocess.run(
        [
            str(cricket_exe),
            "build-table",
            "--sweep",
            str(tmp_path / "s"),
            "--out",
            str(tmp_path / "t.parquet"),
        ],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    notes = [ln for ln in r.stdout.splitlines() if ln.startswith("note:")]
    assert {n for n in ("T_wb", "T_rb") if any(n in ln for ln in notes)} == said


@pytest.mark.slow  # the table's notes on it stay fast (built_table_notes)
def test_lookup_says_a_threshold_rests_on_fewer_than_all_seeds(tmp_path, cricket_exe):
    import subprocess

    from cricket_batch.model.config import load_config

    recs = [
        dict(
            trial_id=f"{g}{k}{s}",
            gait=g,
            step_height_m=k * H,
            step_height_h=float(k),
            seed=s,
            success=not (g == "whole_body" and k == 2 and s > 0),
            failure_reason=None,
            energy_total_j=200.0 + k,
            energy_gait_j=90.0 + k,
            duration_s=10.0,
        )
        for g in ("whole_body", "rear_body")
        for k in (1, 2, 3)
        for s in range(3)
    ]
    write_parquet(
        tmp_path / "s" / "trials.parquet",
        pd.DataFrame(recs),
        {"config_hash": load_config().model_hash(), "schema_version": "1"},
    )
    t = tmp_path / "t.parquet"
    subprocess.run(
        [str(cricket_exe), "build-table", "--sweep", str(tmp_path / "s"), "--out", str(t)],
        check=True,
        capture_output=True,
    )
    for height, thin in (("2h", True), ("1.5h", True), ("2.5h", True), ("1h", False)):
        r = subprocess.run(
            [str(cricket_exe), "lookup", "--table", str(t), "--height", height],
            capture_output=True,
            text=True,
        )
        assert r.returncode == 0, r.stderr
        assert ("T_wb rests on rows where not every seed succeeded" in r.stdout) is thin, r.stdout
        assert "T_rb rests" not in r.stdout
        if thin:
            assert "0.1200 m (2h): 1 of 3 seeds" in r.stdout
