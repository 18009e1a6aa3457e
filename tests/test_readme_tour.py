"""The README's examples: every one names a real command and real options, and writes
under results/try/ only, never into what `make reproduce` wrote (a fast, static check);
and run in order after a stand-in `make reproduce` output, they succeed and leave that
output byte for byte unchanged (slow: real trials, a few of them)."""

from __future__ import annotations

import hashlib
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
EXE = Path(sys.executable).parent / "cricket"
README = (ROOT / "README.md").read_text()
PROTECTED = [
    "results/paper",
    "results/dense",
    "results/table.parquet",
    "results/table.csv",
    "results/transition",
    "results/RESULTS.md",
    "docs/RESULTS.md",
    "results/figures",
]
OUTPUT_OPTIONS = ("--out", "--report", "--gallery")


def quick_start() -> list[list[str]]:
    """The commands of the Quick start block, in order (`.venv/bin/cricket ...`)."""
    block = README.split("## Quick start", 1)[1].split("```", 2)[1]
    return [shlex.split(ln)[1:] for ln in block.splitlines() if ln.startswith(".venv/bin/cricket")]


def all_examples() -> list[list[str]]:
    """Every `cricket ...` command written anywhere in the README."""
    found = [shlex.split(m)[1:] for m in re.findall(r"`(cricket [^`]+)`", README)]
    for ln in README.splitlines():
        ln = ln.strip()
        if ln.startswith(("cricket ", ".venv/bin/cricket ")):
            found.append(shlex.split(ln.split("#", 1)[0])[1:])
    return found + quick_start()


def test_the_quick_start_is_a_whole_small_study():
    cmds = [c[0] for c in quick_start()]
    assert cmds[:2] == ["trial", "sweep"]
    assert {"build-table", "lookup", "run-transition", "figures"} <= set(cmds)


@pytest.mark.parametrize("args", all_examples(), ids=lambda a: " ".join(a)[:60])
def test_every_example_is_a_real_command_and_writes_under_results_try(args):
    from typer.main import get_command

    import cricket_batch.cli.entry  # noqa: F401 - registers the commands
    from cricket_batch.cli.common import PATH_OPTIONS, app

    group = get_command(app)
    assert args[0] in group.commands, args
    if args[0] == "reach":
        return
    cmd = group.commands[args[0]]
    cmd.make_context(args[0], list(args[1:]), resilient_parsing=True)  # options exist
    known = {o for p in cmd.params for o in [*p.opts, *getattr(p, "secondary_opts", [])]}
    for a in args[1:]:
        if a.startswith("--"):
            assert a.split("=")[0] in known, (a, args)
    for i, a in enumerate(args[:-1]):
        if a in PATH_OPTIONS:
            value = args[i + 1].rstrip("/")
            assert not any(value == p or value.startswith(p + "/") for p in PROTECTED), args
            if a in OUTPUT_OPTIONS or (a == "--out"):
                assert value.startswith("results/try/"), args


def _digest(root: Path) -> dict[str, str]:
    out = {}
    for p in PROTECTED:
        path = root / p
        files = [path] if path.is_file() else sorted(path.rglob("*")) if path.is_dir() else []
        for f in files:
            if f.is_file():
                out[str(f.relative_to(root))] = hashlib.sha256(f.read_bytes()).hexdigest()
    return out


@pytest.mark.slow
def test_the_quick_start_in_order_leaves_make_reproduce_output_unchanged(tmp_path):
    root = tmp_path / "repo"
    root.mkdir()
    for name in ("configs", "urdf"):
        os.symlink(ROOT / name, root / name)
    # a stand-in `make reproduce` output: whatever the tour might overwrite
    for p in PROTECTED:
        path = root / p
        if p.endswith((".parquet", ".csv", ".md")):
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_bytes(os.urandom(64))
        else:
            (path / "rows").mkdir(parents=True)
            (path / "rows" / "x.parquet").write_bytes(os.urandom(64))
            (path / "manifest.json").write_text('{"stand-in": true}')
    before = _digest(root)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CRICKET_", "RAY_"))}
    for args in quick_start():
        r = subprocess.run(
            [str(EXE), *args], cwd=root, capture_output=True, text=True, env=env, timeout=900
        )
        assert r.returncode == 0, (args, r.stdout[-2000:], r.stderr[-2000:])
        assert "Traceback" not in r.stderr
    assert _digest(root) == before
    assert (root / "results" / "try" / "table.parquet").is_file()
    assert any((root / "results" / "try" / "figures").glob("*.png"))
