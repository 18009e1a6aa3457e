"""The transition figures' helpers and the decision map, on synthetic rows."""

import math

import pandas as pd
import pytest

from cricket_batch.report.switch_figures import (
    fig_decision_map,
    negotiation_start,
    pick_switch,
)


def test_negotiation_start_is_the_sample_before_e_rw_counts():
    s = pd.DataFrame({"t_s": [0.0, 0.1, 0.2, 0.3], "E_Rw_j": [0.0, 0.0, 0.5, 1.0]})
    assert negotiation_start(s) == pytest.approx(0.1)
    assert math.isnan(negotiation_start(s.assign(E_Rw_j=0.0)))


def _rows():
    recs = []
    for mu in (0.5, 0.9):
        for k in (1.0, 2.0):
            for seed in (0, 1):
                sw = mu == 0.5
                recs.append(
                    dict(
                        trial_id=f"{mu}{k}{seed}",
                        step_height_h=k,
                        step_height_m=0.06 * k,
                        seed=seed,
                        switched=sw,
                        switch_gait="whole_body" if sw else None,
                        success=not (sw and seed == 1),
                        oracle_gait="whole_body" if sw else "rolling",
                        energy_ratio_to_oracle=2.4 if sw else 1.0,
                        decision="right" if not (sw and seed == 1) else "switched too late",
                        **{"world.ground_friction": mu},
                    )
                )
    return pd.DataFrame(recs)


def test_decision_map_renders(tmp_path):
    paths = fig_decision_map(_rows(), tmp_path, "world.ground_friction")
    assert [p.suffix for p in paths] == [".png", ".pdf"]
    assert paths[0].stat().st_size > 5000
    assert fig_decision_map(_rows().drop(columns="decision"), tmp_path, None) == []


def test_pick_switch_prefers_seed_0_and_a_climb():
    r = pick_switch(_rows())
    assert r.switched and r.success and r.seed == 0
