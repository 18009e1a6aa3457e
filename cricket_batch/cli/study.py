"""``cricket build-table``, ``lookup``, ``run-transition`` and ``reproduce`` (registered on
the app of :mod:`cricket_batch.cli`)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Annotated

import typer

from ..control.criteria import criteria_help
from ..model.config import parse_height_for, parse_heights_for
from ..study.layout import FIGURES, TRIALS
from .common import (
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
from .guards import check_report, check_table_apart, check_table_out


def _echo_columns(df, cols: list[str], fmt: str) -> None:
    """Print the columns of ``cols`` that ``df`` has, floats with ``fmt``."""
    typer.echo(df[[c for c in cols if c in df]].to_string(index=False, float_format=fmt.format))


@app.command("build-table")
def build_table_cmd(
    sweep: Annotated[list[Path], typer.Option("--sweep", help="sweep folder (repeatable)")],
    out: Annotated[
        Path, typer.Option(help="table file (.parquet; a .csv is written beside)")
    ] = Path("results/try/table.parquet"),
    config: ConfigOpt = None,
    engine: EngineOpt = None,
) -> None:
    """Build the height-indexed threshold lookup table from sweep results.

    T_wb is the whole-body gait's energy over the whole trial (energy_mean_j); T_rb the
    rear-body gait's energy in its gait phase only, from the back-up on
    (energy_gait_mean_j), not the whole trial that a sweep's summary shows.

    Example: cricket build-table --sweep results/paper --out results/table.parquet

    Example: cricket build-table --engine mujoco --sweep results/mj --out results/mj/table.parquet
    """
    from ..study.table import TableError, build_table, load_sweep_rows, rows_config, write_table

    cfg = _config(config, engine)
    check_table_out(out)
    try:
        rows, chash = load_sweep_rows(list(sweep))
        if chash != cfg.model_hash():
            fail(_sweep_mismatch(sweep[0], cfg))
        eff = rows_config(rows, cfg)  # one robot, one engine; terrains kept apart
        table = build_table(rows, eff.h_m, eff)
        write_table(out, table, eff.model_hash(), eff.h_m, eff)
    except TableError as exc:  # e.g. every trial errored: nothing to build a table of
        fail(str(exc))
    from ..study.table import built_table_notes

    with __import__("pandas").option_context("display.width", 160, "display.max_columns", 20):
        typer.echo(table.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    typer.echo(
        "energy_mean_j: the whole trial's energy; energy_gait_mean_j: the gait phase's "
        "(rear-body: from its back-up on). T_wb = whole-body energy_mean_j, "
        "T_rb = rear-body energy_gait_mean_j"
    )
    typer.echo(f"-> {out} and {out.with_suffix('.csv')}")
    typer.echo(_terrains_line(table))
    for note in built_table_notes(table):  # e.g. a sweep without the walking gaits
        typer.echo(f"note: {note}")


def _terrains_line(table) -> str:
    """``terrains kept apart (ground/step friction): 0.5/0.5, 0.9/0.9`` (or the one)."""
    from ..study.table import table_terrains
    from ..study.terrain import short

    ts = [short((t["ground_friction"], t["step_friction"])) for t in table_terrains(table)]
    if len(ts) == 1:
        return f"terrain (ground/step friction): {ts[0]}"
    return f"{len(ts)} terrains kept apart (ground/step friction): {', '.join(ts)}"


def _sweep_mismatch(folder: Path, cfg) -> str:
    """Why a sweep folder's trials are not of ``cfg``, in words (from its manifest)."""
    import json

    from ..model.confdiff import mismatch
    from ..study.layout import MANIFEST

    try:
        theirs = json.loads((folder / MANIFEST).read_text()).get("config")
    except (OSError, ValueError, AttributeError):
        theirs = None
    return mismatch(f"the sweep {folder}", theirs if isinstance(theirs, dict) else None, cfg)


# the study's terrains (each a group of its own) and the table's (besides the config's)
TERRAINS = ("world.ground_friction=0.4,0.5,0.7,1.0", "world.step_friction=0.3")
TABLE_TERRAINS = "world.ground_friction=0.4,0.5,0.6,0.7,0.8,1.0"
TerrainSetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--set",
        help="a terrain of the transition study, KEY=V1,V2 (repeatable: each one more "
        f"terrain group, not crossed with the others; default {' and '.join(TERRAINS)})",
    ),
]
TableSetOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--table-set",
        help="the threshold table's terrains besides the config's, KEY=V1,V2 "
        f"(crossed; default {TABLE_TERRAINS}; '' for none: a table of one terrain)",
    ),
]
CriteriaOpt = Annotated[
    str | None,
    typer.Option(help="the criteria the study compares, A,B,... (default: every registered)"),
]


@app.command()
def lookup(
    table: Annotated[Path, typer.Option(help="threshold table from build-table")],
    height: Annotated[str, typer.Option(help="step height: 2.3h or 0.14m")],
    sets: Annotated[
        list[str] | None,
        typer.Option(
            "--set",
            help="the terrain to look up at, KEY=V (world.ground_friction, "
            "world.step_friction; repeatable; default: the table's own terrain)",
        ),
    ] = None,
    config: ConfigOpt = None,
    engine: EngineOpt = None,
) -> None:
    """Print the thresholds T_wb and T_rb at a step height (shape-preserving PCHIP
    interpolation between table rows, each gait on its own rows): T_wb is the whole-body
    gait's whole-trial energy, T_rb the rear-body gait's energy in its gait phase only.

    On a table of several terrains, --set world.ground_friction=V (and/or
    world.step_friction) interpolates across terrain too: linear between the two measured
    terrains either side, clamped to the nearest beyond them (said in a note).

    Where the table gives only one of them (the other gait failed there, or has no rows),
    prints that one and names the missing gait; exit status 2 only if it gives neither.

    Example: cricket lookup --table results/table.parquet --height 2.3h

    Example: cricket lookup --table results/t.parquet --height 2h --set world.ground_friction=0.6
    """
    from ..study.table import THRESHOLD_GAIT, TableError, Thresholds, hash_mismatch, read_table

    cfg = _config(config, engine)
    try:
        h_m = parse_height_for(cfg, height)
        terrain = _lookup_terrain(cfg, sets)
        tab, meta = read_table(table)
    except (ValueError, TableError) as exc:
        fail(str(exc))
    if meta.get("config_hash") != cfg.model_hash():
        fail(hash_mismatch(meta, cfg))
    th = Thresholds(tab, cfg.h_m)
    try:
        plan = th.plan(terrain)
    except ValueError as exc:
        fail(str(exc))
    vals = th.each(h_m, terrain)
    found = {k: v for k, v in vals.items() if isinstance(v, float)}
    if not found:
        fail("; ".join(str(v) for v in vals.values()))
    for line in _terrain_lines(th, plan, terrain):
        typer.echo(line)
    what = {"T_wb": "whole-body, whole trial", "T_rb": "rear-body, gait phase"}
    parts = [f"{k} = {v:.2f} J ({what.get(k, k)})" for k, v in found.items()]
    typer.echo(f"{height.strip()} ({h_m:.4f} m, {h_m / cfg.h_m:.4g}h): " + ", ".join(parts))
    for k, v in vals.items():
        if k not in found:
            typer.echo(f"{k}: none - no {THRESHOLD_GAIT[k][0]} threshold here ({v})")
    for k in found:  # a threshold measured by fewer than all seeds: say so
        note = th.thin_note(k, h_m, terrain)
        if note:
            typer.echo(note)


def _lookup_terrain(cfg, sets) -> dict | None:
    """The terrain of lookup's --set (one value per terrain key), or None; ValueError
    (one line) for another key, several values or a value the config refuses."""
    from ..model.overrides import parse_set
    from ..study.terrain import SWEPT

    if not sets:
        return None
    out = {}
    for key, values in parse_set(cfg, sets):
        if key not in SWEPT:
            raise ValueError(f"--set {key}: lookup takes only the terrain keys {', '.join(SWEPT)}")
        if len(values) != 1 or values[0] is None:
            raise ValueError(f"--set {key}: give one number (the terrain to look up at)")
        out[key.removeprefix("world.")] = float(values[0])
    return out


def _terrain_lines(th, plan, terrain) -> list[str]:
    """What lookup says of the terrain: nothing for a one-terrain table looked up at its
    own terrain; else the terrain used and the measured terrains it rests on."""
    from ..study.terrain import short

    held = [short((t["ground_friction"], t["step_friction"])) for t in th.terrains()]
    if terrain is None and len(held) == 1:
        return []
    lines = []
    if terrain is None:
        lines.append(
            f"the table holds {len(held)} terrains (ground/step friction: {', '.join(held)}); "
            "looked up at its own (its config's), --set world.ground_friction=V for another"
        )
    lines.append(plan.describe())
    return lines + [f"note: {n}" for n in plan.notes]


def _table_or_fail(table: Path, cfg, heights_m, axes=()) -> list[str]:
    """The table's notes for ``cfg`` (:func:`study.transitions.table_notes`); a table of
    another robot, motor, gait or sim is one line, exit 2."""
    from ..model.config import ConfigError
    from ..study.table import TableError
    from ..study.transitions import table_notes

    try:
        return table_notes(table, cfg, heights_m, axes)
    except (TableError, ConfigError) as exc:
        fail(str(exc))


def _check_sweep_out(folder: Path, config_hash: str, fresh: bool) -> None:
    from ..study.sweep import SweepInputError, check_out

    try:
        check_out(folder, config_hash, fresh)
    except SweepInputError as exc:
        fail(str(exc))


def _check_transition_out(cfg, table: Path, out: Path, fresh: bool, oracle: bool) -> None:
    """run-transition's folders, checked before any trial: writable, of this config and
    table (or --fresh on a sweep folder), of a sweep's shape; the table outside them."""
    from ..study.transitions import ALONE, with_table

    check_table_apart(table, out)
    _check_out_dir(out)
    _check_sweep_out(out, with_table(cfg, table).hash(), fresh)
    if oracle:
        _check_sweep_out(out / ALONE, cfg.hash(), fresh)


def _transition_columns(axes, baseline: bool, oracle: bool) -> list[str]:
    cols = [k for k, _ in axes] + [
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
    if oracle:
        cols += ["oracle_gait", "oracle_energy_j", "energy_ratio_to_oracle", "decision"]
    return cols


def _transition_grid(cfg, heights: str, seeds: int, sets, reuse) -> tuple[list, tuple]:
    """The heights and axes of ``run-transition`` (its bad input: one line, exit 2)."""
    from ..study.sweep import MAX_SEEDS, SweepInputError, parse_axes

    try:
        hs = parse_heights_for(cfg, heights)
        axes = parse_axes(cfg, sets, len(hs) * max(1, seeds), f"{len(hs)} heights x {seeds} seeds")
    except (ValueError, SweepInputError) as exc:
        fail(str(exc))
    from ..model.course import flight_refusal

    if (why := flight_refusal("transition supervisor", cfg, axes)) is not None:
        fail(why)
    if not 1 <= seeds <= MAX_SEEDS:
        fail(f"--seeds must be between 1 and {MAX_SEEDS}, got {seeds}")
    for r in reuse or ():
        if not r.is_dir():
            fail(f"--reuse {r} is not a folder")
    return hs, axes


def _with_criterion(cfg, name: str):
    """``cfg`` with ``transition.criterion = name`` (a registered one, else exit 2)."""
    from ..control.criteria import criterion_entry
    from ..model.overrides import apply_overrides

    try:
        criterion_entry(name)
    except ValueError as exc:
        fail(f"--criterion: {exc}")
    return apply_overrides(cfg, [("transition.criterion", name)])


@app.command("run-transition")
def run_transition_cmd(
    table: Annotated[Path, typer.Option(help="threshold table from build-table")],
    heights: Annotated[str, typer.Option(help="1h,2h,3h or a range")] = "1h,2h,3h",
    seeds: Annotated[int, typer.Option(help="seeds 0 .. N-1")] = 1,
    config: ConfigOpt = None,
    engine: EngineOpt = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/try/transition"),
    jobs: JobsOpt = None,
    executor: Annotated[str, typer.Option(help="local or ray")] = "local",
    baseline: Annotated[bool, typer.Option(help="run the rolling-only baseline too")] = True,
    oracle: Annotated[
        bool,
        typer.Option(
            help="also run each walking gait alone at every condition (in "
            "OUT/alone) and judge the decision against the cheapest mode that climbed"
        ),
    ] = False,
    reuse: Annotated[
        list[Path] | None,
        typer.Option(help="sweep folder of the same config whose trials are reused (repeatable)"),
    ] = None,
    fresh: Annotated[bool, typer.Option(help="start over")] = False,
    set_: SetOpt = None,
    criterion: Annotated[
        str | None,
        typer.Option(
            help="the decision criterion (default: the config's transition.criterion; "
            "--set transition.criterion=A,B crosses several). Registered: " + criteria_help()
        ),
    ] = None,
) -> None:
    """Autonomous rolling-to-walking trials against the table, beside rolling-only baselines
    (and, with --oracle, each walking gait alone and the decision judged).

    Example: cricket run-transition --table results/table.parquet --heights 1h,2h,3h

    Example: cricket run-transition --table results/table.parquet --heights 1h,2h --seeds 3
    --set world.ground_friction=0.5,0.9 --oracle
    """
    from ..study.decision import decision_lines
    from ..study.sweep import SweepInputError
    from ..study.transitions import ALONE, run_alone, run_transitions

    cfg = _config(config, engine)
    if criterion is not None:
        cfg = _with_criterion(cfg, criterion)
    hs, axes = _transition_grid(cfg, heights, seeds, set_, reuse)
    notes = _table_or_fail(table, cfg, hs, axes)
    _check_transition_out(cfg, table, out, fresh, oracle)
    for n in notes:
        typer.echo(f"note: {n}", err=True)
    alone = ares = None
    run = dict(executor=executor, jobs=jobs, fresh=fresh)
    try:
        if oracle:
            with SweepBar("each mode alone") as bar:
                ares = run_alone(
                    cfg, hs, seeds, out / ALONE, oracle=True, axes=axes,
                    reuse=tuple(reuse or ()), progress=bar.update, **run,
                )  # fmt: skip
            alone = ares.table
            typer.echo(f"each mode alone: {_counts(ares)} -> {out / ALONE}")
        with SweepBar("transitions") as bar:
            res, merged = run_transitions(
                cfg, table, hs, seeds, out, baseline=baseline, alone=alone, axes=axes,
                progress=bar.update, **run,
            )  # fmt: skip
    except SweepInputError as exc:
        fail(str(exc))
    cols = _transition_columns(axes, baseline, oracle)
    with __import__("pandas").option_context("display.width", 250, "display.max_columns", 40):
        _echo_columns(merged, cols, "{:.3g}")
    typer.echo("energy columns (J): the energy of each whole trial, from its start to its end")
    for line in decision_lines(merged):
        typer.echo(line)
    typer.echo(f"{_counts(res)} -> {out}/{TRIALS}")
    sys.exit(max(res.exit_status, ares.exit_status if ares is not None else 0))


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
    dense: Annotated[
        str,
        typer.Option(
            help="dense height grid for the table ('' for none); 4h and 4.5h give the "
            "transition study thresholds above rolling's limit"
        ),
    ] = "0.5h:3.5h:0.25h,4h,4.5h",
    jobs: JobsOpt = None,
    report: Annotated[
        Path | None,
        typer.Option(help="where to write the results report (default: OUT/RESULTS.md)"),
    ] = None,
    study_heights: Annotated[
        str,
        typer.Option(help="heights of the transition study on the config's terrain"),
    ] = "1h,2h,3h,3.5h,4h,4.5h",
    terrain_heights: Annotated[
        str, typer.Option(help="heights of the transition study crossed with --set")
    ] = "1h,2h,3h",
    set_: TerrainSetOpt = None,
    table_set: TableSetOpt = None,
    criteria: CriteriaOpt = None,
    study_seeds: Annotated[int, typer.Option(help="seeds 0 .. N-1 of the transition study")] = 3,
    oracle: Annotated[
        bool, typer.Option(help="run every mode alone at every condition of the study")
    ] = True,
) -> None:
    """The paper's study end to end: the sweep of the config's grid (OUT/paper), a dense
    sweep (OUT/dense), the threshold table (OUT/table.parquet), the transition study
    (OUT/transition: --study-heights on the config's terrain and --terrain-heights x
    --set, --study-seeds seeds, each beside every mode alone in OUT/transition/alone,
    reusing the sweeps' trials), on PyBullet a smaller MuJoCo cross-check of all of it
    (OUT/mujoco), the report (OUT/RESULTS.md, or --report) and the figures
    (OUT/figures).  `make reproduce` writes the report to docs/RESULTS.md.

    Example: cricket reproduce --config configs/paper.toml --out results
    """
    from ..model.config import ConfigError
    from ..report.results import write_results
    from ..study.reproduce import check_outputs, reproduce
    from ..study.sweep import SweepInputError
    from ..study.table import TableError

    if config is None:
        from ..model.config import default_config_path

        config = default_config_path().parent / "paper.toml"
    cfg = _config(config, engine)
    dense_m, study = _study_inputs(
        cfg, dense, study_heights, terrain_heights, set_, study_seeds, oracle
    )
    study = _study_extras(cfg, study, table_set, criteria)
    _check_urdf(cfg)
    report = check_report(out, report)
    _check_study_gaits(cfg, config)
    t0 = time.perf_counter()
    try:
        check_outputs(cfg, out)
        reproduce(cfg, out, dense_m, study, jobs=jobs, bar=SweepBar, say=typer.echo)
    except (SweepInputError, TableError, ConfigError) as exc:
        fail(str(exc))
    write_results(out, report, cfg)
    typer.echo(f"report -> {report}")
    _reproduce_figures(out, config)
    typer.echo(f"reproduce done in {time.perf_counter() - t0:.0f} s")


def _reproduce_figures(out: Path, config: Path) -> None:
    from ..io import UnsafeName
    from ..report.figures import make_figures

    try:
        made = make_figures(out, out / FIGURES, config=config)
    except UnsafeName as exc:
        fail(f"{out}: a figure's name {exc}")
    n = len({p for paths in made.values() for p in paths if p.suffix == ".png"})
    typer.echo(f"figures: {n} PNG (+ PDF) -> {out / FIGURES}")


def _check_study_gaits(cfg, config: Path) -> None:
    """reproduce builds its table from the walking gaits of the config's [sweep]: a
    config whose grid lacks them would run a rolling-only study, so it is refused."""
    from ..study.table import THRESHOLD_GAIT

    need = [g for g, _ in THRESHOLD_GAIT.values()]
    lacking = [g for g in need if g not in cfg.sweep.gaits]
    if lacking:
        fail(
            f"{config}: its [sweep] gaits ({', '.join(cfg.sweep.gaits)}) lack "
            f"{', '.join(lacking)}, so reproduce would run a rolling-only study with no "
            "threshold table: use configs/paper.toml or add the walking gaits to [sweep]"
        )


def _study_inputs(cfg, dense, study_heights, terrain_heights, sets, seeds, oracle):
    """reproduce's dense heights and transition study, checked (bad input: exit 2)."""
    from ..study.reproduce import Study
    from ..study.sweep import MAX_SEEDS, SweepInputError, make_grid, parse_axes

    try:
        dense_m = parse_heights_for(cfg, dense) if dense else []
        make_grid(cfg, None, None, None, check_available=False)  # the config's [sweep]
        study_m = parse_heights_for(cfg, study_heights)
        terrain_m = parse_heights_for(cfg, terrain_heights)
        groups = tuple(
            tuple(parse_axes(cfg, [one])) for one in (sets if sets is not None else TERRAINS)
        )
    except (ValueError, SweepInputError) as exc:
        fail(str(exc))
    from ..model.course import flight_refusal

    for axes in groups or ((),):
        if (why := flight_refusal("transition supervisor", cfg, axes)) is not None:
            fail(why)
    if not 1 <= seeds <= MAX_SEEDS:
        fail(f"--study-seeds must be between 1 and {MAX_SEEDS}, got {seeds}")
    return dense_m, Study(study_m, terrain_m, groups, seeds, oracle)


def _study_extras(cfg, study, table_set, criteria):
    """The study's table terrains and criteria, checked (bad input: exit 2)."""
    from dataclasses import replace

    from ..control.criteria import criterion_entry, registered_criteria
    from ..study.sweep import SweepInputError, parse_axes

    sets = [TABLE_TERRAINS] if table_set is None else [t for t in table_set if t]
    try:
        table_axes = tuple(parse_axes(cfg, sets)) if sets else ()
        names = registered_criteria() if criteria is None else _names(criteria)
        for n in names:
            criterion_entry(n)
    except (ValueError, SweepInputError) as exc:
        fail(str(exc))
    return replace(study, table_axes=table_axes, criteria=tuple(names))


def _names(text: str) -> list[str]:
    names = [t.strip() for t in text.split(",") if t.strip()]
    if not names:
        raise ValueError("--criteria is empty: give one or more criteria, e.g. energy,stall")
    return names


def _counts(res) -> str:
    from ..study.reproduce import counts

    return counts(res)


# figures and reach: registered after this module's commands (the order of --help)
from .figures import figures, reach  # noqa: E402, F401
