"""Criteria as a protocol: a registry (one call to add one), chosen by
``transition.criterion`` (default the paper's energy rule, ids unchanged), crossed with
``--set``, listed in ``cricket run-transition --help``; a criterion gets the trial's seed
and declares its competitive bound.  Unit tests on synthetic traces."""

from __future__ import annotations

import math
import random
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from cricket_batch.control.criteria import (
    CRITERIA,
    DEFAULT_CRITERION,
    Decision,
    EnergyCriterion,
    criteria_help,
    make_criterion,
    register_criterion,
    unregister_criterion,
)
from cricket_batch.control.registry import walking_gaits
from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.decision import judge
from cricket_batch.study.sweep import SweepInputError, make_grid

CRICKET = [str(Path(sys.executable).parent / "cricket")]


class RandomDelay:
    """A toy randomized rule: waits a random share of the first walking threshold (drawn
    from the trial's seed), then picks that gait."""

    reads = ("total",)

    def __init__(self, thresholds, cfg, seed):
        self.seed = seed
        self.gait = next(g for g in walking_gaits() if not g.front_up_first)
        self.t = thresholds.get(self.gait.threshold, math.nan) * random.Random(seed).random()
        self.decision = None

    @property
    def alternatives(self):
        return not math.isnan(self.t)

    def can_fire(self, energies):
        return self.decision is None and energies["total"] <= self.t

    def needs_front(self, energies):
        return False

    def update(self, t_s, energies, front_up):
        if self.decision is None and energies["total"] > self.t:
            self.decision = Decision(self.gait.name, "random", t_s, self.t)
        return self.decision


SEEN: list[int] = []


@pytest.fixture()
def toy():
    def make(thresholds, cfg, seed):
        SEEN.append(seed)
        return RandomDelay(thresholds, cfg, seed)

    register_criterion("random_delay", make, "a random share of T_wb", competitive_ratio=2.718)
    yield "random_delay"
    unregister_criterion("random_delay")


def _fire(crit, energies, dt=0.01):
    for i, e in enumerate(energies):
        d = crit.update(i * dt, {"total": e, "rear": 0.0}, False)
        if d is not None:
            return d
    return None


def test_the_default_is_the_papers_energy_rule():
    cfg = load_config(None)
    assert cfg.transition.criterion == DEFAULT_CRITERION == "energy"
    c = make_criterion("energy", {"T_wb": 10.0, "T_rb": math.nan}, cfg, 0)
    assert isinstance(c, EnergyCriterion)
    d = _fire(c, [0.0, 5.0, 10.0, 10.5])
    assert d.gait == "whole_body" and d.reason == "E_Rw>T_wb" and d.t_s == pytest.approx(0.03)
    assert CRITERIA["energy"].competitive_ratio == 2.0


def test_registering_one_is_one_call_and_it_gets_the_seed(toy):
    assert toy in CRITERIA and toy in criteria_help()
    cfg = load_config(None)
    a = make_criterion(toy, {"T_wb": 100.0}, cfg, seed=7)
    b = make_criterion(toy, {"T_wb": 100.0}, cfg, seed=7)
    c = make_criterion(toy, {"T_wb": 100.0}, cfg, seed=8)
    assert a.seed == 7 and a.t == b.t != c.t  # reproducible from the seed
    trace = [float(i) for i in range(200)]
    assert _fire(a, trace).t_s == _fire(b, trace).t_s
    with pytest.raises(ValueError, match="twice"):
        register_criterion(toy, RandomDelay, "again", 2.0)
    with pytest.raises(ValueError, match="competitive_ratio"):
        register_criterion("bad", RandomDelay, "x", 0.5)


def test_its_bound_judges_its_rows(toy):
    row = {
        "success": True,
        "switched": True,
        "energy_total_j": 250.0,
        "preparation_energy_j": 0.0,
        "baseline_success": False,
        "baseline_energy_j": 1.0,
        "whole_body_success": True,
        "whole_body_energy_j": 100.0,
    }
    assert judge(row)["competitive_bound_j"] == pytest.approx(200.0)
    assert judge(row, toy)["competitive_bound_j"] == pytest.approx(271.8)
    crossed = {**row, "transition.criterion": toy}
    assert judge(crossed)["within_bound"] is True


def test_set_transition_criterion_crosses_and_keeps_the_ids():
    cfg = load_config(None)
    plain = make_grid(cfg, "1h", "rolling", 1)
    crossed = make_grid(cfg, "1h", "rolling", 1, sets=["transition.criterion=energy"])
    assert crossed.axes == (("transition.criterion", ("energy",)),)
    assert [s.trial_id for s in crossed.specs(cfg.hash(), cfg)] == [
        s.trial_id for s in plain.specs(cfg.hash())
    ]
    assert apply_overrides(cfg, [("transition.criterion", "energy")]).hash() == cfg.hash()
    with pytest.raises(SweepInputError, match="unknown transition.criterion 'nope'"):
        make_grid(cfg, "1h", "rolling", 1, sets=["transition.criterion=energy,nope"])


def test_another_criterion_is_another_config(toy):
    cfg = load_config(None)
    other = apply_overrides(cfg, [("transition.criterion", toy)])
    assert other.model_hash() != cfg.model_hash()


def test_run_transition_help_lists_the_criteria():
    r = subprocess.run([*CRICKET, "run-transition", "--help"], capture_output=True, text=True)
    assert r.returncode == 0
    text = " ".join(r.stdout.split())
    assert "--criterion" in text and "energy (at most 2x the oracle)" in text


def test_run_transition_refuses_an_unknown_criterion(tmp_path):
    r = subprocess.run(
        [*CRICKET, "run-transition", "--table", str(tmp_path / "t.parquet"),
         "--criterion", "nope", "--out", str(tmp_path / "o")],
        capture_output=True, text=True,
    )  # fmt: skip
    assert r.returncode == 2 and "unknown transition.criterion 'nope'" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_the_supervisor_hands_the_trials_seed_to_its_criterion(toy, tmp_path):
    from cricket_batch.study.table import build_table, write_table
    from cricket_batch.study.transitions import with_table
    from cricket_batch.study.trial import run_trial

    cfg = load_config(None)
    cfg = apply_overrides(cfg, [("transition.criterion", toy), ("trial.max_duration_s", 3.0)])
    rows = pd.DataFrame(
        [dict(gait=g.name, step_height_m=0.06 * k, seed=0, success=True,
              energy_total_j=1e6, energy_gait_j=1e6, duration_s=10.0)
         for g in walking_gaits() for k in (1, 2)]
    )  # fmt: skip
    path = write_table(tmp_path / "t.parquet", build_table(rows, cfg.h_m), cfg.model_hash(),
                       cfg.h_m, cfg)  # fmt: skip
    SEEN.clear()
    run_trial(with_table(cfg, path), "transition", 0.06, 2)
    assert SEEN == [2]
