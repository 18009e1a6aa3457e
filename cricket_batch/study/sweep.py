"""Sweeps: step heights x gaits x seeds, run in parallel, resumable, into Parquet.

Layout of an output folder ``OUT``::

    OUT/manifest.json       config, config hash, grid, versions, times, counts
    OUT/trials.parquet      one row per trial in the folder (the columns of `cricket
                            trial`): the grid's, and those of earlier grids run into it
                            (same config), sorted by gait, step_height_m, seed
    OUT/rows/<id>.parquet   the row of each finished trial, written as it finishes
    OUT/series/<id>.parquet the series of each finished trial (none for errors, crashes)
    OUT/damaged/            files found damaged (unreadable, empty, another trial's or
                            config's), set aside here, never deleted

Every file is written whole or not at all (temporary file, then rename); a trial counts
as done when its row file and (unless it errored or crashed) its series file read back.
A trial whose files do not is set aside in ``OUT/damaged/``, named in
``SweepResult.damaged``, and run again.  Resume is the default: a trial of the grid that
is done in ``OUT`` is not run again.  An interrupted sweep (Ctrl-C, SIGTERM, a full
disk) still writes ``OUT/trials.parquet`` of the trials that finished, when it can.  ``fresh=True``
removes the sweep's files first.  A folder holding results of another config hash is
refused.  Library code never prints: pass ``progress`` to hear about each trial.
"""

from __future__ import annotations

import contextlib
import dataclasses
import math
import os
import shutil
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..io import atomic_write_json, write_parquet
from ..model.config import Config
from .executors import ExecutorUnavailable, Outcome, TrialSpec, make_executor
from .layout import DAMAGED, MANIFEST, ROWS, SERIES  # noqa: F401 - DAMAGED re-exported
from .layout import TRIALS as TABLE
from .row import CRASHED, file_meta, is_broken, is_error
from .sweep_folder import (  # noqa: F401 - re-exported: the sweep's public names
    LOCK,
    DamagedFile,
    _clear,
    _drop_temporaries,
    _folder_hash,
    _locked,
    _read_row,
    check_out,
    check_row_file,
    check_series_file,
    done_ids,
    scan_done,
)
from .sweep_grid import (  # noqa: F401 - re-exported
    MAX_SEEDS,
    MAX_TRIALS,
    Grid,
    SweepInputError,
    make_grid,
    parse_axes,
)
from .sweep_manifest import (
    _counts,
    _kind,
    _now,
    _previous_manifest,
    _start_manifest,
    _write_manifest_somehow,
)

SORT_KEYS = ["gait", "step_height_m", "seed"]


class SweepStopped(RuntimeError):
    """The sweep could not go on (the disk is full, ...): the finished trials are kept,
    the manifest says ``interrupted``, running it again resumes."""


NO_SPACE_ERRNOS = {28, 122}  # ENOSPC, EDQUOT (a full disk, a full quota)


# --------------------------------------------------------------------------- running
@dataclass
class Progress:
    """Passed to the ``progress`` callback: once before the first trial (``outcome`` is
    None; ``done`` counts resumed trials) and once after each trial."""

    done: int
    total: int
    successes: int
    failures: int  # physical failures: stuck, tipped, timeout, ...
    broken: int  # errored or crashed
    outcome: Outcome | None = None
    jobs: int | None = None  # worker processes used (after the cap)
    jobs_requested: int | None = None  # what was asked for (None: the default)


@dataclass
class SweepResult:
    out: Path
    table: pd.DataFrame
    manifest: dict
    ran: int
    resumed: int
    outcomes: list[Outcome] = field(default_factory=list)
    damaged: list[DamagedFile] = field(default_factory=list)

    @property
    def errors(self) -> int:
        fr = self.table["failure_reason"]
        return int(fr.map(is_error).sum())

    @property
    def crashed(self) -> int:
        return int((self.table["failure_reason"] == CRASHED).sum())

    @property
    def successes(self) -> int:
        return int(self.table["success"].astype(bool).sum())

    @property
    def exit_status(self) -> int:
        """0 when every trial ran, 1 when any trial errored or crashed."""
        return 1 if self.errors or self.crashed else 0


def assemble(rows: list[dict]) -> pd.DataFrame:
    """One table from trial rows, sorted by gait, step height and seed.  Column order:
    that of the first complete row (a row from a trial that produced a result), then any
    other columns as first met; rows without a column get NaN."""
    if not rows:
        return pd.DataFrame(columns=["trial_id", *SORT_KEYS, "success", "failure_reason"])
    rows = sorted(rows, key=lambda r: (r["gait"], r["step_height_m"], r["seed"]))
    full = max(rows, key=len)
    cols = list(dict.fromkeys([*full.keys(), *(k for r in rows for k in r)]))
    df = pd.DataFrame.from_records(rows, columns=cols)
    return df.reset_index(drop=True)


def fill_axis_columns(table: pd.DataFrame, cfg: Config, keys) -> pd.DataFrame:
    """A swept key's column holds the config's own value in rows run without that key
    (e.g. reused from a sweep of the plain config)."""
    from ..model.overrides import get_key

    for k in keys:
        v = get_key(cfg, k)
        if k not in table:
            table[k] = v
        elif v is not None:
            table[k] = table[k].where(table[k].notna(), v)
    return table


def read_trials(out: Path) -> pd.DataFrame:
    """The folder's ``trials.parquet`` (every trial done in it)."""
    return pd.read_parquet(Path(out) / TABLE)


def run_sweep(
    cfg: Config,
    grid: Grid,
    out: str | Path,
    *,
    executor: str | object = "local",
    jobs: int | None = None,
    ray_address: str | None = None,
    fresh: bool = False,
    retry_failed: bool = False,
    progress: Callable[[Progress], None] | None = None,
    reuse: tuple = (),
) -> SweepResult:
    """Run the grid's trials that are not yet in ``out`` and assemble ``out/trials.parquet``.

    ``executor`` is ``"local"`` (a pool of ``jobs`` processes, default one per core),
    ``"ray"`` (Ray tasks on ``ray_address``, ``RAY_ADDRESS`` or a local Ray), or an object
    with ``run(cfg, config_hash, specs) -> iterator of Outcome``.  ``retry_failed`` runs
    again the trials recorded as errored or crashed.  Raises :class:`SweepInputError` for
    bad input before anything is written.

    ``reuse``: other sweep folders of the same config; a trial of the grid already
    finished there (same trial id) is copied in and counts as resumed, not run again."""
    out = Path(out)
    if jobs is not None and jobs < 1:
        raise SweepInputError(f"--jobs must be >= 1, got {jobs}")
    config_hash = cfg.hash()
    check_out(out, config_hash, fresh, what_of(cfg))
    if isinstance(executor, str):
        try:
            ex = make_executor(executor, jobs, ray_address)
        except (ValueError, ExecutorUnavailable) as exc:
            raise SweepInputError(str(exc)) from None
    else:
        ex = executor
    out.mkdir(parents=True, exist_ok=True)
    with _locked(out):
        return _run_locked(
            cfg, grid, out, ex, config_hash, fresh, retry_failed, progress, jobs, reuse
        )


def what_of(cfg: Config) -> str:
    """What a folder's hash stands for: the config, plus the threshold table if one is set."""
    return "config or threshold table" if cfg.transition.table else "config"


def _copy_reused(out: Path, specs: list[TrialSpec], config_hash: str, reuse) -> None:
    """Copy the finished trials of ``specs`` from the ``reuse`` folders (same config
    hash only) into ``out`` (series first, then the row: a row means done)."""
    have = done_ids(out)
    for src in reuse:
        src = Path(src)
        if not src.is_dir() or src.resolve() == out.resolve():
            continue
        if _folder_hash(src) != config_hash:
            continue
        theirs = done_ids(src)
        for s in specs:
            tid = s.trial_id
            if tid in have or tid not in theirs:
                continue
            try:  # only what reads back whole is copied (theirs is not ours to set aside)
                row = check_row_file(src / ROWS / f"{tid}.parquet", tid, config_hash)
                if is_broken(row.get("failure_reason")):
                    continue
                check_series_file(src / SERIES / f"{tid}.parquet", tid)
            except ValueError:
                continue
            (out / SERIES).mkdir(parents=True, exist_ok=True)
            (out / ROWS).mkdir(parents=True, exist_ok=True)
            ser = src / SERIES / f"{tid}.parquet"
            if ser.is_file():
                shutil.copyfile(ser, out / SERIES / f".{tid}.parquet.reuse.tmp")
                os.replace(out / SERIES / f".{tid}.parquet.reuse.tmp", out / SERIES / ser.name)
            shutil.copyfile(src / ROWS / f"{tid}.parquet", out / ROWS / f".{tid}.reuse.tmp")
            os.replace(out / ROWS / f".{tid}.reuse.tmp", out / ROWS / f"{tid}.parquet")
            have.add(tid)


def _run_locked(cfg, grid, out, ex, config_hash, fresh, retry_failed, progress, jobs, reuse=()):
    check_out(out, config_hash, fresh, what_of(cfg))  # again, now that we hold the lock
    if fresh:
        _clear(out)
    _drop_temporaries(out)
    damaged: list[DamagedFile] = []
    previous = _previous_manifest(out, damaged)
    specs = grid.specs(config_hash, cfg)
    known, rows = _finished_rows(out, specs, config_hash, reuse, retry_failed, damaged)
    pending = [s for s in specs if s.trial_id not in rows]
    jobs_requested = jobs
    if getattr(ex, "name", None) in ("local", "ray") and hasattr(ex, "jobs"):
        cores = None if getattr(ex, "address", None) in (None, "local") else 10**9
        ex.jobs = cap_jobs(jobs, len(pending), cores)  # a cluster: only the pending cap
    started = _now()
    t0 = time.perf_counter()
    meta = file_meta(config_hash, grid.engines(cfg))
    manifest = _start_manifest(cfg, config_hash, grid, ex, jobs, previous, started, damaged)
    manifest["counts"] = {"total": grid.size, "resumed": len(rows), "to_run": len(pending)}
    atomic_write_json(out / MANIFEST, manifest)

    counts = Counter(_kind(r) for r in rows.values())

    def tell(outcome=None):
        if progress is not None:
            n = (counts["success"], counts["failure"], counts["broken"])
            running = (getattr(ex, "jobs", jobs), jobs_requested)
            progress(Progress(len(rows), grid.size, *n, outcome, *running))

    tell()
    outcomes: list[Outcome] = []
    peak_rss = 0.0
    status = "running"
    table = None
    folder = (out, cfg, grid, specs, known, meta)
    try:
        for oc in ex.run(cfg, config_hash, pending):
            _write_outcome(out, oc, meta, len(rows))
            rows[oc.spec.trial_id] = oc.row
            outcomes.append(oc)
            counts[_kind(oc.row)] += 1
            peak_rss = max(peak_rss, float(oc.stats.get("peak_rss_mb") or 0.0))
            tell(oc)
            oc.series = None  # written; a long sweep must not hold every series in memory
        missing = [s.trial_id for s in specs if s.trial_id not in rows]
        if missing:
            raise RuntimeError(f"the executor returned no result for {len(missing)} trials")
        table = _final_table(out, cfg, grid, specs, known, rows, outcomes)
        write_parquet(out / TABLE, table, meta)
        manifest["table_rows"] = len(table)
        status = "complete"
    except (KeyboardInterrupt, SweepStopped):
        status = "interrupted"
        _write_partial_table(*folder, rows)
        raise
    except OSError as exc:
        status = "interrupted"
        _write_partial_table(*folder, rows)
        raise SweepStopped(
            f"cannot write into {out} ({exc.strerror or exc}): the {len(rows)} finished "
            "trials are kept; run the same command again to resume"
        ) from None
    except BaseException:
        status = "failed"
        raise
    finally:
        finished = _now()
        manifest.update(
            finished_at=finished, status=status, counts=_counts(grid, rows, outcomes, counts)
        )
        run = {"started_at": started, "finished_at": finished, "status": status}
        run.update(ran=len(outcomes), executor=manifest["executor"], jobs=manifest["jobs"])
        run["wall_s"] = round(time.perf_counter() - t0, 3)
        run["worker_peak_rss_mb"] = round(peak_rss, 1) if peak_rss else None
        manifest["history"].append(run)
        _write_manifest_somehow(out / MANIFEST, manifest)
    return SweepResult(
        out, table, manifest, len(outcomes), len(rows) - len(outcomes), outcomes, damaged
    )


def _finished_rows(out: Path, specs, config_hash: str, reuse, retry_failed: bool, damaged):
    """(every trial done in the folder, the rows of this grid's: not run again).  Trials
    of the ``reuse`` folders are copied in first; a damaged file is added to ``damaged``
    (its trial is run again when it is of this grid); with ``retry_failed`` the errored
    and crashed trials are not kept."""
    if reuse:
        _copy_reused(out, specs, config_hash, reuse)
    known, bad = scan_done(out, config_hash)
    in_grid = {s.trial_id for s in specs}
    damaged += [dataclasses.replace(d, rerun=d.trial_id in in_grid) for d in bad]
    rows: dict[str, dict] = {s.trial_id: known[s.trial_id] for s in specs if s.trial_id in known}
    if retry_failed:
        for tid in [t for t, r in rows.items() if is_broken(r.get("failure_reason"))]:
            del rows[tid]
    return known, rows


def _write_outcome(out: Path, oc, meta: dict, n_done: int) -> None:
    """A finished trial's series and row files (a full disk stops the sweep)."""
    tid = oc.spec.trial_id
    try:
        if oc.series is not None:
            write_parquet(out / SERIES / f"{tid}.parquet", oc.series, oc.meta or meta)
        write_parquet(out / ROWS / f"{tid}.parquet", pd.DataFrame([oc.row]), oc.meta or meta)
    except OSError as exc:
        if exc.errno in NO_SPACE_ERRNOS:
            raise SweepStopped(
                f"no space left on the device writing trial {tid} into {out} "
                f"({exc.strerror or exc}): the {n_done} finished trials are kept; "
                "free some space and run the same command again to resume"
            ) from None
        raise


def _final_table(out: Path, cfg, grid, specs, known: dict, rows: dict, outcomes):
    """The folder's table: from the files, so a resumed sweep's table is built exactly
    like a fresh one's; trials of earlier grids in the folder (same config) stay in it."""
    spec_ids = {s.trial_id for s in specs}
    ran = {oc.spec.trial_id for oc in outcomes}
    earlier = [r for t, r in sorted(known.items()) if t not in spec_ids]
    table = assemble(
        [_read_row(out, s.trial_id) if s.trial_id in ran else rows[s.trial_id] for s in specs]
        + earlier
    )
    return fill_axis_columns(table, cfg, [k for k, _ in grid.axes])


def _write_partial_table(out: Path, cfg, grid, specs, known: dict, meta: dict, rows: dict):
    """On an interrupt: the table of every trial done in the folder (the grid's and
    earlier grids'), if it can be written."""
    spec_ids = {s.trial_id for s in specs}
    earlier = [r for t, r in sorted(known.items()) if t not in spec_ids]
    with contextlib.suppress(Exception):
        table = fill_axis_columns(
            assemble([rows[s.trial_id] for s in specs if s.trial_id in rows] + earlier),
            cfg,
            [k for k, _ in grid.axes],
        )
        write_parquet(out / TABLE, table, meta)


# --------------------------------------------------------------------------- summary
def summarize(table: pd.DataFrame, keys=()) -> pd.DataFrame:
    """Per gait (per value of the swept ``keys``) and step height: trials, successes,
    errors + crashes, mean total energy of the successful trials (J, NaN when none) and
    of all trials that ran."""
    out = []
    keys = [k for k in keys if k in table]
    for group, g in table.groupby(["gait", *keys, "step_height_m"], sort=True):
        gait, h = group[0], group[-1]
        ok = g["success"].astype(bool)
        broken = g["failure_reason"].map(is_broken)
        e = g["energy_total_j"] if "energy_total_j" in g else pd.Series(math.nan, g.index)
        out.append(
            {
                "gait": gait,
                **dict(zip(keys, group[1:-1], strict=True)),
                "step_height_m": float(h),
                "step_label": g["step_label"].iloc[0],
                "trials": len(g),
                "successes": int(ok.sum()),
                "broken": int(broken.sum()),
                "mean_energy_success_j": float(e[ok].mean()) if ok.any() else math.nan,
                "mean_energy_j": float(e[~broken].mean()) if (~broken).any() else math.nan,
            }
        )
    return pd.DataFrame(out)


def default_jobs() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def cap_jobs(requested: int | None, pending: int, cores: int | None = None) -> int:
    """Worker processes for ``pending`` trials: what was asked (default: one per core),
    but never more than the cores, nor than the trials to run (at least 1)."""
    cores = default_jobs() if cores is None else cores
    want = cores if requested is None else requested
    return max(1, min(want, cores, pending))
