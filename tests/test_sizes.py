"""The package's parts stay small, and the gaits' names stay with the gaits.

No file in cricket_batch over 600 lines, no function over 80, no class over 400 (counted
from its first line, decorators included, to its last); the walking gaits' names appear
only in their own modules (control/gait*.py) and the registry: everything else reads
the registry's entries.
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parents[1] / "cricket_batch"
MAX_FILE_LINES = 600
MAX_FUNCTION_LINES = 80
MAX_CLASS_LINES = 400
GAIT_NAMES = ("whole_body", "rear_body")
# files being split on another branch: allowed their present length, no more; a file
# here that is back within the limit fails test_waivers_still_needed (drop it then)
WAIVED_FILE_LINES: dict[str, int] = {}


def _sources() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def _rel(path: Path) -> str:
    try:
        return path.relative_to(PACKAGE).as_posix()
    except ValueError:
        return path.as_posix()


def _span(node: ast.AST) -> int:
    first = min([node.lineno] + [d.lineno for d in getattr(node, "decorator_list", [])])
    return node.end_lineno - first + 1


def too_long(path: Path) -> list[str]:
    """What in ``path`` is over its limit, one line each (empty if nothing)."""
    text = path.read_text(encoding="utf-8")
    out = []
    n = len(text.splitlines())
    limit = max(MAX_FILE_LINES, WAIVED_FILE_LINES.get(_rel(path), 0))
    if n > limit:
        out.append(f"{path}: {n} lines (at most {limit})")
    for node in ast.walk(ast.parse(text, filename=str(path))):
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            limit, what = MAX_FUNCTION_LINES, "function"
        elif isinstance(node, ast.ClassDef):
            limit, what = MAX_CLASS_LINES, "class"
        else:
            continue
        if _span(node) > limit:
            out.append(f"{path}:{node.lineno}: {what} {node.name} has {_span(node)} lines "
                       f"(at most {limit})")  # fmt: skip
    return out


def gait_mentions(path: Path) -> list[str]:
    """The lines of ``path`` that name a walking gait, unless it is a gait's own module
    or the registry."""
    rel = _rel(path)
    if rel == "control/registry.py" or (rel.startswith("control/gait") and rel.count("/") == 1):
        return []
    return [
        f"{rel}:{i}: {line.strip()}"
        for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1)
        if any(name in line for name in GAIT_NAMES)
    ]


def test_the_package_is_there():
    assert len(_sources()) > 50


def test_no_part_too_long():
    bad = [msg for p in _sources() for msg in too_long(p)]
    assert not bad, "\n".join(bad)


def test_waivers_still_needed():
    done = [
        rel
        for rel in WAIVED_FILE_LINES
        if len((PACKAGE / rel).read_text(encoding="utf-8").splitlines()) <= MAX_FILE_LINES
    ]
    assert not done, f"within {MAX_FILE_LINES} lines now, drop from WAIVED_FILE_LINES: {done}"


def test_gait_names_only_with_the_gaits():
    bad = [msg for p in _sources() for msg in gait_mentions(p)]
    assert not bad, "\n".join(bad)


@pytest.mark.parametrize(
    ("body", "found"),
    [
        ("x = 1\n" * (MAX_FILE_LINES + 1), "lines (at most"),
        ("def f():\n" + "    x = 1\n" * MAX_FUNCTION_LINES, "function f"),
        ("class C:\n" + "    x = 1\n" * MAX_CLASS_LINES, "class C"),
        ("@dec\ndef g():\n" + "    x = 1\n" * (MAX_FUNCTION_LINES - 1), "function g"),
    ],
)
def test_the_size_check_can_fail(tmp_path, body, found):
    p = tmp_path / "big.py"
    p.write_text(body, encoding="utf-8")
    assert any(found in msg for msg in too_long(p))


def test_a_short_part_passes(tmp_path):
    p = tmp_path / "small.py"
    p.write_text("def f():\n" + "    x = 1\n" * (MAX_FUNCTION_LINES - 1), encoding="utf-8")
    assert too_long(p) == []


def test_the_gait_name_check_can_fail(tmp_path, monkeypatch):
    pkg = tmp_path / "cricket_batch"
    (pkg / "control").mkdir(parents=True)
    (pkg / "report").mkdir()
    for rel in ("control/gaits.py", "control/registry.py", "report/x.py"):
        (pkg / rel).write_text('G = "rear_body"\n', encoding="utf-8")
    monkeypatch.setattr(sys.modules[__name__], "PACKAGE", pkg)
    assert gait_mentions(pkg / "control" / "gaits.py") == []
    assert gait_mentions(pkg / "control" / "registry.py") == []
    assert gait_mentions(pkg / "report" / "x.py") == ['report/x.py:1: G = "rear_body"']
