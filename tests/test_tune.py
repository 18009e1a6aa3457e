"""`cricket tune`: the scoring, the search's determinism and resume (on a fake executor
whose "trials" are a formula of the candidate), the tuned config, one real tiny run, and
bad input."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd
import pytest

from cricket_batch.model.config import load_config
from cricket_batch.study.executors import Outcome
from cricket_batch.study.tune import (
    EVALS_FILE,
    TRIALS_FILE,
    TUNED_FILE,
    TuneInputError,
    TuneSettings,
    score,
    tune,
)
from cricket_batch.study.tune_params import PARAMS, ParamError, Space, parse_params

CFG = load_config()
KEYS = ("sway_m", "lift_clearance_m", "move_time_s")


class FakeExecutor:
    """Each trial's energy is a bowl in the parameters (its minimum away from the config's
    own values), the height and seed adding a constant; a sway below 0.03 m fails the
    trial, a lift clearance below 0.02 m is short of margin.  ``stop_after`` trials, it
    raises KeyboardInterrupt (an interrupted run)."""

    def __init__(self, stop_after: int | None = None):
        self.stop_after = stop_after
        self.ran = 0

    def run(self, cfg, config_hash, specs):
        for spec in specs:
            if self.stop_after is not None and self.ran >= self.stop_after:
                raise KeyboardInterrupt
            self.ran += 1
            yield Outcome(spec, self.row(cfg, spec), None, None)

    @staticmethod
    def row(cfg, spec) -> dict:
        v = {k.split(".")[-1]: x for k, x in spec.overrides}
        e = (
            40.0
            + 2000 * (v["sway_m"] - 0.05) ** 2
            + 5000 * (v["lift_clearance_m"] - 0.03) ** 2
            + 50 * v["move_time_s"]
            + 10 * spec.step_height_m
            + spec.seed
        )
        ok = v["sway_m"] >= 0.03
        margin = 0.03 if v["lift_clearance_m"] >= 0.02 else 0.01
        return {
            "trial_id": spec.trial_id,
            "gait": spec.gait,
            "step_height_m": spec.step_height_m,
            "seed": spec.seed,
            "success": ok,
            "failure_reason": None if ok else "unstable",
            "energy_gait_j": e if ok else 5.0,
            "energy_total_j": e + 30,
            "duration_s": 10.0,
            "stability_margin_min_m": margin,
            "distance_m": 0.5 if ok else 0.1,
        }


def settings(**kw) -> TuneSettings:
    base = dict(
        gait="rear_body",
        heights_m=(0.12, 0.18),
        seeds=2,
        budget=13,
        keys=KEYS,
        seed=3,
        sigma0=0.3,
        popsize=4,
    )
    base.update(kw)
    return TuneSettings(**base)


def test_score_orders_climbs_short_margins_and_failures():
    m = CFG.gait.stability_margin_m
    ok = {"success": True, "energy_gait_j": 60.0, "stability_margin_min_m": m + 0.01}
    short = dict(ok, stability_margin_min_m=m - 0.005)
    shorter = dict(ok, stability_margin_min_m=m - 0.015)
    failed_far = {"success": False, "failure_reason": "unstable", "distance_m": 0.6}
    failed_near = dict(failed_far, distance_m=0.05)
    crashed = {"success": False, "failure_reason": "crashed"}
    s = [score(r, CFG, "rear_body", 1000.0) for r in (ok, short, shorter, failed_far, failed_near)]
    assert s[0] == (60.0, True)
    assert [f for _, f in s[1:]] == [False] * 4
    values = [v for v, _ in s]
    assert values == sorted(values) and len(set(values)) == 5
    assert score(crashed, CFG, "rear_body", 1000.0)[0] >= s[4][0]
    # whole_body is scored by the whole trial's energy (T_wb)
    assert score(dict(ok, energy_total_j=99.0), CFG, "whole_body", 1000.0)[0] == 99.0


def test_space_maps_the_box_onto_the_bounds_and_starts_at_the_config():
    sp = Space.of(CFG, KEYS, "rear_body")
    assert sp.values([0, 0, 0]) == sp.lo and sp.values([1, 1, 1]) == sp.hi
    assert sp.values(sp.start(CFG)) == tuple(getattr(CFG.gait, k) for k in KEYS)
    assert sp.values([-1, 2, 0.5])[:2] == (sp.lo[0], sp.hi[1])  # clipped
    sp.check(CFG)
    # the belt speeds' top is the track drive's limit
    hi = PARAMS["backup_speed_m_s"].bounds(CFG)[1]
    assert hi == pytest.approx(CFG.motors.track.speed_limit_rad_s * 0.03)


def test_params_of_another_gait_or_unknown_are_refused():
    assert parse_params("rear_body", None)
    assert parse_params("rear_body", "gait.sway_m, move_time_s") == ("sway_m", "move_time_s")
    with pytest.raises(ParamError, match="stride_m"):
        parse_params("rear_body", "stride_m")
    with pytest.raises(ParamError, match="bogus"):
        parse_params("whole_body", "bogus")
    with pytest.raises(ParamError, match="twice"):
        parse_params("whole_body", "sway_m,sway_m")


def test_finds_a_cheaper_feasible_set_and_writes_a_usable_config(tmp_path):
    from cricket_batch.report.tune_figure import energy_per_evaluation

    res = tune(
        CFG, settings(budget=25), tmp_path / "t", executor=FakeExecutor(),
        draw=energy_per_evaluation,
    )  # fmt: skip
    ev = pd.read_parquet(tmp_path / "t" / EVALS_FILE)
    assert list(ev["evaluation"]) == list(range(25))
    assert ev.loc[0, "generation"] == -1 and bool(ev.loc[0, "feasible"])
    assert res.best is not None and res.best["energy_mean_j"] < res.reference["energy_mean_j"]
    tr = pd.read_parquet(tmp_path / "t" / TRIALS_FILE)
    assert len(tr) == tr["trial_id"].nunique() <= 25 * 4
    tuned = load_config(tmp_path / "t" / TUNED_FILE)
    own = tuned.for_gait(settings().gait).gait
    for k in KEYS:
        assert getattr(own, k) == res.best[k]
    # the gait's own section: [gait], and so the other gait, is the tuned config's
    assert tuned.gait == CFG.gait and set(tuned.gaits) == {settings().gait}
    assert own.stability_margin_m == CFG.gait.stability_margin_m
    assert tuned.motors == CFG.motors
    assert (tmp_path / "t" / "energy_per_evaluation.png").stat().st_size > 1000


def test_interrupted_then_resumed_equals_uninterrupted(tmp_path):
    s = settings()
    tune(CFG, s, tmp_path / "a", executor=FakeExecutor())
    with pytest.raises(KeyboardInterrupt):
        tune(CFG, s, tmp_path / "b", executor=FakeExecutor(stop_after=23))
    partial = pd.read_parquet(tmp_path / "b" / TRIALS_FILE)
    assert 0 < len(partial) < len(pd.read_parquet(tmp_path / "a" / TRIALS_FILE))
    again = FakeExecutor()
    tune(CFG, s, tmp_path / "b", executor=again)
    assert again.ran > 0
    a = pd.read_parquet(tmp_path / "a" / EVALS_FILE)
    b = pd.read_parquet(tmp_path / "b" / EVALS_FILE)
    pd.testing.assert_frame_equal(a, b)
    assert (tmp_path / "a" / TUNED_FILE).read_text() == (tmp_path / "b" / TUNED_FILE).read_text()
    # a finished run resumed runs nothing; a larger budget continues the same search
    idle = FakeExecutor()
    tune(CFG, s, tmp_path / "b", executor=idle)
    assert idle.ran == 0
    tune(CFG, settings(budget=21), tmp_path / "b", executor=FakeExecutor())
    tune(CFG, settings(budget=21), tmp_path / "c", executor=FakeExecutor())
    pd.testing.assert_frame_equal(
        pd.read_parquet(tmp_path / "b" / EVALS_FILE), pd.read_parquet(tmp_path / "c" / EVALS_FILE)
    )


def test_the_seed_sets_the_search(tmp_path):
    runs = {}
    for name, seed in (("a", 3), ("b", 3), ("c", 4)):
        tune(CFG, settings(seed=seed), tmp_path / name, executor=FakeExecutor())
        runs[name] = pd.read_parquet(tmp_path / name / EVALS_FILE)
    pd.testing.assert_frame_equal(runs["a"], runs["b"])
    assert not runs["a"]["x_sway_m"].equals(runs["c"]["x_sway_m"])


def test_a_folder_of_other_settings_is_refused(tmp_path):
    tune(CFG, settings(budget=5), tmp_path / "t", executor=FakeExecutor())
    with pytest.raises(TuneInputError, match="seed"):
        tune(CFG, settings(budget=5, seed=9), tmp_path / "t", executor=FakeExecutor())
    tune(CFG, settings(budget=5, seed=9), tmp_path / "t", executor=FakeExecutor(), fresh=True)


def test_no_feasible_candidate_writes_no_tuned_config(tmp_path):
    class Failing(FakeExecutor):
        @staticmethod
        def row(cfg, spec):
            r = FakeExecutor.row(cfg, spec)
            return dict(r, success=False, failure_reason="stuck")

    res = tune(CFG, settings(budget=5), tmp_path / "t", executor=Failing())
    assert res.best is None and not (tmp_path / "t" / TUNED_FILE).exists()
    assert math.isfinite(pd.read_parquet(tmp_path / "t" / EVALS_FILE)["objective_j"].max())


# ------------------------------------------------------------------------ the CLI
def run_cli(args, capsys):
    from cricket_batch.cli import main

    with pytest.raises(SystemExit) as exc:
        main(args)
    return exc.value.code, capsys.readouterr()


@pytest.mark.parametrize(
    ("extra", "words"),
    [
        (["--gait", "rolling"], ["unknown gait", "rolling"]),
        (["--gait", "hopping"], ["unknown gait", "hopping"]),
        (["--gait", "rear_body", "--budget", "0"], ["budget"]),
        (["--gait", "rear_body", "--params", "stride_m"], ["stride_m"]),
        (["--gait", "whole_body", "--params", "sway_m,wings_m"], ["wings_m"]),
        (["--gait", "rear_body", "--heights", "2x"], ["height"]),
        (["--gait", "rear_body", "--seeds", "0"], ["seeds"]),
    ],
)
def test_bad_input_is_one_line_exit_2_nothing_written(extra, words, tmp_path, capsys):
    out = tmp_path / "out"
    code, cap = run_cli(["tune", "--out", str(out), *extra], capsys)
    assert code == 2, cap
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error:"), cap.err
    for w in words:
        assert w in lines[0], lines[0]
    assert not out.exists()


def test_a_real_tiny_tuning_through_the_cli(tmp_path, capsys):
    """Two short real trials (0.5 s: they time out, and score the failure penalty)."""
    short = tmp_path / "short.toml"
    root = Path(__file__).resolve().parent.parent
    short.write_text(
        f'extends = "{(root / "configs" / "default.toml").as_posix()}"\n'
        "[trial]\nmax_duration_s = 0.5\n"
    )
    out = tmp_path / "t"
    args = ["tune", "--gait", "rear_body", "--heights", "1h", "--seeds", "1", "--budget", "2"]
    args += ["--popsize", "2", "--params", "sway_m", "--jobs", "1", "--out", str(out)]
    from cricket_batch.cli import main

    main([*args, "--config", str(short)])  # returns: no SystemExit on success
    cap = capsys.readouterr()
    tr = pd.read_parquet(out / TRIALS_FILE)
    assert len(tr) == 2 and set(tr["failure_reason"]) == {"timeout"}
    assert (tr["score_j"] > 2000).all()
    assert "no tuned.toml" in cap.out


def test_the_committed_tuned_config_only_retunes_the_gaits():
    """configs/tuned.toml (made by `cricket tune`, each tuned gait's command in its
    comment) extends the default and sets walking gaits' own sections only, within the
    tuner's bounds."""
    path = Path(__file__).resolve().parent.parent / "configs" / "tuned.toml"
    if not path.exists():
        pytest.skip("no configs/tuned.toml")
    text = path.read_text()
    tuned = load_config(path)
    a, b = tuned.model_dump(), CFG.model_dump()
    assert {k for k in a if a[k] != b[k]} == {"gaits"}
    assert tuned.gaits and set(tuned.gaits) <= {"whole_body", "rear_body"}
    for gait, values in tuned.gaits.items():
        assert f"cricket tune --gait {gait}" in text
        assert values
        for k, v in values.items():
            assert PARAMS[k].tunable(gait), (gait, k)
            lo, hi = PARAMS[k].bounds(CFG)
            assert lo <= v <= hi, (gait, k)
