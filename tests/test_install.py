"""Install: pyproject's metadata (SPDX licence, Python >= 3.11, Ray only in extras) and the
Makefile's two stamps (base for `make reproduce`, [dev] with Ray for `make test`), checked
with `make -n` in a scratch copy, so nothing is installed."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())


def test_licence_is_an_spdx_string_and_setuptools_can_read_it():
    assert isinstance(PYPROJECT["project"]["license"], str)
    req = [r for r in PYPROJECT["build-system"]["requires"] if r.startswith("setuptools")]
    assert req == ["setuptools>=77"]  # the first setuptools that takes an SPDX string


def test_python_and_ray_requirements():
    assert PYPROJECT["project"]["requires-python"] == ">=3.11"
    deps = " ".join(PYPROJECT["project"]["dependencies"])
    assert "ray" not in deps  # the base install (make reproduce) has no Ray
    assert any(d.startswith("ray") for d in PYPROJECT["project"]["optional-dependencies"]["dev"])


def _make_n(folder: Path, target: str) -> str:
    r = subprocess.run(
        ["make", "-n", target], cwd=folder, capture_output=True, text=True, timeout=60
    )
    assert r.returncode == 0, r.stderr
    return r.stdout


@pytest.fixture
def scratch(tmp_path):
    if shutil.which("make") is None:
        pytest.skip("make is not installed")
    for f in ("Makefile", "pyproject.toml"):
        shutil.copy(ROOT / f, tmp_path / f)
    (tmp_path / ".venv" / "bin").mkdir(parents=True)
    return tmp_path


def _touch(path: Path, t: float) -> None:
    path.touch()
    os.utime(path, (t, t))


BASE_PIP = "pip install -q -e .\n"
DEV_PIP = "pip install -q -e '.[dev]'"


@pytest.mark.parametrize(
    ("stamps", "target", "base", "dev"),
    [
        # (stamps present and newer than pyproject.toml, target, base install?, dev install?)
        ((), "reproduce", True, False),
        ((), "test", True, True),
        ((), "install", True, False),
        ((), "lint", True, True),
        (("base",), "reproduce", False, False),
        (("base",), "test", False, True),
        (("base", "dev"), "test", False, False),
        (("base", "dev"), "reproduce", False, False),
        (("base", "dev", "stale"), "reproduce", True, False),
        (("base", "dev", "stale"), "test", True, True),
    ],
)
def test_make_installs_what_each_target_needs(scratch, stamps, target, base, dev):
    now = time.time()
    _touch(scratch / "pyproject.toml", now - 100)
    if "base" in stamps:
        _touch(scratch / ".venv" / ".installed-base", now - 50)
    if "dev" in stamps:
        _touch(scratch / ".venv" / ".installed-dev", now - 40)
    if "stale" in stamps:  # pyproject.toml edited after both installs
        _touch(scratch / "pyproject.toml", now)
    out = _make_n(scratch, target)
    assert (BASE_PIP in out) is base, out
    assert (DEV_PIP in out) is dev, out
    if target == "test":
        assert "CRICKET_REQUIRE_RAY=1" in out  # the Ray executor's test may not skip


def test_the_base_install_is_enough_for_reproduce_and_figures():
    """`make reproduce` runs on the base install: nothing it imports needs Ray or the
    developer tools (they are made unimportable here)."""
    code = (
        "import sys\n"
        "for m in ('ray', 'pytest', 'hypothesis', 'ruff'): sys.modules[m] = None\n"
        "import cricket_batch.cli.entry, cricket_batch.study.reproduce\n"
        "import cricket_batch.report.figures, cricket_batch.report.filmstrip\n"
        "from cricket_batch.study.executors import ray_available\n"
        "assert not ray_available()\n"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
