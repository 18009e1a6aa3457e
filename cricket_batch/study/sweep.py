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
import datetime as _dt
import json
import math
import os
import platform
import shutil
import time
from collections import Counter
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from .._version import __version__
from ..control.registry import GAITS, choices
from ..io import atomic_write_json, read_parquet_meta, write_parquet
from ..model.config import Config, height_label, parse_heights
from .executors import ExecutorUnavailable, Outcome, TrialSpec, make_executor
from .layout import DAMAGED, MANIFEST, ROWS, SERIES
from .layout import TRIALS as TABLE
from .row import CRASHED, SCHEMA_VERSION, file_meta, is_broken, is_error, trial_id

SORT_KEYS = ["gait", "step_height_m", "seed"]
LOCK = ".sweep.lock"
MAX_SEEDS = 100_000  # seeds 0 .. N-1 of one sweep
MAX_TRIALS = 100_000  # trials of one grid


class SweepInputError(ValueError):
    """Bad input to a sweep (grid, jobs, output folder): nothing has been written."""


class SweepStopped(RuntimeError):
    """The sweep could not go on (the disk is full, ...): the finished trials are kept,
    the manifest says ``interrupted``, running it again resumes."""


NO_SPACE_ERRNOS = {28, 122}  # ENOSPC, EDQUOT (a full disk, a full quota)


@dataclass(frozen=True)
class DamagedFile:
    """A trial's file that did not read back, and where it was set aside."""

    trial_id: str
    path: str  # relative to the sweep folder, where it was
    problem: str
    moved_to: str | None = None
    rerun: bool = False  # a trial of the grid being run (so run again now)


# --------------------------------------------------------------------------- the grid
@dataclass(frozen=True)
class Grid:
    heights_m: tuple[float, ...]
    gaits: tuple[str, ...]
    seeds: int
    axes: tuple = ()  # ((config key, (values...)), ...) from --set: crossed with the rest

    @property
    def size(self) -> int:
        n = 1
        for _, values in self.axes:
            n *= len(values)
        return len(self.heights_m) * len(self.gaits) * self.seeds * n

    def specs(self, config_hash: str, cfg: Config | None = None) -> list[TrialSpec]:
        """One spec per trial, named by :func:`row.identify` (its effective config: a
        value equal to the config's own gives the same trial id as no value).  Without
        axes, ``config_hash`` (the config's) names them; with axes ``cfg`` is needed."""
        from ..model.overrides import points

        pts = points(self.axes)
        if self.axes and cfg is None:
            raise ValueError("a grid with axes needs the config to name its trials")
        hashes = {p: effective_hash(cfg, p) if p else config_hash for p in pts}
        return [
            TrialSpec(trial_id(hashes[p], g, h, s), g, h, s, p)
            for g in self.gaits
            for p in pts
            for h in self.heights_m
            for s in range(self.seeds)
        ]

    def engines(self, cfg: Config) -> list[str]:
        """The engines the grid's trials run on (sorted)."""
        from ..model.overrides import apply_overrides, points

        return sorted({apply_overrides(cfg, p).sim.engine for p in points(self.axes)})

    def describe(self, h_m: float) -> dict:
        from ..model.overrides import describe

        return {
            "heights_m": list(self.heights_m),
            "height_labels": [height_label(h, h_m) for h in self.heights_m],
            "gaits": list(self.gaits),
            "seeds": self.seeds,
            "axes": describe(self.axes),
            "n_trials": self.size,
        }


def effective_hash(cfg: Config, point) -> str:
    """The config hash of ``cfg`` with a point of the axes applied."""
    from ..model.overrides import apply_overrides

    return apply_overrides(cfg, point).hash()


def _split(text: str) -> list[str]:
    return [p.strip() for p in text.split(",")]


def make_grid(
    cfg: Config,
    heights: str | None = None,
    gaits: str | None = None,
    seeds: int | None = None,
    check_available: bool = True,
    sets: list[str] | None = None,
) -> Grid:
    """The grid from the command line (``heights="1h,2h"`` or ``"0.5h:3.5h:0.25h"``,
    ``gaits="rolling,<a walking gait>"``, ``seeds=N`` for seeds 0..N-1), each falling back to
    the config's ``[sweep]`` section.  Duplicates are dropped (first one kept).

    With ``check_available``, a gait that is not implemented yet is bad input too.
    Raises :class:`SweepInputError` naming the problem."""
    sw = cfg.sweep
    if heights is not None:
        h_items, h_from = [heights], "--heights"
    else:
        h_items, h_from = list(sw.heights), "config [sweep] heights"
    hs: list[float] = []
    for item in h_items:
        try:
            hs.extend(parse_heights(str(item), cfg.h_m, cfg.world.max_step_height_m))
        except ValueError as exc:
            raise SweepInputError(f"{h_from}: {exc}") from None
    hs = list(dict.fromkeys(hs))
    if not hs:
        raise SweepInputError(f"{h_from}: no step heights")

    if gaits is not None:
        g_items, g_from = _split(gaits), "--gaits"
    else:
        g_items, g_from = [g.strip() for g in sw.gaits], "config [sweep] gaits"
    gs = list(dict.fromkeys(g_items))
    if not gs or any(not g for g in gs):
        raise SweepInputError(f"{g_from}: empty gait name in '{','.join(g_items)}'")
    for g in gs:
        if g not in GAITS:
            raise SweepInputError(f"{g_from}: unknown gait '{g}' (choose {choices()})")
    if check_available:
        from ..control.base import GaitUnavailable
        from ..control.registry import make_controller

        for g in gs:
            try:
                make_controller(g, cfg, cfg.h_m)
            except GaitUnavailable as exc:
                raise SweepInputError(f"{g_from}: {exc}") from None

    n = sw.seeds if seeds is None else seeds
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SweepInputError(f"seeds must be >= 1, got {n}")
    if n > MAX_SEEDS:
        raise SweepInputError(f"seeds must be at most {MAX_SEEDS}, got {n}")
    axes = parse_axes(cfg, sets)
    grid = Grid(tuple(hs), tuple(gs), int(n), axes)
    if grid.size > MAX_TRIALS:
        extra = "".join(f" x {len(v)} {k}" for k, v in axes)
        raise SweepInputError(
            f"the grid has {grid.size} trials ({len(hs)} heights x {len(gs)} gaits x {n} "
            f"seeds{extra}; limit {MAX_TRIALS}): split it into several sweeps"
        )
    return grid


def parse_axes(cfg: Config, sets: list[str] | None) -> tuple:
    """The ``--set KEY=V1,V2`` axes, every combination validated through the config
    model (:class:`SweepInputError` naming the key otherwise)."""
    from ..model.config import ConfigError
    from ..model.overrides import check_combinations, parse_set

    try:
        axes = parse_set(cfg, sets)
        check_combinations(cfg, axes)
    except ConfigError as exc:
        raise SweepInputError(str(exc)) from None
    from ..control.criteria import criterion_entry
    from ..model.overrides import apply_overrides, points

    for p in points(axes):  # a name the criterion registry does not know
        try:
            criterion_entry(apply_overrides(cfg, p).transition.criterion)
        except ValueError as exc:
            raise SweepInputError(f"--set: {exc}" if p else str(exc)) from None
    return axes


# --------------------------------------------------------------------------- the folder
def _read_manifest(out: Path, damaged_ok: bool = False) -> dict | None:
    """The folder's manifest, or None when there is none.  A manifest that does not read
    back is bad input, unless ``damaged_ok`` (then None: a sweep folder whose rows still
    read is rebuilt from them)."""
    path = out / MANIFEST
    if not path.exists():
        return None
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict) or "config_hash" not in data:
            raise ValueError("not a manifest")
    except (OSError, ValueError, UnicodeDecodeError):
        if damaged_ok:
            return None
        raise SweepInputError(f"{path} is not a sweep manifest (unreadable)") from None
    return data


def _folder_hash(out: Path) -> str | None:
    """The config hash of results already in ``out`` (None when there are none): from
    its manifest, else from the first of its table and row files that reads (a damaged
    one is skipped here, and set aside by the sweep that runs into the folder)."""
    has_rows = (out / ROWS).is_dir() or (out / TABLE).is_file()
    man = _read_manifest(out, damaged_ok=has_rows)
    if man is not None:
        return str(man.get("config_hash"))
    candidates = [out / TABLE]
    if (out / ROWS).is_dir():
        candidates += sorted((out / ROWS).glob("*.parquet"))
    for path in candidates:
        if path.is_file():
            try:
                found = read_parquet_meta(path).get("config_hash")
            except Exception:  # noqa: BLE001 - damaged: try the next one
                continue
            if found:
                return found
    return None


def check_out(out: Path, config_hash: str, fresh: bool = False, what: str = "config") -> None:
    """Refuse an output folder holding results of another ``what`` (unless ``fresh``),
    or one that is a file.  Writes nothing."""
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise SweepInputError(f"output path {out} is a file, not a folder")
    if fresh or not out.is_dir():
        return
    man = _read_manifest(out, damaged_ok=True)
    if man is not None and str(man.get("schema_version")) != str(SCHEMA_VERSION):
        raise SweepInputError(
            f"{out} holds rows of schema version {man.get('schema_version')}, this version "
            f"writes version {SCHEMA_VERSION}: use another --out, or --fresh to discard them"
        )
    found = _folder_hash(out)
    if found is not None and found != config_hash:
        raise SweepInputError(
            f"{out} holds results of another {what} (hash {found}, this one is "
            f"{config_hash}): use another --out, or --fresh to discard them"
        )


@contextlib.contextmanager
def _locked(out: Path) -> Iterator[None]:
    """One sweep at a time in a folder (the lock dies with its process)."""
    import fcntl

    fh = open(out / LOCK, "a")  # noqa: SIM115
    try:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            raise SweepInputError(f"another sweep is running into {out}") from None
        yield
    finally:
        fh.close()


def _clear(out: Path) -> None:
    for name in (ROWS, SERIES):
        shutil.rmtree(out / name, ignore_errors=True)
    for name in (TABLE, MANIFEST):
        (out / name).unlink(missing_ok=True)


def _drop_temporaries(out: Path) -> None:
    """Temporary files left by a killed writer (``.<name>.<random>.tmp``)."""
    for folder in (out, out / ROWS, out / SERIES):
        if folder.is_dir():
            for tmp in folder.glob(".*.tmp"):
                tmp.unlink(missing_ok=True)


def done_ids(out: Path) -> set[str]:
    rows = Path(out) / ROWS
    return {p.stem for p in rows.glob("*.parquet")} if rows.is_dir() else set()


def _read_row(out: Path, tid: str) -> dict:
    df = pd.read_parquet(out / ROWS / f"{tid}.parquet")
    return df.iloc[0].to_dict()


ROW_KEYS = ("trial_id", "gait", "step_height_m", "seed", "success")


def _problem(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    return text[:120]


def check_row_file(path: Path, tid: str, config_hash: str) -> dict:
    """The row of a row file, read back; raises ValueError naming what is wrong."""
    try:
        if path.stat().st_size == 0:
            raise ValueError("empty file")
        meta = read_parquet_meta(path)
        df = pd.read_parquet(path)
    except ValueError:
        raise
    except Exception as exc:  # noqa: BLE001 - garbled, truncated, not Parquet
        raise ValueError(f"unreadable ({_problem(exc)})") from None
    if meta.get("config_hash") != config_hash:
        raise ValueError(f"of another config ({meta.get('config_hash')})")
    if meta.get("schema_version") != str(SCHEMA_VERSION):
        raise ValueError(f"of row schema version {meta.get('schema_version')}")
    if len(df) != 1:
        raise ValueError(f"{len(df)} rows, not 1")
    missing = [k for k in ROW_KEYS if k not in df.columns]
    if missing:
        raise ValueError(f"lacks columns {missing}")
    row = df.iloc[0].to_dict()
    if row["trial_id"] != tid:
        raise ValueError(f"holds trial {row['trial_id']}")
    return row


def check_series_file(path: Path, tid: str) -> None:
    """A series file reads back whole (and is of trial ``tid`` when it says);
    raises ValueError naming what is wrong."""
    import pyarrow.parquet as pq

    try:
        if not path.is_file():
            raise ValueError("missing")
        if path.stat().st_size == 0:
            raise ValueError("empty file")
        tab = pq.read_table(path)
    except ValueError:
        raise
    except Exception as exc:  # noqa: BLE001
        raise ValueError(f"unreadable ({_problem(exc)})") from None
    if tab.num_rows == 0:
        raise ValueError("no samples")
    if "trial_id" in tab.column_names:
        ids = set(tab.column("trial_id").to_pylist())
        if ids != {tid}:
            raise ValueError(f"holds trial {sorted(map(str, ids))[:1]}")


def _set_aside(out: Path, path: Path) -> str | None:
    """Move a damaged file to ``out/damaged/`` (a new name if one is there already)."""
    dest_dir = out / DAMAGED
    try:
        dest_dir.mkdir(exist_ok=True)
        dest = dest_dir / f"{path.parent.name}-{path.name}"
        k = 1
        while dest.exists():
            dest = dest_dir / f"{path.parent.name}-{path.name}.{k}"
            k += 1
        os.replace(path, dest)
        return str(dest.relative_to(out))
    except OSError:
        return None


def scan_done(out: Path, config_hash: str) -> tuple[dict[str, dict], list[DamagedFile]]:
    """Every trial done in ``out``: its row read back, and its series unless the trial
    errored or crashed.  The files of a trial that does not read back are set aside in
    ``out/damaged/`` (so the trial is not done, and a sweep runs it again)."""
    out = Path(out)
    done: dict[str, dict] = {}
    damaged: list[DamagedFile] = []
    folder = out / ROWS
    if not folder.is_dir():
        return done, damaged
    for path in sorted(folder.glob("*.parquet")):
        tid = path.stem
        series = out / SERIES / f"{tid}.parquet"
        try:
            row = check_row_file(path, tid, config_hash)
        except ValueError as exc:
            moved = _set_aside(out, path)
            damaged.append(DamagedFile(tid, f"{ROWS}/{path.name}", str(exc), moved))
            if series.is_file():  # without its row, the series is an orphan: rerun both
                _set_aside(out, series)
            continue
        if not is_broken(row.get("failure_reason")):
            try:
                check_series_file(series, tid)
            except ValueError as exc:
                moved = _set_aside(out, series) if series.exists() else None
                damaged.append(DamagedFile(tid, f"{SERIES}/{series.name}", str(exc), moved))
                _set_aside(out, path)  # the row alone does not make the trial done
                continue
        done[tid] = row
    return done, damaged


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


def _now() -> str:
    return _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")


def _versions(engines: list[str]) -> dict:
    from importlib import metadata

    from ..engine import engine_version

    out = {
        "cricket_batch": __version__,
        "engine": ", ".join(engine_version(e) for e in engines),
        "python": platform.python_version(),
    }
    for dist in ("pybullet", "numpy", "pandas", "pyarrow", "ray"):
        with contextlib.suppress(metadata.PackageNotFoundError):
            out[dist] = metadata.version(dist)
    return out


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


def _previous_manifest(out: Path, damaged: list) -> dict:
    """The folder's last manifest ({} if none); one that does not read back is set aside
    (and added to ``damaged``)."""
    previous = _read_manifest(out, damaged_ok=True)
    if previous is None and (out / MANIFEST).exists():  # does not read back: set aside
        damaged.append(
            DamagedFile("", MANIFEST, "unreadable manifest", _set_aside(out, out / MANIFEST))
        )
    return previous or {}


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


def _start_manifest(cfg, config_hash, grid, ex, jobs, previous: dict, started: str, damaged):
    """The manifest of a run that starts now (``previous``: the folder's last one)."""
    manifest = {
        "kind": "cricket sweep",
        "schema_version": SCHEMA_VERSION,
        "config_hash": config_hash,
        "config": cfg.model_dump(mode="json"),
        "grid": grid.describe(cfg.h_m),
        "engines": grid.engines(cfg),
        "versions": _versions(grid.engines(cfg)),
        "executor": getattr(ex, "name", type(ex).__name__),
        "jobs": getattr(ex, "jobs", jobs),
        "jobs_requested": jobs,
        "created_at": previous.get("created_at", started),
        "started_at": started,
        "finished_at": None,
        "status": "running",
        "counts": {},
        "history": list(previous.get("history", [])),
    }
    if grid.axes:  # each point's effective config: what its trials' rows record
        manifest["points"] = _points(cfg, grid)
    if damaged:
        manifest["damaged"] = [vars(d) for d in damaged]
    if previous.get("status") == "running":  # we hold the lock: that run was killed
        manifest["history"].append(
            {"started_at": previous.get("started_at"), "finished_at": None, "status": "killed"}
        )
    return manifest


def _points(cfg, grid) -> list[dict]:
    from ..model.overrides import apply_overrides, points

    out = []
    for p in points(grid.axes):
        eff = apply_overrides(cfg, p)
        out.append({"set": dict(p), "config_hash": eff.hash(), "engine": eff.sim.engine})
    return out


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


def _counts(grid, rows: dict, outcomes, kinds: Counter) -> dict:
    """The manifest's counts of a run's trials (``kinds``: success, failure, broken)."""
    reasons = Counter(str(r.get("failure_reason")) for r in rows.values() if not r.get("success"))
    return {
        "total": grid.size,
        "done": len(rows),
        "resumed": len(rows) - len(outcomes),
        "ran": len(outcomes),
        "successes": kinds["success"],
        "failures": kinds["failure"],
        "errors": sum(n for k, n in reasons.items() if is_error(k)),
        "crashed": reasons.get(CRASHED, 0),
        "failure_reasons": dict(sorted(reasons.items())),
    }


def _write_manifest_somehow(path: Path, manifest: dict) -> None:
    """The last manifest of a run: atomically; on a full disk, over the old file (its
    blocks are freed first, so it fits where a new file might not); else left as it is
    (the next run then records this one as killed)."""
    try:
        atomic_write_json(path, manifest)
        return
    except OSError:
        pass
    text = json.dumps(manifest, indent=2, sort_keys=True, default=str) + "\n"
    with contextlib.suppress(OSError), open(path, "w") as fh:
        fh.write(text)


def _kind(row: dict) -> str:
    if row.get("success"):
        return "success"
    return "broken" if is_broken(row.get("failure_reason")) else "failure"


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
