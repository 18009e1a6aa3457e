"""The paper's study (``cricket reproduce``): the sweep of the config's grid, a dense
sweep, the threshold table, the transition study (every condition beside each mode
alone) and, on PyBullet, a smaller MuJoCo cross-check of all of it, each into its place
in a results folder (study/layout.py).  The report and the figures are
drawn from that folder afterwards (``report/``, a layer above this one).

The library never prints: ``say(text, err=False)`` receives the progress notes and
``bar(label)`` makes a progress context whose ``update`` a sweep calls."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from ..control.base import GaitUnavailable
from ..control.registry import WALKING, make_controller
from ..model.config import Config
from .decision import decision_lines
from .layout import CROSS_SWEEP, DENSE, MUJOCO, PAPER, TERRAIN, THRESHOLD_TABLE, TRANSITION
from .sweep import Grid, SweepInputError, check_out, make_grid, run_sweep
from .table import build_table, load_sweep_rows, write_table
from .transitions import ALONE, run_alone, run_transitions, table_notes, with_table


@dataclass(frozen=True)
class Study:
    """The transition study: ``heights_m`` on the config's terrain, ``terrain_heights_m``
    on each terrain of ``terrains`` (groups of axes ``((key, values), ...)``, each group
    crossed within itself, the groups one after the other), ``seeds`` seeds, each
    condition beside every mode alone (``oracle``), decided by each of ``criteria``
    (empty: the config's).  ``table_axes``: the terrains the threshold table is measured
    on besides the config's (the paper grid's heights, gaits and seeds on each)."""

    heights_m: tuple | list
    terrain_heights_m: tuple | list
    terrains: tuple
    seeds: int
    oracle: bool = True
    criteria: tuple = ()
    table_axes: tuple = ()

    @property
    def axes(self) -> tuple:
        """Every terrain key of the study with the values it takes (for matching rows)."""
        keys: dict = {}
        for group in self.terrains:
            for k, vals in group:
                keys.setdefault(k, [])
                keys[k] += [v for v in vals if v not in keys[k]]
        return tuple((k, tuple(v)) for k, v in keys.items())


class _NoBar:
    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        pass

    def update(self, p) -> None:
        pass


def _quiet(text: str, err: bool = False) -> None:
    pass


@dataclass
class Reproduced:
    sweeps: dict  # folder name -> SweepResult
    table_path: Path
    transition: object | None  # the transition runs' SweepResult, None without walking
    transition_rows: object | None  # their merged rows (pandas), every condition
    cross_engine: dict | None  # the MuJoCo cross-check (a PyBullet study only)
    wall_s: float


def counts(res) -> str:
    """One line of a sweep's counts."""
    c = res.manifest["counts"]
    return (
        f"{c['total']} trials ({res.ran} run, {res.resumed} resumed), {c['successes']} "
        f"succeeded, {c['failures']} failed, {c['errors']} errors, {c['crashed']} crashed"
    )


def available_gaits(cfg: Config, say=_quiet) -> list[str]:
    gaits = []
    for g in cfg.sweep.gaits:
        try:
            make_controller(g, cfg, cfg.h_m)
            gaits.append(g)
        except GaitUnavailable:
            say(f"note: gait {g} is not available; skipped", err=True)
    return gaits


def check_outputs(cfg: Config, out: Path) -> None:
    """Refuse (SweepInputError) sweep folders of ``out`` that hold another config, and
    any of its sweep folders a sweep cannot write into as it is (a file in place of
    ``rows/``, a link, ...), before the first trial."""
    from .sweep_folder import check_shape

    for sub in (PAPER, DENSE, TERRAIN):
        check_out(out / sub, cfg.hash())
    trans = out / TRANSITION
    for folder in (trans, trans / ALONE, out / MUJOCO / CROSS_SWEEP, out / MUJOCO / TRANSITION):
        check_shape(folder)
        check_shape(folder / ALONE)
    table = out / THRESHOLD_TABLE
    if table.is_symlink() or (table.exists() and not table.is_file()):
        raise SweepInputError(f"{table} is not a regular file: move it away")


def _sweeps(cfg, grid: Grid, dense_m, out: Path, jobs, bar, say, table_axes=()) -> dict:
    with bar("paper grid") as b:
        done = {PAPER: run_sweep(cfg, grid, out / PAPER, jobs=jobs, progress=b.update)}
    say(f"paper grid: {counts(done[PAPER])} -> {out / PAPER}")
    # the dense grid skips the paper grid's heights (same trials, already in OUT/paper)
    have = {round(h, 6) for h in grid.heights_m}
    dense_m = [h for h in dense_m if round(h, 6) not in have]
    if dense_m:
        dgrid = replace(grid, heights_m=tuple(dense_m))
        with bar("dense grid") as b:
            done[DENSE] = run_sweep(cfg, dgrid, out / DENSE, jobs=jobs, progress=b.update)
        say(f"dense grid: {counts(done[DENSE])} -> {out / DENSE}")
    if table_axes:  # the table's other terrains: the paper grid on each
        tgrid = replace(grid, axes=tuple(table_axes))
        with bar("table terrains") as b:
            done[TERRAIN] = run_sweep(cfg, tgrid, out / TERRAIN, jobs=jobs, progress=b.update)
        say(f"table terrains: {counts(done[TERRAIN])} -> {out / TERRAIN}")
    return done


def _study_runs(study: Study) -> list[tuple[str, tuple, tuple]]:
    """(label, heights, terrain axes) of each part of the study: the config's terrain,
    then each terrain group."""
    runs = [("", tuple(study.heights_m), ())]
    for group in study.terrains:
        label = ", ".join(f"{k.split('.')[-1]} {','.join(map(str, v))}" for k, v in group)
        runs.append((f", {label}", tuple(study.terrain_heights_m), tuple(group)))
    return runs


def _transition_study(cfg, tpath: Path, out: Path, study: Study, jobs, sweeps, bar, say):
    """Every condition of the study beside each mode alone (the sweeps' trials of the
    same condition, same trial id, are copied, not run again), decided by each of the
    study's criteria (the modes alone are run once for all of them)."""
    trans = out / TRANSITION
    # the transition trials are derived from the table: if it changed, run them again
    stale = False
    try:
        check_out(trans, with_table(cfg, tpath).hash())
    except SweepInputError:
        stale = True
        say(f"note: the table changed; {trans} is run again", err=True)
    check_out(trans / ALONE, cfg.hash())
    heights = sorted({*study.heights_m, *study.terrain_heights_m})
    seen = []
    for group in study.terrains or ((),):
        for n in table_notes(tpath, cfg, heights, group):
            if n not in seen:
                seen.append(n)
                say(f"note: {n}", err=True)
    runs = _study_runs(study)
    # 1) each mode alone: the config's terrain, then each terrain group
    alone = None
    for label, hs, ax in runs:
        with bar(f"each mode alone{label}") as b:
            ares = run_alone(
                cfg,
                hs,
                study.seeds,
                trans / ALONE,
                oracle=study.oracle,
                axes=ax,
                reuse=tuple(sweeps),
                jobs=jobs,
                progress=b.update,
            )
        say(f"each mode alone{label}: {counts(ares)} -> {trans / ALONE}")
        alone = ares.table
    # 2) the transitions (every criterion), then one table of every condition beside
    # each mode alone
    crit = (("transition.criterion", tuple(study.criteria)),) if study.criteria else ()
    for i, (label, hs, ax) in enumerate(runs):
        with bar(f"transitions{label}") as b:
            tres, merged = run_transitions(
                cfg,
                tpath,
                hs,
                study.seeds,
                trans,
                alone=alone,
                axes=(*study.axes, *crit),
                grid_axes=(*ax, *crit),
                jobs=jobs,
                fresh=stale and i == 0,
                progress=b.update,
            )
        say(f"transitions{label}: {counts(tres)} -> {trans}")
    for line in decision_lines(merged):
        say(line)
    return tres, merged


def reproduce(
    cfg: Config,
    out: Path,
    dense_m,
    study: Study,
    *,
    jobs: int | None = None,
    bar: Callable[[str], contextlib.AbstractContextManager] = lambda label: _NoBar(),
    say: Callable[..., None] = _quiet,
) -> Reproduced:
    """Run the study into ``out``; resumable like its sweeps."""
    out = Path(out)
    t0 = time.perf_counter()
    gaits = available_gaits(cfg, say)
    grid = make_grid(cfg, None, ",".join(gaits), None)
    sweeps = _sweeps(cfg, grid, dense_m, out, jobs, bar, say, study.table_axes)
    folders = [out / name for name in sweeps]
    rows, chash = load_sweep_rows(folders)
    table = build_table(rows, cfg.h_m, cfg)
    tpath = write_table(out / THRESHOLD_TABLE, table, chash, cfg.h_m, cfg)
    say(f"table: {len(table)} rows -> {tpath}")
    tres = merged = None
    if set(WALKING) <= set(gaits):
        tres, merged = _transition_study(cfg, tpath, out, study, jobs, folders, bar, say)
    else:
        say("walking gaits unavailable: no transition trials", err=True)
    cx = None
    if cfg.sim.engine == "pybullet":
        from .crossengine import run_cross_engine

        with bar("MuJoCo cross-check") as b:
            cx = run_cross_engine(cfg, out / MUJOCO, gaits, jobs=jobs, progress=b.update)
        for name, r in zip(("MuJoCo grid", "MuJoCo rolling limit"), cx["sweeps"], strict=False):
            say(f"{name}: {counts(r)} -> {out / MUJOCO / CROSS_SWEEP}")
        if cx["transition"] is not None:
            say(f"MuJoCo transitions: {counts(cx['transition'])}")
    return Reproduced(sweeps, tpath, tres, merged, cx, time.perf_counter() - t0)
