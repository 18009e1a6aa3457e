"""``cricket tune`` (registered on the app of :mod:`cricket_batch.cli`)."""

from __future__ import annotations

import math
import shlex
import sys
from pathlib import Path
from typing import Annotated

import typer

from ..control.registry import WALKING
from ..model.config import parse_heights
from .common import (
    ConfigOpt,
    EngineOpt,
    JobsOpt,
    _check_out_dir,
    _check_urdf,
    _config,
    _RichBar,
    app,
    fail,
)

_WALKING = sorted(WALKING)  # the walking gaits, for the help text


class TuneBar(_RichBar):
    """Evaluations done / budget and the best so far: a rich bar on a terminal's stderr,
    one plain line per generation otherwise.  ``update`` is the tuning's callback."""

    def __init__(self, gait: str):
        self.gait = gait
        self.bar = self.task = None
        self.last_gen = None
        if sys.stderr.isatty():
            from rich.console import Console
            from rich.progress import (
                BarColumn,
                MofNCompleteColumn,
                Progress,
                TextColumn,
                TimeElapsedColumn,
            )

            self.bar = Progress(
                TextColumn(f"tune {gait}"), BarColumn(), MofNCompleteColumn(),
                TextColumn("{task.fields[note]}"), TimeElapsedColumn(),
                console=Console(stderr=True),
            )  # fmt: skip

    @staticmethod
    def note(p) -> str:
        gen = "own" if p.generation < 0 else f"gen {p.generation}"
        best = "-" if math.isnan(p.best_objective_j) else f"{p.best_objective_j:.1f} J"
        if not math.isnan(p.best_objective_j) and not p.best_feasible:
            best += " (none feasible yet)"
        ref = "" if math.isnan(p.reference_objective_j) else f", own {p.reference_objective_j:.1f}"
        return f"{gen} trials {p.trials_done}/{p.trials_total}, best {best}{ref}"

    def update(self, p) -> None:
        if self.bar is None:
            if p.trials_done == p.trials_total and p.generation != self.last_gen:
                self.last_gen = p.generation
                print(f"tune {self.gait}: {p.evaluations}/{p.budget} evaluations, "
                      f"{self.note(p)}", file=sys.stderr, flush=True)  # fmt: skip
            return
        if self.task is None:
            self.task = self.bar.add_task("tune", total=p.budget, note="")
        self.bar.update(self.task, completed=p.evaluations, note=self.note(p))


@app.command()
def tune(
    gait: Annotated[str, typer.Option(help=f"walking gait to tune: {' or '.join(_WALKING)}")],
    heights: Annotated[str, typer.Option(help="step heights, one set for all")] = "1h,2h,3h",
    seeds: Annotated[int, typer.Option(help="seeds 0 .. N-1 at every height")] = 3,
    budget: Annotated[int, typer.Option(help="evaluations (the config's own included)")] = 400,
    params: Annotated[
        str | None,
        typer.Option(help="comma list of [gait] keys to tune (default: the gait's set)"),
    ] = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/tune"),
    config: ConfigOpt = None,
    engine: EngineOpt = None,
    jobs: JobsOpt = None,
    executor: Annotated[str, typer.Option(help="local or ray")] = "local",
    seed: Annotated[int, typer.Option(help="the search's seed")] = 0,
    sigma: Annotated[float, typer.Option(help="CMA's initial step in the [0, 1] box")] = 0.2,
    popsize: Annotated[int | None, typer.Option(help="CMA population (default 4+3ln n)")] = None,
    penalty_j: Annotated[
        float, typer.Option(help="penalty unit P for a failed or short-margin trial (J)")
    ] = 1000.0,
    fresh: Annotated[bool, typer.Option(help="start over")] = False,
) -> None:
    """Tune a walking gait's [gait] parameters for energy with CMA-ES; resumable.

    Writes OUT/evaluations.parquet, OUT/trials.parquet, OUT/tuned.toml (a config that
    extends the one tuned) and OUT/energy_per_evaluation.png.

    Example: cricket tune --gait {gait} --heights 1h,2h,3h --seeds 3 --budget 400
    --out results/tune/{gait}
    """
    from ..study.sweep import MAX_SEEDS
    from ..study.tune import TuneInputError, TuneSettings, check_out, energy_column
    from ..study.tune import tune as run_tune
    from ..study.tune_params import ParamError, Space, parse_params

    cfg = _config(config, engine)
    try:
        energy_column(gait)  # an unknown gait first: the rest depends on it
        hs = tuple(parse_heights(heights, cfg.h_m, cfg.world.max_step_height_m))
        keys = parse_params(gait, params)
        settings = TuneSettings(
            gait=gait, heights_m=hs, seeds=seeds, budget=budget, keys=keys, seed=seed,
            sigma0=sigma, popsize=popsize, penalty_j=penalty_j,
        )  # fmt: skip
        settings.check()
        if seeds > MAX_SEEDS:
            fail(f"--seeds must be between 1 and {MAX_SEEDS}, got {seeds}")
        Space.of(cfg, keys, gait).check(cfg)
        _check_urdf(cfg)
        _check_out_dir(out)
        check_out(out, cfg, settings, fresh)
    except (TuneInputError, ParamError, ValueError) as exc:
        fail(str(exc))
    from ..report.tune_figure import energy_per_evaluation

    command = "cricket " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    try:
        with TuneBar(gait) as bar:
            res = run_tune(
                cfg, settings, out, executor=executor, jobs=jobs, fresh=fresh,
                progress=bar.update, config_path=config, command=command,
                draw=energy_per_evaluation,
            )  # fmt: skip
    except KeyboardInterrupt:
        raise typer.Exit(130) from None  # the entry point says how to resume
    _report(res, out)


if tune.__doc__:  # the example with a registered walking gait
    tune.__doc__ = tune.__doc__.format(gait=_WALKING[0])


def _report(res, out: Path) -> None:
    ref, best = res.reference, res.best
    typer.echo(f"{len(res.evaluations)} evaluations ({res.trials_run} trials run now) -> {out}")
    if ref is not None:
        state = "climbed" if ref["feasible"] else "NOT feasible"
        typer.echo(f"the config's own: {ref['energy_mean_j']:.1f} J ({state})")
    if best is None:
        typer.echo("no candidate climbed every trial with the margin kept: no tuned.toml")
        return
    gain = ""
    if ref is not None and ref["feasible"]:
        gain = f", {100 * (best['energy_mean_j'] / ref['energy_mean_j'] - 1):+.1f} % vs own"
    typer.echo(
        f"best: evaluation {best['evaluation']}, {best['energy_mean_j']:.1f} J{gain}, "
        f"least margin {best['margin_min_m']:.3f} m -> {out}/tuned.toml"
    )
