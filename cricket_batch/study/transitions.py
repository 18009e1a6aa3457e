"""Batch runs of the transition: transition trials beside their rolling baselines, run
like a sweep (parallel, resumable) into one ``trials.parquet``."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..io import write_parquet
from ..model.config import Config
from .layout import TRIALS
from .row import file_meta
from .sweep import Grid, read_table, run_sweep

BASELINE_COLUMNS = {
    "success": "baseline_success",
    "energy_total_j": "baseline_energy_j",
    "duration_s": "baseline_duration_s",
}


def merge_baseline(rows):
    """Transition rows beside their rolling-only baselines (same height and seed)."""
    tr = rows[rows["gait"] == "transition"].copy()
    base = rows[rows["gait"] == "rolling"]
    tr["h_key"] = tr["step_height_m"].round(6)
    if len(base):
        b = base[["step_height_m", "seed", *BASELINE_COLUMNS]].rename(columns=BASELINE_COLUMNS)
        b["h_key"] = b.pop("step_height_m").round(6)
        tr = tr.merge(b, on=["h_key", "seed"], how="left")
    else:
        for c in BASELINE_COLUMNS.values():
            tr[c] = pd.NA
    saving = (tr["baseline_energy_j"] - tr["energy_total_j"]) / tr["baseline_energy_j"]
    # the same energy summed in another order differs in the last bits: that is no saving
    tr["energy_saving_frac"] = saving.mask(saving.abs() < 1e-12, 0.0)
    tr = tr.drop(columns=["h_key"]).sort_values(["step_height_m", "seed"], ignore_index=True)
    return tr


def with_table(cfg: Config, table_path) -> Config:
    """``cfg`` with its threshold table set (the table's bytes enter :meth:`Config.hash`)."""
    table = str(Path(table_path).resolve())
    return cfg.model_copy(update={"transition": cfg.transition.model_copy(update={"table": table})})


def run_transitions(
    cfg: Config,
    table_path,
    heights_m,
    seeds: int,
    out,
    *,
    baseline=True,
    executor="local",
    jobs=None,
    ray_address=None,
    fresh=False,
    progress=None,
):
    """Transition trials (and rolling baselines) at every height and seed, in parallel and
    resumable like a sweep; writes ``out/trials.parquet`` with the baseline columns."""
    tcfg = with_table(cfg, table_path)
    gaits = ("transition", "rolling") if baseline else ("transition",)
    grid = Grid(tuple(heights_m), gaits, seeds)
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
    rows = read_table(Path(out))
    merged = merge_baseline(rows)
    write_parquet(Path(out) / TRIALS, merged, file_meta(tcfg.hash()))
    return res, merged
