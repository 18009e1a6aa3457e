"""The Python API for notebooks and scripts: the few calls a study needs, importable from
``cricket_batch`` itself (``import cricket_batch as cb``; docs/API.md).

- :func:`config` - load a config (a file, or the packaged default) with overrides;
- :func:`trial` - run one trial: its row and its series;
- :func:`sweep` - run a grid into a folder (parallel, resumable: the CLI's ``sweep``);
- :func:`rows`, :func:`series` - read a folder's rows and series as pandas;
- :func:`table`, :func:`lookup` - build a threshold table from sweep folders, query it.

Each is a thin layer over the library the CLI uses too; errors are the library's
(:class:`~cricket_batch.model.config.ConfigError`, ``SweepInputError``, ``TableError``),
one line each.  Nothing here prints.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from pathlib import Path

__all__ = ["config", "lookup", "rows", "series", "sweep", "table", "trial"]


def config(path=None, overrides: Mapping[str, object] | None = None, engine: str | None = None):
    """A validated config: ``path`` (None: the packaged ``configs/default.toml``) with
    ``overrides`` applied (``{"world.ground_friction": 0.5}``, validated like ``--set``)
    and ``engine`` ("pybullet" or "mujoco") if given.  Its ``[robot]`` numbers are checked
    against its URDF."""
    from .model.config import load_config
    from .model.overrides import apply_overrides
    from .model.urdfcheck import check_robot_urdf

    cfg = load_config(path)
    items = list((overrides or {}).items())
    if engine is not None:
        items.append(("sim.engine", engine))
    cfg = apply_overrides(cfg, items)
    check_robot_urdf(cfg)
    return cfg


def _height_m(cfg, height) -> float:
    from .model.config import parse_height

    if isinstance(height, int | float):
        return float(height)
    return parse_height(str(height), cfg.h_m, cfg.world.max_step_height_m)


def trial(cfg, gait: str, height, seed: int = 0, overrides: Mapping[str, object] | None = None):
    """Run one trial (``height``: "2h", "0.12m" or metres) and return its
    :class:`~cricket_batch.study.trial.TrialResult`: ``.row`` (a dict, the columns of
    docs/COLUMNS.md), ``.series`` (a DataFrame, one row per sample), ``.meta``."""
    from .study.trial import run_trial

    return run_trial(
        cfg, gait, _height_m(cfg, height), int(seed), overrides=tuple((overrides or {}).items())
    )


def sweep(
    cfg,
    out,
    heights: str | None = None,
    gaits: str | None = None,
    seeds: int | None = None,
    sets: Iterable[str] | None = None,
    jobs: int | None = None,
    fresh: bool = False,
):
    """Run heights x gaits x seeds (x the ``sets`` axes, ``["world.ground_friction=0.5,0.9"]``)
    into the folder ``out``, as ``cricket sweep`` does (what is done there already is
    resumed); each left out falls back to the config's ``[sweep]``.  Returns the
    :class:`~cricket_batch.study.sweep.SweepResult` (``.table``: the folder's rows)."""
    from .study.sweep import make_grid, run_sweep

    grid = make_grid(cfg, heights, gaits, seeds, sets=list(sets) if sets else None)
    return run_sweep(cfg, grid, Path(out), jobs=jobs, fresh=fresh)


def rows(folder):
    """The rows of a result folder (its ``trials.parquet``; a folder of a single trial
    too) as a DataFrame, the row schema version checked."""
    from .study.layout import TRIALS
    from .study.row import read_rows

    return read_rows(Path(folder) / TRIALS)


def series(folder, trial_id: str | None = None):
    """The series of a result folder as one DataFrame (column ``trial_id`` names the
    trial of each sample), or of one trial."""
    import pandas as pd

    from .study.layout import SERIES, SERIES_FILE

    folder = Path(folder)
    if (folder / SERIES_FILE).is_file():  # the folder of `cricket trial`
        df = pd.read_parquet(folder / SERIES_FILE)
        return df if trial_id is None else df[df["trial_id"] == trial_id].reset_index(drop=True)
    if trial_id is not None:
        return pd.read_parquet(folder / SERIES / f"{trial_id}.parquet")
    files = sorted((folder / SERIES).glob("*.parquet"))
    if not files:
        return pd.DataFrame()
    return pd.concat([pd.read_parquet(f) for f in files], ignore_index=True)


def table(sweeps, out, cfg=None):
    """Build the threshold table from sweep folders (one robot and engine; each terrain's
    rows kept apart) into ``out`` (a ``.parquet`` file; a ``.csv`` is written beside it),
    as ``cricket build-table`` does; returns the table (a DataFrame)."""
    from .study.table import (
        TableError,
        build_table,
        load_sweep_rows,
        rows_config,
        write_table,
    )

    cfg = config() if cfg is None else cfg
    folders = [Path(sweeps)] if isinstance(sweeps, str | Path) else [Path(s) for s in sweeps]
    found, chash = load_sweep_rows(folders)
    if chash != cfg.model_hash():
        raise TableError(f"sweeps are of config {chash}, not of this config ({cfg.model_hash()})")
    eff = rows_config(found, cfg)
    tab = build_table(found, eff.h_m, eff)
    write_table(Path(out), tab, eff.model_hash(), eff.h_m, eff)
    return tab


def lookup(table_path, height, cfg=None, terrain=None) -> dict[str, float]:
    """Every walking gait's threshold at ``height`` ("2.3h" or metres) from a table:
    ``{"T_wb": J, "T_rb": J, ...}``, NaN where the table gives none; at ``terrain``
    (e.g. ``{"ground_friction": 0.6}``; default: the table's own)."""
    from .study.table import Thresholds, read_table

    tab, meta = read_table(Path(table_path))  # checked: its track_height_m is a number
    h_m = float(meta["track_height_m"]) if cfg is None else cfg.h_m
    if cfg is None:
        from .model.config import parse_height

        at = height if isinstance(height, int | float) else parse_height(str(height), h_m)
    else:
        at = _height_m(cfg, height)
    return Thresholds(tab, h_m).at(float(at), terrain)
