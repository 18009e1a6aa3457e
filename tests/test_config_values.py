"""Every number of a config, and `extends`: NaN, infinities and signs that make no sense
are refused with one line naming the key; `extends = "cricket:default"` is the packaged
default; a relative `extends` is read from the folder of the file that has it, and a
missing one is named with the path it came from."""

from __future__ import annotations

import json
import math
import subprocess
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from cricket_batch.model.config import ConfigError, load_config

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = load_config()
TREE = DEFAULT.model_dump(mode="json")


def _leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield from _leaves(v, (*path, i))
    elif isinstance(node, int | float) and not isinstance(node, bool):
        yield path


NUMBERS = sorted(_leaves(TREE), key=str)
# numbers whose sign is free (D-H offsets and angles, poses, a shoulder height, pitches)
SIGNED = {
    ("robot", "shoulder_z_m"),
    ("gait", "land_pitch_deg"),
    ("gait", "front_retract_pitch_deg"),
}
SIGNED_PREFIX = {("robot", "dh"), ("robot", "home_front_rad"), ("robot", "home_rear_rad")}


def _signed(path) -> bool:
    return path in SIGNED or path[:2] in SIGNED_PREFIX


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return (
            "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) else repr(v)
        )
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return (
            "{" + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items() if x is not None) + "}"
        )
    raise TypeError(v)


def _toml(tree: dict) -> str:
    """A whole config as TOML (tables for sections, inline tables below them)."""
    lines = []

    def table(name, node):
        plain = {k: v for k, v in node.items() if not isinstance(v, dict) and v is not None}
        subs = {k: v for k, v in node.items() if isinstance(v, dict)}
        if name:
            lines.append(f"[{name}]")
        lines.extend(f"{k} = {_toml_value(v)}" for k, v in plain.items())
        for k, v in subs.items():
            table(f"{name}.{k}" if name else k, v)

    table("", tree)
    return "\n".join(lines) + "\n"


def _with(path, value) -> dict:
    tree = json.loads(json.dumps(TREE))
    node = tree
    for k in path[:-1]:
        node = node[k]
    node[path[-1]] = value
    return tree


def _key(path) -> str:
    return ".".join(str(p) for p in path)


def test_the_default_config_written_back_loads_the_same(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text(_toml(TREE))
    assert load_config(p).model_hash() == DEFAULT.model_hash()


@pytest.mark.parametrize("path", NUMBERS, ids=_key)
def test_no_number_of_a_config_may_be_nan_or_infinite(tmp_path, path):
    for value in (math.nan, math.inf, -math.inf):
        p = tmp_path / "c.toml"
        p.write_text(_toml(_with(path, value)))
        with pytest.raises(ConfigError) as exc:
            load_config(p)
        msg = str(exc.value)
        assert "\n" not in msg and str(path[0]) in msg, (path, msg)


@given(
    st.sampled_from([p for p in NUMBERS if not _signed(p)]),
    st.one_of(st.floats(max_value=-1e-9, allow_infinity=False), st.integers(max_value=-1)),
)
def test_a_negative_number_is_refused_where_a_sign_makes_no_sense(tmp_path_factory, path, value):
    p = tmp_path_factory.mktemp("c") / "c.toml"
    p.write_text(_toml(_with(path, value)))
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    assert "\n" not in str(exc.value)


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('extends = "cricket:default"\n', None),
        ('extends = "cricket:paper"\n', None),
        ('extends = "cricket:nope"\n', ["cricket:nope", "cricket:default"]),
        ('extends = "default.toml"\n', ["extends", "default.toml", "folder of", "cricket:default"]),
        ('extends = "../nope/default.toml"\n', ["extends", "nope", "cricket:default"]),
        ("extends = 3\n", ["extends"]),
        ('extends = ""\n', ["extends"]),
        ('extends = "c.toml"\n', ["circular"]),
    ],
)
def test_extends(tmp_path, text, words):
    p = tmp_path / "own" / "c.toml"
    p.parent.mkdir()
    p.write_text(text + "\n[world]\nground_friction = 0.7\n")
    if words is None:
        assert load_config(p).world.ground_friction == 0.7
        return
    with pytest.raises(ConfigError) as exc:
        load_config(p)
    msg = str(exc.value)
    assert "\n" not in msg
    for w in words:
        assert w in msg, (w, msg)
    if "default.toml" in text and "nope" not in text:
        assert str(p.parent / "default.toml") in msg  # the path it looked for


def test_a_relative_extends_is_read_from_the_folder_of_its_file(tmp_path):
    base = tmp_path / "base.toml"
    base.write_text('extends = "cricket:default"\n[world]\nground_friction = 0.5\n')
    (tmp_path / "sub").mkdir()
    child = tmp_path / "sub" / "child.toml"
    child.write_text('extends = "../base.toml"\n[seeds]\npayload_kg = 0.1\n')
    cfg = load_config(child)
    assert cfg.world.ground_friction == 0.5 and cfg.seeds.payload_kg == 0.1


@pytest.mark.parametrize(
    "value", ["nan", "inf", "-inf", "-0.9", "0"], ids=["nan", "inf", "-inf", "neg", "zero"]
)
def test_the_cli_refuses_a_bad_config_number_in_one_line(tmp_path, cricket_exe, value):
    p = tmp_path / "c.toml"
    p.write_text(f'extends = "cricket:default"\n[world]\nground_friction = {value}\n')
    out = tmp_path / "out"
    r = subprocess.run(
        [str(cricket_exe), "trial", "--config", str(p), "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert r.returncode == 2, r.stderr
    lines = r.stderr.splitlines()
    assert len(lines) == 1 and "world.ground_friction" in lines[0], r.stderr
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "h_text"), [("20h", "(20h)"), ("1.5", "(25h)"), ("0.9:1.2:0.1", "h)")]
)
def test_absurd_heights_are_named_in_metres_and_h(text, h_text):
    from cricket_batch.model.config import parse_heights

    with pytest.raises(ValueError) as exc:
        parse_heights(text, 0.06, 1.0)
    msg = str(exc.value)
    assert " m (" in msg and h_text in msg and "limit 1.0 m, 16.67h" in msg


def test_hash_is_kept_per_config_until_a_file_it_reads_changes(cfg, tmp_path):
    """A config's hash is computed once and kept with the object; an edited URDF (the
    same config object, its file's bytes changed) gives the new bytes' hash."""
    import os
    import shutil

    urdf = tmp_path / "robot.urdf"
    shutil.copy(cfg.urdf_path, urdf)
    c = cfg.model_copy(update={"robot": cfg.robot.model_copy(update={"urdf": str(urdf)})})
    first = c.hash()
    assert c.hash() == first == c._hash()
    urdf.write_text(urdf.read_text() + "\n<!-- edited -->\n")
    st = urdf.stat()
    os.utime(urdf, ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert c.hash() != first
    assert c.hash() == c._hash()
