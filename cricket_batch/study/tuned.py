"""The tuned gaits beside the hand-tuned ones (``cricket tuned``): for each of two configs
(the hand-tuned one and the tuned one, e.g. ``configs/tuned.toml``), the same grid of
rolling and both walking gaits, the threshold table built from it, and the transition
study with that table on the config's floor (every condition beside each mode alone);
and the walking gaits of both configs on MuJoCo at a few heights, seed 0.

Each part is a sweep folder under ``OUT/<name>/`` (``sweep``, ``table.parquet``,
``transition``, ``mujoco``), resumable like every sweep.  The report (report/tuned.py)
reads the folders afterwards.  The library never prints: ``say`` and ``bar`` as in
:mod:`.reproduce`."""

from __future__ import annotations

import contextlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..control.registry import WALKING
from ..model.config import Config
from ..model.overrides import apply_overrides
from .reproduce import _NoBar, _quiet, counts
from .sweep import Grid, read_trials, run_sweep
from .table import build_table, load_sweep_rows, write_table
from .transitions import ALONE, run_alone, run_transitions

NAMES = ("hand", "tuned")  # the two configs' folders under OUT
SWEEP, TABLE, TRANSITION, MUJOCO = "sweep", "table.parquet", "transition", "mujoco"


@dataclass(frozen=True)
class TunedStudy:
    heights_m: tuple  # the grid of every gait
    seeds: int
    transition_heights_m: tuple
    transition_seeds: int
    mujoco_heights_m: tuple  # walking gaits on MuJoCo, seed 0


@dataclass
class TunedRows:
    """What the report reads: each config's sweep rows, transition rows (every condition
    beside each mode alone) and MuJoCo rows, by name (``hand``, ``tuned``)."""

    sweep: dict
    transition: dict
    mujoco: dict


def run_tuned_study(
    configs: dict[str, Config],
    out: Path,
    study: TunedStudy,
    *,
    jobs: int | None = None,
    bar: Callable[[str], contextlib.AbstractContextManager] = lambda label: _NoBar(),
    say: Callable[..., None] = _quiet,
    reuse: tuple = (),
) -> TunedRows:
    """Run the study of each config of ``configs`` (name -> config) into ``out/<name>``;
    a grid trial already finished in a ``reuse`` sweep folder of the same config (the same
    trial id) is copied from there."""
    out = Path(out)
    gaits = ("rolling", *WALKING)
    for name, cfg in configs.items():
        base = out / name
        grid = Grid(tuple(study.heights_m), gaits, study.seeds)
        with bar(f"{name}: grid") as b:
            res = run_sweep(
                cfg, grid, base / SWEEP, jobs=jobs, progress=b.update, reuse=tuple(reuse)
            )
        say(f"{name}: grid: {counts(res)} -> {base / SWEEP}")
        rows, chash = load_sweep_rows([base / SWEEP])
        tpath = write_table(base / TABLE, build_table(rows, cfg.h_m, cfg), chash, cfg.h_m, cfg)
        hs = tuple(study.transition_heights_m)
        trans = base / TRANSITION
        with bar(f"{name}: each mode alone") as b:
            ares = run_alone(
                cfg, hs, study.transition_seeds, trans / ALONE, oracle=True,
                reuse=(base / SWEEP,), jobs=jobs, progress=b.update,
            )  # fmt: skip
        with bar(f"{name}: transitions") as b:
            tres, _ = run_transitions(
                cfg, tpath, hs, study.transition_seeds, trans, alone=ares.table, jobs=jobs,
                progress=b.update,
            )  # fmt: skip
        say(f"{name}: transitions: {counts(tres)} -> {trans}")
        mj = apply_overrides(cfg, [("sim.engine", "mujoco")])
        mgrid = Grid(tuple(study.mujoco_heights_m), tuple(WALKING), 1)
        with bar(f"{name}: MuJoCo") as b:
            mres = run_sweep(mj, mgrid, base / MUJOCO, jobs=jobs, progress=b.update)
        say(f"{name}: MuJoCo: {counts(mres)} -> {base / MUJOCO}")
    return read_tuned(out, tuple(configs))


def read_tuned(out: Path, names=NAMES) -> TunedRows:
    """The rows of a finished study (the report's input)."""
    out = Path(out)
    sweep, trans, mj = {}, {}, {}
    for name in names:
        sweep[name] = read_trials(out / name / SWEEP)
        trans[name] = pd.read_parquet(out / name / TRANSITION / "trials.parquet")
        mj[name] = read_trials(out / name / MUJOCO)
    return TunedRows(sweep, trans, mj)
