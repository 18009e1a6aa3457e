"""A sweep folder's integrity: whose results it holds, its lock, reading back each
trial's row and series files, and setting aside (never deleting) those that do not read
back.  See :mod:`cricket_batch.study.sweep` for the layout."""

from __future__ import annotations

import contextlib
import json
import os
import stat
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from ..io import read_parquet_meta
from .layout import DAMAGED, MANIFEST, ROWS, SERIES
from .layout import TRIALS as TABLE
from .row import SCHEMA_VERSION, is_broken
from .sweep_grid import SweepInputError

LOCK = ".sweep.lock"


@dataclass(frozen=True)
class DamagedFile:
    """A trial's file that did not read back, and where it was set aside."""

    trial_id: str
    path: str  # relative to the sweep folder, where it was
    problem: str
    moved_to: str | None = None
    rerun: bool = False  # a trial of the grid being run (so run again now)


def _read_manifest(out: Path, damaged_ok: bool = False) -> dict | None:
    """The folder's manifest, or None when there is none.  A manifest that does not read
    back is bad input, unless ``damaged_ok`` (then None: a sweep folder whose rows still
    read is rebuilt from them)."""
    path = out / MANIFEST
    if not path.exists():
        return None
    if not is_regular(path):  # a pipe, a device, a folder: never opened (a pipe hangs)
        raise SweepInputError(f"{path} is not a regular file: move it away")
    try:
        data = json.loads(path.read_text())
        if not isinstance(data, dict) or "config_hash" not in data:
            raise ValueError("not a manifest")
        history = data.get("history", [])
        if not isinstance(history, list) or not all(isinstance(h, dict) for h in history):
            raise ValueError("not a manifest's history")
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


SWEEP_KIND = "cricket sweep"  # the manifest's "kind": the mark of a sweep folder
SUBFOLDERS = (ROWS, SERIES, DAMAGED)  # folders a sweep writes into (never through a link)
FILES = (TABLE, MANIFEST)  # files a sweep writes (regular files only)


def is_regular(path: Path) -> bool:
    """Is ``path`` a regular file (not a pipe, a device, a folder; links followed)?"""
    try:
        return stat.S_ISREG(path.stat().st_mode)
    except OSError:
        return False


def check_shape(out: Path) -> None:
    """Refuse (:class:`SweepInputError`, one line) an output folder a sweep cannot write
    into as it is, before any trial runs: a file or a dangling link in place of the
    folder; ``rows/``, ``series/`` or ``damaged/`` a link (a sweep never writes through
    one) or a file; ``trials.parquet`` or ``manifest.json`` a link, a folder or another
    non-regular file.  Writes nothing."""
    out = Path(out)
    if out.is_symlink() and not out.exists():
        raise SweepInputError(f"output path {out} is a dangling symbolic link")
    if out.exists() and not out.is_dir():
        raise SweepInputError(f"output path {out} is a file, not a folder")
    if not out.is_dir():
        return
    for name in SUBFOLDERS:
        sub = out / name
        if sub.is_symlink():
            raise SweepInputError(
                f"{sub} is a symbolic link: a sweep writes into its own {name}/ folder only"
            )
        if sub.exists() and not sub.is_dir():
            raise SweepInputError(f"{sub} is a file, not the sweep's {name}/ folder")
    for name in FILES:
        f = out / name
        if f.is_symlink():
            raise SweepInputError(f"{f} is a symbolic link: a sweep replaces only its own files")
        if f.exists() and not is_regular(f):
            what = "a folder" if f.is_dir() else "not a regular file"
            raise SweepInputError(f"{f} is {what}: move it away or use another --out")


def is_sweep_folder(out: Path) -> bool:
    """Does ``out`` carry a sweep's mark (a manifest.json a sweep wrote)?"""
    path = Path(out) / MANIFEST
    if not is_regular(path):
        return False
    try:
        return json.loads(path.read_text()).get("kind") == SWEEP_KIND
    except (OSError, ValueError, UnicodeDecodeError, AttributeError):
        return False


def _holds_sweep_files(out: Path) -> bool:
    return any((out / n).exists() or (out / n).is_symlink() for n in (*FILES, ROWS, SERIES))


def check_out(out: Path, config_hash: str, fresh: bool = False, what: str = "config") -> None:
    """Refuse an output folder holding results of another ``what`` (unless ``fresh``),
    one that is not of a sweep's shape (:func:`check_shape`), and, with ``fresh``, one
    that holds a sweep's file names but no sweep's mark (--fresh deletes only what a
    sweep wrote).  Writes nothing."""
    out = Path(out)
    check_shape(out)
    if not out.is_dir():
        return
    if fresh:
        if _holds_sweep_files(out) and not is_sweep_folder(out):
            raise SweepInputError(
                f"--fresh: {out} is not a sweep folder (no manifest.json written by a "
                "sweep): nothing was deleted; use another --out"
            )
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
    """Remove what a sweep wrote (``--fresh``): its row and series files, its table and
    manifest; any other file in ``rows/`` or ``series/`` stays (and so does the folder)."""
    for name in (ROWS, SERIES):
        folder = out / name
        if folder.is_dir() and not folder.is_symlink():
            for f in [*folder.glob("*.parquet"), *folder.glob(".*.tmp")]:
                f.unlink(missing_ok=True)
            with contextlib.suppress(OSError):
                folder.rmdir()  # only when empty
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
