"""The newcomer's path: --engine where the MuJoCo workflow needs it and a config mismatch
said in words, --version, gait names and heights as people write them, trial --set, the
sweep summary at 80 columns with its energies named, energy_saving_frac against a failed
baseline.  In-process (``cricket_batch.cli.main``), no physics but one 0.3 s trial."""

from __future__ import annotations

import json
import math
import types
from pathlib import Path

import pandas as pd
import pytest

from cricket_batch.model.config import load_config, parse_height


def run(args, capsys) -> tuple[int, str, str]:
    from cricket_batch.cli import main

    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code or 0
    out, err = capsys.readouterr()
    return code, out, err


def one_line_error(code: int, err: str) -> str:
    assert code == 2, err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in err, err
    return lines[0]


def test_version(capsys):
    from cricket_batch import __version__

    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.strip() == f"cricket-batch {__version__}"


# ----------------------------------------------------------------- gait names and heights
@pytest.mark.parametrize(
    ("written", "name"),
    [
        ("whole-body", "whole_body"),
        ("Whole_Body", "whole_body"),
        ("rear body", "rear_body"),
        ("REAR-BODY", "rear_body"),
        (" rolling ", "rolling"),
    ],
)
def test_gait_names_as_the_docs_write_them_are_accepted(written, name):
    from cricket_batch.cli.trials import _gait_list
    from cricket_batch.control.registry import gait_name

    assert gait_name(written) == name
    assert _gait_list(f"rolling,{written}") == f"rolling,{name}"


@pytest.mark.parametrize(
    ("written", "hint"),
    [("wholebody", "whole_body"), ("rear_bdy", "rear_body"), ("rollin", "rolling"), ("walk", None)],
)
@pytest.mark.parametrize("command", ["trial", "sweep"])
def test_an_unknown_gait_is_one_line_with_the_nearest_name(
    written, hint, command, capsys, tmp_path
):
    opt = "--gait" if command == "trial" else "--gaits"
    code, _, err = run([command, opt, written, "--out", tmp_path / "o"], capsys)
    line = one_line_error(code, err)
    assert f"'{written}'" in line and "choose rolling, whole_body, rear_body" in line
    assert (f"did you mean {hint}?" in line) if hint else ("did you mean" not in line)
    assert not (tmp_path / "o").exists()


@pytest.mark.parametrize(
    ("text", "metres"),
    [("2H", 0.12), ("2h", 0.12), (" 2.5H ", 0.15), ("0.12M", 0.12), ("0.12m", 0.12)],
)
def test_heights_in_either_case(text, metres):
    assert parse_height(text, 0.06) == pytest.approx(metres)


# ----------------------------------------------------------------------------- trial --set
@pytest.mark.parametrize(
    ("item", "says"),
    [
        ("world.ground_friction=0.5,0.7", "a trial takes one value"),
        ("world.nope=1", "unknown config key 'world.nope'"),
        ("world.ground_friction", "expected KEY=V1,V2"),
        ("sweep.seeds=2", "cannot be swept"),
    ],
)
def test_trial_set_refuses_in_one_line(item, says, capsys, tmp_path):
    code, _, err = run(["trial", "--set", item, "--out", tmp_path / "o"], capsys)
    assert says in one_line_error(code, err)
    assert not (tmp_path / "o").exists()


def test_trial_set_changes_the_trial(capsys, tmp_path):
    out = tmp_path / "t"
    args = ["trial", "--height", "1H", "--out", out, "--set", "world.ground_friction=0.5"]
    code, stdout, err = run([*args, "--set", "trial.max_duration_s=0.3"], capsys)
    assert code == 0, err
    row = pd.read_parquet(out / "trials.parquet").iloc[0]
    assert row.ground_friction == pytest.approx(0.5) and row.duration_s <= 0.31
    assert row.step_label == "1h" and "J (whole trial)" in stdout
    _, help_text, _ = run(["trial", "--help"], capsys)
    assert "whole trial" in help_text and "--set" in help_text


# ------------------------------------------------- --engine and the mismatch said in words
def _sweep_of(folder: Path, cfg, fake_sweep) -> None:
    """A simulated-free sweep folder whose trials claim ``cfg`` (hash and manifest)."""
    fake_sweep(folder, chash=cfg.model_hash())
    (folder / "manifest.json").write_text(
        json.dumps({"config": cfg.model_dump(mode="json"), "config_hash": cfg.hash()})
    )


def _with(cfg, section: str, **values):
    part = getattr(cfg, section).model_copy(update=values)
    return cfg.model_copy(update={section: part})


DIFFERENT = {  # how the sweep's config differs -> what the error says
    "engine": (
        lambda c: _with(c, "sim", engine="mujoco"),
        "was run on mujoco, this config is pybullet; pass --engine mujoco",
    ),
    "terrain": (
        lambda c: _with(c, "world", ground_friction=0.5),
        "world.ground_friction = 0.5 there, 0.9 here",
    ),
    "motor": (
        lambda c: _with(c, "motors", kp_nm_per_rad=400.0),
        "motors.kp_nm_per_rad = 400.0 there, 500.0 here",
    ),
}


@pytest.mark.parametrize("how", sorted(DIFFERENT))
def test_build_table_says_in_words_what_differs(how, fake_sweep, capsys, tmp_path):
    change, says = DIFFERENT[how]
    theirs = change(load_config())
    _sweep_of(tmp_path / "sw", theirs, fake_sweep)
    table = tmp_path / "t.parquet"
    code, _, err = run(["build-table", "--sweep", tmp_path / "sw", "--out", table], capsys)
    line = one_line_error(code, err)
    assert says in line and theirs.model_hash() not in line
    assert not table.exists()


def test_the_mujoco_workflow_goes_through_build_table_and_lookup(fake_sweep, capsys, tmp_path):
    mj = _with(load_config(), "sim", engine="mujoco")
    _sweep_of(tmp_path / "sw", mj, fake_sweep)
    table = tmp_path / "t.parquet"
    args = ["build-table", "--sweep", tmp_path / "sw", "--out", table, "--engine", "mujoco"]
    code, out, err = run(args, capsys)
    assert code == 0, err
    assert "T_rb = rear-body energy_gait_mean_j" in out  # which energy each threshold is
    code, _, err = run(["lookup", "--table", table, "--height", "2H"], capsys)
    assert "pass --engine mujoco" in one_line_error(code, err)
    code, out, err = run(
        ["lookup", "--table", table, "--height", "2H", "--engine", "mujoco"], capsys
    )
    assert code == 0, err
    assert "(whole-body, whole trial)" in out and "(rear-body, gait phase)" in out


# a table keeps its bytes (its transition trials their ids): what its metadata tells
TABLE_SAYS = {
    "engine": "the table was measured on mujoco, this config is pybullet; pass --engine mujoco",
    "terrain": "measured on another terrain (world.ground_friction 0.5 -> 0.9)",
    "motor": "measured with another robot, motor, gait or sim setting",
}


@pytest.mark.parametrize("how", sorted(DIFFERENT))
def test_lookup_says_in_words_what_differs(how, fake_sweep, capsys, tmp_path):
    from cricket_batch.study.table import build_table, load_sweep_rows, write_table

    change, says = DIFFERENT[how][0], TABLE_SAYS[how]
    theirs = change(load_config())
    _sweep_of(tmp_path / "sw", theirs, fake_sweep)
    table = tmp_path / "t.parquet"
    rows, chash = load_sweep_rows([tmp_path / "sw"])
    write_table(table, build_table(rows, theirs.h_m), chash, theirs.h_m, theirs)
    code, _, err = run(["lookup", "--table", table, "--height", "2h"], capsys)
    assert says in one_line_error(code, err)


# ------------------------------------------------------------------- the sweep's summary
def _summary_res(n_axes: int):
    rows = []
    for gait in ("rolling", "whole_body", "rear_body"):
        for k in (1.0, 2.0, 3.5):
            for ok in (True, False):
                rows.append(
                    dict(
                        gait=gait, step_height_m=0.06 * k, step_label=f"{k:g}h", seed=int(ok),
                        success=ok, failure_reason=None if ok else "stuck",
                        energy_total_j=123.456 * k,
                        **{"world.ground_friction": 0.9, "motors.track.speed_limit_rad_s": 12.0},
                    )
                )  # fmt: skip
    keys = ["world.ground_friction", "motors.track.speed_limit_rad_s"][:n_axes]
    res = types.SimpleNamespace(
        table=pd.DataFrame(rows), manifest={"config_hash": "abafadbf91fb935d"}
    )
    return res, types.SimpleNamespace(axes=[(k, (0.9,)) for k in keys])


@pytest.mark.parametrize("n_axes", [0, 1, 2])
@pytest.mark.parametrize("columns", [80, 120])
def test_the_sweep_summary_keeps_every_column_whole(n_axes, columns, capsys, monkeypatch):
    from cricket_batch.cli.trials import _print_summary

    monkeypatch.setenv("COLUMNS", str(columns))
    res, grid = _summary_res(n_axes)
    _print_summary(res, grid, Path("/tmp/some/sweep"))
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert all(len(line) <= columns for line in lines), out
    head = next(line for line in lines if line.startswith("gait"))
    assert head.split()[-5:] == ["ok", "err", "J", "ok", "J"] or {"ok", "err"} <= set(head.split())
    data = [line.split() for line in lines if line.startswith(("rolling", "whole_body", "rear"))]
    assert len(data) == 9
    for cells in data:  # trials 2, ok 1, err 0, the energies whole
        assert cells[-5:-2] == ["2", "1", "0"], cells
        assert all(c.replace(".", "").isdigit() for c in cells[-2:]), cells
    assert "whole trial" in " ".join(out.split())


# ------------------------------------------------------------ energy_saving_frac
@pytest.mark.parametrize(
    ("baseline_success", "saving"),
    [(True, 0.5), (False, None), (None, None), ("missing", None)],
)
def test_energy_saving_only_against_a_baseline_that_climbed(baseline_success, saving):
    from cricket_batch.study.transitions import merge_baseline

    rows = [
        dict(gait="transition", step_height_m=0.12, seed=0, success=True, energy_total_j=50.0,
             duration_s=10.0, failure_reason=None, trial_id="t")
    ]  # fmt: skip
    if baseline_success != "missing":
        rows.append(
            dict(gait="rolling", step_height_m=0.12, seed=0, success=baseline_success,
                 energy_total_j=100.0, duration_s=5.0, failure_reason=None, trial_id="r")
        )  # fmt: skip
    merged = merge_baseline(pd.DataFrame(rows))
    got = merged.energy_saving_frac.iloc[0]
    if saving is None:
        assert math.isnan(got)
    else:
        assert got == pytest.approx(saving)
