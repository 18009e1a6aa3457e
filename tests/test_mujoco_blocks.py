"""MuJoCo blocks (``engine/mujoco_block.py``, ``study/trial._Loop.blocks``): many engine steps
in one call must give exactly the trial that step-by-step stepping gives, rows and series,
including where a per-step rule acts and the block falls back to single steps."""

from __future__ import annotations

import pytest

pytest.importorskip("mujoco")

from cricket_batch.control.base import Controller, Rolling  # noqa: E402
from cricket_batch.control.registry import make_controller  # noqa: E402
from cricket_batch.engine.mujoco_block import BlockRunner  # noqa: E402
from cricket_batch.study.trial import run_trial  # noqa: E402


def _mj(cfg, **mujoco):
    """MuJoCo at one physics step per control step, or as ``mujoco`` says."""
    mujoco = {"physics_substeps": 1, **mujoco}
    return cfg.model_copy(
        update={
            "sim": cfg.sim.model_copy(update={"engine": "mujoco"}),
            "mujoco": cfg.mujoco.model_copy(update=mujoco),
        }
    )


def _same_trial(a, b) -> None:
    ra, rb = a.row, b.row
    # the whole row, its trial id too: block settings are speed only, not in the hash
    diff = [k for k in ra if ra[k] != rb[k] and ra[k] == ra[k]]
    assert not diff, {k: (ra[k], rb[k]) for k in diff}
    sa, sb = a.series, b.series
    assert list(sa.columns) == list(sb.columns) and sa.shape == sb.shape
    bad = [c for c in sa.columns if not sa[c].equals(sb[c])]
    assert not bad, bad


def _count_blocks(monkeypatch) -> dict:
    seen = {"taken": 0, "refused": 0}
    run = BlockRunner.run

    def counted(self, n, every=1):
        blk = run(self, n, every)
        seen["taken" if blk is not None else "refused"] += 1
        return blk

    monkeypatch.setattr(BlockRunner, "run", counted)
    return seen


@pytest.mark.parametrize(
    ("height_h", "seed", "k"), [(1.0, 0, 1), (3.5, 1, 1), (1.0, 0, 2), (3.5, 1, 2)]
)
def test_blocks_give_the_step_by_step_trial(cfg, monkeypatch, height_h, seed, k):
    """Rolling 1h (a success, ending inside a block) and 3.5h (stuck at the face), at one
    and at two physics steps per control step: the same row and the same series, bit for
    bit, with blocks as without."""
    per_step = run_trial(
        _mj(cfg, block_samples=0, physics_substeps=k), "rolling", height_h * cfg.h_m, seed
    )
    seen = _count_blocks(monkeypatch)
    blocks = run_trial(
        _mj(cfg, block_samples=50, physics_substeps=k), "rolling", height_h * cfg.h_m, seed
    )
    assert seen["taken"] >= 5
    _same_trial(per_step, blocks)
    assert per_step.row["success"] == (height_h == 1.0)


@pytest.mark.parametrize("k", [1, 2])
def test_blocks_fall_back_to_steps_where_a_rule_acts(cfg, monkeypatch, k):
    """Too few contact slots for a pod's contacts: those blocks are refused and stepped one
    step at a time, and the trial is still the step-by-step one."""
    c = _mj(cfg, belt_contact_slots=1, physics_substeps=k)
    short = c.model_copy(update={"trial": c.trial.model_copy(update={"max_duration_s": 1.5})})
    per_step = run_trial(
        short.model_copy(update={"mujoco": short.mujoco.model_copy(update={"block_samples": 0})}),
        "rolling",
        cfg.h_m,
        0,
    )
    seen = _count_blocks(monkeypatch)
    blocks = run_trial(short, "rolling", cfg.h_m, 0)
    assert seen["refused"] >= 1
    _same_trial(per_step, blocks)


@pytest.mark.parametrize("k", [1, 2])
def test_dc_motor_belts_ramp_and_limit_in_blocks_as_step_by_step(cfg, k):
    """A weak DC drive: the belts' speeds ramp and sag onto the motor's line at the face;
    blocks step the ramp (surface speeds change each step) and refuse the overloads."""
    tr = cfg.motors.track.model_copy(
        update={"drive": "dc_motor", "supply_voltage_v": 20.0, "ra_ohm": 40.0}
    )
    weak = cfg.model_copy(update={"motors": cfg.motors.model_copy(update={"track": tr})})
    a = run_trial(_mj(weak, block_samples=0, physics_substeps=k), "rolling", 2 * cfg.h_m, 0)
    b = run_trial(_mj(weak, block_samples=20, physics_substeps=k), "rolling", 2 * cfg.h_m, 0)
    _same_trial(a, b)


def test_only_controllers_that_command_nothing_between_samples_run_in_blocks(cfg):
    assert Rolling(cfg).commands_constant()
    assert Controller(cfg).commands_constant()
    assert not make_controller("whole_body", cfg, cfg.h_m).commands_constant()
    assert not make_controller("rear_body", cfg, cfg.h_m).commands_constant()


def test_pybullet_runs_no_blocks(cfg):
    from cricket_batch.study.trial import setup

    sim, *_ = setup(cfg, cfg.h_m, 0)
    try:
        assert sim.supports_blocks is False and sim.run_block(10) is None
    finally:
        sim.close()


def test_a_block_in_which_mujoco_warned_is_refused(cfg, monkeypatch):
    """A rollout stops stepping at a MuJoCo warning: such a block must not be taken."""
    c = _mj(cfg)
    short = c.model_copy(update={"trial": c.trial.model_copy(update={"max_duration_s": 1.0})})
    want = run_trial(short, "rolling", cfg.h_m, 0)
    steps = BlockRunner.engine_steps

    def warned(self, n, start=0):
        steps(self, n, start)
        self.eng.d.warning[0].number = 1  # as if MuJoCo had warned in the rollout

    monkeypatch.setattr(BlockRunner, "engine_steps", warned)
    seen = _count_blocks(monkeypatch)
    got = run_trial(short, "rolling", cfg.h_m, 0)
    assert seen["refused"] >= 1 and seen["taken"] == 0
    _same_trial(want, got)


def test_contact_slots_change_no_result_in_one_process(cfg):
    """The sensor slots are speed only (left out of the hash): trials with other slot
    counts, one after another in one process, give the same trial (each gets a model
    with its own slots, not a cached one with another layout)."""
    trials = [run_trial(_mj(cfg, belt_contact_slots=k), "rolling", 0.06, 0) for k in (16, 4, 16)]
    assert trials[0].row["energy_tracks_j"] > 0
    _same_trial(trials[0], trials[1])
    _same_trial(trials[0], trials[2])


def test_blocks_end_where_the_judge_may_end_the_trial(cfg, monkeypatch):
    """Blocks shrink before the stuck rule could fire and at the success line: a stuck
    rolling trial (3.5h seed 1) and a climb (1h) in 300-sample blocks step no more than
    they keep (without the shrink the stuck trial stepped up to a block in vain)."""
    from cricket_batch.engine.mujoco_block import BlockRunner

    stepped = [0]
    for name in ("engine_steps", "ramp_steps"):
        real = getattr(BlockRunner, name)

        def counted(self, n, *args, _real=real):
            stepped[0] += n
            return _real(self, n, *args)

        monkeypatch.setattr(BlockRunner, name, counted)
    c = _mj(cfg, block_samples=300)
    for height_h, seed, fails in ((3.5, 1, "stuck"), (1.0, 0, None)):
        stepped[0] = 0
        res = run_trial(c, "rolling", height_h * cfg.h_m, seed)
        kept = round((c.sim.settle_s + res.row["duration_s"]) / c.sim.dt_s)
        assert res.row["failure_reason"] == fails
        assert kept <= stepped[0] <= kept + 5, (height_h, stepped[0] - kept)
