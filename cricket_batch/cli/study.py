"""``cricket build-table``, ``lookup``, ``run-transition`` and ``reproduce`` (registered on
the app of :mod:`cricket_batch.cli`)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from ..model.config import parse_height, parse_heights
from ..study.layout import FIGURES, RESULTS_MD
from .common import (
    ConfigOpt,
    EngineOpt,
    JobsOpt,
    SweepBar,
    _check_out_dir,
    _check_urdf,
    _config,
    app,
    fail,
)


def _echo_columns(df, cols: list[str], fmt: str) -> None:
    """Print the columns of ``cols`` that ``df`` has, floats with ``fmt``."""
    typer.echo(df[[c for c in cols if c in df]].to_string(index=False, float_format=fmt.format))


@app.command("build-table")
def build_table_cmd(
    sweep: Annotated[list[Path], typer.Option("--sweep", help="sweep folder (repeatable)")],
    out: Annotated[
        Path, typer.Option(help="table file (.parquet; a .csv is written beside)")
    ] = Path("results/table.parquet"),
    config: ConfigOpt = None,
) -> None:
    """Build the height-indexed threshold lookup table from sweep results.

    Example: cricket build-table --sweep results/paper --out results/table.parquet
    """
    from ..study.table import TableError, build_table, load_sweep_rows, write_table

    cfg = _config(config)
    _check_table_out(out)
    try:
        rows, chash = load_sweep_rows(list(sweep))
    except TableError as exc:
        fail(str(exc))
    if chash != cfg.model_hash():
        fail(f"sweeps are of config {chash}, not of this config ({cfg.model_hash()})")
    table = build_table(rows, cfg.h_m)
    write_table(out, table, chash, cfg.h_m)
    with __import__("pandas").option_context("display.width", 160, "display.max_columns", 20):
        typer.echo(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    typer.echo(f"-> {out} and {out.with_suffix('.csv')}")


def _check_table_out(out: Path) -> None:
    """A table goes to a .parquet file (its .csv beside it) that is new or a table."""
    from ..study.table import is_table_file

    if out.suffix != ".parquet":
        fail(f"--out {out} must be a .parquet file (the .csv is written beside it)")
    if out.is_dir():
        fail(f"--out {out} is a folder, not a table file")
    if out.exists() and not is_table_file(out):
        fail(f"--out {out} exists and is not a threshold table: remove it or choose another")
    _check_out_dir(out.parent)


@app.command()
def lookup(
    table: Annotated[Path, typer.Option(help="threshold table from build-table")],
    height: Annotated[str, typer.Option(help="step height: 2.3h or 0.14m")],
    config: ConfigOpt = None,
) -> None:
    """Print the thresholds T_wb and T_rb at a step height (PCHIP between rows).

    Example: cricket lookup --table results/table.parquet --height 2.3h
    """
    from ..study.table import OutOfRange, TableError, Thresholds, read_table

    cfg = _config(config)
    try:
        h_m = parse_height(height, cfg.h_m, cfg.world.max_step_height_m)
        tab, _ = read_table(table, cfg.model_hash())
        th = Thresholds(tab)
        vals = {k: th.value(k, h_m) for k in ("T_wb", "T_rb")}
    except (ValueError, TableError, OutOfRange) as exc:
        fail(str(exc))
    typer.echo(
        f"{height.strip()} ({h_m:.4f} m): T_wb = {vals['T_wb']:.2f} J, T_rb = {vals['T_rb']:.2f} J"
    )


def _table_or_fail(table: Path, cfg, heights_m):
    from ..study.table import OutOfRange, TableError, Thresholds, read_table

    try:
        tab, _ = read_table(table, cfg.model_hash())
    except TableError as exc:
        fail(str(exc))
    th = Thresholds(tab)
    for h in heights_m:
        for key in ("T_wb", "T_rb"):
            try:
                th.value(key, h)
            except (OutOfRange, TableError) as exc:
                fail(str(exc))


@app.command("run-transition")
def run_transition_cmd(
    table: Annotated[Path, typer.Option(help="threshold table from build-table")],
    heights: Annotated[str, typer.Option(help="1h,2h,3h or a range")] = "1h,2h,3h",
    seeds: Annotated[int, typer.Option(help="seeds 0 .. N-1")] = 1,
    config: ConfigOpt = None,
    engine: EngineOpt = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/transition"),
    jobs: JobsOpt = None,
    executor: Annotated[str, typer.Option(help="local or ray")] = "local",
    baseline: Annotated[bool, typer.Option(help="run the rolling-only baseline too")] = True,
    fresh: Annotated[bool, typer.Option(help="start over")] = False,
) -> None:
    """Autonomous rolling-to-walking trials against the table, beside rolling-only baselines.

    Example: cricket run-transition --table results/table.parquet --heights 1h,2h,3h
    """
    from ..study.sweep import SweepInputError
    from ..study.transitions import run_transitions

    cfg = _config(config, engine)
    try:
        hs = parse_heights(heights, cfg.h_m, cfg.world.max_step_height_m)
    except ValueError as exc:
        fail(str(exc))
    from ..study.sweep import MAX_SEEDS

    if not 1 <= seeds <= MAX_SEEDS:
        fail(f"--seeds must be between 1 and {MAX_SEEDS}, got {seeds}")
    _table_or_fail(table, cfg, hs)
    _check_out_dir(out)
    try:
        with SweepBar("transitions") as bar:
            res, merged = run_transitions(
                cfg,
                table,
                hs,
                seeds,
                out,
                baseline=baseline,
                executor=executor,
                jobs=jobs,
                fresh=fresh,
                progress=bar.update,
            )
    except SweepInputError as exc:
        fail(str(exc))
    cols = [
        "step_height_h",
        "seed",
        "perceived_height_m",
        "switched",
        "switch_gait",
        "switch_time_s",
        "success",
        "energy_total_j",
        "duration_s",
    ]
    if baseline:
        cols += [
            "baseline_success",
            "baseline_energy_j",
            "baseline_duration_s",
            "energy_saving_frac",
        ]
    _echo_columns(merged, cols, "{:.3g}")
    typer.echo(f"{_counts(res)} -> {out}/trials.parquet")
    sys.exit(res.exit_status)


@app.command()
def reproduce(
    config: Annotated[
        Path | None,
        typer.Option(
            "--config", help="TOML config with a [sweep] grid (default: configs/paper.toml)"
        ),
    ] = None,
    engine: EngineOpt = None,
    out: Annotated[Path, typer.Option(help="results folder")] = Path("results"),
    dense: Annotated[str, typer.Option(help="dense height grid for the table ('' for none)")] = (
        "0.5h:3.5h:0.25h"
    ),
    jobs: JobsOpt = None,
    report: Annotated[
        Path | None,
        typer.Option(help="where to write the results report (default: OUT/RESULTS.md)"),
    ] = None,
) -> None:
    """The paper's study end to end: the sweep of the config's grid (OUT/paper), a dense
    sweep (OUT/dense), the threshold table (OUT/table.parquet), the transition trials beside
    rolling-only baselines (OUT/transition), on PyBullet a smaller MuJoCo cross-check of
    all of it (OUT/mujoco), the report (OUT/RESULTS.md, or --report) and the figures
    (OUT/figures).  `make reproduce` writes the report to docs/RESULTS.md.

    Example: cricket reproduce --config configs/paper.toml --out results
    """
    from ..report.figures import make_figures
    from ..report.results import write_results
    from ..study.reproduce import TRANSITION_SUMMARY, check_outputs, reproduce
    from ..study.sweep import SweepInputError, make_grid

    if config is None:
        from ..model.config import default_config_path

        config = default_config_path().parent / "paper.toml"
    cfg = _config(config, engine)
    try:
        dense_m = parse_heights(dense, cfg.h_m, cfg.world.max_step_height_m) if dense else []
        make_grid(cfg, None, None, None, check_available=False)  # the config's [sweep]
    except (ValueError, SweepInputError) as exc:
        fail(str(exc))
    _check_urdf(cfg)
    report = out / RESULTS_MD if report is None else report
    if report.is_dir():
        fail(f"--report {report} is a folder, not a file")
    _check_out_dir(out)
    _check_out_dir(report.parent)
    try:
        check_outputs(cfg, out)
        t0 = time.perf_counter()
        done = reproduce(cfg, out, dense_m, jobs=jobs, bar=SweepBar, say=typer.echo)
    except SweepInputError as exc:
        fail(str(exc))
    if done.transition_rows is not None:
        _echo_columns(done.transition_rows, TRANSITION_SUMMARY, "{:.1f}")
    write_results(out, report, cfg)
    typer.echo(f"report -> {report}")
    made = make_figures(out, out / FIGURES, config=config)
    n = sum(1 for paths in made.values() for p in paths if p.suffix == ".png")
    typer.echo(f"figures: {n} PNG (+ PDF) -> {out / FIGURES}")
    typer.echo(f"reproduce done in {time.perf_counter() - t0:.0f} s")


def _counts(res) -> str:
    from ..study.reproduce import counts

    return counts(res)


@app.command()
def figures(
    results: Annotated[Path, typer.Option(help="folder `cricket reproduce` wrote")] = Path(
        "results"
    ),
    out: Annotated[Path, typer.Option(help="folder for the PNG and PDF figures")] = Path(
        "results/figures"
    ),
    filmstrips: Annotated[bool, typer.Option(help="render side-view filmstrips (slower)")] = True,
    gallery: Annotated[
        Path | None, typer.Option(help="also write small PNG copies here (the README gallery)")
    ] = None,
) -> None:
    """Draw the paper's figures 9-13 and more from result files (PNG and PDF).

    Example: cricket figures --results results --out results/figures
    """
    from ..report.figures import make_figures

    if not results.is_dir():
        fail(f"results folder {results} does not exist (run `make reproduce` first)")
    inputs = ("paper/trials.parquet", "dense/trials.parquet", "table.parquet")
    if not any((results / f).is_file() for f in inputs + ("transition/trials.parquet",)):
        fail(f"{results} holds no results (paper/, dense/, table.parquet, transition/)")
    _check_out_dir(out)
    if gallery is not None:
        _check_out_dir(gallery)
    made = make_figures(results, out, filmstrips=filmstrips)
    n = 0
    for name, paths in made.items():
        pngs = [p for p in paths if p.suffix == ".png"]
        n += len(pngs)
        typer.echo(
            f"{name}: " + (", ".join(p.name for p in pngs) if pngs else "skipped (no input)")
        )
    typer.echo(f"{n} figures -> {out}")
    if gallery is not None:
        from ..report.figures import write_gallery

        g = write_gallery(made, gallery)
        typer.echo(f"{len(g)} gallery images -> {gallery}")
