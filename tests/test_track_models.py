"""The rollers track model (see urdf/cricket/TRACK_MODELS.md) loads and drives forward."""

from __future__ import annotations

from pathlib import Path

import pytest

from cricket_batch.engine import Contact
from cricket_batch.model.config import load_config
from cricket_batch.robot.robot import RollerTracks, make_tracks
from cricket_batch.study.trial import run_trial, setup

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
    sim, tracks = _tracks(cfg)
    assert tracks.dc
    return sim, tracks, cfg


def _tracks(cfg):
    """A set-up trial's PyBullet client and its TractionTracks."""
    from cricket_batch.robot.robot import TractionTracks

    sim, robot, world, _ = setup(cfg, cfg.h_m, 0)
    tracks = make_tracks(robot, world.surface_friction)
    assert isinstance(tracks, TractionTracks)
    return sim, tracks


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
    from cricket_batch.model.config import ConfigError

    bad = tmp_path / "dc.toml"
    bad.write_text(
        f'extends = "{ROOT / "configs" / "default.toml"}"\n[motors.track]\ndrive = "dc_motor"\n'
    )
    with pytest.raises(ConfigError, match="supply_voltage_v"):
        load_config(bad)


# ------------------------------------------------- Janosi-Hanamoto shear traction (option)
def _shear_tracks(k_m: float = 0.002, lmin_m: float = 0.01):
    base = load_config(None)
    track = base.track.model_copy(update={"shear_modulus_m": k_m, "min_patch_length_m": lmin_m})
    return _tracks(base.model_copy(update={"track": track}))


def _contact(body: int, link: int, normal, pos):
    """A contact of the robot's link 0 with ``link`` of ``body``, 10 N of normal force."""
    return Contact(body, 0, link, pos, normal, 10.0)


def test_shear_factor_matches_janosi_hanamoto_by_hand():
    import math

    k, lmin = 0.002, 0.01
    sim, tr = _shear_tracks(k, lmin)
    try:
        t = (1.0, 0.0, 0.0)  # belt direction
        up = (0.0, 0.0, 1.0)
        # pod 0: two contacts with body 7, same normal, 0.05 m apart along the belt
        # (patch 0.05 + lmin); pod 1: one contact on an edge (patch lmin); v_belt 0.2 m/s
        c1 = _contact(7, -1, up, (0.10, 0.0, 0.0))
        c2 = _contact(7, -1, up, (0.15, 0.0, 0.0))
        c3 = _contact(8, 2, (1.0, 0.0, 0.0), (0.30, 0.0, 0.1))
        pending = [
            (0, 0, 9.0, -0.1, *t, c1.position_m, c1),  # slip 0.1 m/s: i = 0.5
            (0, 0, 9.0, -0.1, *t, c2.position_m, c2),
            (1, 0, 9.0, -0.2, *t, c3.position_m, c3),  # slip 0 m/s: i = 0
        ]
        got = tr._shear_factors(pending, [0.2, 0.2, 0.0, 0.0])

        def phi(x):
            return 1.0 - (1.0 - math.exp(-x)) / x if x > 0 else 0.0

        x = 0.5 * (0.05 + lmin) / k
        assert got[0] == pytest.approx(phi(x), rel=1e-12)
        assert got[1] == got[0]
        assert got[2] == pytest.approx(0.0, abs=1e-12)
        # a braked belt keeps its elements in the patch: full friction
        braked = tr._shear_factors(pending[:1], [0.0, 0.0, 0.0, 0.0])
        assert braked[0] == pytest.approx(1.0, abs=1e-8)
        # a short patch develops less traction than a long one at the same slip ratio
        edge = tr._shear_factors([(1, 0, 9.0, -0.1, *t, c3.position_m, c3)], [0.0, 0.2, 0.0, 0.0])
        assert edge[0] == pytest.approx(phi(0.5 * lmin / k), rel=1e-12) and edge[0] < got[0]
    finally:
        sim.close()


def test_shear_off_by_default_and_refused_with_a_dc_drive(tmp_path):
    from cricket_batch.model.config import ConfigError

    assert load_config(None).track.shear_modulus_m == 0.0
    bad = tmp_path / "shear_dc.toml"
    bad.write_text(
        f'extends = "{ROOT / "configs" / "default.toml"}"\n[track]\nshear_modulus_m = 0.002\n'
        '[motors.track]\ndrive = "dc_motor"\nsupply_voltage_v = 12.0\n'
    )
    with pytest.raises(ConfigError, match="shear_modulus_m"):
        load_config(bad)


def test_shear_traction_rolls_a_short_trial():
    base = load_config(None)
    track = base.track.model_copy(update={"shear_modulus_m": 0.002})
    trial = base.trial.model_copy(update={"max_duration_s": 1.0})
    cfg = base.model_copy(update={"track": track, "trial": trial})
    row = run_trial(cfg, "rolling", cfg.h_m, 0).row
    assert row["final_x_m"] > 0.12 and row["energy_tracks_j"] > 0.0


def test_shear_factor_is_a_share_rising_with_slip_and_patch():
    from hypothesis import example, given
    from hypothesis import strategies as st

    sim, tr = _shear_tracks(0.002, 0.01)
    up, t = (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)

    def factor(slip, spread):
        a = _contact(7, -1, up, (0.0, 0.0, 0.0))
        b = _contact(7, -1, up, (spread, 0.0, 0.0))
        pend = [
            (0, 0, 1.0, slip - 0.2, *t, a.position_m, a),
            (0, 0, 1.0, slip - 0.2, *t, b.position_m, b),
        ]
        return tr._shear_factors(pend, [0.2, 0.0, 0.0, 0.0])[0]

    @given(
        st.floats(0.0, 0.4),
        st.floats(0.0, 0.4),
        st.floats(0.0, 0.2),
        st.floats(0.0, 0.2),
    )
    @example(7.3138e-08, 0.25, 0.0, 7.3138e-08)  # once failed: X ~ 2e-6 cancelled to noise
    def check(s1, s2, l1, l2):
        (s1, s2), (l1, l2) = sorted((s1, s2)), sorted((l1, l2))
        f = factor(s1, l1)
        assert 0.0 <= f < 1.0
        assert factor(s2, l1) >= f - 1e-12  # more slip: more traction
        assert factor(s1, l2) >= f - 1e-12  # longer patch: more traction

    try:
        check()
    finally:
        sim.close()
