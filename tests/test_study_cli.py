"""build-table, lookup, run-transition (bad input), figures and the report."""

import subprocess
import sys
from pathlib import Path

import pytest

from cricket_batch.model.config import load_config
from cricket_batch.report.figures import make_figures
from cricket_batch.report.results import results_markdown

ROOT = Path(__file__).resolve().parent.parent
CRICKET = [sys.executable, "-m", "cricket_batch.cli"]


def run(*args):
    return subprocess.run([*CRICKET, *args], cwd=ROOT, capture_output=True, text=True)


@pytest.fixture(scope="module")
def table(tmp_path_factory, fake_sweep):
    d = tmp_path_factory.mktemp("study")
    fake_sweep(d / "sweep")
    r = run("build-table", "--sweep", str(d / "sweep"), "--out", str(d / "table.parquet"))
    assert r.returncode == 0, r.stderr
    assert (d / "table.csv").is_file()
    return d / "table.parquet"


def test_lookup_inside_and_outside(table):
    r = run("lookup", "--table", str(table), "--height", "2.5h")
    assert r.returncode == 0, r.stderr
    assert "T_wb" in r.stdout and "T_rb" in r.stdout
    r = run("lookup", "--table", str(table), "--height", "4h")
    assert r.returncode == 2
    assert r.stderr.count("\n") == 1 and "outside the table" in r.stderr


def test_lookup_keeps_the_gaits_apart(tmp_path, fake_sweep):
    """rear_body fails at 3h: T_wb is still given there (and between 2h and 3h), and the
    line names the missing gait; only a height with neither threshold is refused."""
    fake_sweep(tmp_path / "s", failed=(("rear_body", 3),))
    t = tmp_path / "t.parquet"
    assert run("build-table", "--sweep", str(tmp_path / "s"), "--out", str(t)).returncode == 0
    for h in ("3h", "2.5h"):
        r = run("lookup", "--table", str(t), "--height", h)
        assert r.returncode == 0, r.stderr
        assert "T_wb = " in r.stdout and "T_rb = " not in r.stdout
        assert "T_rb: none - no rear_body threshold here" in r.stdout
    r = run("lookup", "--table", str(t), "--height", "1.5h")
    assert r.returncode == 0 and "T_wb = " in r.stdout and "T_rb = " in r.stdout
    assert "none" not in r.stdout


def test_build_table_refuses_other_config(tmp_path, fake_sweep):
    fake_sweep(tmp_path / "s", "0123456789abcdef")
    r = run("build-table", "--sweep", str(tmp_path / "s"), "--out", str(tmp_path / "t.parquet"))
    assert r.returncode == 2 and "config" in r.stderr
    assert not (tmp_path / "t.parquet").exists()


@pytest.mark.parametrize("case", ["missing", "not_a_table", "other_robot", "bad_set"])
def test_run_transition_bad_input(table, tmp_path, case):
    out = tmp_path / "out"
    if case == "other_robot":  # a table of another config, without a robot hash
        from cricket_batch.study.table import read_table, write_table

        write_table(tmp_path / "other.parquet", read_table(table)[0], "0123456789abcdef", 0.06)
    tab = {
        "missing": tmp_path / "nope.parquet",
        "not_a_table": ROOT / "README.md",
        "other_robot": tmp_path / "other.parquet",
        "bad_set": table,
    }[case]
    extra = ["--set", "world.ground_friction=-0.5"] if case == "bad_set" else []
    r = run("run-transition", "--table", str(tab), "--heights", "1h", "--out", str(out), *extra)
    assert r.returncode == 2, r.stderr
    assert r.stderr.startswith("error:") and r.stderr.count("\n") == 1
    assert "Traceback" not in r.stderr
    assert not out.exists()


def test_figures_and_report_from_result_files(table, tmp_path, fake_sweep):
    res = table.parent
    (res / "paper").mkdir(exist_ok=True)
    fake_sweep(res / "paper", "x")
    made = make_figures(res, tmp_path / "figs", filmstrips=False)
    assert made["table"] and made["breakdown"]
    for paths in made.values():
        for p in paths:
            assert p.stat().st_size > 1000
    md = results_markdown(res, load_config())
    assert "| highest step rolling climbs | 3h" in md
    assert "T_wb (J)" in md
