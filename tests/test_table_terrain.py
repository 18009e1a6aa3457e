"""A threshold table over terrain: rows of several ground/step frictions kept apart, the
lookup across terrain (measured terrains exact, linear between two, clamped beyond,
availability from the nearer), a one-terrain table as before, old table files, the CLI."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from cricket_batch.io import read_parquet_meta, write_parquet
from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.executors import Outcome, failure_row
from cricket_batch.study.sweep import Grid, run_sweep
from cricket_batch.study.table import (
    TABLE_COLUMNS_V1,
    TableError,
    Thresholds,
    build_table,
    check_table,
    read_table,
    table_meta,
    write_table,
)

H = 0.06
CFG = load_config(None)


def _energy(gait: str, k: float, mu: float, seed: int) -> float:
    base = {"rolling": 60.0, "whole_body": 300.0, "rear_body": 120.0}[gait]
    return base + 10 * k**1.5 + 3 * seed + 200 * mu


def _rows(terrains=(0.5, 0.7, 0.9), step=None, fail=(), ks=(1, 2, 3)) -> pd.DataFrame:
    """Trial rows over ``terrains`` (world.ground_friction; world.step_friction ``step``
    when given); ``fail``: the (gait, k, mu) that never succeed."""
    recs = []
    for mu in terrains:
        for g in ("rolling", "whole_body", "rear_body"):
            for k in ks:
                for s in range(2):
                    e = _energy(g, k, mu, s)
                    rec = dict(
                        trial_id=f"{g}{k}{s}{mu}",
                        gait=g,
                        step_height_m=H * k,
                        seed=s,
                        success=(g, k, mu) not in fail,
                        energy_total_j=e,
                        energy_gait_j=e / 2 + k,
                        duration_s=10.0,
                    )
                    rec["world.ground_friction"] = mu
                    if step is not None:
                        rec["world.step_friction"] = step
                    recs.append(rec)
    return pd.DataFrame(recs)


def _th(rows, cfg=CFG) -> Thresholds:
    return Thresholds(build_table(rows, H, cfg), H, cfg.terrain())


def test_terrains_are_kept_apart_with_their_effective_values():
    t = build_table(_rows(), H, CFG)
    assert len(t) == 3 * 3 * 3  # gait x height x terrain
    assert sorted(set(t["ground_friction"])) == [0.5, 0.7, 0.9]
    assert (t["step_friction"] == t["ground_friction"]).all()  # unset: the ground's
    check_table(t, table_meta("abc", H, CFG))
    wb = t[(t["gait"] == "whole_body") & (t["step_height_m"] == H)]
    assert wb["energy_mean_j"].tolist() == pytest.approx(
        [_energy("whole_body", 1, m, 0) + 1.5 for m in (0.5, 0.7, 0.9)]
    )
    fixed = build_table(_rows(step=0.8), H, CFG)  # the step's own friction kept
    assert set(fixed["step_friction"]) == {0.8}


def test_a_measured_terrain_gives_its_own_pchip_value_exactly():
    th = _th(_rows())
    for mu in (0.5, 0.7, 0.9):
        alone = Thresholds(build_table(_rows((mu,)), H, CFG), H)
        for k in (1, 1.4, 2.5, 3):
            assert th.at(H * k, {"ground_friction": mu}) == alone.at(H * k)


def test_midway_between_two_terrains_is_their_mean_and_beyond_is_clamped():
    th = _th(_rows((0.5, 1.0)))
    for k in (1, 1.7, 3):
        lo, hi = (th.at(H * k, {"ground_friction": m}) for m in (0.5, 1.0))
        mid = th.at(H * k, {"ground_friction": 0.75})
        for name in lo:
            assert mid[name] == pytest.approx((lo[name] + hi[name]) / 2, rel=1e-12)
            assert lo[name] < mid[name] < hi[name]  # the energies grow with friction here
        assert th.at(H * k, {"ground_friction": 0.3}) == lo
        assert th.at(H * k, {"ground_friction": 1.4}) == hi
    assert any("no extrapolation" in n for n in th.notes({"ground_friction": 0.3}))
    assert th.notes({"ground_friction": 0.75}) == []
    p = th.plan({"ground_friction": 0.6})
    assert (p.lo, p.hi, p.w) == ((0.5, 0.5), (1.0, 1.0), pytest.approx(0.2))
    whole = th.whole(H * 2, {"ground_friction": 0.75})
    assert whole["whole_body"] == pytest.approx(
        (_energy("whole_body", 2, 0.5, 0.5) + _energy("whole_body", 2, 1.0, 0.5)) / 2
    )


def test_along_ground_at_a_fixed_step_friction_and_along_step_at_a_ground():
    grid = pd.concat([_rows((0.5, 0.9), step=0.9), _rows((0.9,), step=0.5)], ignore_index=True)
    cfg = apply_overrides(CFG, [("world.step_friction", 0.9)])
    th = _th(grid, cfg)
    assert len(th.terrains()) == 3
    p = th.plan({"ground_friction": 0.7})  # step 0.9 (the config's): along the ground
    assert (p.lo, p.hi, p.axis) == ((0.5, 0.9), (0.9, 0.9), "ground_friction")
    p = th.plan({"ground_friction": 0.9, "step_friction": 0.7})  # along the step
    assert (p.lo, p.hi, p.axis) == ((0.9, 0.5), (0.9, 0.9), "step_friction")
    p = th.plan({"ground_friction": 0.7, "step_friction": 0.6})  # nearest step friction 0.5
    assert p.lo == p.hi == (0.9, 0.5) and p.notes


def test_availability_comes_from_the_nearer_terrain():
    th = _th(_rows((0.5, 0.7), fail=(("rear_body", 3, 0.5),)))
    assert math.isnan(th.at(H * 3, {"ground_friction": 0.55})["T_rb"])  # nearer: failed
    near = th.at(H * 3, {"ground_friction": 0.7})["T_rb"]
    assert th.at(H * 3, {"ground_friction": 0.65})["T_rb"] == near  # the other failed
    assert isinstance(th.each(H * 3, {"ground_friction": 0.55})["T_rb"], str)
    assert not math.isnan(th.at(H * 3, {"ground_friction": 0.55})["T_wb"])


def test_the_supervisors_lookup_gives_the_nominal_terrain_and_takes_one(tmp_path):
    cfg = apply_overrides(CFG, [("world.ground_friction", 0.6)])  # nominal: unmeasured
    p = write_table(
        tmp_path / "t.parquet", build_table(_rows((0.5, 0.7)), H, cfg), cfg.model_hash(), H, cfg
    )
    tab, meta = read_table(p)
    assert json.loads(meta["terrains"]) == [
        {"ground_friction": m, "step_friction": m} for m in (0.5, 0.7)
    ]
    lookup = Thresholds(tab).at  # as study/trial.py builds it
    assert lookup(H * 2) == lookup(H * 2, {"ground_friction": 0.6})
    assert lookup(H * 2)["T_wb"] != lookup(H * 2, {"ground_friction": 0.7})["T_wb"]


# ------------------------------------------------------------------ one terrain as before
OLD = {  # Thresholds.at on this table before the terrain columns (k: T_wb, T_rb)
    0.5: (306.53553390593277, 63.76776695296636),
    0.75: (309.54474445070684, 65.52146249631426),
    1.3: (317.81776298713487, 70.20911861203075),
    2.2: (335.6258823585958, 80.01308997048785),
    2.9: (352.3788501213799, 89.19351010521973),
    3.0: (354.9615242270663, 90.48076211353316),
    3.2: (math.nan, 92.89389808486482),
    3.5: (math.nan, 96.23950213427197),
    3.6: (math.nan, math.nan),
}


def _one_terrain_rows() -> pd.DataFrame:
    recs = []
    for g, base in (("rolling", 60.0), ("whole_body", 300.0), ("rear_body", 120.0)):
        for k in (0.5, 1, 1.5, 2, 2.5, 3, 3.5):
            for s in range(3):
                e = base + 10 * k**1.5 + 3 * s
                recs.append(
                    dict(
                        trial_id=f"{g}{k}{s}",
                        gait=g,
                        step_height_m=H * k,
                        seed=s,
                        success=k <= 3 or (g == "rear_body" and s == 0),
                        energy_total_j=e,
                        energy_gait_j=e / 2 + k,
                        duration_s=10.0,
                    )
                )
    return pd.DataFrame(recs)


@pytest.mark.parametrize("cfg", [None, CFG])
def test_a_one_terrain_tables_lookups_are_those_of_before(cfg):
    th = Thresholds(build_table(_one_terrain_rows(), H, cfg), H)
    for k, (wb, rb) in OLD.items():
        got = th.at(H * k)
        np.testing.assert_array_equal([got["T_wb"], got["T_rb"]], [wb, rb])
    assert th.thin_note("T_rb", H * 3.2) == (
        "note: T_rb rests on rows where not every seed succeeded (0.2100 m (3.5h): 1 of 3 seeds)"
    )
    assert "outside the table (0.0300-0.2100 m" in th.each(H * 3.6)["T_rb"]


def test_an_old_table_file_without_terrain_columns_reads_as_its_one_terrain(tmp_path):
    wet = apply_overrides(CFG, [("world.ground_friction", 0.6)])
    new = build_table(_one_terrain_rows(), H, wet)
    meta = table_meta(wet.model_hash(), H, wet) | {"schema_version": "1"}
    meta.pop("terrains", None)
    write_parquet(tmp_path / "old.parquet", new[TABLE_COLUMNS_V1], meta)
    tab, _ = read_table(tmp_path / "old.parquet")
    assert set(tab["ground_friction"]) == {0.6} and set(tab["step_friction"]) == {0.6}
    th = Thresholds(tab, H)
    assert th.terrains() == [{"ground_friction": 0.6, "step_friction": 0.6}]
    assert th.at(H * 2.2) == Thresholds(new, H).at(H * 2.2)
    meta["schema_version"] = "2"  # today's schema must have the columns
    write_parquet(tmp_path / "bad.parquet", new[TABLE_COLUMNS_V1], meta)
    with pytest.raises(TableError, match="lacks columns"):
        read_table(tmp_path / "bad.parquet")


def test_a_bad_terrain_value_is_refused_in_one_line():
    t = build_table(_rows((0.5, 0.7)), H, CFG)
    t.loc[3, "ground_friction"] = -0.5
    with pytest.raises(TableError, match=r"row 3 .*ground_friction is -0.5"):
        check_table(t, table_meta("abc", H, CFG))


# ------------------------------------------------------------------ CLI, end to end
class _FakeTrials:
    """Successful made-up trials whose energy grows with the ground friction (no physics)."""

    name = "fake"
    jobs = 1

    def run(self, cfg, config_hash, specs):
        for spec in specs:
            mu = dict(spec.overrides).get("world.ground_friction", cfg.world.ground_friction)
            row = failure_row(cfg, config_hash, spec, "")
            e = _energy(spec.gait, spec.step_height_m / H, mu, spec.seed)
            row.update(success=True, failure_reason=None, energy_total_j=e, duration_s=1.0)
            row["energy_gait_j"] = e / 2
            t = np.linspace(0, 1, 5)
            series = pd.DataFrame({"t_s": t, "energy_total_j": t, "trial_id": spec.trial_id})
            yield Outcome(spec, row, series, {"config_hash": config_hash, "schema_version": "1"})


def _cli(args, capsys):
    from cricket_batch.cli import main

    try:
        main([str(a) for a in args])
        code = 0
    except SystemExit as exc:
        code = exc.code or 0
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def two_sweeps(tmp_path_factory):
    d = tmp_path_factory.mktemp("terrain")
    gaits = ("rolling", "whole_body", "rear_body")
    wet = (("world.ground_friction", (0.5,)),)
    run_sweep(CFG, Grid((H, 2 * H, 3 * H), gaits, 1, wet), d / "wet", executor=_FakeTrials())
    run_sweep(CFG, Grid((H, 2 * H, 3 * H), gaits, 1), d / "dry", executor=_FakeTrials())
    return d


def test_build_table_and_lookup_over_two_sweeps_of_two_terrains(two_sweeps, capsys):
    d, t = two_sweeps, two_sweeps / "t.parquet"
    code, out, err = _cli(
        ["build-table", "--sweep", d / "wet", "--sweep", d / "dry", "--out", t], capsys
    )
    assert code == 0, err
    assert "2 terrains kept apart (ground/step friction): 0.5/0.5, 0.9/0.9" in out
    tab, meta = read_table(t)
    assert len(tab) == 3 * 3 * 2 and meta["config_hash"] == CFG.model_hash()
    code, out, err = _cli(
        ["lookup", "--table", t, "--height", "2h", "--set", "world.ground_friction=0.7"], capsys
    )
    assert code == 0, err
    assert "between the measured terrains 0.5/0.5 and 0.9/0.9" in out
    wb = float(out.split("T_wb = ")[1].split()[0])
    mean = (_energy("whole_body", 2, 0.5, 0) + _energy("whole_body", 2, 0.9, 0)) / 2
    assert wb == pytest.approx(mean, abs=0.01)
    code, out, err = _cli(["lookup", "--table", t, "--height", "2h"], capsys)
    assert code == 0 and "the table holds 2 terrains" in out and "(measured)" in out
    code, out, _ = _cli(
        ["lookup", "--table", t, "--height", "2h", "--set", "world.ground_friction=0.3"], capsys
    )
    assert code == 0 and "no extrapolation across terrain" in out


@pytest.mark.parametrize(
    ("item", "says"),
    [
        ("world.step_distance_m=0.1", "only the terrain keys"),
        ("world.ground_friction=abc", "world.ground_friction"),
        ("world.ground_friction=0.5,0.6", "give one number"),
        ("world.ground_friction=-1", "ground_friction"),
        ("sim.engine=mujoco", "only the terrain keys"),
    ],
)
def test_lookup_refuses_a_bad_terrain_in_one_line(two_sweeps, capsys, item, says):
    t = two_sweeps / "t1.parquet"
    if not t.exists():
        assert _cli(["build-table", "--sweep", two_sweeps / "dry", "--out", t], capsys)[0] == 0
    code, out, err = _cli(["lookup", "--table", t, "--height", "2h", "--set", item], capsys)
    assert code == 2 and len(err.strip().splitlines()) == 1 and says in err, err
    assert "Traceback" not in err and out == ""


def test_a_transition_on_a_terrain_the_table_holds_is_told_so(tmp_path):
    from cricket_batch.study.table import terrain_note

    p = write_table(
        tmp_path / "t.parquet", build_table(_rows((0.5, 0.9)), H, CFG), CFG.model_hash(), H, CFG
    )
    _, meta = read_table(p)
    assert terrain_note(meta, CFG) is None
    wet = apply_overrides(CFG, [("world.ground_friction", 0.5)])
    assert terrain_note(meta, wet).endswith("it holds 0.5/0.5 (ground/step) among its 2 terrains")
    other = apply_overrides(CFG, [("world.ground_friction", 0.6)])
    assert "among" not in terrain_note(meta, other)


def test_build_table_replaces_a_table_of_the_old_schema(two_sweeps, capsys):
    import cricket_batch as cb

    t = two_sweeps / "old.parquet"
    new = build_table(_one_terrain_rows(), H, CFG)
    meta = table_meta(CFG.model_hash(), H, CFG) | {"schema_version": "1"}
    write_parquet(t, new[TABLE_COLUMNS_V1], meta)
    t.with_suffix(".csv").write_text(new[TABLE_COLUMNS_V1].to_csv(index=False))
    assert cb.lookup(t, "2h", terrain={"ground_friction": 0.9}) == cb.lookup(t, "2h")
    code, _, err = _cli(["build-table", "--sweep", two_sweeps / "dry", "--out", t], capsys)
    assert code == 0, err
    assert read_parquet_meta(t)["schema_version"] == "2"
    assert t.with_suffix(".csv").read_text().startswith("gait,step_height_m,step_height_h,ground")


def test_a_stall_where_the_table_says_rolling_climbs_is_explained_by_a_worse_floor():
    # rolling fails at 3h on floors 0.5 and 0.7, climbs on 0.9
    fail = {("rolling", 3, 0.5), ("rolling", 3, 0.7), ("rolling", 2, 0.5)}
    th = _th(_rows((0.5, 0.7, 0.9), fail=fail))
    est = {"ground_friction": 0.88}
    # at 3h the table says rolling climbs near 0.88: the highest measured floor below it
    # where rolling fails stands in
    assert th.success_rate("rolling", 3 * H, est) >= 0.5
    assert th.stall_terrain(3 * H, est) == {"ground_friction": 0.7, "step_friction": 0.7}
    # at 2h only 0.5 fails
    assert th.stall_terrain(2 * H, est) == {"ground_friction": 0.5, "step_friction": 0.5}
    # where the table already says rolling fails, the estimate explains the stall itself
    assert th.stall_terrain(3 * H, {"ground_friction": 0.6}) == {"ground_friction": 0.6}
    # no measured floor below where rolling fails: the estimate is kept
    assert th.stall_terrain(1 * H, est) == est
    # only floors below the estimate are candidates
    assert th.stall_terrain(3 * H, {"ground_friction": 0.45}) == {"ground_friction": 0.45}
    # without an estimate, the table's own floor is the start
    nominal = Thresholds(build_table(_rows((0.5, 0.7, 0.9), fail=fail), H, CFG), H, CFG.terrain())
    assert nominal.stall_terrain(3 * H) == {"ground_friction": 0.7, "step_friction": 0.7}
