"""The terrain-aware criteria's units on synthetic traces, without simulation: the leg
statics, the friction estimator, the randomized draw, the stall rule, the stop mode."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from cricket_batch.control.criteria import (
    CRITERIA,
    STALL_LAMBDA,
    STOP,
    EnergyCriterion,
    RandomizedCriterion,
    Signals,
    StallCriterion,
    TerrainEnergyCriterion,
    randomized_fraction,
)
from cricket_batch.control.estimate import (
    GRAVITY,
    FrictionEstimator,
    gravity_moments,
    pitch_chain_force,
)
from cricket_batch.control.registry import REGISTRY, walking_gaits
from cricket_batch.study.decision import STOP_MODE, judge, mode_columns

Y = np.array([0.0, 1.0, 0.0])


def _torques(axes, origins, p, F, g):
    """The joint torques that hold force ``F`` at ``p`` (and moments ``g``) at rest."""
    return [-(a @ np.cross(p - o, F)) - gj for a, o, gj in zip(axes, origins, g, strict=True)]


@settings(max_examples=60, deadline=None)
@given(
    fx=st.floats(-80, 80),
    fz=st.floats(1, 120),
    px=st.floats(-0.3, 0.3),
    flip=st.booleans(),
)
def test_the_leg_statics_give_back_the_force_that_made_the_torques(fx, fz, px, flip):
    origins = [np.array([0.0, 0.1, 0.3]), np.array([0.12, 0.1, 0.2]), np.array([0.2, 0.1, 0.08])]
    axes = [Y, -Y if flip else Y, Y]  # parallel, of either sign
    p = np.array([px, 0.1, 0.0])
    F = np.array([fx, 0.0, fz])
    g = [0.7, -0.3, 0.1]
    tau = _torques(axes, origins, p, F, g)
    est = pitch_chain_force(axes, origins, tau, g)
    assert np.allclose(est, F, atol=1e-8)


def test_the_gravity_moment_of_one_link_is_its_weight_times_its_lever():
    a, o = Y, np.zeros(3)
    c = np.array([0.2, 0.0, 0.0])  # 0.2 m ahead of the axis
    (m,) = gravity_moments([a], [o], [c], [1.5])
    # r x (m g) about +y for r = +x, g = -z: (0.2 x (-14.715)) along x cross z = +y
    assert m == pytest.approx(float(a @ np.cross(c, 1.5 * GRAVITY)))
    assert m == pytest.approx(0.2 * 1.5 * 9.81)


def _pods(mu_eff, load=40.0, disagree=0.0):
    d = mu_eff * load
    return [(d, load, d + disagree), (d, load, d + disagree)]


def test_the_estimator_waits_for_the_stall_to_settle_then_takes_the_median():
    est = FrictionEstimator(belt_friction=0.9, samples=4, settle_s=0.1)
    assert est.observe(0.00, 0.15, 0.2, _pods(0.45)) is None  # rolling: no slip sample
    assert est.observe(0.50, 0.0, 0.2, _pods(0.60)) is None  # the stall starts
    assert est.observe(0.55, 0.0, 0.2, _pods(0.60)) is None  # its transient
    assert est.values == []
    assert est.observe(0.60, 0.0, 0.2, _pods(0.45)) is None  # 2 values
    got = est.observe(0.61, 0.0, 0.2, _pods(0.45))
    assert got == pytest.approx(0.5) and est.t_s == pytest.approx(0.61)
    assert est.observe(0.7, 0.0, 0.2, _pods(0.1)) == pytest.approx(0.5)  # made once


def test_the_estimator_refuses_samples_that_are_not_friction():
    est = FrictionEstimator(belt_friction=1.0, samples=2, settle_s=0.0)
    assert est.observe(0.0, 0.0, 0.0, _pods(0.5)) is None  # belt stopped: no slip
    assert est.observe(0.1, 0.1, 0.2, _pods(0.5)) is None  # moving
    assert est.observe(0.2, 0.0, 0.2, _pods(0.5, load=1.0)) is None  # unloaded pods
    assert est.observe(0.3, 0.0, 0.2, _pods(0.5, disagree=20.0)) is None  # the face pushes
    assert est.values == []
    assert est.observe(0.4, 0.0, 0.2, _pods(0.5)) == pytest.approx(0.5)


def test_the_randomized_fraction_is_the_seeds_and_follows_e_over_e_minus_1():
    assert randomized_fraction(3) == randomized_fraction(3)
    draws = np.array([randomized_fraction(s) for s in range(4000)])
    assert ((draws >= 0) & (draws <= 1)).all()
    # mean of density e^a / (e - 1) on [0, 1]: 1 / (e - 1)
    assert draws.mean() == pytest.approx(1 / (math.e - 1), abs=0.02)
    # its distribution function (e^a - 1) / (e - 1) at a = 0.5
    assert (draws <= 0.5).mean() == pytest.approx((math.exp(0.5) - 1) / (math.e - 1), abs=0.03)


def _thresholds(value=100.0):
    return {g.threshold: value for g in walking_gaits()}


def test_randomized_scales_every_threshold_by_its_draw():
    c = RandomizedCriterion(_thresholds(100.0), 0.0, seed=7)
    f = randomized_fraction(7)
    assert all(v == pytest.approx(100.0 * f) for v in c.t.values())
    c.retable(_thresholds(50.0))
    assert all(v == pytest.approx(50.0 * f) for v in c.t.values())


def test_energy_terrain_takes_new_thresholds_and_the_papers_rule_keeps_its_own():
    e, t = EnergyCriterion(_thresholds(100.0)), TerrainEnergyCriterion(_thresholds(100.0))
    e.retable(_thresholds(10.0))
    t.retable(_thresholds(10.0))
    assert set(e.t.values()) == {100.0} and set(t.t.values()) == {10.0}
    assert not e.uses_terrain and t.uses_terrain


def _stall(thr=100.0, whole=150.0, rolling_ok=1.0):
    c = StallCriterion(_thresholds(thr), None, STALL_LAMBDA, 40.0)
    c.retable(_thresholds(thr), {g.name: whole for g in walking_gaits()}, {"rolling": rolling_ok})
    return c


def _feed(c, t, e_total, front_up=False, **sig):
    c.sense(Signals(**sig))
    return c.update(t, {"total": e_total, "rear": e_total / 2}, front_up)


def test_the_stall_rule_is_break_even_until_a_stall_then_buys_at_lambda():
    c = _stall()
    assert _feed(c, 0.1, 30.0) is None and not c.predicted
    assert _feed(c, 0.2, 30.0, stalled=True) is None and c.predicted  # front sensed next
    rent = STALL_LAMBDA * 150.0
    assert _feed(c, 0.3, rent - 1.0, stalled=True, friction=0.9) is None
    d = _feed(c, 0.4, rent + 1.0, stalled=True, friction=0.9)
    assert d is not None and d.gait in REGISTRY and d.from_scratch
    assert d.threshold_j == pytest.approx(rent) and d.reason.startswith("stalled")


def test_the_stall_rule_with_the_front_up_weighs_a_front_first_gait_at_its_threshold():
    c = _stall(thr=40.0, whole=150.0)
    _feed(c, 0.1, 5.0, front_up=True, stalled=True)
    d = _feed(c, 0.2, 20.0, front_up=True, stalled=True, friction=0.9)
    first = [g.name for g in walking_gaits() if g.front_up_first]
    assert d is not None and d.gait in first and not d.from_scratch


def test_after_a_stall_the_rule_waits_for_the_floors_estimate_a_while():
    c = _stall()
    _feed(c, 1.0, 100.0, stalled=True)
    assert _feed(c, 1.5, 100.0, stalled=True) is None  # no estimate yet: waits
    assert _feed(c, 2.0 + 1e-6, 100.0, stalled=True) is not None  # waited long enough


def test_the_most_reliable_gait_is_chosen_before_the_cheapest():
    names = [g.name for g in walking_gaits()]
    c = StallCriterion(_thresholds(100.0), None, STALL_LAMBDA, 40.0)
    whole = {n: 100.0 + 10 * k for k, n in enumerate(names)}  # the first is cheapest
    c.retable(_thresholds(100.0), whole, {"rolling": 0.0, names[0]: 0.67, names[1]: 1.0})
    _feed(c, 0.1, 1.0)
    d = _feed(c, 0.2, 200.0, friction=0.5)
    assert d.gait == names[1]


def test_the_stall_rule_stops_where_the_table_gives_no_gait():
    c = _stall()
    c.retable(_thresholds(math.nan), {g.name: math.nan for g in walking_gaits()}, {"rolling": 0.0})
    assert _feed(c, 0.1, 1.0) is None and c.predicted  # the table predicts the failure
    d = _feed(c, 0.2, 1.0)
    assert d.gait == STOP and d.reason.startswith("table")


def test_the_stall_rule_decides_at_once_when_pitching_toward_a_tip():
    c = _stall()
    assert _feed(c, 0.1, 1.0, pitch_deg=-45.0) is None
    d = _feed(c, 0.2, 1.0, pitch_deg=-45.0)
    assert d is not None and d.reason.startswith("tipping")


def test_every_criterion_declares_a_bound():
    assert CRITERIA["energy"].competitive_ratio == 2.0
    assert CRITERIA["randomized"].competitive_ratio == pytest.approx(math.e / (math.e - 1))
    assert CRITERIA["stall"].competitive_ratio == pytest.approx(1 + 1 / STALL_LAMBDA)


def _row(**kw):
    row = {c: False for c, _ in mode_columns().values()}
    row.update({e: math.nan for _, e in mode_columns().values()})
    row.update(success=False, energy_total_j=30.0, switched=True, preparation_energy_j=0.0)
    row.update(kw)
    return row


def test_where_no_mode_climbs_the_oracle_stops_at_rolling_alones_stall():
    stopped = judge(_row(switch_gait=STOP, baseline_stall_energy_j=25.0), "stall")
    assert stopped["oracle_gait"] == STOP_MODE and stopped["decision"] == "right"
    assert stopped["energy_ratio_to_oracle"] == pytest.approx(30.0 / 25.0)
    assert stopped["within_bound"] is True
    rolled = judge(_row(switched=False, energy_total_j=60.0, baseline_stall_energy_j=25.0))
    assert rolled["decision"] == "should have stopped"
    assert rolled["energy_ratio_to_oracle"] == pytest.approx(60.0 / 25.0)
    nothing = judge(_row(switched=False))
    assert nothing["oracle_gait"] is None and nothing["decision"] == "none works"


def test_stopping_where_a_mode_climbs_is_needless():
    s, e = mode_columns()["rolling"]
    row = _row(switch_gait=STOP, **{s: True, e: 50.0})
    assert judge(row, "stall")["decision"] == "stopped needlessly"


def test_after_a_stall_the_supervisor_asks_the_table_for_the_terrain_that_explains_it():
    from types import SimpleNamespace

    from cricket_batch.control.supervisor import TransitionSupervisor
    from cricket_batch.model.config import load_config

    asked = []

    def lookup(h, terrain=None):
        asked.append(terrain)
        return {g.threshold: 1.0 for g in walking_gaits()}

    def explain(h, terrain):
        return {"ground_friction": 0.7, "step_friction": 0.7}

    class Crit:
        uses_terrain = True

        def __init__(self):
            self.outlooks = []

        def sense(self, s):
            pass

        def retable(self, thresholds, whole=None, success=None):
            self.outlooks.append(thresholds)

    sup = TransitionSupervisor(load_config(None), lookup, explain=explain)
    sup.criterion = Crit()
    sup.perceived_height_m = 0.18
    feed = iter(
        [
            Signals(friction=None),
            Signals(friction=0.83),  # the floor's estimate: looked up there
            Signals(friction=0.83),  # unchanged: no new lookup
            Signals(stalled=True, friction=0.83),  # a stall: the explaining terrain
            Signals(stalled=True, friction=0.83),
        ]
    )
    sup.signals = SimpleNamespace(sample=lambda ctx, t: next(feed))
    for t in range(5):
        sup._sense_rolling(SimpleNamespace(t_s=float(t)))
    assert asked == [{"ground_friction": 0.83}, {"ground_friction": 0.7, "step_friction": 0.7}]
    assert len(sup.criterion.outlooks) == 2
    assert sup.friction_estimate == 0.83 and sup.friction_estimate_time_s == 1.0
    assert sup.terrain_used == {"ground_friction": 0.7, "step_friction": 0.7}
