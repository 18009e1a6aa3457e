"""The ``cricket`` command: a thin layer over the library.

Each command parses its options, validates them (bad input: exit status 2, one line, no
traceback, nothing written), calls one library function and prints where results went.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

try:  # typer >= 0.20 vendors click
    from typer import _click as click
except ImportError:  # pragma: no cover
    import click

from .config import ConfigError, load_config, parse_height

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
    help="Batch studies of rolling-to-walking transition for track-legged robots.",
)


@app.callback()
def _root() -> None:
    """cricket: batch studies of rolling-to-walking transition (see `cricket COMMAND --help`)."""


class BadInput(Exception):
    """Invalid user input: reported as one line, exit status 2."""


def fail(msg: str) -> None:
    raise BadInput(msg)


ConfigOpt = Annotated[
    Path | None, typer.Option("--config", help="TOML config (default: configs/default.toml)")
]


def _config(path: Path | None):
    try:
        return load_config(path)
    except ConfigError as exc:
        fail(str(exc))


def _check_out_dir(out: Path) -> None:
    """Refuse an output folder that cannot be written, before anything runs."""
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        fail(f"output path {out} is under a file, not a folder")
    import os

    if not os.access(probe, os.W_OK):
        fail(f"output folder {out} is not writable")


@app.command()
def trial(
    gait: Annotated[str, typer.Option(help="rolling, whole_body or rear_body")] = "rolling",
    height: Annotated[str, typer.Option(help="step height: 2h, 2.5h, 0.12 or 0.12m")] = "1h",
    seed: Annotated[int, typer.Option(help="0 = nominal; others perturb the trial")] = 0,
    config: ConfigOpt = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/trial"),
    gui: Annotated[bool, typer.Option(help="watch in PyBullet's window")] = False,
) -> None:
    """Run one trial and write OUT/trials.parquet (one row) and OUT/series.parquet.

    Example: cricket trial --gait rolling --height 2h --seed 0 --out results/t1
    """
    from .controllers import GaitUnavailable, make_controller
    from .io import write_parquet
    from .sim import SimError, display_available
    from .trial import GAITS, run_trial

    cfg = _config(config)
    if gait not in GAITS:
        fail(f"unknown gait '{gait}' (choose {', '.join(GAITS)})")
    try:
        h_m = parse_height(height, cfg.h_m, cfg.world.max_step_height_m)
    except ValueError as exc:
        fail(str(exc))
    if seed < 0:
        fail(f"seed must be >= 0, got {seed}")
    if gui and not display_available():
        fail("--gui needs a display, and none is available (DISPLAY is unset)")
    try:
        make_controller(gait, cfg)
    except GaitUnavailable as exc:
        fail(str(exc))
    _check_out_dir(out)
    try:
        res = run_trial(cfg, gait, h_m, seed, gui=gui)
    except SimError as exc:
        fail(str(exc))
    import pandas as pd

    write_parquet(out / "trials.parquet", pd.DataFrame([res.row]), res.meta)
    write_parquet(out / "series.parquet", res.series, res.meta)
    r = res.row
    status = "success" if r["success"] else f"failed ({r['failure_reason']})"
    typer.echo(
        f"{gait} at {r['step_label']} ({h_m:.3f} m), seed {seed}: {status} in "
        f"{r['duration_s']:.2f} s, {r['energy_total_j']:.1f} J -> {out}/trials.parquet"
    )


def main(argv: list[str] | None = None) -> None:
    """Entry point: one-line errors with exit status 2 for bad input."""
    try:
        app(args=argv, standalone_mode=False)
    except BadInput as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except click.exceptions.UsageError as exc:
        if type(exc).__name__.startswith("NoArgsIsHelp"):
            print(exc.ctx.get_help() if exc.ctx else exc.format_message())
            sys.exit(0)
        print(f"error: {exc.format_message()}", file=sys.stderr)
        sys.exit(2)
    except click.exceptions.ClickException as exc:
        print(f"error: {exc.format_message()}", file=sys.stderr)
        sys.exit(2)
    except click.exceptions.Abort:
        print("aborted", file=sys.stderr)
        sys.exit(130)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)


if __name__ == "__main__":
    main()
