"""The rollers track model (see urdf/cricket/TRACK_MODELS.md) loads and drives forward."""

from __future__ import annotations

from pathlib import Path

import pytest

from cricket_batch.config import load_config
from cricket_batch.robot import RollerTracks, make_tracks
from cricket_batch.trial import run_trial, setup

ROOT = Path(__file__).resolve().parent.parent


def test_rollers_urdf_loads_and_a_1s_rolling_trial_moves_forward():
    cfg = load_config(ROOT / "configs" / "track_rollers8.toml")
    assert cfg.urdf_path == (ROOT / "urdf" / "cricket" / "cricket_rollers8.urdf").resolve()
    sim, robot, world, _ = setup(cfg, cfg.h_m, 0)
    try:
        assert robot.track_model == "rollers"
        assert [len(r) for r in robot.rollers] == [8, 8, 8, 8]
        assert isinstance(make_tracks(robot, world.surface_friction), RollerTracks)
    finally:
        sim.close()

    short = cfg.model_copy(update={"trial": cfg.trial.model_copy(update={"max_duration_s": 1.0})})
    row = run_trial(short, "rolling", cfg.h_m, 0).row
    assert row["failure_reason"] == "timeout"  # ran its whole second
    # belt at 0.2 m/s for 1 s: well over half of that is made good on the flat
    assert row["final_x_m"] > 0.12
    assert row["energy_tracks_j"] > 0.0


# ---------------------------------------------------------------- DC-motor track drives
def _dc_tracks(voltage_v: float = 12.0, ra_ohm: float = 6.0, gear: float = 40.0):
    """TractionTracks with a DC-motor drive, built on the default model."""
    from cricket_batch.robot import TractionTracks

    base = load_config(None)
    drive = base.motors.track.model_copy(
        update={
            "drive": "dc_motor",
            "supply_voltage_v": voltage_v,
            "ra_ohm": ra_ohm,
            "gear_ratio": gear,
        }
    )
    cfg = base.model_copy(update={"motors": base.motors.model_copy(update={"track": drive})})
    sim, robot, world, _ = setup(cfg, cfg.h_m, 0)
    tracks = make_tracks(robot, world.surface_friction)
    assert isinstance(tracks, TractionTracks) and tracks.dc
    return sim, tracks, cfg


def _motor_line(cfg):
    """The drive, its joint-side Kt, sprocket radius, no-load belt speed, force per belt
    speed on the motor's line (kt^2 / (Ra r^2)) and the traction slip velocity."""
    drv = cfg.motors.track
    kt, r = drv.kt_joint_nm_per_a, drv.sprocket_radius_m
    v0 = drv.supply_voltage_v * r / kt
    kf = kt * kt / (drv.ra_ohm * r * r)
    return drv, kt, r, v0, kf, cfg.track.slip_velocity_m_s


def test_dc_drive_keeps_the_commanded_speed_under_a_light_load():
    sim, tr, _ = _dc_tracks()
    try:
        # one contact on pod 0, ground still (u = 0), capacity 20 N: at 0.2 m/s the
        # traction saturates at 20 N, far below what the motor gives there
        speeds = tr._dc_belt_speeds([0.2, 0.2, 0.0, 0.0], [(0, 0, 20.0, 0.0)])
        assert speeds == [0.2, 0.2, 0.0, 0.0]
    finally:
        sim.close()


def test_dc_drive_overloaded_lands_exactly_on_the_motor_line():
    sim, tr, cfg = _dc_tracks()
    try:
        drv, kt, r, v0, kf, s0 = _motor_line(cfg)
        cap = 500.0  # a contact that could take far more than the motor gives
        u = -0.19  # the pod's contact moves backward along the belt: slip = u + v
        (v,) = [tr._dc_belt_speeds([0.2, 0.0, 0.0, 0.0], [(0, 0, cap, u)])[0]]
        assert v < 0.2
        traction = cap * max(-1.0, min(1.0, (u + v) / s0))
        motor = min(tr.f_max, kf * (v0 - v))
        assert traction == pytest.approx(motor, rel=1e-9)
        # the meter's current is then the motor's: tau / kt = (V - kt w) / Ra
        tau, w = motor * r, v / r
        assert tau / kt == pytest.approx((drv.supply_voltage_v - kt * w) / drv.ra_ohm)
    finally:
        sim.close()


def test_dc_drive_backing_up_overloaded_lands_on_the_reverse_line():
    sim, tr, cfg = _dc_tracks()
    try:
        drv, kt, r, v0, kf, s0 = _motor_line(cfg)
        cap, u = 500.0, 0.09
        v = tr._dc_belt_speeds([-0.1, 0.0, 0.0, 0.0], [(0, 0, cap, u)])[0]
        assert v > -0.1
        traction = cap * max(-1.0, min(1.0, (u + v) / s0))
        assert traction == pytest.approx(max(-tr.f_max, -kf * (v0 + v)), rel=1e-9)
    finally:
        sim.close()


def test_dc_drive_needs_a_supply_voltage(tmp_path):
    from cricket_batch.config import ConfigError

    bad = tmp_path / "dc.toml"
    bad.write_text(
        f'extends = "{ROOT / "configs" / "default.toml"}"\n[motors.track]\ndrive = "dc_motor"\n'
    )
    with pytest.raises(ConfigError, match="supply_voltage_v"):
        load_config(bad)
