"""Parquet and JSON output, written whole or not at all (temporary file, then rename)."""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq


class UnsafeName(ValueError):
    """A name read from data that cannot be one part of a path (it would leave its folder)."""


def safe_name(name: str) -> str:
    """``name`` when it can be a file name inside a folder: not empty, no ``/`` or ``\\``,
    no NUL, not ``.`` or ``..`` nor starting with a dot; :class:`UnsafeName` otherwise."""
    text = str(name)
    bad = (
        not text
        or text.startswith(".")
        or any(c in text for c in "/\\\0")
        or len(text.encode("utf-8", "replace")) > 200
    )
    if bad:
        raise UnsafeName(f"{text[:60]!r} (read from the data) is not a safe file name")
    return text


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_FILE_MODE = 0o666 & ~_umask()  # what open() would give: mkstemp makes files 0600


def _tmp_path(path: Path) -> Path:
    fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        os.fchmod(fd, _FILE_MODE)
    finally:
        os.close(fd)
    return Path(name)


def atomic_write_bytes(path: Path, data: bytes) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = _tmp_path(path)
    try:
        with open(tmp, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def atomic_write_text(path: Path, text: str) -> None:
    atomic_write_bytes(path, text.encode())


def atomic_write_json(path: Path, obj) -> None:
    atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=str) + "\n")


def write_parquet(path: Path, df: pd.DataFrame, meta: dict[str, str] | None = None) -> None:
    """Write ``df`` with ``meta`` (schema version, config hash, package version) in the
    file's key-value metadata, atomically."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    table = pa.Table.from_pandas(df, preserve_index=False)
    if meta:
        md = dict(table.schema.metadata or {})
        md.update({f"cricket.{k}".encode(): str(v).encode() for k, v in meta.items()})
        table = table.replace_schema_metadata(md)
    tmp = _tmp_path(path)
    try:
        pq.write_table(table, tmp)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def read_parquet_meta(path: Path) -> dict[str, str]:
    md = pq.read_schema(path).metadata or {}
    out = {}
    for k, v in md.items():
        k = k.decode()
        if k.startswith("cricket."):
            out[k[len("cricket.") :]] = v.decode()
    return out
