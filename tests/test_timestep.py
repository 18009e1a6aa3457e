"""The time step: physics steps of dt_s / n under the control period dt_s on both engines
(pybullet.traction_substeps, mujoco.physics_substeps), their meter reports, the study's
pairs and report, and the convergence of trials on both engines (urdf/cricket/README.md,
"Time step")."""

from __future__ import annotations

import math
import subprocess
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from cricket_batch.engine.mujoco_drives import substep_report as mj_substep_report
from cricket_batch.model.config import ConfigError, load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.robot.energy import EnergyMeter
from cricket_batch.robot.robot import substep_report
from cricket_batch.study.timestep import SUBSTEP_KEYS, compare, physics_substeps, settings
from cricket_batch.study.trial import run_trial

ROOT = Path(__file__).resolve().parent.parent


def _meter(n):
    return EnergyMeter([f"a{i}" for i in range(n)], [0.5] * n, [2.0] * n)


def test_substep_report_gives_the_meter_the_physics_steps_integrals():
    # three physics steps of 1 ms, two drives: torques and speeds by hand
    taus = [[2.0, -1.0], [-1.0, 3.0], [0.5, 0.0]]
    oms = [[4.0, 2.0], [4.0, -2.0], [4.0, 1.0]]
    fine, coarse = _meter(2), _meter(2)
    for t, w in zip(taus, oms, strict=True):
        fine.add(t, w, 0.001)
    t_eq, w_eq = substep_report(taus, oms)
    coarse.add(t_eq, w_eq, 0.003)
    # drive 0: positive power 8 + 0 + 2 = 10 W -> 0.01 J; tau^2 4 + 1 + 0.25 -> heat
    assert coarse.mech_j[0] == pytest.approx(0.010, rel=1e-12)
    assert coarse.heat_j[0] == pytest.approx(5.25 * 0.001 * 2.0 / 0.25, rel=1e-12)
    assert coarse.mech_j == pytest.approx(fine.mech_j, rel=1e-12)
    assert coarse.heat_j == pytest.approx(fine.heat_j, rel=1e-12)
    # a drive at zero torque throughout keeps the first speed
    assert substep_report([[0.0], [0.0]], [[3.0], [5.0]]) == ([0.0], [3.0])


def test_traction_substeps_is_validated():
    cfg = load_config()
    assert cfg.pybullet.traction_substeps == 2
    with pytest.raises(ConfigError, match="traction_substeps"):
        apply_overrides(cfg, (("pybullet.traction_substeps", 0),))


def test_the_mujoco_hash_ignores_the_pybullet_section():
    cfg = apply_overrides(load_config(), (("sim.engine", "mujoco"),))
    other = apply_overrides(cfg, (("pybullet.traction_substeps", 4),))
    assert cfg.hash() == other.hash()
    pb = load_config()
    assert pb.hash() != apply_overrides(pb, (("pybullet.traction_substeps", 4),)).hash()


def _energy(cfg, gait="rolling", height_h=1.0, **sets):
    cfg = apply_overrides(cfg, tuple(sets.items()))
    r = run_trial(cfg, gait, height_h * cfg.h_m, 0).row
    return r


@pytest.fixture(scope="module")
def short_roll():
    """1.5 s of rolling toward a 1h step on PyBullet (a time-out, at three settings)."""
    cfg = apply_overrides(load_config(), (("trial.max_duration_s", 1.5),))
    keys = {
        "default": {},
        "half": {"pybullet.traction_substeps": 4},
        "explicit": {"pybullet.traction_substeps": 1},
    }
    return {k: _energy(cfg, **{kk: v for kk, v in s.items()}) for k, s in keys.items()}


def test_pybullet_rolling_converges_at_the_default_step(short_roll):
    d, h = short_roll["default"], short_roll["half"]
    assert d["failure_reason"] == h["failure_reason"]
    assert abs(h["energy_total_j"] / d["energy_total_j"] - 1) <= 0.01


def test_explicit_traction_at_2_ms_chatters(short_roll):
    """The traction once per 2 ms step (the cause): its energy is far from the converged."""
    e, h = short_roll["explicit"], short_roll["half"]
    assert e["energy_tracks_j"] / h["energy_tracks_j"] - 1 > 0.05


def test_mujoco_substep_report_is_the_physics_steps_integrals_with_the_sign():
    taus = np.array([[2.0, -1.0, 0.0], [-1.0, -3.0, 0.0], [0.5, 0.0, 0.0]])
    oms = np.array([[4.0, 2.0, 3.0], [4.0, -2.0, 5.0], [4.0, 1.0, 6.0]])
    fine, coarse = _meter(3), _meter(3)
    for t, w in zip(taus, oms, strict=True):
        fine.add(t.tolist(), w.tolist(), 0.001)
    t_eq, w_eq = mj_substep_report(taus, oms)
    coarse.add(t_eq.tolist(), w_eq.tolist(), 0.003)
    assert coarse.mech_j == pytest.approx(fine.mech_j, rel=1e-12)
    assert coarse.heat_j == pytest.approx(fine.heat_j, rel=1e-12)
    assert t_eq[0] > 0 > t_eq[1]  # signed as the mean torque (the rear-load statics read it)
    assert t_eq[2] == 0.0 and w_eq[2] == 3.0  # no torque: the first speed


def test_mujoco_physics_substeps_is_validated_and_hashed_only_on_mujoco():
    cfg = load_config()
    assert cfg.mujoco.physics_substeps >= 1
    for bad in (0, 17, 1.5):
        with pytest.raises(ConfigError, match="physics_substeps"):
            apply_overrides(cfg, (("mujoco.physics_substeps", bad),))
    other = 3 if cfg.mujoco.physics_substeps != 3 else 4
    assert cfg.hash() == apply_overrides(cfg, (("mujoco.physics_substeps", other),)).hash()
    mj = apply_overrides(cfg, (("sim.engine", "mujoco"),))
    assert mj.hash() != apply_overrides(mj, (("mujoco.physics_substeps", other),)).hash()


def test_a_bad_physics_substeps_is_one_line_exit_2(cricket_exe, tmp_path):
    toml = tmp_path / "bad.toml"
    default = (ROOT / "configs" / "default.toml").as_posix()
    toml.write_text(f'extends = "{default}"\n\n[mujoco]\nphysics_substeps = 0\n')
    out = tmp_path / "out"
    res = subprocess.run(
        [str(cricket_exe), "trial", "--config", str(toml), "--out", str(out)],
        cwd=ROOT, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    lines = res.stderr.splitlines()
    assert len(lines) == 1 and "physics_substeps" in lines[0], res.stderr
    assert not out.exists()


def test_mujoco_substeps_step_the_physics_under_the_control_step():
    from cricket_batch.study.trial import setup

    cfg = apply_overrides(load_config(), (("sim.engine", "mujoco"), ("mujoco.physics_substeps", 4)))
    sim, robot, _world, _pert = setup(cfg, cfg.h_m, 0)
    try:
        assert sim.m.opt.timestep == pytest.approx(cfg.sim.dt_s / 4)
        t0 = float(sim.d.time)
        sim.step()
        assert sim.steps == 1
        assert float(sim.d.time) - t0 == pytest.approx(cfg.sim.dt_s)
        tau, _ = robot.servo_step()
        assert len(tau) == 16 and all(math.isfinite(t) for t in tau)
        assert sim.physics_substeps == 4  # blocks step 4 physics steps a step too
        # (tests/test_mujoco_blocks.py: blocks at 2 physics steps give the per-step trial)
    finally:
        sim.close()


def test_the_study_runs_default_half_before_and_nudged():
    cfg = load_config()
    for engine in SUBSTEP_KEYS:
        ecfg = apply_overrides(cfg, (("sim.engine", engine),))
        k = physics_substeps(ecfg, engine)
        runs = {name: (n, nudge) for name, n, nudge in settings(ecfg, engine)}
        assert runs["default"] == (k, 0.0) and runs["half"] == (2 * k, 0.0)
        assert runs["nudged"][0] == k and runs["nudged"][1] > 0
        assert ("before" in runs) == (k > 1)


def _rows():
    base = dict(engine="mujoco", gait="rolling", step_height_m=0.06, seed=0, dt_s=0.002,
                failure_reason=None, switched=None, switch_gait=None, duration_s=5.0)  # fmt: skip
    e = {"before": 60.0, "default": 50.0, "half": 50.4, "nudged": 51.0}
    rows = [dict(base, run=r, energy_total_j=v, success=True, physics_substeps=1, nudge_m=0.0,
                 physics_dt_s=0.001) for r, v in e.items()]  # fmt: skip
    rows.append(dict(rows[2], gait="whole_body", energy_total_j=110.0))  # half only
    rows.append(dict(rows[1], gait="whole_body", energy_total_j=100.0))
    rows.append(dict(rows[3], gait="whole_body", energy_total_j=103.0, success=False,
                     failure_reason="stuck"))  # fmt: skip
    return pd.DataFrame(rows)


def test_compare_pairs_the_runs():
    c = compare(_rows()).set_index(["gait", "pair"])
    assert c.loc[("rolling", "default/half"), "energy_change_frac"] == pytest.approx(0.008)
    assert c.loc[("rolling", "before/default"), "energy_change_frac"] == pytest.approx(-1 / 6)
    assert c.loc[("whole_body", "default/half"), "energy_change_frac"] == pytest.approx(0.1)
    assert bool(c.loc[("whole_body", "default/half"), "same_outcome"])
    assert not bool(c.loc[("whole_body", "default/nudged"), "same_outcome"])


def test_the_report_counts_and_splices(tmp_path):
    from cricket_batch.report.timestep import SECTION, figure, section, splice, summary

    s = summary(_rows()).set_index("pair")
    h = s.loc["default/half"]
    assert (h.trials, h.within_tolerance, h.within_tolerance_or_nudge) == (2, 1, 1)
    assert h.worst.startswith("whole_body") and h.max_abs_energy_change_frac == pytest.approx(0.1)
    assert s.loc["default/nudged"].outcome_changes == 1
    assert (h.means, h.means_within_tolerance) == (2, 1)  # per gait and height, over seeds
    assert h.worst_mean_change_frac == pytest.approx(0.1)
    lines = section(_rows(), 0.06, "gallery/timestep.png")
    assert lines[1] == SECTION and any("timestep.png" in x for x in lines)
    text = "# R\n\n## A\nx\n\n## Time step\nOLDTEXT\n\n## B\ny\n"
    new = splice(text, lines)
    assert "OLDTEXT" not in new and new.index("## A") < new.index(SECTION) < new.index("## B")
    assert splice("# R\n", lines).rstrip().endswith("gallery/timestep.png)")
    paths = figure(_rows(), tmp_path)
    assert paths[0].is_file() and paths[0].stat().st_size > 1000


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
@pytest.mark.parametrize("gait", ["rolling", "rear_body"])
def test_trials_converge_when_the_physics_step_is_halved(engine, gait):
    """The default physics step against half of it, the control period the same."""
    cfg = apply_overrides(load_config(), (("sim.engine", engine),))
    key = SUBSTEP_KEYS[engine]
    a = _energy(cfg, gait, 2.0)
    b = _energy(cfg, gait, 2.0, **{key: 2 * physics_substeps(cfg, engine)})
    assert a["success"] and b["success"]
    assert abs(b["energy_total_j"] / a["energy_total_j"] - 1) <= 0.01
    assert math.isclose(a["duration_s"], b["duration_s"], rel_tol=0.02)


def test_the_results_report_takes_the_study_or_keeps_its_section(tmp_path):
    """reproduce's report: the "Time step" section from results/timestep when the study
    is there; without it, the section the report already has (not a blank one)."""
    from cricket_batch.io import write_parquet
    from cricket_batch.report.results import results_markdown
    from cricket_batch.report.timestep import SECTION, existing_section
    from cricket_batch.study.row import file_meta

    cfg = load_config()
    empty = tmp_path / "results"
    empty.mkdir()
    bare = results_markdown(empty, cfg, None)
    assert "no time-step study" in bare.split(SECTION)[1]
    (empty / "timestep").mkdir()
    write_parquet(empty / "timestep" / "timestep.parquet", _rows(), file_meta(cfg.hash(), "mujoco"))
    report = tmp_path / "RESULTS.md"
    report.write_text(results_markdown(empty, cfg, report))
    made = existing_section(report.read_text())
    assert made and "| mujoco | rolling | 1h | 0 | climbs |" in "\n".join(made)
    (empty / "timestep" / "timestep.parquet").unlink()
    again = results_markdown(empty, cfg, report)
    assert existing_section(again) == made and again.count(SECTION) == 1
