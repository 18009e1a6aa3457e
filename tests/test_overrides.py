"""``--set KEY=V1,V2`` axes: parsing, validation through the config model, trial ids."""

import pytest

from cricket_batch.model.config import ConfigError, load_config
from cricket_batch.model.overrides import apply_overrides, effective, parse_set, points
from cricket_batch.study.sweep import Grid, SweepInputError, make_grid
from cricket_batch.study.trial import perturbation, trial_id


@pytest.fixture(scope="module")
def cfg():
    return load_config()


def test_parse_set_canonical_values_and_cross_product(cfg):
    axes = parse_set(cfg, ["world.ground_friction=0.50,0.7,0.5", "world.step_friction=0.3"])
    assert axes == (("world.ground_friction", (0.5, 0.7)), ("world.step_friction", (0.3,)))
    assert points(axes) == [
        (("world.ground_friction", 0.5), ("world.step_friction", 0.3)),
        (("world.ground_friction", 0.7), ("world.step_friction", 0.3)),
    ]
    assert points(()) == [()]
    # an int is validated into the field's float; a bare word is a string
    assert parse_set(cfg, ["world.ground_friction=1"]) == (("world.ground_friction", (1.0,)),)
    axes = parse_set(cfg, ["motors.track.drive=speed_source"])
    assert axes == (("motors.track.drive", ("speed_source",)),)


@pytest.mark.parametrize(
    "item, match",
    [
        ("world.ground_fricton=0.5", "unknown config key 'world.ground_fricton'"),
        ("world.ground_friction=-1", "invalid value for 'world.ground_friction'"),
        ("world.ground_friction=abc", "invalid value for 'world.ground_friction'"),
        ("world.ground_friction=0.5,", "empty value"),
        ("world.ground_friction=nan", "not a finite number"),
        ("world=1", "section"),
        ("world.ground_friction", "expected KEY=V1"),
        ("sweep.seeds=3", "cannot be swept"),
        ("transition.table=x.parquet", "cannot be swept"),
        ("motors.track.drive=hydraulic", "invalid value for 'motors.track.drive'"),
    ],
)
def test_bad_set_names_the_problem(cfg, item, match):
    with pytest.raises(ConfigError, match=match):
        parse_set(cfg, [item])


def test_a_key_set_twice_is_refused(cfg):
    with pytest.raises(ConfigError, match="set twice"):
        parse_set(cfg, ["world.ground_friction=0.5", "world.ground_friction=0.7"])


def test_make_grid_crosses_axes_and_checks_combinations(cfg):
    g = make_grid(cfg, "1h,2h", "rolling", 2, sets=["world.ground_friction=0.5,0.7"])
    assert g.size == 8 and len(g.specs(cfg.hash(), cfg)) == 8
    # a value that breaks a cross-key rule of the config (shear needs a speed-source drive)
    with pytest.raises(SweepInputError, match="shear_modulus_m"):
        make_grid(
            cfg.model_copy(
                update={
                    "motors": cfg.motors.model_copy(
                        update={
                            "track": cfg.motors.track.model_copy(
                                update={"drive": "dc_motor", "supply_voltage_v": 24.0}
                            )
                        }
                    )
                }
            ),
            "1h",
            "rolling",
            1,
            sets=["track.shear_modulus_m=0.002"],
        )


def test_a_value_equal_to_the_configs_own_is_the_same_trial(cfg):
    h = cfg.hash()
    g = Grid((0.06,), ("rolling",), 1, (("world.ground_friction", (0.5, 0.9)),))
    ids = [s.trial_id for s in g.specs(h, cfg)]
    assert ids[1] == trial_id(h, "rolling", 0.06, 0)  # 0.9 is the default's own value
    assert ids[0] != ids[1]
    wet = apply_overrides(cfg, [("world.ground_friction", 0.5)])
    assert ids[0] == trial_id(wet.hash(), "rolling", 0.06, 0)  # named by its effective config
    assert effective(cfg, (("world.ground_friction", 0.9),)) == ()
    with pytest.raises(ValueError, match="needs the config"):
        g.specs(h)


def test_overrides_reach_the_trial_and_seed_perturbation(cfg):
    c = apply_overrides(cfg, [("world.ground_friction", 0.5), ("world.step_friction", 0.3)])
    assert c.world.ground_friction == 0.5 and c.world.step_friction == 0.3
    assert cfg.world.ground_friction == 0.9  # frozen original untouched
    p0, p1 = perturbation(c, 0), perturbation(c, 1)
    assert (p0.friction, p0.step_friction_or_ground) == (0.5, 0.3)
    # a seed's friction factor scales the ground and the step alike
    assert p1.step_friction_or_ground / 0.3 == pytest.approx(p1.friction / 0.5)
    # unset, the step has the ground's friction
    assert perturbation(cfg, 1).step_friction_or_ground == perturbation(cfg, 1).friction


def test_default_step_friction_keeps_the_hash(cfg):
    same = apply_overrides(cfg, [("world.step_friction", None)])
    assert same.model_hash() == cfg.model_hash()
    wet = apply_overrides(cfg, [("world.step_friction", 0.3)])
    assert wet.model_hash() != cfg.model_hash()
