"""A sweep folder's manifest: what a run records at its start and end (the config, the
grid, versions, counts, the history of every run into the folder)."""

from __future__ import annotations

import contextlib
import datetime as _dt
import json
import platform
from collections import Counter
from pathlib import Path

from .._version import __version__
from ..io import atomic_write_json
from .layout import MANIFEST
from .row import CRASHED, SCHEMA_VERSION, is_broken, is_error
from .sweep_folder import SWEEP_KIND, DamagedFile, _read_manifest, _set_aside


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


def _previous_manifest(out: Path, damaged: list) -> dict:
    """The folder's last manifest ({} if none); one that does not read back is set aside
    (and added to ``damaged``)."""
    previous = _read_manifest(out, damaged_ok=True)
    if previous is None and (out / MANIFEST).exists():  # does not read back: set aside
        damaged.append(
            DamagedFile("", MANIFEST, "unreadable manifest", _set_aside(out, out / MANIFEST))
        )
    return previous or {}


def _start_manifest(cfg, config_hash, grid, ex, jobs, previous: dict, started: str, damaged):
    """The manifest of a run that starts now (``previous``: the folder's last one)."""
    manifest = {
        "kind": SWEEP_KIND,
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
