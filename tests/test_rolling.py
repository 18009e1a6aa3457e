"""Rolling over a step, by physics (issue 2, 'Done when')."""

import pytest

from cricket_batch.model.config import load_config
from cricket_batch.study.trial import run_trial

G = 9.81


@pytest.fixture(scope="module")
def cfg():
    return load_config()


@pytest.fixture(scope="module")
def results(cfg):
    return {k: run_trial(cfg, "rolling", k * cfg.h_m, 0).row for k in (1.0, 3.0, 4.5)}


def test_rolling_climbs_1h_and_3h_and_fails_at_4_5h(results):
    assert results[1.0]["success"] and results[1.0]["failure_reason"] is None
    assert results[3.0]["success"]
    assert not results[4.5]["success"]
    assert results[4.5]["failure_reason"] in {"stuck", "tipped", "timeout"}


@pytest.mark.parametrize("k", [1.0, 3.0])
def test_positive_work_at_least_0_9_mgH(results, cfg, k):
    r = results[k]
    assert r["energy_mech_j"] >= 0.9 * r["robot_mass_kg"] * G * k * cfg.h_m


@pytest.mark.parametrize("k", [1.0, 3.0, 4.5])
def test_energy_parts_sum_to_total(results, k):
    r = results[k]
    tot = r["energy_total_j"]
    assert r["energy_mech_j"] + r["energy_heat_j"] == pytest.approx(tot, rel=1e-12)
    assert r["energy_front_j"] + r["energy_rear_j"] == pytest.approx(tot, rel=1e-12)
    assert r["energy_joints_j"] + r["energy_tracks_j"] == pytest.approx(tot, rel=1e-12)
    per = sum(
        v
        for c, v in r.items()
        if c.startswith("energy_")
        and c.endswith("_j")
        and (c[7:9] in ("fl", "fr", "rl", "rr"))
        and c.count("_") == 3
    )
    assert per == pytest.approx(tot, rel=1e-12)


def test_rolling_gait_energy_equals_total(results):
    r = results[1.0]
    # the meter's total (mechanical sum + heat sum) and the row's (sum of the per-joint
    # totals) are the same sums in another order: equal to the last bits, not bit-equal
    assert r["energy_gait_j"] == pytest.approx(r["energy_total_j"], rel=1e-12, abs=0.0)
