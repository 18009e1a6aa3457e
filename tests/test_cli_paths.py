"""Every path argument of every command, whatever its form: empty, blank, a name or a
whole path too long for the system, not text, a file where a folder is expected (and the
reverse), under a file, missing, unicode.  Each bad form exits 2 with one line before
anything runs, and writes nothing; good unicode and trailing-slash paths work.  Also
`trial --gui` with a display that does not open."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cricket_batch.cli.common import PATH_OPTIONS, path_problem

EXE = Path(sys.executable).parent / "cricket"


@pytest.fixture(scope="module")
def inputs(tmp_path_factory, fake_sweep):
    d = tmp_path_factory.mktemp("inputs")
    fake_sweep(d / "sweep")
    r = subprocess.run(
        [str(EXE), "build-table", "--sweep", str(d / "sweep"), "--out", str(d / "t.parquet")],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    return d


# (command, base arguments, {path option: "in-file" | "in-folder" | "out-file" | "out-folder"})
COMMANDS = {
    "trial": (["trial"], {"--out": "out-folder", "--config": "in-file"}),
    "sweep": (["sweep", "--heights", "1h"], {"--out": "out-folder", "--config": "in-file"}),
    "build-table": (
        ["build-table", "--sweep", "{sweep}", "--out", "{tmp}/t.parquet"],
        {"--sweep": "in-folder", "--out": "out-file", "--config": "in-file"},
    ),
    "lookup": (
        ["lookup", "--table", "{table}", "--height", "1h"],
        {"--table": "in-file", "--config": "in-file"},
    ),
    "run-transition": (
        ["run-transition", "--table", "{table}", "--heights", "1h", "--out", "{tmp}/o"],
        {"--table": "in-file", "--out": "out-folder", "--config": "in-file"},
    ),
    "reproduce": (
        ["reproduce", "--out", "{tmp}/r"],
        {"--out": "out-folder", "--report": "out-file", "--config": "in-file"},
    ),
    "tune": (
        ["tune", "--gait", "rear_body", "--budget", "1"],
        {"--out": "out-folder", "--config": "in-file"},
    ),
    "figures": (
        ["figures", "--results", "{sweep}", "--out", "{tmp}/f", "--no-filmstrips"],
        {"--results": "in-folder", "--out": "out-folder", "--gallery": "out-folder"},
    ),
    "timestep": (
        ["timestep", "--engines", "mujoco", "--heights", "1h", "--seeds", "1"],
        {
            "--out": "out-folder",
            "--config": "in-file",
            "--report": "in-file",
            "--gallery": "out-folder",
        },
    ),
    "tuned": (
        ["tuned", "--heights", "1h", "--seeds", "1", "--transition-heights", "1h"],
        {
            "--tuned": "in-file",
            "--reuse": "in-folder",
            "--out": "out-folder",
            "--config": "in-file",
            "--report": "in-file",
            "--gallery": "out-folder",
        },
    ),
}
ANY = ["empty", "blank", "long_name", "long_path", "not_utf8", "under_a_file"]
FORMS = {
    "in-file": [*ANY, "missing", "missing_unicode", "a_folder"],
    "in-folder": [*ANY, "missing", "missing_unicode", "a_file"],
    "out-file": [*ANY, "a_folder", "a_file_not_parquet"],
    "out-folder": [*ANY, "a_file"],
}
CASES = [
    (cmd, opt, form)
    for cmd, (_, opts) in COMMANDS.items()
    for opt, role in opts.items()
    for form in FORMS[role]
]


def bad_value(form: str, tmp: Path) -> str:
    (tmp / "afile.txt").write_text("x")
    (tmp / "afolder").mkdir(exist_ok=True)
    return {
        "empty": "",
        "blank": "   ",
        "long_name": str(tmp / ("x" * 300)),
        "long_path": "/".join(["y" * 200] * 25),
        "not_utf8": str(tmp) + "/\udcff\udcfe",
        "under_a_file": str(tmp / "afile.txt" / "sub"),
        "missing": str(tmp / "no" / "such"),
        "missing_unicode": str(tmp / "Müller-数据" / "ü.toml"),
        "a_folder": str(tmp / "afolder"),
        "a_file": str(tmp / "afile.txt"),
        "a_file_not_parquet": str(tmp / "afile.txt"),
    }[form]


def tree(root: Path) -> set:
    return {(str(p.relative_to(root)), p.stat().st_size) for p in root.rglob("*")}


def run_cli(args, capsys):
    from cricket_batch.cli import main

    with pytest.raises(SystemExit) as exc:
        main(args)
    return exc.value.code, capsys.readouterr().err


@pytest.mark.parametrize(("cmd", "opt", "form"), CASES, ids=[f"{c}-{o}-{f}" for c, o, f in CASES])
def test_every_bad_path_is_one_line_and_writes_nothing(
    cmd, opt, form, inputs, tmp_path, capsys, monkeypatch
):
    monkeypatch.chdir(tmp_path)  # a relative default (results/...) would land here
    base, _ = COMMANDS[cmd]
    fill = {
        "sweep": str(inputs / "sweep"),
        "table": str(inputs / "t.parquet"),
        "tmp": str(tmp_path),
    }
    args = [a.format(**fill) for a in base]
    value = bad_value(form, tmp_path)
    if opt in args:
        args[args.index(opt) + 1] = value
    else:
        args += [opt, value]
    before, before_inputs = tree(tmp_path), tree(inputs)
    code, err = run_cli(args, capsys)
    assert code == 2, (args, err)
    lines = err.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert "Traceback" not in err
    assert tree(tmp_path) == before and tree(inputs) == before_inputs


@given(st.text(max_size=300))
@settings(max_examples=200)
def test_path_problem_never_raises_and_names_only_unusable_forms(value):
    problem = path_problem(value)
    if problem is None:
        assert value.strip() and "\0" not in value
        assert all(len(n.encode()) <= 255 for n in value.split("/"))
    else:
        assert "\n" not in problem


def test_every_path_option_of_every_command_is_checked():
    """Each option typed as a path, in every command's signature, is in PATH_OPTIONS."""
    import inspect
    import typing

    import cricket_batch.cli.entry  # noqa: F401 - registers every command
    from cricket_batch.cli.common import app

    seen = set()
    for cmd in app.registered_commands:
        sig = inspect.signature(cmd.callback, eval_str=True)
        for param in sig.parameters.values():
            ann = param.annotation
            if typing.get_origin(ann) is not typing.Annotated:
                continue
            base, *extra = typing.get_args(ann)
            if "Path" not in str(base):
                continue
            decls = [d for info in extra for d in (getattr(info, "param_decls", None) or ())]
            seen.add(decls[0] if decls else "--" + param.name.replace("_", "-"))
    assert seen and seen <= set(PATH_OPTIONS), seen - set(PATH_OPTIONS)


@pytest.mark.parametrize(
    "name",
    [
        "Müller-数据",
        pytest.param("with space", marks=pytest.mark.slow),
        pytest.param("trailing-slash/", marks=pytest.mark.slow),
        pytest.param("ü/nested/deeper/", marks=pytest.mark.slow),
    ],
)
def test_good_unicode_and_trailing_slash_paths_work(inputs, tmp_path, name):
    out = tmp_path / name
    table = str(out).rstrip("/") + "/t.parquet"
    r = subprocess.run(
        [str(EXE), "build-table", "--sweep", str(inputs / "sweep") + "/", "--out", table],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    assert Path(table).is_file()
    r = subprocess.run(
        [str(EXE), "lookup", "--table", table, "--height", "1.5h"], capture_output=True, text=True
    )
    assert r.returncode == 0 and "T_wb" in r.stdout, r.stderr


@pytest.mark.parametrize("display", ["", ":987", "unix:987", ":987.0"])
def test_gui_without_a_display_that_opens_is_one_line_exit_2(tmp_path, display):
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    if display:
        env["DISPLAY"] = display
    out = tmp_path / "t"
    r = subprocess.run(
        [str(EXE), "trial", "--gui", "--out", str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=60,
    )
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and "--gui" in lines[0] and "display" in lines[0].lower(), r.stderr
    assert r.stdout == "" and not out.exists()
