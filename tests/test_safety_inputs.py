"""No silent wrong result, no hang, no traceback: non-finite measurements, bare heights,
--set types, absurd tables, sample rates, grid sizes, config files that loop or nest, URDFs
MuJoCo cannot use, sweeps whose every trial errored, SIGTERM at start.  Each is one line
and exit 2 (130 for a signal), or an error row naming the problem."""

from __future__ import annotations

import json
import math
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pandas as pd
import pytest

from cricket_batch.io import write_parquet
from cricket_batch.model.config import ConfigError, load_config, parse_height_for
from cricket_batch.model.overrides import parse_set

ROOT = Path(__file__).resolve().parent.parent


def _main(argv, capsys) -> tuple[int, str]:
    from cricket_batch.cli import main

    try:
        main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code or 0, capsys.readouterr().err
    return 0, capsys.readouterr().err


def _one_line(code: int, err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error:"), (code, err)
    for w in words:
        assert w.lower() in lines[0].lower(), (w, lines[0])


@pytest.fixture(scope="module")
def cfg():
    return load_config(None)


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("tiny")
    urdf = d / "cricket.urdf"
    shutil.copy(load_config(None).urdf_path, urdf)
    path = d / "tiny.toml"
    path.write_text(
        'extends = "cricket:default"\n'
        f'[robot]\nurdf = "{urdf}"\n'
        "[trial]\nmax_duration_s = 1.0\n[sim]\nsettle_s = 0.05\n"
        '[sweep]\nheights = ["1h"]\ngaits = ["rolling"]\nseeds = 1\n'
    )
    return path


# --------------------------------------------------------------------------- non-finite
@pytest.mark.parametrize("value", [math.inf, -math.inf, math.nan])
@pytest.mark.parametrize("where", ["energy_total_j", "energy_heat_j", "energies"])
def test_a_non_finite_energy_is_no_result(value, where):
    from cricket_batch.study.trial import NonFiniteMeasurement, check_finite

    measured = {"energy_total_j": 1.0, "energy_heat_j": 0.5, "energies": {"energy_fl_j": 1.0}}
    if where == "energies":
        measured["energies"]["energy_fl_j"] = value
        name = "energy_fl_j"
    else:
        measured[where] = value
        name = where
    with pytest.raises(NonFiniteMeasurement, match=name):
        check_finite(measured)
    check_finite({"energy_total_j": 1.0, "energies": {"energy_fl_j": 0.0}})


@pytest.mark.filterwarnings("ignore:divide by zero:RuntimeWarning")  # made so on purpose
def test_a_trial_with_an_infinite_energy_is_an_error_row(tiny):
    from cricket_batch.model.overrides import apply_overrides
    from cricket_batch.study.executors import TrialSpec, run_one
    from cricket_batch.study.row import is_error

    cfg = apply_overrides(load_config(tiny), [("motors.leg.kt_nm_per_a", 1e-300)])
    oc = run_one(cfg, cfg.hash(), TrialSpec("t", "rolling", cfg.h_m, 0))
    reason = oc.row["failure_reason"]
    assert is_error(reason) and "NonFiniteMeasurement" in reason and "_j is" in reason
    assert not oc.row["success"] and oc.series is None


# --------------------------------------------------------------------------- heights
@pytest.mark.parametrize("text", ["1", "0.6", "2", "3.5", "1e1", " 4 "])
def test_a_bare_number_above_the_robots_reach_is_refused_with_a_hint(cfg, text):
    with pytest.raises(ValueError, match=r"no unit.*reach.*h.*m if you mean metres"):
        parse_height_for(cfg, text)


@pytest.mark.parametrize(
    ("text", "metres"), [("0.12", 0.12), ("0.5", 0.5), ("1h", 0.06), ("1m", 1.0), ("0.6m", 0.6)]
)
def test_units_and_small_bare_metres_are_taken(cfg, text, metres):
    assert parse_height_for(cfg, text) == pytest.approx(metres)


@pytest.mark.parametrize("argv", [["trial", "--height", "1"], ["sweep", "--heights", "1h,2"]])
def test_the_commands_refuse_a_bare_height_above_reach(tmp_path, capsys, argv):
    code, err = _main([*argv, "--out", tmp_path / "o"], capsys)
    _one_line(code, err, "no unit", "reach")
    assert not (tmp_path / "o").exists()


# --------------------------------------------------------------------------- --set types
@pytest.mark.parametrize(
    "item",
    [
        "world.ground_friction=true",
        'world.ground_friction="0.5"',
        "world.step_friction='0.9'",
        "sim.dt_s=false",
        "mujoco.block_samples=3.0",
        "trial.max_duration_s=0.5,true",
    ],
)
def test_set_values_of_the_wrong_type_are_refused_not_converted(cfg, item):
    with pytest.raises(ConfigError, match="not converted"):
        parse_set(cfg, [item])


@pytest.mark.parametrize(
    ("item", "value"),
    [
        ("world.ground_friction=1", 1.0),
        ("sim.engine=mujoco", "mujoco"),
        ("seeds.payload_kg=0", 0.0),
    ],
)
def test_set_values_of_the_right_type_are_taken(cfg, item, value):
    ((_, values),) = parse_set(cfg, [item])
    assert values == (value,) and type(values[0]) is type(value)


# --------------------------------------------------------------------------- tables
def _table():
    from cricket_batch.study.table import build_table

    recs = [
        dict(
            trial_id=f"{g}{k}",
            gait=g,
            step_height_m=0.06 * k,
            seed=0,
            success=True,
            energy_total_j=100.0 + k,
            energy_gait_j=50.0 + k,
            duration_s=10.0,
        )
        for g in ("rolling", "whole_body", "rear_body")
        for k in (1, 2)
    ]
    return build_table(pd.DataFrame(recs), 0.06)


@pytest.mark.parametrize(
    ("gait", "col", "value", "match"),
    [
        ("whole_body", "gait", "walking", "unknown gait"),
        ("rear_body", "gait", "whole-body", "unknown gait"),
        ("whole_body", "energy_mean_j", 0.0, "> 0"),
        ("rear_body", "energy_gait_mean_j", 0.0, "> 0"),
        ("whole_body", "energy_mean_j", 1e308, "within"),
        ("rear_body", "energy_gait_mean_j", 1e308, "within"),
        ("rolling", "energy_mean_j", 1e12, "within"),
        ("whole_body", "energy_mean_j", math.inf, "within"),
    ],
)
def test_a_table_with_unknown_gaits_or_absurd_thresholds_is_refused(gait, col, value, match):
    from cricket_batch.study.table import TableError, check_table, table_meta

    t = _table()
    check_table(t, table_meta("h", 0.06))
    i = t.index[t["gait"] == gait][0]
    t[col] = t[col].astype(object)
    t.loc[i, col] = value
    with pytest.raises(TableError, match=match):
        check_table(t, table_meta("h", 0.06))


def _errored_sweep(folder: Path, how: str) -> None:
    chash = load_config().model_hash()
    base = dict(gait="whole_body", step_height_m=0.06, step_height_h=1.0, seed=0)
    if how == "all-errored":
        recs = [
            dict(trial_id=f"t{i}", **base, success=False, failure_reason="error: X") for i in (0, 1)
        ]
    else:  # finished, with an infinite energy (rows written before energies were checked)
        recs = [
            dict(
                trial_id=f"t{i}",
                **base,
                success=True,
                failure_reason=None,
                energy_total_j=math.inf,
                energy_gait_j=math.inf,
                duration_s=10.0,
            )  # fmt: skip
            for i in (0, 1)
        ]
    folder.mkdir()
    write_parquet(folder / "trials.parquet", pd.DataFrame(recs), {"config_hash": chash})


@pytest.mark.parametrize("how", ["all-errored", "infinite-energy"])
def test_build_table_on_a_sweep_of_no_results_is_one_line(tmp_path, capsys, how):
    _errored_sweep(tmp_path / "s", how)
    out = tmp_path / "t.parquet"
    code, err = _main(["build-table", "--sweep", tmp_path / "s", "--out", out], capsys)
    _one_line(code, err)
    assert not out.exists() and not out.with_suffix(".csv").exists()


@pytest.mark.parametrize("errored", ["rolling", "transition", "whole_body", "rear_body"])
def test_transitions_merge_when_every_trial_of_a_kind_errored(errored):
    from cricket_batch.study.decision import add_decisions
    from cricket_batch.study.transitions import merge_baseline

    recs = []
    for gait in ("transition", "rolling", "whole_body", "rear_body"):
        for h in (0.06, 0.12):
            r = dict(trial_id=f"{gait}{h}", gait=gait, step_height_m=h, seed=0)
            if gait == errored:
                r.update(success=False, failure_reason="error: RuntimeError: x")
            else:
                r.update(success=True, failure_reason=None, energy_total_j=100.0, duration_s=9.0)
                if gait == "transition":
                    r.update(switched=True, switch_gait="whole_body")
            recs.append(r)
    rows = pd.DataFrame.from_records(recs)
    merged = merge_baseline(rows)
    assert len(merged) == 2 and "energy_saving_frac" in merged
    add_decisions(merged)


# --------------------------------------------------------------------------- hangs
@pytest.mark.parametrize(
    ("item", "match"),
    [
        ("sim.sample_rate_hz=1e-9", "one sample every"),
        ("sim.sample_rate_hz=0.01", "one sample every"),
        ("mujoco.block_samples=10000000", "block_samples"),
        ("world.ground_friction=" + "[" * 5000 + "]" * 5000, "nested too deep"),
    ],
)
def test_settings_that_would_hang_are_refused(cfg, item, match):
    with pytest.raises(ConfigError, match=match):
        parse_set(cfg, [item])


def test_a_config_file_whose_sample_period_passes_the_time_limit_is_refused(tmp_path):
    path = tmp_path / "slow.toml"
    path.write_text('extends = "cricket:default"\n[sim]\nsample_rate_hz = 1e-9\n')
    with pytest.raises(ConfigError, match="one sample every"):
        load_config(path)


@pytest.mark.parametrize("argv", [["sweep"], ["run-transition", "--table", "t.parquet"]])
def test_a_cross_product_past_the_limit_is_refused_before_it_is_made(tmp_path, capsys, argv):
    sets = [
        "--set", "world.ground_friction=" + ",".join(f"{0.001 * (i + 1):.3f}" for i in range(1000)),
        "--set", "world.step_distance_m=" + ",".join(f"{0.1 + 0.001 * i:.3f}" for i in range(100)),
        "--set", "world.step_depth_m=" + ",".join(f"{1.0 + 0.001 * i:.3f}" for i in range(100)),
    ]  # fmt: skip
    t0 = time.perf_counter()
    code, err = _main([*argv, "--heights", "1h", *sets, "--out", tmp_path / "o"], capsys)
    assert time.perf_counter() - t0 < 20
    if argv[0] == "sweep":
        _one_line(code, err, "10000000 trials", "limit")
    else:  # the table is checked first: no table here
        _one_line(code, err)


@pytest.mark.parametrize("how", ["self", "pair", "extends-self"])
def test_extends_through_a_loop_of_links_is_one_line(tmp_path, how):
    a = tmp_path / "a.toml"
    if how == "self":
        (tmp_path / "b.toml").symlink_to(tmp_path / "b.toml")
    elif how == "pair":
        (tmp_path / "b.toml").symlink_to(tmp_path / "c.toml")
        (tmp_path / "c.toml").symlink_to(tmp_path / "b.toml")
    a.write_text('extends = "b.toml"\n' if how != "extends-self" else 'extends = "a.toml"\n')
    with pytest.raises(ConfigError):
        load_config(a)


@pytest.mark.parametrize(
    "body",
    ["x = " + "[" * 5000 + "]" * 5000 + "\n", "x = " + "{a = " * 3000 + "1" + "}" * 3000 + "\n"],
    ids=["array", "table"],
)
def test_a_config_nested_5000_deep_is_one_line(tmp_path, capsys, body):
    path = tmp_path / "deep.toml"
    path.write_text(body)
    with pytest.raises(ConfigError):
        load_config(path)
    code, err = _main(["sweep", "--config", path, "--out", tmp_path / "o"], capsys)
    _one_line(code, err)


URDFS = {
    "garbage": "garbage<",
    "no-pods": '<?xml version="1.0"?>\n<robot name="x"><link name="body"/></robot>\n',
    "rollers": None,  # the roller track model's URDF
}


@pytest.mark.parametrize("engine", ["mujoco", "pybullet"])
@pytest.mark.parametrize("case", sorted(URDFS))
def test_a_urdf_the_engine_cannot_use_is_one_line(tmp_path, capsys, case, engine):
    if case == "rollers":
        if engine == "pybullet":
            pytest.skip("PyBullet runs the roller track model")
        config = ROOT / "configs" / "track_rollers4.toml"
    else:
        urdf = tmp_path / "robot.urdf"
        urdf.write_text(URDFS[case])
        config = tmp_path / "robot.toml"
        config.write_text(f'extends = "cricket:default"\n[robot]\nurdf = "{urdf}"\n')
    out = tmp_path / "t"
    code, err = _main(["trial", "--config", config, "--engine", engine, "--out", out], capsys)
    lines = [ln for ln in err.splitlines() if ln.startswith("error:")]
    assert code == 2 and len(lines) == 1 and "Traceback" not in err, err
    assert not (out / "trials.parquet").exists()


@pytest.mark.parametrize("delay_s", [0.3, 0.8, 1.5])
def test_sigterm_in_the_first_seconds_is_one_line(tmp_path, delay_s):
    env = {k: v for k, v in os.environ.items() if not k.startswith("CRICKET_")}
    cmd = [sys.executable, "-m", "cricket_batch.cli", "sweep", "--heights", "1h", "--gaits",
           "rolling", "--seeds", "1", "--out", str(tmp_path / "o")]  # fmt: skip
    p = subprocess.Popen(cmd, cwd=ROOT, env=env, stderr=subprocess.PIPE, text=True)
    time.sleep(delay_s)
    p.send_signal(signal.SIGTERM)
    _, err = p.communicate(timeout=120)
    assert "Traceback" not in err, err
    if p.returncode == -signal.SIGTERM:  # before Python ran the handler's installation
        assert err == ""
        return
    # 130; or ended by SIGINT, which a shell shows as 130 too (Python does so when the
    # interrupt came inside an import: its unhandled-interrupt flag)
    assert p.returncode in (130, -signal.SIGINT), (p.returncode, err)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and ("interrupted" in lines[0] or "aborted" in lines[0]), err


def test_manifest_as_a_pipe_is_never_opened(tmp_path):
    from cricket_batch.study.sweep import SweepInputError, check_out

    os.mkfifo(tmp_path / "manifest.json")
    with pytest.raises(SweepInputError, match="manifest.json"):
        check_out(tmp_path, "h")
    json.dumps({})  # (the pipe was not opened: a read would block here)
