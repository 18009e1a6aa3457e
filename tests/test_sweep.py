"""`cricket sweep`: grid, output, resume after SIGKILL, crash isolation, Ray, bad input.

Every sweep here runs a tiny config (1.5 s trials, 0.1 s settle) with its own copy of the
URDF, so the suite is fast and does not see the URDF being regenerated meanwhile.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from cricket_batch.model.config import load_config
from cricket_batch.study.executors import TrialSpec, run_one
from cricket_batch.study.sweep import (
    SweepInputError,
    check_out,
    make_grid,
    summarize,
)
from cricket_batch.study.trial import run_trial, trial_id

ROOT = Path(__file__).resolve().parent.parent
EXE = Path(sys.executable).parent / "cricket"
N_TRIALS = 12  # tiny config's grid: rolling x (0.5h, 1h) x 6 seeds
CRASH = "rolling:0.5h:1"
RAISE = "rolling:1h:2"


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("tiny")
    urdf = d / "cricket.urdf"
    shutil.copy(load_config(None).urdf_path, urdf)
    path = d / "tiny.toml"
    path.write_text(
        f'extends = "{ROOT / "configs" / "default.toml"}"\n'
        f'[robot]\nurdf = "{urdf}"\n'
        "[trial]\nmax_duration_s = 1.5\n"
        "[sim]\nsettle_s = 0.1\n"
        '[sweep]\nheights = ["0.5h", "1h"]\ngaits = ["rolling"]\nseeds = 6\n'
    )
    return path


def _env(**extra) -> dict:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CRICKET_", "RAY_"))}
    env.update(extra)
    return env


def sweep(config: Path, out: Path, *args: str, **env) -> subprocess.CompletedProcess:
    cmd = [str(EXE), "sweep", "--config", str(config), "--out", str(out), "--quiet", *args]
    return subprocess.run(cmd, capture_output=True, text=True, env=_env(**env), timeout=300)


def table(out: Path) -> pd.DataFrame:
    return pd.read_parquet(out / "trials.parquet")


def manifest(out: Path) -> dict:
    return json.loads((out / "manifest.json").read_text())


def row_files(out: Path) -> list[Path]:
    return sorted((out / "rows").glob("*.parquet"))


def temporaries(out: Path) -> list[Path]:
    return [p for p in out.rglob("*") if p.name.endswith(".tmp")]


@pytest.fixture(scope="module")
def reference(tiny, tmp_path_factory) -> Path:
    """An uninterrupted sweep of the tiny grid with --jobs 1."""
    out = tmp_path_factory.mktemp("ref") / "sweep"
    r = sweep(tiny, out, "--jobs", "1")
    assert r.returncode == 0, r.stderr
    return out


@pytest.fixture(scope="module")
def crashed_run(tiny, tmp_path_factory) -> Path:
    """The same grid, --jobs 2, one trial kills its worker and one raises."""
    out = tmp_path_factory.mktemp("crash") / "sweep"
    r = sweep(tiny, out, "--jobs", "2", CRICKET_CRASH_TRIAL=CRASH, CRICKET_RAISE_TRIAL=RAISE)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "1 errors, 1 crashed" in r.stdout
    return out


# --------------------------------------------------------------------------- output
def test_output_layout(tiny, reference):
    cfg = load_config(tiny)
    df = table(reference)
    assert len(df) == N_TRIALS
    assert df["trial_id"].is_unique
    keys = df[["gait", "step_height_m", "seed"]]
    assert keys.equals(keys.sort_values(["gait", "step_height_m", "seed"]).reset_index(drop=True))
    expected = {trial_id(cfg.hash(), "rolling", h, s) for h in (0.03, 0.06) for s in range(6)}
    assert set(df["trial_id"]) == expected
    assert {p.stem for p in row_files(reference)} == expected
    for tid in df["trial_id"]:
        series = pd.read_parquet(reference / "series" / f"{tid}.parquet")
        assert len(series) > 0 and set(series["trial_id"]) == {tid}
    man = manifest(reference)
    assert man["status"] == "complete"
    assert man["config_hash"] == cfg.hash()
    assert man["grid"]["n_trials"] == N_TRIALS and man["grid"]["seeds"] == 6
    assert man["grid"]["height_labels"] == ["0.5h", "1h"]
    assert man["counts"]["ran"] == N_TRIALS and man["counts"]["total"] == N_TRIALS
    assert man["config"]["trial"]["max_duration_s"] == 1.5
    assert {"pybullet", "engine", "cricket_batch"} <= set(man["versions"])
    assert man["started_at"] and man["finished_at"]
    from cricket_batch.io import read_parquet_meta

    assert read_parquet_meta(reference / "trials.parquet")["config_hash"] == cfg.hash()
    assert not temporaries(reference)


def test_row_equals_cricket_trial(tiny, reference):
    cfg = load_config(tiny)
    res = run_trial(cfg, "rolling", 0.03, 3)
    got = table(reference).set_index("trial_id").loc[res.row["trial_id"]]
    assert list(table(reference).columns) == list(res.row)
    for k, v in res.row.items():
        if k == "trial_id":
            continue
        assert got[k] == v or (pd.isna(got[k]) and pd.isna(v)), k


def test_summary_per_gait_and_height(reference):
    s = summarize(table(reference))
    assert list(s["step_label"]) == ["0.5h", "1h"]
    assert list(s["trials"]) == [6, 6]
    assert (s["broken"] == 0).all()
    assert s["mean_energy_j"].notna().all()


# --------------------------------------------------------------------------- resume
def test_sigkill_then_resume_equals_uninterrupted(tiny, reference, tmp_path):
    out = tmp_path / "sweep"
    cmd = [str(EXE), "sweep", "--config", str(tiny), "--out", str(out), "--jobs", "2", "--quiet"]
    proc = subprocess.Popen(
        cmd,
        env=_env(),
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    try:
        deadline = time.monotonic() + 60
        while len(row_files(out)) < 3 and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.01)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep, its fork server and its workers
        proc.wait()
    done = len(row_files(out))
    assert 0 < done < N_TRIALS, f"kill came too late or too early ({done} done)"
    for p in row_files(out):  # every file there is whole
        assert len(pd.read_parquet(p)) == 1
    assert not (out / "trials.parquet").exists()

    r = sweep(tiny, out, "--jobs", "1")
    assert r.returncode == 0, r.stderr
    assert f"({N_TRIALS - done} run, {done} resumed)" in r.stdout
    df = table(out)
    assert df["trial_id"].is_unique and len(df) == N_TRIALS
    pd.testing.assert_frame_equal(df, table(reference))
    assert manifest(out)["counts"]["ran"] == N_TRIALS - done
    assert [h["status"] for h in manifest(out)["history"]] == ["killed", "complete"]
    assert not temporaries(out)


def test_rerun_of_finished_sweep_simulates_nothing(tiny, reference, tmp_path):
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    before = {p.name: p.stat().st_mtime_ns for p in row_files(out)}
    everything = ",".join(table(out)["trial_id"])  # any trial that runs would crash
    r = sweep(tiny, out, "--jobs", "2", CRICKET_CRASH_TRIAL=everything)
    assert r.returncode == 0, r.stderr
    assert f"(0 run, {N_TRIALS} resumed)" in r.stdout
    assert {p.name: p.stat().st_mtime_ns for p in row_files(out)} == before
    assert manifest(out)["counts"]["ran"] == 0
    assert len(manifest(out)["history"]) == 2
    pd.testing.assert_frame_equal(table(out), table(reference))


# --------------------------------------------------------------------------- failures
def test_crashing_worker_is_recorded_and_sweep_goes_on(tiny, reference, crashed_run):
    cfg = load_config(tiny)
    df = table(crashed_run).set_index("trial_id")
    crash_id = trial_id(cfg.hash(), "rolling", 0.03, 1)
    raise_id = trial_id(cfg.hash(), "rolling", 0.06, 2)
    assert len(df) == N_TRIALS
    assert df.loc[crash_id, "failure_reason"] == "crashed"
    assert not df.loc[crash_id, "success"]
    assert df.loc[raise_id, "failure_reason"].startswith("error: RuntimeError: ")
    assert not (crashed_run / "series" / f"{crash_id}.parquet").exists()
    # every other trial ran, and exactly as in the reference sweep
    ref = table(reference).set_index("trial_id")
    others = df.drop(index=[crash_id, raise_id])
    pd.testing.assert_frame_equal(others, ref.drop(index=[crash_id, raise_id]))
    counts = manifest(crashed_run)["counts"]
    assert counts["crashed"] == 1 and counts["errors"] == 1


def test_retry_failed_reruns_only_errors_and_crashes(tiny, reference, crashed_run, tmp_path):
    out = tmp_path / "sweep"
    shutil.copytree(crashed_run, out)
    r = sweep(tiny, out, "--jobs", "2")  # plain resume: the failures are results
    assert r.returncode == 1 and "(0 run, 12 resumed)" in r.stdout
    r = sweep(tiny, out, "--jobs", "2", "--retry-failed")
    assert r.returncode == 0, r.stderr
    assert "(2 run, 10 resumed)" in r.stdout
    pd.testing.assert_frame_equal(table(out), table(reference))


def test_exception_in_trial_becomes_error_row(tiny):
    cfg = load_config(tiny).model_copy(
        update={
            "robot": load_config(tiny).robot.model_copy(
                update={"urdf": "/nonexistent/cricket.urdf"}
            )
        }
    )
    spec = TrialSpec(trial_id(cfg.hash(), "rolling", 0.03, 0), "rolling", 0.03, 0)
    out = run_one(cfg, cfg.hash(), spec)
    assert out.series is None and out.broken
    assert out.row["failure_reason"].startswith("error: SimError: cannot load URDF")
    assert out.row["success"] is False and out.row["trial_id"] == spec.trial_id


# --------------------------------------------------------------------------- ray
def test_ray_gives_the_same_table_as_local_pool(tiny, crashed_run, tmp_path):
    if os.environ.get("CRICKET_REQUIRE_RAY"):  # make test (and CI): Ray must be there
        import ray  # noqa: F401
    else:
        pytest.importorskip("ray")
    out = tmp_path / "sweep"
    r = sweep(
        tiny,
        out,
        "--executor",
        "ray",
        "--jobs",
        "2",
        CRICKET_CRASH_TRIAL=CRASH,
        CRICKET_RAISE_TRIAL=RAISE,
    )
    assert r.returncode == 1, r.stdout + r.stderr
    assert manifest(out)["executor"] == "ray"
    pd.testing.assert_frame_equal(table(out), table(crashed_run))


def test_ray_missing_is_a_clear_error(tiny, tmp_path, monkeypatch, capsys):
    import cricket_batch.study.executors as ex

    monkeypatch.setattr(ex, "ray_available", lambda: False)
    code, err = _main(
        ["sweep", "--config", str(tiny), "--out", str(tmp_path / "o"), "--executor", "ray"], capsys
    )
    assert code == 2 and "needs Ray" in err
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- bad input
def _main(argv, capsys) -> tuple[int, str]:
    from cricket_batch.cli import main

    with pytest.raises(SystemExit) as exc:
        main(argv)
    return exc.value.code, capsys.readouterr().err


BAD_ARGS = [
    ["--heights", "-1h"],
    ["--heights", "0"],
    ["--heights", "0h,1h"],
    ["--heights", "nan"],
    ["--heights", "inf"],
    ["--heights", "abc"],
    ["--heights", "1h,,2h"],
    ["--heights", "2h:1h:0.5h"],
    ["--heights", "1h:2h:0h"],
    ["--heights", "100h"],
    ["--gaits", "walking"],
    ["--gaits", "rolling,"],
    ["--jobs", "0"],
    ["--jobs", "-2"],
    ["--seeds", "0"],
    ["--seeds", "x"],
    ["--executor", "dask"],
]


@pytest.mark.parametrize("args", BAD_ARGS, ids=lambda a: " ".join(a))
def test_bad_arguments_exit_2_nothing_written(tiny, tmp_path, capsys, args):
    out = tmp_path / "o"
    code, err = _main(["sweep", "--config", str(tiny), "--out", str(out), *args], capsys)
    assert code == 2
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_unavailable_gait_exit_2_nothing_written(tiny, tmp_path, capsys, monkeypatch):
    import cricket_batch.control.registry as controllers
    from cricket_batch.control.base import GaitUnavailable

    real = controllers.make_controller

    def make(gait, cfg, step_height_m=None):
        if gait == "rear_body":
            raise GaitUnavailable("gait 'rear_body' is not available yet")
        return real(gait, cfg, step_height_m)

    monkeypatch.setattr(controllers, "make_controller", make)
    out = tmp_path / "o"
    argv = ["sweep", "--config", str(tiny), "--out", str(out), "--gaits", "rolling,rear_body"]
    code, err = _main(argv, capsys)
    assert code == 2 and "rear_body" in err and "not available" in err
    assert err.count("\n") == 1 and not out.exists()


BAD_CONFIGS = {
    "missing": None,
    "malformed": "[trial\nmax_duration_s = 1",
    "unknown key": "[trial]\nbogus_s = 1.0\n",
    "bad value": "[sim]\ndt_s = -1.0\n",
    "bad sweep heights": '[sweep]\nheights = ["-1h"]\n',
    "unknown sweep gait": '[sweep]\ngaits = ["hopping"]\n',
    "sweep seeds 0": "[sweep]\nseeds = 0\n",
    "missing urdf": '[robot]\nurdf = "/nonexistent/cricket.urdf"\n',
}


@pytest.mark.parametrize("name", list(BAD_CONFIGS))
def test_bad_config_exit_2_nothing_written(tmp_path, capsys, name):
    path = tmp_path / "c.toml"
    body = BAD_CONFIGS[name]
    if body is not None:
        path.write_text(f'extends = "{ROOT / "configs" / "default.toml"}"\n{body}')
    out = tmp_path / "o"
    code, err = _main(["sweep", "--config", str(path), "--out", str(out)], capsys)
    assert code == 2, err
    assert err.startswith("error: ") and err.count("\n") == 1 and "Traceback" not in err
    assert not out.exists()


def test_out_under_a_file_exit_2(tiny, tmp_path, capsys):
    (tmp_path / "f").write_text("x")
    code, err = _main(["sweep", "--config", str(tiny), "--out", str(tmp_path / "f" / "o")], capsys)
    assert code == 2 and err.startswith("error: ")


def test_folder_of_another_config_refused_then_fresh(tiny, reference, tmp_path, capsys):
    out = tmp_path / "sweep"
    shutil.copytree(reference, out)
    other = tmp_path / "other.toml"
    other.write_text(tiny.read_text().replace("settle_s = 0.1", "settle_s = 0.12"))
    before = sorted((p.name, p.stat().st_mtime_ns) for p in out.rglob("*"))
    code, err = _main(["sweep", "--config", str(other), "--out", str(out)], capsys)
    assert code == 2 and "another config" in err and err.count("\n") == 1
    assert sorted((p.name, p.stat().st_mtime_ns) for p in out.rglob("*")) == before

    r = sweep(other, out, "--fresh", "--heights", "0.5h", "--seeds", "1", "--jobs", "1")
    assert r.returncode == 0, r.stderr
    assert len(row_files(out)) == 1 and len(table(out)) == 1
    assert manifest(out)["config_hash"] == load_config(other).hash()
    assert not (out / "series").exists() or len(list((out / "series").glob("*"))) == 1


# --------------------------------------------------------------------------- grid
def test_grid_from_config_and_overrides(tiny):
    cfg = load_config(tiny)
    g = make_grid(cfg)
    assert g.heights_m == (0.03, 0.06) and g.gaits == ("rolling",) and g.seeds == 6
    g = make_grid(cfg, heights="0.5h:1.5h:0.25h", seeds=2)
    assert g.heights_m == (0.03, 0.045, 0.06, 0.075, 0.09) and g.seeds == 2
    assert make_grid(cfg, heights="1h,0.06,1h").heights_m == (0.06,)  # duplicates dropped
    assert make_grid(cfg, gaits="rolling,rolling").gaits == ("rolling",)
    specs = make_grid(cfg, heights="1h", seeds=3).specs(cfg.hash())
    assert [s.seed for s in specs] == [0, 1, 2]
    assert len({s.trial_id for s in specs}) == 3
    with pytest.raises(SweepInputError, match="seeds"):
        make_grid(cfg, seeds=0)


def test_paper_config_grid():
    cfg = load_config(ROOT / "configs" / "paper.toml")
    g = make_grid(cfg, check_available=False)
    h = cfg.h_m
    assert g.heights_m == pytest.approx((h, 2 * h, 3 * h))
    assert g.gaits == ("rolling", "whole_body", "rear_body") and g.seeds == 3
    assert g.size == 27
    assert cfg.hash() == load_config(None).hash()  # [sweep] is not physics


def test_check_out_accepts_new_and_empty_folders(tmp_path):
    check_out(tmp_path / "new", "abc")
    check_out(tmp_path, "abc")
    (tmp_path / "file").write_text("x")
    with pytest.raises(SweepInputError, match="a file"):
        check_out(tmp_path / "file", "abc")
