"""One gait's own values: ``[gaits.NAME]`` over ``[gait]``, read by that gait alone."""

from __future__ import annotations

import pytest

from cricket_batch.cli import main
from cricket_batch.control.registry import check_gait_sections, make_controller
from cricket_batch.model.config import ConfigError, load_config
from cricket_batch.model.overrides import apply_overrides, parse_set
from cricket_batch.study.trial import run_trial

CFG = load_config()


def own(**kw):
    return apply_overrides(CFG, [(f"gaits.{g}.{k}", v) for (g, k), v in kw.items()])


def test_a_gait_reads_its_own_values_and_the_other_gait_does_not():
    cfg = apply_overrides(CFG, [("gaits.rear_body.sway_m", 0.05)])
    assert cfg.gait == CFG.gait  # [gait] itself is untouched
    assert cfg.for_gait("rear_body").gait.sway_m == 0.05
    assert cfg.for_gait("whole_body").gait == CFG.gait
    assert CFG.for_gait("rear_body") is CFG  # no section: the config itself
    assert make_controller("rear_body", cfg, 0.06).g.sway_m == 0.05
    assert make_controller("whole_body", cfg, 0.06).g.sway_m == CFG.gait.sway_m


def test_the_hash_moves_only_when_a_gait_reads_something_else():
    same = apply_overrides(CFG, [("gaits.rear_body.sway_m", CFG.gait.sway_m)])
    assert same.hash() == CFG.hash()  # equal to [gait]: the same physics
    a = apply_overrides(CFG, [("gaits.rear_body.sway_m", 0.05)])
    b = apply_overrides(CFG, [("gaits.whole_body.sway_m", 0.05)])
    assert len({CFG.hash(), a.hash(), b.hash()}) == 3
    # a whole number is the same value as the float
    c = apply_overrides(CFG, [("gaits.rear_body.settle_max_s", 1)])
    d = apply_overrides(CFG, [("gaits.rear_body.settle_max_s", 1.0)])
    assert c.hash() == d.hash()


@pytest.mark.parametrize(
    "item, words",
    [
        ("gaits.rear_body.bogus=1", "unknown config key 'gaits.rear_body.bogus'"),
        ("gaits.rear_body.sway_m=-1", "gaits.rear_body.sway_m"),
        ("gaits.rear_body.sway_m=true", "takes a number"),
        ("gaits.rear_body=1", "unknown config key"),
    ],
)
def test_bad_set_keys_are_refused(item, words):
    with pytest.raises(ConfigError, match=words):
        parse_set(CFG, [item])


def test_a_section_of_no_walking_gait_is_refused(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('extends = "cricket:default"\n[gaits.rear_bdy]\nsway_m = 0.05\n')
    cfg = load_config(bad)
    with pytest.raises(ConfigError, match="'rear_bdy' is not a walking gait"):
        check_gait_sections(cfg)
    with pytest.raises(ConfigError, match="'rolling' is not a walking gait"):
        check_gait_sections(CFG, ["gaits.rolling.sway_m"])
    out = tmp_path / "out"
    for args in (
        ["trial", "--gait", "rear_body", "--height", "1h", "--config", str(bad)],
        ["sweep", "--heights", "1h", "--gaits", "rear_body", "--seeds", "1",
         "--set", "gaits.rolling.sway_m=0.05"],
    ):  # fmt: skip
        with pytest.raises(SystemExit) as exc:
            main([*args, "--out", str(out)])
        err = capsys.readouterr().err.strip().splitlines()
        assert exc.value.code == 2 and len(err) == 1 and "not a walking gait" in err[0], err
        assert not out.exists()


@pytest.mark.slow  # two walking trials; the fast tests check the controller's config
def test_a_gait_section_acts_like_the_shared_value_on_that_gait():
    """The physics: rear-body with its own sway equals rear-body with [gait]'s sway set
    the same, bit for bit (the other gait's section is not read by it: see the first
    test, the controller's config is [gait] itself)."""
    h = 0.06
    shared = run_trial(apply_overrides(CFG, [("gait.sway_m", 0.05)]), "rear_body", h, 0).row
    mine = run_trial(apply_overrides(CFG, [("gaits.rear_body.sway_m", 0.05)]), "rear_body", h, 0)
    assert mine.row["energy_total_j"] == shared["energy_total_j"]
    assert mine.row["duration_s"] == shared["duration_s"]
