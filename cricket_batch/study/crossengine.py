"""The cross-engine study: the paper's study again on MuJoCo, smaller, beside PyBullet's.

``cricket reproduce`` (on PyBullet) runs it into ``OUT/mujoco/``: the config's gaits at
the paper's heights plus the gaits' reach (``WALK_EXTRA_H``), rolling also up to and past
its limit (``ROLL_EXTRA_H``), seeds 0-2 (``OUT/mujoco/sweep``); the threshold table built
from those trials (``OUT/mujoco/table.parquet``); and the transition trials beside rolling
baselines, seed 0, at the paper's heights (``OUT/mujoco/transition``).  Nothing is tuned
toward either engine's or the paper's numbers: the same config, another engine.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..control.registry import WALKING
from ..model.config import Config
from .layout import CROSS_SWEEP, THRESHOLD_TABLE, TRANSITION
from .sweep import SweepInputError, check_out, make_grid, run_sweep
from .table import build_table, load_sweep_rows, write_table
from .transitions import run_transitions, with_table

PAPER_H = (1.0, 2.0, 3.0)
WALK_EXTRA_H = (3.5, 4.0)  # the gaits' reach (the reach study: about 4h)
ROLL_EXTRA_H = (2.5, 2.75, 3.25, 3.5, 3.75, 4.0)  # the rolling limit, bracketed
SEEDS = 3


def mujoco_config(cfg: Config) -> Config:
    return cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": "mujoco"})})


def run_cross_engine(cfg: Config, out: Path, gaits, jobs=None, progress=None) -> dict:
    """Run the MuJoCo grid, its table and its transitions under ``out``; returns the sweeps'
    and the transitions' results (for the CLI's counts)."""
    out = Path(out)
    mcfg = mujoco_config(cfg)
    h = cfg.h_m
    walk = [g for g in gaits if g != "rolling"]
    grid = make_grid(mcfg, None, ",".join(gaits), SEEDS)
    grid = replace(grid, heights_m=tuple(round(k * h, 9) for k in PAPER_H + WALK_EXTRA_H))
    sweep = out / CROSS_SWEEP
    res = run_sweep(mcfg, grid, sweep, jobs=jobs, progress=progress)
    sweeps = [res]
    if "rolling" in gaits:
        rgrid = replace(
            grid, gaits=("rolling",), heights_m=tuple(round(k * h, 9) for k in ROLL_EXTRA_H)
        )
        sweeps.append(run_sweep(mcfg, rgrid, sweep, jobs=jobs, progress=progress))
    rows, chash = load_sweep_rows([sweep])
    table = build_table(rows, h)
    tpath = write_table(out / THRESHOLD_TABLE, table, chash, h, mcfg)
    tres = None
    if set(WALKING) <= set(walk):
        try:  # the transition trials follow the table: if it changed, run them again
            check_out(out / TRANSITION, with_table(mcfg, tpath).hash())
            stale = False
        except SweepInputError:
            stale = True
        tres, _ = run_transitions(
            mcfg,
            tpath,
            [round(k * h, 9) for k in PAPER_H],
            1,
            out / TRANSITION,
            jobs=jobs,
            fresh=stale,
            progress=progress,
        )
    return {"sweeps": sweeps, "transition": tres, "table": tpath}
