"""Batch runs of the transition: transition trials beside each mode alone (rolling, and
with the oracle every registered walking gait) at the same conditions, run like a
sweep (parallel, resumable) into one ``trials.parquet``, judged by :mod:`.decision`."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..control.registry import WALKING
from ..io import write_parquet
from ..model.config import Config
from .decision import add_decisions
from .layout import TRIALS
from .row import file_meta
from .sweep import Grid, fill_axis_columns, read_trials, run_sweep

BASELINE_COLUMNS = {
    "success": "baseline_success",
    "energy_total_j": "baseline_energy_j",
    "duration_s": "baseline_duration_s",
    "stall_energy_j": "baseline_stall_energy_j",  # what stopping costs (decision.STOP_MODE)
}


def alone_gaits() -> tuple[str, ...]:
    """Each mode alone, from the same start: rolling and every registered walking gait."""
    return ("rolling", *WALKING)


def _mode_columns(gait: str) -> dict[str, str]:
    if gait == "rolling":
        return {
            **BASELINE_COLUMNS,
            "failure_reason": "baseline_failure_reason",
            "trial_id": "baseline_trial_id",
        }
    return {
        "success": f"{gait}_success",
        "energy_total_j": f"{gait}_energy_j",
        "duration_s": f"{gait}_duration_s",
        "failure_reason": f"{gait}_failure_reason",
        "trial_id": f"{gait}_trial_id",
    }


def merge_baseline(rows, keys=()):
    """Transition rows beside each mode alone at the same condition (height, seed and the
    swept ``keys``): rolling as ``baseline_*``, each walking gait as ``<gait>_*`` (when
    its rows are there), and the saving against rolling alone."""
    keys = [k for k in keys if k in rows]
    rows = rows.copy()
    for k in keys:  # a key unset in some rows (None) and numbers in others: NaN and floats
        vals = rows[k].dropna()
        if len(vals) and all(isinstance(v, int | float | np.number) for v in vals):
            rows[k] = pd.to_numeric(rows[k], errors="coerce").astype(float)
    tr = rows[rows["gait"] == "transition"].copy()
    keys = [k for k in keys if k not in DECISION_KEYS]  # the modes alone are shared
    tr["h_key"] = tr["step_height_m"].round(6)
    on = ["h_key", "seed", *keys]
    for gait in alone_gaits():
        alone = rows[rows["gait"] == gait]
        cols = _mode_columns(gait)
        if len(alone):
            cols = {k: v for k, v in cols.items() if k in alone}
            b = alone[["step_height_m", "seed", *keys, *cols]].rename(columns=cols)
            b["h_key"] = b.pop("step_height_m").round(6)
            b = b.drop_duplicates(subset=on, keep="last")
            tr = tr.merge(b, on=on, how="left")
        if len(alone) or gait == "rolling":  # every trial of a kind errored: no energies
            for c in _mode_columns(gait).values():
                if c not in tr:
                    tr[c] = pd.NA
    for c in ("energy_total_j", "duration_s"):  # likewise, the transitions themselves
        if c not in tr:
            tr[c] = float("nan")
    for c in ("energy_total_j", "baseline_energy_j"):
        tr[c] = pd.to_numeric(tr[c], errors="coerce")
    saving = (tr["baseline_energy_j"] - tr["energy_total_j"]) / tr["baseline_energy_j"]
    # the same energy summed in another order differs in the last bits: that is no saving
    saving = saving.mask(saving.abs() < 1e-12, 0.0)
    # a saving against a baseline that failed (stuck early, cheap) means nothing: empty
    climbed = tr["baseline_success"].map(lambda v: isinstance(v, bool | np.bool_) and bool(v))
    tr["energy_saving_frac"] = saving.where(climbed.astype(bool)).astype(float)
    first = [k for k in DECISION_KEYS if k in tr]
    tr = tr.drop(columns=["h_key"])
    tr = tr.sort_values([*first, *keys, "step_height_m", "seed"], ignore_index=True)
    return tr


def with_table(cfg: Config, table_path) -> Config:
    """``cfg`` with its threshold table set (the table's bytes enter :meth:`Config.hash`)."""
    table = str(Path(table_path).resolve())
    return cfg.model_copy(update={"transition": cfg.transition.model_copy(update={"table": table})})


ALONE = "alone"  # OUT/alone: the sweep folder of each mode alone (no table in its hash)
DECISION_KEYS = ("transition.criterion",)  # axes that act on the transition trials only


def run_alone(
    cfg: Config,
    heights_m,
    seeds: int,
    out,
    *,
    oracle=False,
    axes=(),
    reuse=(),
    executor="local",
    jobs=None,
    ray_address=None,
    fresh=False,
    progress=None,
):
    """Each mode alone at every condition into ``out`` (a sweep folder of ``cfg``, no
    table): rolling (the baseline), and with ``oracle`` every walking gait.  A trial
    already finished in a ``reuse`` folder of the same config (the same trial id) is
    taken from there, not run again."""
    from .table import as_measured

    gaits = alone_gaits() if oracle else ("rolling",)
    # the modes alone do not decide: one run of each, shared by every criterion
    axes = tuple((k, v) for k, v in axes if k not in DECISION_KEYS)
    grid = Grid(tuple(heights_m), gaits, seeds, axes)
    return run_sweep(
        as_measured(cfg),
        grid,
        out,
        executor=executor,
        jobs=jobs,
        ray_address=ray_address,
        fresh=fresh,
        progress=progress,
        reuse=tuple(reuse),
    )


def run_transitions(
    cfg: Config,
    table_path,
    heights_m,
    seeds: int,
    out,
    *,
    baseline=True,
    alone=None,
    axes=(),
    grid_axes=None,
    executor="local",
    jobs=None,
    ray_address=None,
    fresh=False,
    progress=None,
):
    """Transition trials at every condition (height x seed x ``axes``), in parallel and
    resumable like a sweep; writes ``out/trials.parquet`` with each mode alone beside
    (``alone``: the table of :func:`run_alone`; with the gaits in it, the oracle columns of
    :mod:`decision` too).  Without ``alone`` and with ``baseline`` the rolling baselines
    run in ``out`` itself (as before the oracle).  ``grid_axes`` (default ``axes``): the
    axes this call runs; ``axes`` also names the keys rows are matched on, so a grid
    without axes can be merged with the rows of an earlier one that had them."""
    tcfg = with_table(cfg, table_path)
    gaits = ("transition", "rolling") if (baseline and alone is None) else ("transition",)
    grid = Grid(tuple(heights_m), gaits, seeds, tuple(axes if grid_axes is None else grid_axes))
    res = run_sweep(
        tcfg,
        grid,
        out,
        executor=executor,
        jobs=jobs,
        ray_address=ray_address,
        fresh=fresh,
        progress=progress,
    )
    keys = [k for k, _ in axes]
    rows = fill_axis_columns(read_trials(Path(out)), cfg, keys)
    rows = rows[rows["gait"].isin(gaits)]
    if alone is not None:  # its rows of other terrain groups hold the config's value too
        alone = fill_axis_columns(alone[alone["gait"].isin(alone_gaits())].copy(), cfg, keys)
        rows = pd.concat([rows, alone], ignore_index=True)
    merged = merge_baseline(rows, keys)
    if alone is not None and set(WALKING) <= set(alone["gait"]):
        merged = add_decisions(merged, tcfg.transition.criterion)
    write_parquet(Path(out) / TRIALS, merged, file_meta(tcfg.hash(), grid.engines(tcfg)))
    return res, merged


def table_notes(table, cfg: Config, heights_m, axes=()) -> list[str]:
    """Read the table for ``cfg`` (and every point of the axes): TableError for another
    robot, motor, gait or sim; notes (one line each) for another terrain, and for heights
    where the table has only one gait or none (rolling only, "no walking alternative")."""
    from ..model.config import height_label
    from ..model.overrides import apply_overrides, points
    from .table import Thresholds, read_table, terrain_note

    tab, meta = read_table(table)
    notes = []
    for p in points(axes):
        note = terrain_note(meta, apply_overrides(cfg, p))
        if note and note not in notes:
            notes.append(note)
    th = Thresholds(tab)
    one, none = [], []
    for h in heights_m:
        t = th.at(h)
        have = [k for k in t if t[k] == t[k]]
        if not have:
            none.append(height_label(h, cfg.h_m))
        elif len(have) == 1:
            one.append(f"{height_label(h, cfg.h_m)} ({have[0]} only)")
    if one:
        notes.append("one walking gait in the table at " + ", ".join(one))
    if none:
        notes.append(
            "no walking gait in the table at " + ", ".join(none) + ": rolling only there "
            '(switch_reason "no walking alternative")'
        )
    return notes
