"""Nothing of the user's is deleted or replaced, and nothing is written outside OUT: a
command replaces only what it wrote (known by its mark), never writes through a link, and
refuses everything else in one line (exit 2) before any work.  In-process, no trial runs."""

from __future__ import annotations

import inspect
import json
import os
import shutil
from pathlib import Path

import pandas as pd
import pytest

from cricket_batch.io import UnsafeName, safe_name, write_parquet
from cricket_batch.model.config import load_config

ROOT = Path(__file__).resolve().parent.parent


def _main(argv, capsys) -> tuple[int, str]:
    from cricket_batch.cli import main

    with pytest.raises(SystemExit) as exc:
        main([str(a) for a in argv])
    return exc.value.code, capsys.readouterr().err


def _one_line(code: int, err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:"), (code, err)
    for w in words:
        assert w.lower() in lines[0].lower(), (w, lines[0])


def _tree(folder: Path) -> dict:
    """Every path under ``folder`` (links not followed) with its bytes (files) or kind."""
    out = {}
    for dirpath, dirs, files in os.walk(folder):
        for n in dirs + files:
            p = Path(dirpath) / n
            rel = str(p.relative_to(folder))
            if p.is_symlink():
                out[rel] = ("link", os.readlink(p))
            elif p.is_file():
                out[rel] = p.read_bytes()
            else:
                out[rel] = "dir"
    return out


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("tiny")
    urdf = d / "cricket.urdf"
    shutil.copy(load_config(None).urdf_path, urdf)
    path = d / "tiny.toml"
    path.write_text(
        'extends = "cricket:default"\n'
        f'[robot]\nurdf = "{urdf}"\n'
        "[trial]\nmax_duration_s = 1.5\n[sim]\nsettle_s = 0.1\n"
        '[sweep]\nheights = ["1h"]\ngaits = ["rolling"]\nseeds = 1\n'
    )
    return path


# --------------------------------------------------------------------------- --fresh
def _users_folder(out: Path, kind: str) -> None:
    out.mkdir(parents=True)
    if kind == "rows-notes":
        (out / "rows").mkdir()
        (out / "rows" / "notes.md").write_text("my notes")
    elif kind == "series-chapter":
        (out / "series").mkdir()
        (out / "series" / "chapter1.txt").write_text("chapter 1")
    elif kind == "trials-only":
        (out / "trials.parquet").write_text("my own table")
    elif kind == "manifest-other":
        (out / "manifest.json").write_text(json.dumps({"kind": "my tool", "config_hash": "x"}))
        (out / "rows").mkdir()
        (out / "rows" / "keep.txt").write_text("keep")


@pytest.mark.parametrize("kind", ["rows-notes", "series-chapter", "trials-only", "manifest-other"])
def test_fresh_refuses_a_folder_that_is_not_a_sweep_folder(tiny, tmp_path, capsys, kind):
    out = tmp_path / "mine"
    _users_folder(out, kind)
    before = _tree(out)
    code, err = _main(["sweep", "--config", tiny, "--out", out, "--fresh"], capsys)
    _one_line(code, err, "not a sweep folder", "nothing was deleted")
    assert _tree(out) == before


def test_fresh_removes_only_the_sweeps_own_files(tmp_path):
    from cricket_batch.study.sweep_folder import _clear

    out = tmp_path / "s"
    for sub in ("rows", "series"):
        (out / sub).mkdir(parents=True)
        (out / sub / "t1.parquet").write_bytes(b"x")
        (out / sub / "readme.txt").write_text("mine")
    (out / "manifest.json").write_text(json.dumps({"kind": "cricket sweep", "config_hash": "h"}))
    (out / "trials.parquet").write_bytes(b"x")
    (out / "notes.md").write_text("mine")
    _clear(out)
    assert sorted(_tree(out)) == [
        "notes.md",
        "rows",
        "rows/readme.txt",
        "series",
        "series/readme.txt",
    ]


# --------------------------------------------------------------------------- tables
@pytest.fixture
def swept(tmp_path, fake_sweep) -> Path:
    d = tmp_path / "sweep"
    d.mkdir()
    fake_sweep(d)
    return d


def _table_case(out: Path, case: str) -> Path:
    csv = out.with_suffix(".csv")
    out.parent.mkdir(parents=True, exist_ok=True)
    if case == "csv-not-ours":
        csv.write_text("precious,data\n1,2\n")
    elif case == "csv-folder":
        csv.mkdir()
        (csv / "inside.txt").write_text("mine")
    elif case == "csv-link":
        (out.parent / "elsewhere.txt").write_text("mine")
        csv.symlink_to(out.parent / "elsewhere.txt")
    elif case == "out-fifo":
        os.mkfifo(out)
    elif case == "out-link":
        (out.parent / "target.parquet").write_text("mine")
        out.symlink_to(out.parent / "target.parquet")
    elif case == "out-not-ours":
        out.write_text("mine")
    return csv


@pytest.mark.parametrize(
    "case", ["csv-not-ours", "csv-folder", "csv-link", "out-fifo", "out-link", "out-not-ours"]
)
def test_build_table_replaces_only_its_own_table_and_csv(swept, tmp_path, capsys, case):
    out = tmp_path / "t" / "precious.parquet"
    _table_case(out, case)
    before = _tree(out.parent)
    code, err = _main(["build-table", "--sweep", swept, "--out", out], capsys)
    _one_line(code, err)
    assert _tree(out.parent) == before  # nothing written, not even the .parquet


def test_build_table_replaces_its_own_table(swept, tmp_path, capsys):
    out = tmp_path / "t.parquet"
    for _ in range(2):  # the second time over its own parquet and csv
        code, err = _call(["build-table", "--sweep", swept, "--out", out], capsys)
        assert code == 0, err
        assert out.is_file() and out.with_suffix(".csv").is_file()


def _call(argv, capsys):
    from cricket_batch.cli import main

    try:
        main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code or 0, capsys.readouterr().err
    return 0, capsys.readouterr().err


def test_default_outputs_are_not_make_reproduces(tmp_path):
    from cricket_batch.cli.study import build_table_cmd, run_transition_cmd

    reproduces = {Path("results/table.parquet"), Path("results/transition")}
    for cmd in (build_table_cmd, run_transition_cmd):
        default = inspect.signature(cmd).parameters["out"].default
        assert Path(default) not in reproduces
        assert not any(Path(default).is_relative_to(p) for p in reproduces)


@pytest.mark.parametrize("where", ["trials.parquet", "rows/t.parquet", "alone/t.parquet"])
@pytest.mark.parametrize("fresh", [True, False])
def test_run_transition_refuses_a_table_inside_what_it_writes(
    swept, tmp_path, capsys, where, fresh
):
    table = tmp_path / "table.parquet"
    code, _ = _call(["build-table", "--sweep", swept, "--out", table], capsys)
    assert code == 0
    out = tmp_path / "tr"
    inside = out / where
    inside.parent.mkdir(parents=True)
    shutil.copy(table, inside)
    before = _tree(out)
    argv = ["run-transition", "--table", inside, "--heights", "1h", "--out", out]
    code, err = _main([*argv, *(["--fresh"] if fresh else [])], capsys)
    _one_line(code, err, "--table")
    assert _tree(out) == before


# --------------------------------------------------------------------------- report
@pytest.mark.parametrize("case", ["link", "fifo", "device", "not-ours"])
def test_reproduce_report_replaces_only_a_report_it_wrote(tmp_path, capsys, case):
    report = tmp_path / "REPORT.md"
    if case == "link":
        (tmp_path / "mine.md").write_text("# Results: the paper beside this tool\n")
        report.symlink_to(tmp_path / "mine.md")
    elif case == "fifo":
        os.mkfifo(report)
    elif case == "device":
        report = Path("/dev/null")
    else:
        report.write_text("# my notes\n")
    before = _tree(tmp_path)
    code, err = _main(["reproduce", "--out", tmp_path / "res", "--report", report], capsys)
    _one_line(code, err, "--report")
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("config", ["default.toml", "track_rollers4.toml"])
def test_reproduce_refuses_a_rolling_only_study(tmp_path, capsys, config):
    out = tmp_path / "res"
    code, err = _main(["reproduce", "--config", ROOT / "configs" / config, "--out", out], capsys)
    _one_line(code, err, "rolling-only", "whole_body")
    assert not out.exists()


# --------------------------------------------------------------------------- trial
@pytest.mark.parametrize("name", ["trials.parquet", "series.parquet"])
def test_trial_replaces_only_its_own_files(tmp_path, capsys, name):
    (tmp_path / name).write_text("mine")
    code, err = _main(["trial", "--out", tmp_path], capsys)
    _one_line(code, err, "not a trial's file")
    assert (tmp_path / name).read_text() == "mine"


# --------------------------------------------------------------------------- urdfgen
def _urdfgen(argv, capsys) -> tuple[int, str]:
    from cricket_batch.model.urdfgen import main

    try:
        main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code, capsys.readouterr().err
    return 0, capsys.readouterr().err


@pytest.mark.parametrize("extends", ["cricket:default", "{root}/configs/default.toml", None])
def test_urdfgen_never_replaces_an_inherited_urdf(tmp_path, capsys, extends):
    tracked = load_config(None).urdf_path
    before = tracked.read_bytes(), tracked.stat().st_mtime_ns
    argv = []
    if extends is not None:
        cfg = tmp_path / "my_robot.toml"
        cfg.write_text(f'extends = "{extends.format(root=ROOT)}"\n[robot]\nbody_mass_kg = 7.0\n')
        argv = ["--config", cfg]
    code, err = _urdfgen(argv, capsys)
    assert code == 2 and err.startswith("error:") and "no robot.urdf of its own" in err
    assert (tracked.read_bytes(), tracked.stat().st_mtime_ns) == before
    code, _ = _urdfgen([*argv, "--out", tmp_path / "mine.urdf"], capsys)
    assert code == 0 and (tmp_path / "mine.urdf").read_text().startswith("<?xml")


@pytest.mark.parametrize("case", ["not-urdf", "link", "folder"])
def test_urdfgen_out_must_be_new_or_a_urdf(tmp_path, capsys, case):
    out = tmp_path / "robot.urdf"
    if case == "not-urdf":
        out.write_text("my thesis")
    elif case == "link":
        (tmp_path / "t.urdf").write_text('<?xml version="1.0"?>\n<robot name="x"/>')
        out.symlink_to(tmp_path / "t.urdf")
    else:
        out.mkdir()
    before = _tree(tmp_path)
    code, err = _urdfgen(["--config", ROOT / "configs" / "default.toml", "--out", out], capsys)
    assert code == 2 and err.startswith("error:")
    assert _tree(tmp_path) == before


# --------------------------------------------------------------------------- inside OUT
@pytest.mark.parametrize(
    "name", ["1h/../../../../tmp/x", "../x", "..", ".", "", "a\\b", "a\0b", ".hidden", "x" * 300]
)
def test_names_from_data_are_checked_before_they_are_path_parts(tmp_path, name):
    with pytest.raises(UnsafeName):
        safe_name(name)


@pytest.mark.parametrize("label", ["1h/../../escape", "../escape"])
def test_a_figure_named_from_data_is_never_written_outside_out(tmp_path, label):
    import matplotlib.pyplot as plt

    from cricket_batch.report.style import _save

    out = tmp_path / "a" / "b" / "figs"
    fig = plt.figure()
    with pytest.raises(UnsafeName):
        _save(fig, out, f"transition_{label}")
    assert not any(tmp_path.rglob("*escape*"))
    assert _save(plt.figure(), out, "transition_1h")[0].parent == out


def _shape_case(out: Path, case: str, elsewhere: Path) -> None:
    elsewhere.mkdir()
    (elsewhere / "theirs.txt").write_text("theirs")
    if case == "dangling-out":
        out.symlink_to(elsewhere / "nothing-here")
        return
    out.mkdir()
    if case in ("rows-link", "series-link", "damaged-link"):
        (out / case.split("-")[0]).symlink_to(elsewhere, target_is_directory=True)
    elif case in ("rows-file", "series-file"):
        (out / case.split("-")[0]).write_text("a file")
    elif case == "trials-folder":
        (out / "trials.parquet").mkdir()
    elif case == "trials-link":
        (out / "trials.parquet").symlink_to(elsewhere / "theirs.txt")
    elif case == "manifest-fifo":
        os.mkfifo(out / "manifest.json")
    elif case == "manifest-folder":
        (out / "manifest.json").mkdir()


SHAPES = [
    "dangling-out",
    "rows-link",
    "series-link",
    "damaged-link",
    "rows-file",
    "series-file",
    "trials-folder",
    "trials-link",
    "manifest-fifo",
    "manifest-folder",
]


@pytest.mark.parametrize("case", SHAPES)
def test_output_folder_problems_are_found_before_the_first_trial(tiny, tmp_path, capsys, case):
    out, elsewhere = tmp_path / "out", tmp_path / "elsewhere"
    _shape_case(out, case, elsewhere)
    before = _tree(tmp_path)
    code, err = _main(["sweep", "--config", tiny, "--out", out], capsys)
    _one_line(code, err)
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("case", SHAPES)
def test_check_shape_refuses_every_bad_shape_in_the_library(tmp_path, case):
    from cricket_batch.study.sweep import SweepInputError
    from cricket_batch.study.sweep_folder import check_shape

    out = tmp_path / "out"
    _shape_case(out, case, tmp_path / "elsewhere")
    with pytest.raises(SweepInputError):
        check_shape(out)


@pytest.mark.parametrize("history", [5, "x", [1], {"a": 1}])
def test_a_manifest_with_a_bad_history_is_not_read_as_one(tmp_path, history):
    from cricket_batch.study.sweep import SweepInputError, check_out

    (tmp_path / "manifest.json").write_text(
        json.dumps({"kind": "cricket sweep", "config_hash": "h", "history": history})
    )
    with pytest.raises(SweepInputError, match="not a sweep manifest"):
        check_out(tmp_path, "h")


def test_a_damaged_history_beside_rows_is_set_aside(tmp_path):
    from cricket_batch.study.sweep_manifest import _previous_manifest

    (tmp_path / "rows").mkdir()
    write_parquet(tmp_path / "rows" / "a.parquet", pd.DataFrame([{"x": 1}]), {"config_hash": "h"})
    (tmp_path / "manifest.json").write_text(json.dumps({"config_hash": "h", "history": 5}))
    damaged: list = []
    assert _previous_manifest(tmp_path, damaged) == {}
    assert damaged and not (tmp_path / "manifest.json").exists()
