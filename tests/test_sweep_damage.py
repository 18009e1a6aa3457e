"""Every file of a sweep folder may be damaged by a crash or a person; a full disk and a
Ctrl-C may stop a sweep at any moment.  None of it may end in a traceback or lose a
finished trial: a damaged trial is named, set aside in OUT/damaged/ and run again; a trial
counts as done only when its row and its series read back; a full disk is one line, the
manifest says interrupted, and the same command resumes; Ctrl-C in the first seconds is
one line and status 130, and OUT/trials.parquet holds the trials that finished.

Most cases run in-process against a fake executor (no physics); a few run the real CLI on
the tiny config of test_sweep (1.5 s trials)."""

from __future__ import annotations

import errno
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cricket_batch.study.sweep as sw
from cricket_batch.io import write_parquet
from cricket_batch.model.config import load_config
from cricket_batch.study.executors import Outcome, failure_row

ROOT = Path(__file__).resolve().parent.parent
EXE = Path(sys.executable).parent / "cricket"
CFG = load_config()


# --------------------------------------------------------------------------- fake runs
class FakeExecutor:
    """Yields a made-up successful outcome per spec (no physics): its row, a series."""

    name = "fake"
    jobs = 1

    def __init__(self):
        self.ran: list[str] = []

    def run(self, cfg, config_hash, specs):
        for spec in specs:
            self.ran.append(spec.trial_id)
            row = failure_row(cfg, config_hash, spec, "")
            row.update(success=True, failure_reason=None, energy_total_j=10.0 + spec.seed)
            row["duration_s"] = 1.0
            t = np.linspace(0, 1, 20)
            series = pd.DataFrame({"t_s": t, "energy_total_j": t, "trial_id": spec.trial_id})
            meta = {"config_hash": config_hash, "schema_version": "1"}
            yield Outcome(spec, row, series, meta)


def grid(heights="1h,2h", seeds=3):
    return sw.make_grid(CFG, heights, "rolling", seeds)


def run(out, g=None, **kw):
    ex = FakeExecutor()
    res = sw.run_sweep(CFG, g or grid(), out, executor=ex, **kw)
    return res, ex


DAMAGES = ["empty", "garbled", "truncated", "text", "no_rows", "other_trial", "other_config"]


def damage(out: Path, path: Path, how: str) -> None:
    if how == "empty":
        path.write_bytes(b"")
    elif how == "garbled":
        path.write_bytes(os.urandom(300))
    elif how == "truncated":
        raw = path.read_bytes()
        path.write_bytes(raw[: len(raw) // 2])
    elif how == "text":
        path.write_text("trial_id,gait\nx,rolling\n")
    elif how == "no_rows":
        write_parquet(path, pd.read_parquet(path).iloc[:0], {"config_hash": CFG.hash()})
    elif how == "other_trial":
        other = sorted(p for p in path.parent.glob("*.parquet") if p != path)[0]
        shutil.copyfile(other, path)
    elif how == "other_config":
        write_parquet(path, pd.read_parquet(path), {"config_hash": "0123456789abcdef"})


@pytest.mark.parametrize("kind", ["rows", "series"])
@pytest.mark.parametrize("how", DAMAGES)
def test_a_damaged_file_is_named_set_aside_and_its_trial_run_again(tmp_path, kind, how):
    out = tmp_path / "s"
    first, _ = run(out)
    victim = sorted((out / kind).glob("*.parquet"))[1]
    if kind == "series" and how == "other_config":
        how = "garbled"  # a series' metadata is not checked: its content is
    damage(out, victim, how)
    res, ex = run(out)
    assert ex.ran == [victim.stem]  # that trial only, run again
    assert [d.trial_id for d in res.damaged] == [victim.stem]
    d = res.damaged[0]
    assert d.path == f"{kind}/{victim.name}" and d.rerun and "\n" not in d.problem
    assert (out / d.moved_to).is_file()  # set aside, not deleted
    assert f"{kind}-{victim.name}" in {p.name for p in (out / sw.DAMAGED).iterdir()}
    pd.testing.assert_frame_equal(
        res.table.drop(columns="energy_total_j"), first.table.drop(columns="energy_total_j")
    )
    for p in (out / "rows").glob("*.parquet"):  # all whole again
        sw.check_row_file(p, p.stem, CFG.hash())
        sw.check_series_file(out / "series" / p.name, p.stem)
    assert json.loads((out / "manifest.json").read_text())["damaged"][0]["trial_id"] == victim.stem


def test_a_missing_series_means_not_done(tmp_path):
    out = tmp_path / "s"
    run(out)
    victim = sorted((out / "series").glob("*.parquet"))[0]
    victim.unlink()
    res, ex = run(out)
    assert ex.ran == [victim.stem] and res.damaged[0].problem == "missing"


@pytest.mark.parametrize("how", ["same_grid", "retry_failed", "another_grid"])
def test_damage_never_stops_a_later_run(tmp_path, how):
    out = tmp_path / "s"
    run(out)
    victims = sorted((out / "rows").glob("*.parquet"))[:2]
    damage(out, victims[0], "empty")
    damage(out, victims[1], "garbled")
    if how == "another_grid":
        res, ex = run(out, grid("3h", 1))
        assert len(ex.ran) == 1 and {d.rerun for d in res.damaged} == {False}
        assert len(res.table) == 6 + 1 - 2  # the damaged trials of the first grid left out
    else:
        res, ex = run(out, retry_failed=how == "retry_failed")
        assert sorted(ex.ran) == sorted(v.stem for v in victims)
        assert len(res.table) == 6
    assert len(res.damaged) == 2


@pytest.mark.parametrize("how", ["empty", "garbled", "not_an_object", "truncated_json"])
def test_a_damaged_manifest_is_set_aside_and_rebuilt(tmp_path, how):
    out = tmp_path / "s"
    run(out)
    m = out / "manifest.json"
    m.write_text(
        {"empty": "", "garbled": "\x00\x01{", "not_an_object": "[1, 2]"}.get(
            how, m.read_text()[:40]
        )
    )
    res, ex = run(out)
    assert ex.ran == [] and res.manifest["status"] == "complete"
    assert any(d.path == "manifest.json" for d in res.damaged)


@given(st.lists(st.tuples(st.integers(0, 5), st.sampled_from(DAMAGES)), min_size=1, max_size=4))
@settings(max_examples=15)
def test_any_pattern_of_damaged_rows_resumes_to_the_same_table(tmp_path_factory, hits):
    out = tmp_path_factory.mktemp("h") / "s"
    first, _ = run(out)
    rows = sorted((out / "rows").glob("*.parquet"))
    for i, how in dict(hits).items():  # one damage per file
        damage(out, rows[i], how)
    res, ex = run(out)
    assert len(res.table) == 6 and res.table["trial_id"].is_unique
    assert set(res.table["trial_id"]) == set(first.table["trial_id"])
    again, ex2 = run(out)
    assert ex2.ran == [] and again.damaged == []


# --------------------------------------------------------------------------- full disk
@pytest.mark.parametrize("after", [0, 1, 3, 5])
def test_a_full_disk_stops_in_one_line_marks_the_manifest_and_resumes(tmp_path, monkeypatch, after):
    out = tmp_path / "s"
    real = sw.write_parquet
    calls = [0]

    def full(path, df, meta=None):
        if Path(path).parent.name in ("rows", "series"):
            calls[0] += 1
            if calls[0] > after:
                raise OSError(errno.ENOSPC, "No space left on device", str(path))
        return real(path, df, meta)

    monkeypatch.setattr(sw, "write_parquet", full)
    with pytest.raises(sw.SweepStopped) as exc:
        run(out)
    msg = str(exc.value)
    assert "\n" not in msg and "no space left" in msg and "run the same command again" in msg
    man = json.loads((out / "manifest.json").read_text())
    assert man["status"] == "interrupted"
    monkeypatch.setattr(sw, "write_parquet", real)
    res, ex = run(out)
    assert res.manifest["status"] == "complete" and len(res.table) == 6
    assert len(ex.ran) == 6 - after // 2  # a trial is its series, then its row
    assert [h["status"] for h in res.manifest["history"]] == ["interrupted", "complete"]


def test_an_interrupt_writes_the_table_of_the_finished_trials(tmp_path):
    out = tmp_path / "s"

    class Interrupted(FakeExecutor):
        def run(self, cfg, config_hash, specs):
            for k, oc in enumerate(super().run(cfg, config_hash, specs)):
                if k == 4:
                    raise KeyboardInterrupt
                yield oc

    with pytest.raises(KeyboardInterrupt):
        sw.run_sweep(CFG, grid(), out, executor=Interrupted())
    t = pd.read_parquet(out / "trials.parquet")
    assert len(t) == 4 and set(t["trial_id"]) == {p.stem for p in (out / "rows").glob("*")}
    assert json.loads((out / "manifest.json").read_text())["status"] == "interrupted"


# --------------------------------------------------------------------------- --jobs cap
@pytest.mark.parametrize(
    ("requested", "pending", "cores", "expect"),
    [
        (None, 20, 2, 2),
        (10000, 20, 2, 2),
        (10000, 1, 2, 1),
        (1, 20, 8, 1),
        (4, 3, 8, 3),
        (None, 0, 4, 1),
    ],
)
def test_jobs_are_capped_at_the_cores_and_the_pending_trials(requested, pending, cores, expect):
    assert sw.cap_jobs(requested, pending, cores) == expect


@given(st.one_of(st.none(), st.integers(1, 10**6)), st.integers(0, 10**5), st.integers(1, 512))
def test_jobs_cap_never_exceeds_cores_or_trials(requested, pending, cores):
    n = sw.cap_jobs(requested, pending, cores)
    assert 1 <= n <= cores and n <= max(1, pending)
    if requested is not None:
        assert n <= requested


# --------------------------------------------------------------------------- real CLI
@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("tiny")
    urdf = d / "cricket.urdf"
    shutil.copy(CFG.urdf_path, urdf)
    path = d / "tiny.toml"
    path.write_text(
        'extends = "cricket:default"\n'
        f'[robot]\nurdf = "{urdf}"\n'
        "[trial]\nmax_duration_s = 1.5\n[sim]\nsettle_s = 0.1\n"
        '[sweep]\nheights = ["0.5h", "1h"]\ngaits = ["rolling"]\nseeds = 2\n'
    )
    return path


def _env() -> dict:
    return {k: v for k, v in os.environ.items() if not k.startswith(("CRICKET_", "RAY_"))}


def cli(*args, timeout=300) -> subprocess.CompletedProcess:
    return subprocess.run(
        [str(EXE), *args], capture_output=True, text=True, env=_env(), timeout=timeout
    )


@pytest.mark.slow  # the library's resume of damaged rows stays in the fast suite
def test_cli_names_a_damaged_row_and_reruns_it(tiny, tmp_path):
    out = tmp_path / "s"
    r = cli("sweep", "--config", str(tiny), "--out", str(out), "--quiet", "--jobs", "1")
    assert r.returncode == 0, r.stderr
    victim = sorted((out / "rows").glob("*.parquet"))[0]
    victim.write_bytes(b"")
    for extra in ([], ["--retry-failed"], ["--heights", "0.75h", "--seeds", "1"]):
        r = cli("sweep", "--config", str(tiny), "--out", str(out), "--quiet", *extra)
        assert r.returncode == 0 and "Traceback" not in r.stderr, r.stderr
        if not extra:
            assert f"damaged file {out}/rows/{victim.name} (empty file)" in r.stdout
            assert "run again" in r.stdout and "(1 run, 3 resumed)" in r.stdout
    r = cli("figures", "--results", str(out), "--out", str(tmp_path / "f"), "--no-filmstrips")
    assert r.returncode == 0, r.stderr


def test_cli_caps_jobs_and_says_so(tiny, tmp_path):
    out = tmp_path / "s"
    r = cli("sweep", "--config", str(tiny), "--out", str(out), "--quiet", "--jobs", "10000")
    assert r.returncode == 0, r.stderr
    assert "note: --jobs 10000 capped at" in r.stdout
    man = json.loads((out / "manifest.json").read_text())
    assert man["jobs"] <= min(os.cpu_count() or 1, 4) and man["jobs_requested"] == 10000


@pytest.mark.parametrize(
    "after_s",
    [
        pytest.param(0.3, marks=pytest.mark.slow),
        pytest.param(0.9, marks=pytest.mark.slow),
        1.6,
        pytest.param(3.0, marks=pytest.mark.slow),
    ],
)
def test_ctrl_c_to_the_process_group_is_one_line_and_130(tiny, tmp_path, after_s):
    out = tmp_path / "s"
    cmd = [str(EXE), "sweep", "--config", str(tiny), "--out", str(out), "--quiet", "--jobs", "2"]
    proc = subprocess.Popen(
        cmd,
        env=_env(),
        start_new_session=True,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    time.sleep(after_s)
    os.killpg(proc.pid, signal.SIGINT)  # as a terminal sends it: to every process
    _, err = proc.communicate(timeout=60)
    if proc.returncode == 0:  # pragma: no cover - the machine was faster than the timer
        return
    assert proc.returncode == 130, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    rows = {p.stem for p in (out / "rows").glob("*.parquet")} if (out / "rows").is_dir() else set()
    if rows:
        assert set(pd.read_parquet(out / "trials.parquet")["trial_id"]) == rows
    r = cli("sweep", "--config", str(tiny), "--out", str(out), "--quiet", "--jobs", "2")
    assert r.returncode == 0, r.stderr
