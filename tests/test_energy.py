"""The energy meter (paper eqs. 3-4): hand-computed cases, exact sums, split windows."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from cricket_batch.robot.energy import EnergyMeter, integrate
from cricket_batch.robot.robot import actuator_groups, actuator_names

NAMES = actuator_names()
GROUPS = actuator_groups()
N = len(NAMES)
TORQUE = st.floats(-50.0, 50.0, allow_nan=False, allow_infinity=False)
OMEGA = st.floats(-20.0, 20.0, allow_nan=False, allow_infinity=False)


def _meter(kt=1.5, ra=0.8, names=NAMES, groups=GROUPS) -> EnergyMeter:
    n = len(names)
    return EnergyMeter(
        names, [kt] * n if np.isscalar(kt) else kt, [ra] * n if np.isscalar(ra) else ra, groups
    )


def _run(meter, tau, omega, dt, steps):
    for _ in range(steps):
        meter.add(np.asarray(tau, dtype=float), np.asarray(omega, dtype=float), dt)


# --------------------------------------------------------------------------- hand cases
def test_stall_is_heat_only():
    # 2 N m held for 1 s (500 steps of 2 ms) at omega = 0: (2 / 0.5)^2 * 1.2 * 1 = 19.2 J
    m = EnergyMeter(["j"], [0.5], [1.2])
    _run(m, [2.0], [0.0], 0.002, 500)
    assert m.mech_j[0] == 0.0
    assert m.heat_j[0] == pytest.approx(19.2, rel=1e-12)
    assert m.total_j == pytest.approx(19.2, rel=1e-12)


def test_constant_power():
    # 3 N m at 4 rad/s for 2 s: mech = 3 * 4 * 2 = 24 J; heat = (3 / 0.25)^2 * 0.5 * 2 = 144 J
    m = EnergyMeter(["j"], [0.25], [0.5])
    _run(m, [3.0], [4.0], 0.01, 200)
    assert m.mech_j[0] == pytest.approx(24.0, rel=1e-12)
    assert m.heat_j[0] == pytest.approx(144.0, rel=1e-12)
    assert m.total_j == pytest.approx(168.0, rel=1e-12)


def test_negative_power_is_not_credited():
    # the load drives the motor backwards (tau * omega < 0): no mechanical energy comes
    # back, heat still accrues: (3 / 0.25)^2 * 0.5 * 2 = 144 J
    m = EnergyMeter(["j"], [0.25], [0.5])
    _run(m, [3.0], [-4.0], 0.01, 200)
    assert m.mech_j[0] == 0.0
    assert m.heat_j[0] == pytest.approx(144.0, rel=1e-12)
    # and a positive phase after it is not reduced by the negative one
    _run(m, [3.0], [4.0], 0.01, 200)
    assert m.mech_j[0] == pytest.approx(24.0, rel=1e-12)


def test_mixed_signs_per_joint():
    # four joints, one step of 0.5 s: (tau, omega) = (2, 3), (-2, 3), (-2, -3), (0, 5)
    m = EnergyMeter(
        ["a", "b", "c", "d"],
        [1.0, 2.0, 0.5, 1.0],
        [1.0, 1.0, 2.0, 3.0],
        {"ab": ["a", "b"], "cd": ["c", "d"]},
    )
    m.add(np.array([2.0, -2.0, -2.0, 0.0]), np.array([3.0, 3.0, -3.0, 5.0]), 0.5)
    np.testing.assert_allclose(m.mech_j, [3.0, 0.0, 3.0, 0.0], rtol=1e-15)
    # heat = (tau / kt)^2 ra dt: 4*1*.5, 1*1*.5, 16*2*.5, 0
    np.testing.assert_allclose(m.heat_j, [2.0, 0.5, 16.0, 0.0], rtol=1e-15)
    snap = m.snapshot()
    assert snap["energy_a_j"] == pytest.approx(5.0)
    assert snap["energy_b_j"] == pytest.approx(0.5)
    assert snap["energy_c_j"] == pytest.approx(19.0)
    assert snap["energy_d_j"] == 0.0
    assert snap["energy_ab_j"] == pytest.approx(5.5)
    assert snap["energy_cd_j"] == pytest.approx(19.0)
    assert snap["energy_mech_j"] == pytest.approx(6.0)
    assert snap["energy_heat_j"] == pytest.approx(18.5)
    assert snap["energy_total_j"] == pytest.approx(24.5)


def test_heat_uses_the_joint_side_torque_constant(cfg):
    """The meter's Kt is the joint-side constant Kt_motor * gear ratio (ideal gearbox)."""
    mot = cfg.motors.leg
    assert mot.kt_joint_nm_per_a == pytest.approx(mot.kt_nm_per_a * mot.gear_ratio)
    m = EnergyMeter(["j"], [mot.kt_joint_nm_per_a], [mot.ra_ohm])
    m.add(np.array([5.0]), np.array([0.0]), 1.0)
    current = 5.0 / (mot.kt_nm_per_a * mot.gear_ratio)
    assert m.heat_j[0] == pytest.approx(current**2 * mot.ra_ohm, rel=1e-12)


def test_reset_and_validation():
    m = EnergyMeter(["a", "b"], [1.0, 1.0], [1.0, 1.0])
    m.add(np.array([1.0, 2.0]), np.array([1.0, 1.0]), 1.0)
    assert m.total_j > 0
    m.reset()
    assert m.total_j == 0.0
    with pytest.raises(ValueError):
        EnergyMeter(["a", "b"], [1.0], [1.0, 1.0])
    with pytest.raises(ValueError):
        EnergyMeter(["a"], [0.0], [1.0])
    with pytest.raises(ValueError):
        EnergyMeter(["a"], [1.0], [-1.0])


# --------------------------------------------------------------------------- sums
def _traces(n_steps: int):
    return st.tuples(
        hnp.arrays(float, (n_steps, N), elements=TORQUE),
        hnp.arrays(float, (n_steps, N), elements=OMEGA),
    )


@given(data=st.integers(1, 30).flatmap(_traces), dt=st.floats(1e-4, 0.05, allow_nan=False))
def test_parts_sum_to_the_total_exactly(cfg, data, dt):
    tau, om = data
    mot = cfg.motors
    kt = [mot.leg.kt_joint_nm_per_a] * 16 + [mot.track.kt_joint_nm_per_a] * 4
    ra = [mot.leg.ra_ohm] * 16 + [mot.track.ra_ohm] * 4
    m = EnergyMeter(NAMES, kt, ra, GROUPS)
    for t, w in zip(tau, om, strict=True):
        m.add(t, w, dt)
    s = m.snapshot()
    total = s["energy_total_j"]
    tol = 1e-12 * max(1.0, abs(total))
    assert math.fsum(s[f"energy_{nm}_j"] for nm in NAMES) == pytest.approx(total, abs=tol)
    assert s["energy_front_j"] + s["energy_rear_j"] == pytest.approx(total, abs=tol)
    assert s["energy_joints_j"] + s["energy_tracks_j"] == pytest.approx(total, abs=tol)
    assert sum(s[f"energy_{leg}_j"] for leg in ("fl", "fr", "rl", "rr")) == pytest.approx(
        total, abs=tol
    )
    assert s["energy_mech_j"] + s["energy_heat_j"] == pytest.approx(total, abs=tol)
    assert m.total_j == pytest.approx(total, abs=tol)
    assert np.all(m.mech_j >= 0) and np.all(m.heat_j >= 0)


def test_groups_partition_the_actuators():
    assert sorted(GROUPS["front"] + GROUPS["rear"]) == sorted(NAMES)
    assert sorted(GROUPS["joints"] + GROUPS["tracks"]) == sorted(NAMES)
    assert sorted(sum((GROUPS[leg] for leg in ("fl", "fr", "rl", "rr")), [])) == sorted(NAMES)
    assert len(set(NAMES)) == N == 20


@given(
    data=st.integers(2, 40).flatmap(lambda n: st.tuples(st.just(n), _traces(n), st.integers(0, n))),
    dt=st.floats(1e-4, 0.05, allow_nan=False),
)
def test_split_window_equals_the_whole(data, dt):
    n, (tau, om), k = data
    whole, first, second = _meter(), _meter(), _meter()
    for i in range(n):
        whole.add(tau[i], om[i], dt)
        (first if i < k else second).add(tau[i], om[i], dt)
    for attr in ("mech_j", "heat_j"):
        a = getattr(first, attr) + getattr(second, attr)
        b = getattr(whole, attr)
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-300)
    assert first.total_j + second.total_j == pytest.approx(whole.total_j, rel=1e-9, abs=1e-300)


@given(
    trace=st.integers(1, 60).flatmap(
        lambda n: st.tuples(
            hnp.arrays(float, n, elements=TORQUE), hnp.arrays(float, n, elements=OMEGA)
        )
    ),
    dt=st.floats(1e-4, 0.05, allow_nan=False),
    kt=st.floats(0.01, 10.0, allow_nan=False),
    ra=st.floats(0.0, 5.0, allow_nan=False),
)
def test_reference_integral_agrees_with_the_meter(trace, dt, kt, ra):
    tau, om = trace
    m = EnergyMeter(["j"], [kt], [ra])
    for t, w in zip(tau, om, strict=True):
        m.add(np.array([t]), np.array([w]), dt)
    mech, heat = integrate(tau, om, dt, kt, ra)
    assert m.mech_j[0] == pytest.approx(mech, rel=1e-9, abs=1e-12)
    assert m.heat_j[0] == pytest.approx(heat, rel=1e-9, abs=1e-12)


def test_meter_does_not_modify_its_inputs():
    m = _meter()
    tau = np.linspace(-3, 3, N)
    om = np.linspace(2, -2, N)
    tau0, om0 = tau.copy(), om.copy()
    m.add(tau, om, 0.002)
    np.testing.assert_array_equal(tau, tau0)
    np.testing.assert_array_equal(om, om0)


def test_cost_of_transport_by_hand():
    from cricket_batch.robot.energy import GRAVITY_M_S2, cost_of_transport

    # 98.1 J to move 10 kg by 1 m: E / (m g d) = 98.1 / (10 * 9.81 * 1) = 1
    assert GRAVITY_M_S2 == 9.81
    assert cost_of_transport(98.1, 10.0, 1.0) == pytest.approx(1.0)
    assert cost_of_transport(32.1, 16.8, 0.18) == pytest.approx(32.1 / (16.8 * 9.81 * 0.18))
    for bad in ((1.0, 10.0, 0.0), (1.0, 0.0, 1.0), (math.nan, 10.0, 1.0), (1.0, 10.0, -1.0)):
        assert math.isnan(cost_of_transport(*bad))


@given(
    hnp.arrays(np.float64, (6, 5, 3), elements=st.floats(-50, 50)),
    hnp.arrays(np.float64, (6, 5, 3), elements=st.floats(-20, 20)),
    st.integers(0, 5),
)
def test_samples_of_a_block_equal_step_by_step_records(tau, omega, cut):
    """``integrate_samples`` gives, bit for bit, the energies that ``record`` at every step
    and a read at every sample give; ``set_totals`` keeps one sample's."""
    names = ["a", "b", "c"]
    kt, ra = [0.5, 0.7, 0.9], [1.0, 2.0, 0.0]
    one = EnergyMeter(names, kt, ra, dt_s=0.002)
    blk = EnergyMeter(names, kt, ra, dt_s=0.002)
    for m in (one, blk):  # history: a sample before the block (read, as the trial does)
        m.record([1.0, -2.0, 3.0], [0.5, 0.5, -1.0])
        m.joint_j  # noqa: B018
    want = []
    for s in range(6):
        for i in range(5):
            one.record(tau[s, i].tolist(), omega[s, i].tolist())
        want.append(one.joint_j.copy())
    mech, heat = blk.integrate_samples(tau.reshape(30, 3), omega.reshape(30, 3), 5)
    assert np.array_equal(mech + heat, np.array(want))
    blk.set_totals(mech[cut], heat[cut])
    assert np.array_equal(blk.joint_j, want[cut])
