"""The CLI's promises on odd input: absurd grids, huge seeds, unwritable or wrong output
paths, a folder that holds a sweep, Ctrl-C, a Ray address that does not answer; and a
second grid run into a sweep folder keeps the first one's trials."""

from __future__ import annotations

import os
import socket
import stat
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from cricket_batch.model.config import ConfigError, load_config

ROOT = Path(__file__).resolve().parent.parent
CRICKET = [sys.executable, "-m", "cricket_batch.cli"]


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([*CRICKET, *args], cwd=ROOT, capture_output=True, text=True, timeout=300)


def one_line_error(r: subprocess.CompletedProcess, *words: str) -> None:
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), r.stderr
    for w in words:
        assert w.lower() in lines[0].lower(), (w, lines[0])


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--heights", "1h:2h:1e-9h"], ["1 mm"]),
        (["--heights", "0.001m:1.0m:0.001m", "--seeds", "101"], ["101000 trials", "limit"]),
        (["--heights", "1e-300"], ["below"]),
        (["--seeds", "99999999999"], ["seeds", "at most"]),
    ],
    ids=["tiny-range-step", "huge-grid", "tiny-height", "huge-seeds"],
)
def test_absurd_grids_are_refused_at_once(tmp_path, args, words):
    out = tmp_path / "out"
    default = [] if "--heights" in args else ["--heights", "1h"]
    r = run("sweep", "--gaits", "rolling", *default, *args, "--out", str(out))
    one_line_error(r, *words)
    assert not out.exists()


def test_trial_refuses_a_seed_past_the_int32_range(tmp_path):
    out = tmp_path / "t"
    one_line_error(run("trial", "--seed", str(2**31), "--out", str(out)), "seed")
    assert not out.exists()


@pytest.mark.skipif(not Path("/proc/self").is_dir(), reason="needs /proc")
def test_out_where_no_folder_can_be_made_is_one_line(tmp_path):
    one_line_error(run("trial", "--out", "/proc/cricket-nope"), "cannot be written")
    one_line_error(
        run("build-table", "--sweep", str(tmp_path), "--out", "/proc/nope/t.parquet"),
        "cannot be written",
    )


@pytest.mark.skipif(not Path("/proc/self/mem").exists(), reason="needs /proc")
def test_unreadable_config_is_a_config_error():
    with pytest.raises(ConfigError, match="cannot read"):
        load_config("/proc/self/mem")


def test_trial_refuses_a_sweep_folder(tmp_path):
    (tmp_path / "manifest.json").write_text("{}")
    one_line_error(run("trial", "--out", str(tmp_path)), "holds a sweep")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["manifest.json"]


def test_build_table_out_must_be_a_parquet_that_is_new_or_a_table(tmp_path):
    one_line_error(
        run("build-table", "--sweep", str(tmp_path), "--out", str(tmp_path / "t.csv")),
        ".parquet",
    )
    other = tmp_path / "notes.parquet"
    other.write_text("mine")
    one_line_error(
        run("build-table", "--sweep", str(tmp_path), "--out", str(other)), "not a threshold"
    )
    assert other.read_text() == "mine"


def test_figures_of_an_empty_results_folder(tmp_path):
    one_line_error(run("figures", "--results", str(tmp_path)), "no results")


def test_reproduce_checks_jobs_and_the_configs_grid(tmp_path):
    out = tmp_path / "res"
    one_line_error(run("reproduce", "--jobs", "0", "--out", str(out)), "--jobs")
    bad = tmp_path / "bad.toml"
    bad.write_text(
        f'extends = "{(ROOT / "configs" / "default.toml").as_posix()}"\n'
        '[sweep]\ngaits = ["flying"]\n'
    )
    one_line_error(run("reproduce", "--config", str(bad), "--out", str(out)), "flying")
    assert not out.exists()


def test_interrupt_exits_130_with_one_line(monkeypatch, tmp_path, capsys):
    import cricket_batch.study.trial as trial_mod
    from cricket_batch import cli

    def interrupted(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(trial_mod, "run_trial", interrupted)
    with pytest.raises(SystemExit) as exc:
        cli.main(["trial", "--out", str(tmp_path / "t")])
    assert exc.value.code == 130
    err = capsys.readouterr().err.splitlines()
    assert len(err) == 1 and err[0].startswith("interrupted")
    assert not (tmp_path / "t" / "trials.parquet").exists()


def test_unreachable_ray_address_fails_fast():
    from cricket_batch.study.executors import ExecutorUnavailable, check_ray_address

    with socket.socket() as s:  # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    with pytest.raises(ExecutorUnavailable, match="cannot reach"):
        check_ray_address(f"127.0.0.1:{port}", timeout_s=1.0)
    with pytest.raises(ExecutorUnavailable, match="host:port"):
        check_ray_address("nonsense")
    check_ray_address("auto")  # left to Ray


def test_output_files_follow_the_umask(tmp_path):
    from cricket_batch.io import write_parquet

    path = tmp_path / "x.parquet"
    write_parquet(path, pd.DataFrame({"a": [1]}))
    mask = os.umask(0)
    os.umask(mask)
    assert stat.S_IMODE(path.stat().st_mode) == 0o666 & ~mask


def test_a_second_grid_keeps_the_first_grids_trials(tmp_path):
    out = tmp_path / "sw"
    base = ["sweep", "--gaits", "rolling", "--seeds", "1", "--jobs", "1", "--quiet"]
    r = run(*base, "--heights", "1h,2h", "--out", str(out))
    assert r.returncode == 0, r.stderr
    r = run(*base, "--heights", "1h", "--out", str(out))
    assert r.returncode == 0, r.stderr
    assert "1 trials (0 run, 1 resumed)" in r.stdout
    assert "also keeps 1 trials of earlier grids" in r.stdout
    t = pd.read_parquet(out / "trials.parquet")
    assert len(t) == 2 and t.trial_id.is_unique
    assert sorted(t.step_label) == ["1h", "2h"]
