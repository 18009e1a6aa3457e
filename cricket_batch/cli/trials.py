"""``cricket trial`` and ``cricket sweep``."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated

import typer

from ..control.registry import choices, gait_name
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
    set_: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="a config value KEY=VALUE for this trial (repeatable), e.g. "
            "world.ground_friction=0.5",
        ),
    ] = None,
) -> None:
    """Run one trial and write OUT/trials.parquet (one row) and OUT/series.parquet.

    The energy printed is the whole trial's (energy_total_j), from the start to the end.

    Example: cricket trial --gait rolling --height 2h --seed 0 --out results/t1

    Example: cricket trial --gait whole-body --height 2h --set world.ground_friction=0.5
    """
    from ..control.base import GaitUnavailable
    from ..control.registry import make_controller
    from ..engine import SimError, display_problem
    from ..io import write_parquet
    from ..study.trial import run_trial

    cfg = _apply_sets(_config(config, engine), set_)
    try:
        gait = gait_name(gait)
    except ValueError as exc:
        fail(str(exc))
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
        f"{r['duration_s']:.2f} s, {r['energy_total_j']:.1f} J (whole trial) -> "
        f"{out}/trials.parquet"
    )


def _apply_sets(cfg, sets: list[str] | None):
    """``cfg`` with ``--set KEY=VALUE`` applied (one value per key; bad input: exit 2)."""
    if not sets:
        return cfg
    from ..control.registry import check_gait_sections
    from ..model.config import ConfigError
    from ..model.overrides import apply_overrides, parse_set

    try:
        axes = parse_set(cfg, sets)
        check_gait_sections(cfg, [k for k, _ in axes])
    except ConfigError as exc:
        fail(str(exc))
    for key, values in axes:
        if len(values) != 1:
            fail(f"--set {key}: a trial takes one value, got {len(values)} (a sweep takes several)")
    return apply_overrides(cfg, [(k, v[0]) for k, v in axes])


def _gait_list(gaits: str | None) -> str | None:
    """``--gaits`` with each name as the registry spells it (a dash for an underscore,
    capitals: :func:`~cricket_batch.control.registry.gait_name`)."""
    if gaits is None:
        return None
    out = []
    for g in gaits.split(","):
        if not g.strip():
            out.append(g)  # make_grid names the empty item
            continue
        try:
            out.append(gait_name(g))
        except ValueError as exc:
            fail(f"--gaits: {exc}")
    return ",".join(out)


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
        grid = make_grid(cfg, heights, _gait_list(gaits), seeds, sets=sets)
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
    """The sweep's table: per gait, height (and --set point) the counts and the mean
    energies of the whole trial.  Every column keeps its cells whole at 80 columns: no
    borders between columns, a swept key headed by its last part (named in full below)."""
    from rich import box
    from rich.console import Console
    from rich.table import Table

    from ..study.sweep import summarize

    def _j(v: float) -> str:
        return "-" if v != v else f"{v:.1f}"

    keys = [k for k, _ in grid.axes]
    summ = summarize(res.table, keys)
    rows = []
    for r, axv in zip(summ.itertuples(), summ[keys].to_dict("records"), strict=True):
        rows.append(
            [
                r.gait,
                *(f"{axv[k]:g}" if isinstance(axv[k], float) else str(axv[k]) for k in keys),
                r.step_label,
                f"{r.step_height_m:.3f}",
                str(r.trials),
                str(r.successes),
                str(r.broken),
                _j(r.mean_energy_success_j),
                _j(r.mean_energy_j),
            ]
        )
    heads = ["gait", *(k.split(".")[-1] for k in keys), "height", "m", "trials", "ok", "err"]
    heads += ["J ok", "J all"]
    swept = "".join(f"; {k.split('.')[-1]}: {k}" for k in keys)
    tab = Table(
        title=f"{out}: config {res.manifest['config_hash']}",
        caption="ok: successes; err: errors + crashes; J ok, J all: mean energy of the whole "
        "trial (J) of the successes and of every trial that ran (the threshold table's T_rb "
        f"is the rear-body gait phase only){swept}",
        box=box.SIMPLE_HEAD,
        show_edge=False,
        padding=(0, 1, 0, 0),
    )
    for i, head in enumerate(heads):
        width = max([len(row[i]) for row in rows] + [min(len(head), 4)])
        tab.add_column(
            head, justify="left" if i == 0 else "right", min_width=width,
            overflow="fold",
        )  # fmt: skip
    for row in rows:
        tab.add_row(*row)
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
