"""One identity: a trial is named by its effective config (``--set`` applied), the bytes
of the files it reads and the code's revision; rows, manifests and tables say which
config and engine ran; a threshold table never pools configs; ``[robot]`` agrees with
the URDF; the row schema version is checked on read."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from cricket_batch.io import read_parquet_meta, write_parquet
from cricket_batch.model import identity
from cricket_batch.model.config import ConfigError, load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.model.urdfcheck import check_robot_urdf
from cricket_batch.study.executors import Outcome, failure_row
from cricket_batch.study.row import SCHEMA_VERSION, SchemaError, identify, read_rows, trial_id
from cricket_batch.study.sweep import Grid, SweepInputError, check_out, run_sweep
from cricket_batch.study.table import TableError, load_sweep_rows, rows_config

CRICKET = [str(Path(sys.executable).parent / "cricket")]
ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture()
def own_urdf(tmp_path) -> tuple[Path, Path]:
    """A config that reads its own copy of the URDF (path, config path)."""
    urdf = tmp_path / "robot.urdf"
    shutil.copy(load_config(None).urdf_path, urdf)
    cfg = tmp_path / "own.toml"
    cfg.write_text(f'extends = "cricket:default"\n[robot]\nurdf = "{urdf}"\n')
    return urdf, cfg


# ------------------------------------------------------------------ the hash rule
def test_default_ids_are_those_of_before():
    """The rule keeps the hashes it had: the default config's on PyBullet since its
    physics revision 2 (rule 3: the track traction per physics step; abafadbf91fb935d
    before), on MuJoCo since the default config's 1 ms physics (`mujoco.physics_substeps
    = 2`, a value off the key's declared default, so hashed; 794840cbefe43d62 before).
    Change these only with a new hash version, an engine's revision or a default
    config's value."""
    cfg = load_config(None)
    mj = apply_overrides(cfg, [("sim.engine", "mujoco")])
    assert cfg.model_hash() == "c5cdcdd6a394ad53"
    assert mj.model_hash() == "c68fd78140c1dd0c"
    # the key's declared default (one physics step per control step) is the old hash
    one = apply_overrides(mj, [("mujoco.physics_substeps", 1)])
    assert one.model_hash() == "794840cbefe43d62"


def test_an_engine_revision_is_hashed_on_its_engine_only():
    cfg = load_config(None)
    assert identity.hash_payload(cfg)["engine_revision"] == identity.ENGINE_REVISIONS["pybullet"]
    mj = apply_overrides(cfg, [("sim.engine", "mujoco")])
    assert "engine_revision" not in identity.hash_payload(mj)
    assert "pybullet" not in identity.hash_payload(mj)


def test_a_key_added_later_is_hashed_only_away_from_its_default():
    cfg = load_config(None)
    assert "robot.link_friction" not in identity.HASH_V1_KEYS
    assert "link_friction" not in identity.hash_payload(cfg)["robot"]
    moved = apply_overrides(cfg, [("robot.link_friction", 0.7)])
    assert identity.hash_payload(moved)["robot"]["link_friction"] == 0.7
    assert moved.model_hash() != cfg.model_hash()
    # a key of hash version 1 is hashed at any value, its default too
    assert "ground_friction" in identity.hash_payload(cfg)["world"]
    # the section of an engine that does not run is not hashed; speed-only keys never
    assert "mujoco" not in identity.hash_payload(cfg)
    fast = apply_overrides(cfg, [("mujoco.block_samples", 3), ("sim.engine", "mujoco")])
    mj = apply_overrides(cfg, [("sim.engine", "mujoco")])
    assert fast.model_hash() == mj.model_hash()


# ------------------------------------------------------------------ the files read
def test_editing_the_urdf_gives_a_new_trial_id(own_urdf):
    urdf, path = own_urdf
    cfg = load_config(path)
    before = identify(cfg, "rolling", 0.06, 0).trial_id
    assert identify(load_config(path), "rolling", 0.06, 0).trial_id == before
    urdf.write_text(urdf.read_text().replace('<mass value="6"/>', '<mass value="6.5"/>'))
    assert identify(load_config(path), "rolling", 0.06, 0).trial_id != before


def test_set_robot_urdf_names_the_files_bytes_not_its_path(own_urdf, tmp_path):
    urdf, _ = own_urdf
    cfg = load_config(None)
    point = (("robot.urdf", str(urdf)),)
    g = Grid((0.06,), ("rolling",), 1, (("robot.urdf", (str(urdf),)),))
    first = g.specs(cfg.hash(), cfg)[0].trial_id
    assert first == identify(cfg, "rolling", 0.06, 0, point).trial_id
    urdf.write_text(urdf.read_text() + "<!-- edited -->\n")
    assert g.specs(cfg.hash(), cfg)[0].trial_id != first


def test_the_meshes_a_urdf_names_are_read(tmp_path):
    mesh = tmp_path / "pod.stl"
    mesh.write_bytes(b"solid a\nendsolid a\n")
    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        '<robot><link name="x"><visual><geometry><mesh filename="pod.stl"/>'
        "</geometry></visual></link></robot>"
    )
    cfg = apply_overrides(load_config(None), [("robot.urdf", str(urdf))])
    assert identity.files_read(cfg) == [urdf, tmp_path / "pod.stl"]
    before = cfg.model_hash()
    mesh.write_bytes(b"solid b\nendsolid b\n")
    assert cfg.model_hash() != before


# ------------------------------------------------------------------ [robot] vs the URDF
@pytest.mark.parametrize(
    "key, value, named",
    [
        ("robot.body_mass_kg", 1e-6, "robot.body_mass_kg"),
        ("robot.track_height_m", 0.03, "robot.track_height_m"),
        ("robot.track_mass_kg", 2.0, "robot.track_mass_kg"),
        ("robot.shoulder_x_m", 0.25, "robot.shoulder_x_m"),
    ],
)
def test_robot_numbers_are_checked_against_the_urdf(key, value, named):
    cfg = load_config(None)
    check_robot_urdf(cfg)  # the shipped config and URDF agree
    with pytest.raises(ConfigError, match=named) as exc:
        check_robot_urdf(apply_overrides(cfg, [(key, value)]))
    assert "\n" not in str(exc.value)


def test_a_sweep_with_a_robot_key_the_urdf_contradicts_is_refused(tmp_path):
    out = tmp_path / "s"
    r = subprocess.run(
        [
            *CRICKET,
            "sweep",
            "--heights",
            "1h",
            "--out",
            str(out),
            "--quiet",
            "--set",
            "robot.body_mass_kg=1e-6",
        ],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert r.returncode == 2, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert "robot.body_mass_kg" in r.stderr and "URDF" in r.stderr
    assert not out.exists()


# ------------------------------------------------------------------ engine in metadata
class _NoPhysics:
    """An executor that runs nothing: every trial is an error row (no series)."""

    name = "fake"

    def run(self, cfg, config_hash, specs):
        for s in specs:
            yield Outcome(s, failure_row(cfg, config_hash, s, "error: X: fake"), None, None)


def test_a_mujoco_sweep_says_mujoco(tmp_path):
    cfg = apply_overrides(load_config(None), [("sim.engine", "mujoco")])
    grid = Grid((0.06,), ("rolling",), 1)
    res = run_sweep(cfg, grid, tmp_path / "s", executor=_NoPhysics())
    meta = read_parquet_meta(tmp_path / "s" / "trials.parquet")
    assert "mujoco" in meta["engine"] and "pybullet" not in meta["engine"]
    man = json.loads((tmp_path / "s" / "manifest.json").read_text())
    assert man["engines"] == ["mujoco"]
    assert "mujoco" in man["versions"]["engine"] and "pybullet" not in man["versions"]["engine"]
    assert res.table["config_hash"].tolist() == [cfg.hash()]


def test_rows_of_a_set_point_carry_its_effective_config_hash(tmp_path):
    cfg = load_config(None)
    grid = Grid((0.06,), ("rolling",), 1, (("world.ground_friction", (0.5, 0.9)),))
    res = run_sweep(cfg, grid, tmp_path / "s", executor=_NoPhysics())
    by_mu = dict(zip(res.table["world.ground_friction"], res.table["config_hash"], strict=True))
    assert by_mu[0.9] == cfg.hash()
    assert by_mu[0.5] == apply_overrides(cfg, [("world.ground_friction", 0.5)]).hash()
    assert by_mu[0.5] != cfg.hash()
    man = json.loads((tmp_path / "s" / "manifest.json").read_text())
    assert {p["config_hash"] for p in man["points"]} == set(by_mu.values())


# ------------------------------------------------------------------ no pooling
def _rows(**extra) -> pd.DataFrame:
    base = dict(
        gait=["whole_body"] * 2,
        step_height_m=[0.06] * 2,
        success=[True] * 2,
        energy_total_j=[214.5, 172.5],
        duration_s=[10.0, 10.0],
        config_hash=["a", "b"],
        engine=["pybullet", "pybullet"],
    )
    base.update(extra)
    return pd.DataFrame(base)


def test_build_table_refuses_a_mix_of_engines():
    rows = _rows(engine=["pybullet", "mujoco"], **{"sim.engine": ["pybullet", "mujoco"]})
    with pytest.raises(TableError, match="several engines"):
        rows_config(rows, load_config(None))


def test_build_table_keeps_terrains_apart():
    cfg = load_config(None)
    wet = apply_overrides(cfg, [("world.ground_friction", 0.5)])
    # two terrains, each of its own config: allowed, the table's config is cfg's terrain
    rows = _rows(config_hash=[wet.hash(), cfg.hash()], **{"world.ground_friction": [0.5, 0.9]})
    assert rows_config(rows, cfg).model_hash() == cfg.model_hash()
    # a terrain's rows of another config are refused, naming it
    rows = _rows(**{"world.ground_friction": [100.0, 0.9]})
    with pytest.raises(TableError, match="not of this config .*world.ground_friction"):
        rows_config(rows, cfg)
    rows = _rows(**{"world.step_friction": [0.3, None]}, config_hash=["a", "a"])
    # two terrains (the other rows' value is the config's own, filled by the sweep)
    with pytest.raises(TableError, match="not of this config"):
        rows_config(rows, cfg)
    # any other world key still makes one table per value
    rows = _rows(**{"world.step_distance_m": [0.1, 0.2]})
    with pytest.raises(TableError, match="several terrains .*world.step_distance_m"):
        rows_config(rows, cfg)


def test_build_table_refuses_rows_of_several_robots():
    rows = _rows(**{"robot.urdf": ["a.urdf", "b.urdf"]})
    with pytest.raises(TableError, match="several configs .*robot.urdf"):
        rows_config(rows, load_config(None))


def test_build_table_of_one_set_point_records_that_config():
    cfg = load_config(None)
    wet = apply_overrides(cfg, [("world.ground_friction", 0.5)])
    rows = _rows(config_hash=[wet.hash()] * 2, **{"world.ground_friction": [0.5, 0.5]})
    eff = rows_config(rows, cfg)
    assert eff.model_hash() == wet.model_hash() and eff.world.ground_friction == 0.5


def test_build_table_cli_refuses_pooled_engines(tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    cfg = load_config(None)
    rows = _rows(engine=["pybullet", "mujoco"], **{"sim.engine": ["pybullet", "mujoco"]})
    rows["trial_id"], rows["seed"] = ["t1", "t2"], [0, 0]
    write_parquet(
        folder / "trials.parquet",
        rows,
        {"config_hash": cfg.model_hash(), "schema_version": str(SCHEMA_VERSION)},
    )
    r = subprocess.run(
        [*CRICKET, "build-table", "--sweep", str(folder), "--out", str(tmp_path / "t.parquet")],
        capture_output=True,
        text=True,
        cwd=ROOT,
    )
    assert r.returncode == 2 and "several engines" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    assert not (tmp_path / "t.parquet").exists()


# ------------------------------------------------------------------ schema version
def test_the_row_schema_version_is_checked_on_read(tmp_path):
    folder = tmp_path / "s"
    folder.mkdir()
    rows = _rows()
    write_parquet(folder / "trials.parquet", rows, {"config_hash": "x", "schema_version": "0"})
    with pytest.raises(SchemaError, match="schema version 0"):
        read_rows(folder / "trials.parquet")
    with pytest.raises(TableError, match="schema version 0"):
        load_sweep_rows([folder])
    (folder / "manifest.json").write_text(json.dumps({"config_hash": "x", "schema_version": 0}))
    with pytest.raises(SweepInputError, match="schema version 0"):
        check_out(folder, "x")


def test_trial_id_holds_the_gaits_revision():
    assert trial_id("h", "rolling", 0.06, 0) != trial_id("h", "whole_body", 0.06, 0)
