"""``cricket trial`` and ``cricket sweep``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from ..control.registry import GAITS, choices
from ..model.config import parse_height_for
from ..study.layout import MANIFEST, ROWS, SERIES_FILE, TRIALS
from .common import (
    MAX_SEED,
    ConfigOpt,
    EngineOpt,
    JobsOpt,
    SetOpt,
    SweepBar,
    _check_out_dir,
    _check_urdf,
    _config,
    app,
    fail,
)
from .guards import check_trial_out


@app.command()
def trial(
    gait: Annotated[str, typer.Option(help=choices(" or "))] = "rolling",
    height: Annotated[str, typer.Option(help="step height: 2h, 2.5h, 0.12 or 0.12m")] = "1h",
    seed: Annotated[int, typer.Option(help="0 = nominal; others perturb the trial")] = 0,
    config: ConfigOpt = None,
    engine: EngineOpt = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/trial"),
    gui: Annotated[bool, typer.Option(help="watch in PyBullet's window")] = False,
) -> None:
    """Run one trial and write OUT/trials.parquet (one row) and OUT/series.parquet.

    Example: cricket trial --gait rolling --height 2h --seed 0 --out results/t1
    """
    from ..control.base import GaitUnavailable
    from ..control.registry import make_controller
    from ..engine import SimError, display_problem
    from ..io import write_parquet
    from ..study.trial import run_trial

    cfg = _config(config, engine)
    if gait not in GAITS:
        fail(f"unknown gait '{gait}' (choose {choices()})")
    try:
        h_m = parse_height_for(cfg, height)
    except ValueError as exc:
        fail(str(exc))
    if not 0 <= seed <= MAX_SEED:
        fail(f"seed must be between 0 and {MAX_SEED}, got {seed}")
    if gui and (problem := display_problem()) is not None:
        fail(problem)
    _check_urdf(cfg)
    try:
        make_controller(gait, cfg, h_m)
    except GaitUnavailable as exc:
        fail(str(exc))
    _check_out_dir(out)
    if (out / MANIFEST).exists() or (out / ROWS).is_dir():
        fail(f"{out} holds a sweep (manifest.json, rows/): give `cricket trial` another --out")
    check_trial_out(out)
    try:
        res = run_trial(cfg, gait, h_m, seed, gui=gui)
    except SimError as exc:
        fail(str(exc))
    import pandas as pd

    write_parquet(out / TRIALS, pd.DataFrame([res.row]), res.meta)
    write_parquet(out / SERIES_FILE, res.series, res.meta)
    r = res.row
    status = "success" if r["success"] else f"failed ({r['failure_reason']})"
    typer.echo(
        f"{gait} at {r['step_label']} ({h_m:.3f} m), seed {seed}: {status} in "
        f"{r['duration_s']:.2f} s, {r['energy_total_j']:.1f} J -> {out}/trials.parquet"
    )


@app.command()
def sweep(
    heights: Annotated[
        str | None,
        typer.Option(
            help="step heights: 1h,2h,3h or a range 0.5h:3.5h:0.25h "
            "(default: the config's [sweep] heights)"
        ),
    ] = None,
    gaits: Annotated[
        str | None,
        typer.Option(help=f"comma list of {choices()} (default: the config's [sweep] gaits)"),
    ] = None,
    seeds: Annotated[
        int | None, typer.Option(help="seeds 0 .. N-1 (default: the config's [sweep] seeds)")
    ] = None,
    config: ConfigOpt = None,
    engine: EngineOpt = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/sweep"),
    jobs: JobsOpt = None,
    executor: Annotated[str, typer.Option(help="local (process pool) or ray")] = "local",
    ray_address: Annotated[
        str | None,
        typer.Option(
            "--ray-address",
            envvar="RAY_ADDRESS",
            help="Ray cluster to run on (default: RAY_ADDRESS, else a local Ray)",
        ),
    ] = None,
    fresh: Annotated[bool, typer.Option(help="discard the results in OUT, start over")] = False,
    retry_failed: Annotated[
        bool, typer.Option(help="run again the trials recorded as errored or crashed")
    ] = False,
    quiet: Annotated[bool, typer.Option(help="no progress bar, no summary table")] = False,
    set_: SetOpt = None,
) -> None:
    """Run step heights x gaits x seeds (x any --set axes) in parallel into OUT (resumable).

    Writes OUT/trials.parquet (one row per trial), OUT/series/<trial_id>.parquet and
    OUT/manifest.json.  A trial already in OUT is not run again (--fresh starts over).
    Exit status: 0 every trial ran, 1 some trial errored or crashed, 2 bad input.

    Example: cricket sweep --heights 0.5h:3.5h:0.25h --gaits rolling --seeds 3 --jobs 2

    Example: cricket sweep --heights 1h,2h --set world.ground_friction=0.5,0.7,0.9
    """
    from ..study.executors import stop_helpers
    from ..study.sweep import SweepInputError, SweepStopped, run_sweep

    cfg = _config(config, engine)
    grid = _sweep_grid(cfg, heights, gaits, seeds, set_, executor, out, fresh)
    bar = SweepBar("sweep", enabled=not quiet)
    opts = dict(jobs=jobs, ray_address=ray_address, fresh=fresh, retry_failed=retry_failed)
    try:
        with bar:
            res = run_sweep(
                cfg, grid, out, executor=executor, progress=jobs_noted(bar.update), **opts
            )
            stop_helpers()
    except SweepInputError as exc:
        fail(str(exc))
    except SweepStopped as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(1)
    except KeyboardInterrupt:
        print(
            f"interrupted: finished trials are kept in {out} (trials.parquet has them); "
            "run again to resume",
            file=sys.stderr,
        )
        sys.exit(130)

    if not quiet:
        _print_summary(res, grid, out)
    typer.echo(f"{_counts_line(res)} -> {out}/{TRIALS}")
    earlier_note(res)
    damaged_note(res)
    if res.exit_status:
        sys.exit(res.exit_status)


def _sweep_grid(cfg, heights, gaits, seeds, sets, executor: str, out: Path, fresh: bool):
    """The sweep's grid, once every input is checked (bad input: exit 2)."""
    from ..study.executors import EXECUTORS, ray_available
    from ..study.sweep import SweepInputError, check_out, make_grid

    try:
        grid = make_grid(cfg, heights, gaits, seeds, sets=sets)
    except SweepInputError as exc:
        fail(str(exc))
    if executor not in EXECUTORS:
        fail(f"unknown executor '{executor}' (choose {', '.join(EXECUTORS)})")
    if executor == "ray" and not ray_available():
        fail("--executor ray needs Ray, which is not installed (pip install 'cricket-batch[ray]')")
    _check_urdf(cfg)
    _check_out_dir(out)
    try:
        check_out(out, cfg.hash(), fresh)
    except SweepInputError as exc:
        fail(str(exc))
    return grid


def _print_summary(res, grid, out: Path) -> None:
    """The sweep's table: per gait, height (and --set point) the counts and energies."""
    from rich.console import Console
    from rich.table import Table

    from ..study.sweep import summarize

    def _j(v: float) -> str:
        return "-" if v != v else f"{v:.1f}"

    tab = Table(
        title=f"{out}: config {res.manifest['config_hash']}",
        caption="ok: successes; err: errors + crashes; mean energy (J) of the successes "
        "and of every trial that ran",
    )
    tab.add_column("gait", no_wrap=True, min_width=10)
    keys = [k for k, _ in grid.axes]
    for col in (*keys, "height", "m", "trials", "ok", "err", "mean J ok", "mean J all"):
        tab.add_column(col, justify="right", no_wrap=True)
    summ = summarize(res.table, keys)
    for r, axv in zip(summ.itertuples(), summ[keys].to_dict("records"), strict=True):
        tab.add_row(
            r.gait,
            *(f"{axv[k]:g}" if isinstance(axv[k], float) else str(axv[k]) for k in keys),
            r.step_label,
            f"{r.step_height_m:.3f}",
            str(r.trials),
            str(r.successes),
            str(r.broken),
            _j(r.mean_energy_success_j),
            _j(r.mean_energy_j),
        )
    Console().print(tab)


def _counts_line(res) -> str:
    c = res.manifest["counts"]
    return (
        f"{c['total']} trials ({res.ran} run, {res.resumed} resumed): {c['successes']} "
        f"succeeded, {c['failures']} failed, {c['errors']} errors, {c['crashed']} crashed"
    )


def jobs_noted(update):
    """A progress callback that first says so when --jobs was capped (at the cores, or
    at the trials to run), then passes each report on to ``update``."""
    said = [False]

    def progress(p) -> None:
        if not said[0] and p.jobs is not None:
            said[0] = True
            if p.jobs_requested is not None and p.jobs < p.jobs_requested:
                from ..study.sweep import default_jobs

                typer.echo(
                    f"note: --jobs {p.jobs_requested} capped at {p.jobs} worker processes "
                    f"({default_jobs()} cores here, {p.total - p.done} trials to run)"
                )
        update(p)

    return progress


def damaged_note(res, limit: int = 5) -> None:
    """Name the damaged files a sweep set aside (and so ran again)."""
    dmg = getattr(res, "damaged", [])
    for d in dmg[:limit]:
        where = f"set aside as {res.out}/{d.moved_to}" if d.moved_to else "left in place"
        if not d.trial_id:
            what = "rebuilt"
        elif d.rerun:
            what = f"trial {d.trial_id} run again"
        else:
            what = f"trial {d.trial_id} (of an earlier grid) left out; run its grid to redo it"
        typer.echo(f"note: damaged file {res.out}/{d.path} ({d.problem}): {where}; {what}")
    if len(dmg) > limit:
        typer.echo(f"note: ... and {len(dmg) - limit} more damaged files (see manifest.json)")


def earlier_note(res) -> None:
    """Say so when the folder's table also holds trials of earlier grids."""
    extra = len(res.table) - res.manifest["counts"]["total"]
    if extra > 0:
        typer.echo(
            f"note: {res.out}/trials.parquet also keeps {extra} trials of earlier grids run "
            f"into this folder ({len(res.table)} in all; --fresh starts over)"
        )
