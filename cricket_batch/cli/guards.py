"""What a command may replace: only files it wrote itself, known by a mark it wrote (a
table's ``cricket.kind`` metadata and its CSV's header, a report's first line, a trial's
``cricket.config_hash``); a link, a pipe, a device or anyone else's file in its way is
refused in one line before any work (:func:`common.fail`)."""

from __future__ import annotations

import stat
from pathlib import Path

from .common import _check_out_dir, fail


def _kind_of(path: Path) -> str | None:
    """'link', 'folder', 'file' (regular), 'special' (pipe, device, socket) or None."""
    try:
        if path.is_symlink():
            return "link"
        mode = path.stat().st_mode
    except OSError:
        return None
    if stat.S_ISDIR(mode):
        return "folder"
    return "file" if stat.S_ISREG(mode) else "special"


def _not_a_file(opt: str, path: Path, kind: str) -> None:
    what = {
        "link": "a symbolic link (it is never replaced nor written through)",
        "folder": "a folder, not a file",
        "special": "not a regular file (a pipe, a device or a socket)",
    }[kind]
    fail(f"{opt} {path} is {what}")


def _first_line(path: Path) -> str:
    try:
        with open(path, encoding="utf-8", errors="replace") as fh:
            return fh.readline().rstrip("\r\n")
    except OSError:
        return ""


def check_table_out(out: Path) -> None:
    """A table goes to a .parquet file, its .csv beside; each new, or a table this package
    wrote (the parquet's metadata, the CSV's header line)."""
    from ..study.table import TABLE_COLUMNS, TABLE_COLUMNS_V1, is_table_file

    if out.suffix != ".parquet":
        fail(f"--out {out} must be a .parquet file (the .csv is written beside it)")
    csv = out.with_suffix(".csv")
    headers = {",".join(TABLE_COLUMNS), ",".join(TABLE_COLUMNS_V1)}  # today's, schema 1's
    checks = ((out, is_table_file), (csv, lambda p: _first_line(p) in headers))
    for path, ours in checks:
        kind = _kind_of(path)
        if kind is None:
            continue
        if kind != "file":
            _not_a_file("--out" if path == out else "the table's CSV", path, kind)
        if not ours(path):
            fail(
                f"{path} exists and is not a threshold table this tool wrote: "
                "remove it or choose another --out"
            )
    _check_out_dir(out.parent)


def check_report(out: Path, report: Path | None) -> Path:
    """The report path (default OUT/RESULTS.md): new, or a report `cricket reproduce`
    wrote (its first line); never a link, a folder, a pipe or a device."""
    from ..report.results import REPORT_TITLE
    from ..study.layout import RESULTS_MD

    report = out / RESULTS_MD if report is None else report
    kind = _kind_of(report)
    if kind is not None and kind != "file":
        _not_a_file("--report", report, kind)
    if kind == "file" and _first_line(report).strip() != REPORT_TITLE:
        fail(f"--report {report} exists and is not a results report: remove it or choose another")
    _check_out_dir(out)
    _check_out_dir(report.parent)
    return report


def check_trial_out(out: Path) -> None:
    """`cricket trial` replaces OUT/trials.parquet and OUT/series.parquet only when a
    trial wrote them (their ``cricket.config_hash`` metadata)."""
    from ..io import read_parquet_meta
    from ..study.layout import SERIES_FILE, TRIALS

    for name in (TRIALS, SERIES_FILE):
        path = out / name
        kind = _kind_of(path)
        if kind is None:
            continue
        if kind != "file":
            _not_a_file("the trial's", path, kind)
        try:
            ours = bool(read_parquet_meta(path).get("config_hash"))
        except Exception:  # noqa: BLE001 - not Parquet: not ours
            ours = False
        if not ours:
            fail(f"{path} exists and is not a trial's file: give `cricket trial` another --out")


def _inside(path: Path, folder: Path) -> bool:
    try:
        path.resolve().relative_to(folder.resolve())
        return True
    except (ValueError, OSError):
        return False


def check_table_apart(table: Path, out: Path) -> None:
    """run-transition writes OUT/trials.parquet, OUT/manifest.json, OUT/rows/, OUT/series/
    and OUT/alone/ (and --fresh deletes them): its --table must be none of them."""
    from ..study.layout import MANIFEST, ROWS, SERIES, TRIALS
    from ..study.transitions import ALONE

    for name in (TRIALS, MANIFEST, ROWS, SERIES, ALONE):
        if _inside(table, out / name):
            fail(
                f"--table {table} is {out / name}, which run-transition writes or "
                "deletes: keep the table outside those (e.g. beside OUT)"
            )
