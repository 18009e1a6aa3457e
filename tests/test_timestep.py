"""The time step: PyBullet's track traction at every physics step of dt_s / n under the
control period dt_s (pybullet.traction_substeps), its meter report, and the convergence of
trials on both engines (urdf/cricket/README.md, "Time step")."""

from __future__ import annotations

import math

import pytest

from cricket_batch.model.config import ConfigError, load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.robot.energy import EnergyMeter
from cricket_batch.robot.robot import substep_report
from cricket_batch.study.trial import run_trial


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
        "half": {"sim.dt_s": 0.001},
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


@pytest.mark.slow
@pytest.mark.parametrize("engine", ["pybullet", "mujoco"])
@pytest.mark.parametrize("gait", ["rolling", "rear_body"])
def test_trials_converge_when_the_step_is_halved(engine, gait):
    cfg = apply_overrides(load_config(), (("sim.engine", engine),))
    a = _energy(cfg, gait, 2.0)
    b = _energy(cfg, gait, 2.0, **{"sim.dt_s": cfg.sim.dt_s / 2})
    assert a["success"] and b["success"]
    assert abs(b["energy_total_j"] / a["energy_total_j"] - 1) <= 0.01
    assert math.isclose(a["duration_s"], b["duration_s"], rel_tol=0.02)
