"""The CLI's shared parts: the typer app, the one-line input errors, the config and
output-folder checks, the sweep progress bar."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from ..model.config import ConfigError, load_config

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    help="Batch studies of rolling-to-walking transition for track-legged robots.",
)


def _version(value: bool) -> None:
    if value:
        from .. import __version__

        typer.echo(f"cricket-batch {__version__}")
        raise typer.Exit(0)


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option(
            "--version", help="print the version and exit", callback=_version, is_eager=True
        ),
    ] = False,
) -> None:
    """cricket: batch studies of rolling-to-walking transition (see `cricket COMMAND --help`)."""


class BadInput(Exception):
    """Invalid user input: reported as one line, exit status 2."""


def fail(msg: str) -> None:
    raise BadInput(msg)


ConfigOpt = Annotated[
    Path | None, typer.Option("--config", help="TOML config (default: configs/default.toml)")
]
SetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="a config axis KEY=V1,V2,... crossed with the grid (repeatable), e.g. "
        "world.ground_friction=0.5,0.7,0.9; each key becomes a column of trials.parquet",
    ),
]


EngineOpt = Annotated[
    str | None,
    typer.Option(
        "--engine",
        help="physics engine: pybullet or mujoco (default: the config's [sim] engine)",
    ),
]


def _config(path: Path | None, engine: str | None = None):
    from ..control.registry import check_gait_sections

    try:
        cfg = load_config(path)
        check_gait_sections(cfg)
    except ConfigError as exc:
        fail(str(exc))
    if engine is not None:
        from ..engine import ENGINES

        if engine not in ENGINES:
            fail(f"unknown engine '{engine}' (choose {', '.join(ENGINES)})")
        cfg = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": engine})})
    from ..model.urdfcheck import check_robot_urdf

    try:
        check_robot_urdf(cfg)
    except ConfigError as exc:
        fail(str(exc))
    return cfg


def _check_urdf(cfg) -> None:
    if not cfg.urdf_path.is_file():
        fail(f"the robot's URDF {cfg.urdf_path} does not exist (run `make urdf`)")


def _check_out_dir(out: Path) -> None:
    """Refuse an output folder that cannot be written, before anything runs: a file, a
    path under a file, or a place where no folder can be made (tried with a temporary
    folder in the nearest existing parent, removed at once)."""
    import tempfile

    try:
        if out.exists() and not out.is_dir():
            fail(f"output path {out} is a file, not a folder")
        probe = out
        while not probe.exists():
            probe = probe.parent
        if not probe.is_dir():
            fail(f"output path {out}: {probe} is a file, not a folder")
    except OSError as exc:  # a loop of links, a folder we may not look into, ...
        fail(f"output path {out}: {exc.strerror or exc}")
    try:
        Path(tempfile.mkdtemp(prefix=".cricket-probe-", dir=probe)).rmdir()
    except OSError as exc:
        fail(f"output folder {out} cannot be written ({exc.strerror or exc})")


# options whose value is a path, in every command (checked before any command runs)
PATH_OPTIONS = (
    "--out",
    "--config",
    "--sweep",
    "--table",
    "--results",
    "--gallery",
    "--report",
    "--reuse",
    "--tuned",
)
NAME_MAX = 255  # bytes of one name in a path (Linux, macOS)
PATH_MAX = 4095  # bytes of a whole path


def path_problem(value: str) -> str | None:
    """What makes ``value`` unusable as a path whatever the command (None when nothing
    does): empty, not text, a NUL byte, a name or the whole longer than the system
    takes.  (Whether it must exist, be a file or a folder is each command's check.)"""
    if not value.strip():
        return "is empty"
    if "\0" in value:
        return "contains a NUL byte"
    try:
        raw = value.encode("utf-8")
    except UnicodeEncodeError:
        return f"is not valid UTF-8 text ({ascii(value)[:60]})"
    if len(raw) > PATH_MAX:
        return f"is {len(raw)} bytes long (the limit is {PATH_MAX})"
    for name in value.split("/"):
        if len(name.encode("utf-8")) > NAME_MAX:
            return f"has a name of {len(name.encode())} bytes ({name[:24]}...; limit {NAME_MAX})"
    return None


def check_path_args(argv: list[str]) -> None:
    """Refuse (:func:`fail`) a path option whose value no command could use."""
    for i, arg in enumerate(argv):
        name, eq, value = arg.partition("=")
        if name not in PATH_OPTIONS:
            continue
        if not eq:
            if i + 1 >= len(argv):
                continue  # click says the value is missing
            value = argv[i + 1]
        problem = path_problem(value)
        if problem is not None:
            fail(f"{name} {problem}")


MAX_SEED = 2**31 - 1


def _at_least_one(value: int | None) -> int | None:
    if value is not None and value < 1:
        raise typer.BadParameter(f"must be >= 1, got {value}")
    return value


JobsOpt = Annotated[
    int | None,
    typer.Option(help="worker processes / local Ray CPUs (default: cores)", callback=_at_least_one),
]


class _RichBar:
    """A context that starts and stops ``self.bar`` (a rich ``Progress``, or None)."""

    bar = None

    def __enter__(self):
        if self.bar is not None:
            self.bar.start()
        return self

    def __exit__(self, *exc) -> None:
        if self.bar is not None:
            self.bar.stop()


class SweepBar(_RichBar):
    """A rich progress bar (done / total, failures, ETA) on a terminal's stderr; when
    stderr is not a terminal (a log file, CI), one plain line per tenth of the work.
    Silent when disabled.  ``update`` is a sweep's progress callback."""

    def __init__(self, label: str, enabled: bool = True):
        self.label = label
        self.bar = self.task = None
        self.plain = enabled and not sys.stderr.isatty()
        self.next_tenth = 1
        self.t0 = None
        if enabled and sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
                TimeRemainingColumn,
            )

            self.bar = Progress(
                TextColumn(label),
                BarColumn(),
                MofNCompleteColumn(),
                TextColumn("{task.fields[note]}"),
                TimeElapsedColumn(),
                TextColumn("eta"),
                TimeRemainingColumn(),
                console=Console(stderr=True),
                transient=False,
            )

    def update(self, p) -> None:
        note = f"{p.successes} ok, {p.failures} failed, {p.broken} errors/crashes"
        if self.plain:
            if self.t0 is None:
                self.t0 = time.perf_counter()
            if p.total and p.outcome is not None and p.done * 10 >= self.next_tenth * p.total:
                self.next_tenth = p.done * 10 // p.total + 1
                print(
                    f"{self.label}: {p.done}/{p.total} done ({note}), "
                    f"{time.perf_counter() - self.t0:.0f} s",
                    file=sys.stderr,
                    flush=True,
                )
            return
        if self.bar is None:
            return
        if self.task is None:
            self.task = self.bar.add_task(self.label, total=p.total, completed=p.done, note=note)
        else:
            self.bar.update(self.task, completed=p.done, note=note)


def publish(paths, key: str, gallery, report, section_lines, splice, name: str) -> None:
    """A study's figure into the gallery (``key``) and its section into a report:
    ``section_lines(figure)`` gives the section with the figure's path relative to the
    report (None without a gallery), ``splice(text, lines)`` puts it in place."""
    rel = None
    if gallery is not None:
        from ..report.figures import write_gallery

        g = write_gallery({key: paths}, gallery, keys=(key,))
        typer.echo(f"gallery: {g[0]}")
        if report is not None:
            import os

            rel = os.path.relpath(g[0], report.parent)
    if report is not None:
        from ..io import atomic_write_text

        atomic_write_text(report, splice(report.read_text(), section_lines(rel)))
        typer.echo(f"'{name}' section -> {report}")
