"""Decision logic and lookup table, apart from the physics."""

import math

import numpy as np
import pandas as pd
import pytest

from cricket_batch.control.criteria import EnergyCriterion as _Energy
from cricket_batch.study.table import (
    OutOfRange,
    TableError,
    Thresholds,
    build_table,
    check_table,
    read_table,
    table_meta,
    terrain_note,
    write_table,
)
from cricket_batch.study.transitions import merge_baseline


def EnergyCriterion(t_wb, t_rb, persistence_s=0.0):  # noqa: N802 - the paper's two gaits
    return _Energy({"T_wb": t_wb, "T_rb": t_rb}, persistence_s)


def _e(e_rw, e_rr):
    return {"total": e_rw, "rear": e_rr}


def _trace(crit, e_rw, e_rr, front_up=False, dt=0.01):
    for i, (w, r) in enumerate(zip(e_rw, e_rr, strict=True)):
        d = crit.update(i * dt, _e(w, r), front_up)
        if d is not None:
            return d
    return None


def test_no_switch_below_thresholds():
    c = EnergyCriterion(100.0, 50.0)
    assert _trace(c, np.linspace(0, 90, 100), np.linspace(0, 40, 100)) is None


def test_rear_threshold_crossing_switches_to_rear_body():
    c = EnergyCriterion(1000.0, 50.0)
    d = _trace(c, np.linspace(0, 90, 101), np.linspace(0, 100, 101), front_up=True)
    assert d.gait == "rear_body" and d.reason == "E_Rr>T_rb"
    assert d.t_s == pytest.approx(0.51)  # first sample above 50 J: 50.99 J at i = 51
    assert d.threshold_j == 50.0


def test_rear_threshold_waits_for_the_front_unless_no_whole_body_threshold():
    # a front stall defeats the rear-body gait (it rolls its front up first)
    e = np.linspace(0, 100, 101)
    assert _trace(EnergyCriterion(1000.0, 50.0), e * 0, e, front_up=False) is None
    d = _trace(EnergyCriterion(math.nan, 50.0), e * 0, e, front_up=False)
    assert d.gait == "rear_body"  # the only gait the table has here
    d = _trace(EnergyCriterion(100.0, math.nan), e * 2, e * 0, front_up=True)
    assert d.gait == "whole_body"  # the only gait: wherever the front is


def test_patience_while_a_threshold_is_ahead():
    c = EnergyCriterion(100.0, 50.0)
    assert c.alternatives and c.can_fire(_e(90.0, 60.0)) and c.can_fire(_e(120.0, 40.0))
    assert not c.can_fire(_e(120.0, 60.0))
    assert not c.needs_front(_e(90.0, 40.0)) and c.needs_front(_e(90.0, 60.0))
    one = EnergyCriterion(math.nan, 50.0)
    assert one.alternatives and one.can_fire(_e(1e9, 40.0)) and not one.can_fire(_e(0.0, 60.0))
    none = EnergyCriterion(math.nan, math.nan)
    assert not none.alternatives and not none.can_fire(_e(0.0, 0.0))
    c.update(0.0, _e(0.0, 60.0), True)
    assert c.decision is not None and not c.can_fire(_e(0.0, 0.0))  # decided: no more waiting


def test_whole_threshold_only_while_front_below():
    e = np.linspace(0, 200, 101)
    assert _trace(EnergyCriterion(100.0, 1e9), e, e * 0, front_up=True) is None
    d = _trace(EnergyCriterion(100.0, 1e9), e, e * 0, front_up=False)
    assert d.gait == "whole_body"


def test_persistence_window_ignores_short_excursions():
    # a 0.05 s spike over the threshold, then below; then a lasting excess
    rr = np.r_[np.zeros(10), np.full(5, 60.0), np.zeros(10), np.full(40, 60.0)]
    c = EnergyCriterion(1e9, 50.0, persistence_s=0.1)
    d = _trace(c, np.zeros_like(rr), rr, front_up=True)
    assert d is not None and d.t_s == pytest.approx((25 + 10) * 0.01)
    assert _trace(EnergyCriterion(1e9, 50.0, 0.1), np.zeros(15), rr[:15], front_up=True) is None


def test_nan_threshold_never_fires():
    c = EnergyCriterion(math.nan, math.nan)
    assert _trace(c, np.full(10, 1e9), np.full(10, 1e9)) is None


def _rows():
    recs = []
    for gait, base in (("whole_body", 300.0), ("rear_body", 100.0), ("rolling", 50.0)):
        for k, h in enumerate((0.06, 0.12, 0.18)):
            for seed in range(2):
                recs.append(
                    dict(
                        trial_id=f"{gait}{k}{seed}",
                        gait=gait,
                        step_height_m=h,
                        seed=seed,
                        success=not (gait == "rolling" and h > 0.15),
                        duration_s=10.0,
                        energy_total_j=base + 10 * k + seed,
                        energy_gait_j=base / 2 + 5 * k,
                    )
                )
    return pd.DataFrame(recs)


def test_build_table_means_and_unusable_rows(tmp_path):
    t = build_table(_rows(), 0.06)
    assert len(t) == 9
    wb = t[t.gait == "whole_body"].set_index("step_height_m")
    assert wb.loc[0.12, "energy_mean_j"] == pytest.approx(310.5)
    assert wb.loc[0.12, "energy_std_j"] == pytest.approx(0.5)
    roll = t[t.gait == "rolling"].set_index("step_height_m")
    assert not roll.loc[0.18, "usable"] and math.isnan(roll.loc[0.18, "energy_mean_j"])
    p = write_table(tmp_path / "t.parquet", t, "abc", 0.06)
    assert (tmp_path / "t.csv").is_file()
    back, meta = read_table(p, "abc")
    assert back.equals(t)
    with pytest.raises(TableError, match="config"):
        read_table(p, "other")


def test_thresholds_interpolate_monotone_and_refuse_outside():
    th = Thresholds(build_table(_rows(), 0.06))
    assert th.value("T_wb", 0.12) == pytest.approx(310.5)
    assert th.value("T_rb", 0.06) == pytest.approx(50.0)
    v = [th.value("T_wb", h) for h in np.linspace(0.06, 0.18, 25)]
    assert all(b >= a - 1e-9 for a, b in zip(v, v[1:], strict=False))
    with pytest.raises(OutOfRange):
        th.value("T_wb", 0.20)
    with pytest.raises(OutOfRange):
        th.value("T_rb", 0.03)


def test_check_table_refuses_unsorted_duplicate_nan():
    t = build_table(_rows(), 0.06)
    meta = table_meta("abc", 0.06)
    check_table(t, meta)
    with pytest.raises(TableError, match="sorted"):
        check_table(t.iloc[::-1].reset_index(drop=True), meta)
    with pytest.raises(TableError, match="duplicate"):
        check_table(pd.concat([t, t.iloc[:1]]).sort_values(["gait", "step_height_m"]), meta)
    bad = t.copy()
    bad.loc[0, "energy_mean_j"] = math.nan
    with pytest.raises(TableError, match="energy_mean_j is nan"):
        check_table(bad, meta)
    with pytest.raises(TableError, match="not a threshold table"):
        check_table(t, {})


def test_merge_baseline_energy_saving():
    rows = pd.DataFrame(
        [
            dict(
                gait="transition",
                step_height_m=0.12,
                seed=0,
                success=True,
                energy_total_j=80.0,
                duration_s=20.0,
            ),
            dict(
                gait="rolling",
                step_height_m=0.12,
                seed=0,
                success=True,
                energy_total_j=100.0,
                duration_s=10.0,
            ),
        ]
    )
    m = merge_baseline(rows)
    assert len(m) == 1
    assert m.loc[0, "baseline_energy_j"] == 100.0
    assert m.loc[0, "energy_saving_frac"] == pytest.approx(0.2)


def test_no_threshold_next_to_an_unusable_row():
    rows = _rows()
    mask = (rows.gait == "rear_body") & (rows.step_height_m == 0.12)
    rows.loc[mask, "success"] = False
    th = Thresholds(build_table(rows, 0.06))
    assert th.value("T_rb", 0.06) == pytest.approx(50.0)
    for h in (0.09, 0.12, 0.15):
        with pytest.raises(OutOfRange, match="never succeeded"):
            th.value("T_rb", h)
    assert math.isnan(th.at(0.12)["T_rb"])


def test_a_table_is_of_the_robot_not_of_the_floor():
    from cricket_batch.model.config import load_config
    from cricket_batch.model.overrides import apply_overrides

    cfg = load_config()
    meta = table_meta(cfg.model_hash(), cfg.h_m, cfg)
    assert terrain_note(meta, cfg) is None  # measured with this very config
    wet = apply_overrides(cfg, [("world.ground_friction", 0.5), ("world.step_friction", 0.3)])
    note = terrain_note(meta, wet)
    assert note.count("\n") == 0 and "world.ground_friction 0.9 -> 0.5" in note
    assert "world.step_friction None -> 0.3" in note
    for key, value in (("motors.leg.ra_ohm", 2.0), ("gait.sway_m", 0.05), ("sim.dt_s", 0.001)):
        with pytest.raises(TableError, match="robot, motor, gait or sim"):
            terrain_note(meta, apply_overrides(cfg, [(key, value)]))
    old = table_meta(cfg.model_hash(), cfg.h_m)  # a table written before robot hashes
    with pytest.raises(TableError):
        terrain_note(old, wet)
