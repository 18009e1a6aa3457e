"""``cricket timestep`` (registered on the app of :mod:`cricket_batch.cli`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .common import ConfigOpt, JobsOpt, SweepBar, _check_out_dir, _config, app, fail, publish


@app.command()
def timestep(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/timestep"),
    config: ConfigOpt = None,
    engines: Annotated[str, typer.Option(help="engines, comma-separated")] = "pybullet,mujoco",
    heights: Annotated[str, typer.Option(help="step heights in h")] = "1,2,3,3.5",
    seeds: Annotated[int, typer.Option(help="seeds 0 .. N-1")] = 3,
    transition: Annotated[bool, typer.Option(help="run the transition trials too")] = True,
    before: Annotated[
        bool, typer.Option(help="also one physics step per control step (the paper's)")
    ] = True,
    nudge: Annotated[
        bool, typer.Option(help="also the default with the step 10 um further")
    ] = True,
    report: Annotated[
        Path | None, typer.Option(help="a report whose 'Time step' section to (re)write")
    ] = None,
    gallery: Annotated[
        Path | None, typer.Option(help="also write a small PNG copy of the figure here")
    ] = None,
    jobs: JobsOpt = None,
) -> None:
    """The time-step study: rolling, both gaits and the transition on each engine at the
    default physics step, at half of it, at one physics step per control step and nudged
    (the control period the config's sim.dt_s throughout; each run with its own threshold
    table); writes OUT/timestep.parquet, OUT/timestep.md and OUT/figures/timestep.png.

    Example: cricket timestep --out results/try/timestep --heights 1,2,3,3.5 --seeds 3

    Example: cricket timestep --out results/timestep --report docs/RESULTS.md --gallery docs/gallery
    """
    from ..report.timestep import figure, markdown, section, splice
    from ..study.sweep import SweepInputError
    from ..study.timestep import run_timestep

    cfg = _config(config)
    try:
        eng = tuple(e.strip() for e in engines.split(",") if e.strip())
        hs = tuple(float(x.strip().rstrip("h")) for x in heights.split(","))
    except ValueError as exc:
        fail(f"--heights: {exc}")
    if report is not None and not report.is_file():
        fail(f"--report {report}: no such file (a report to put the section into)")
    _check_out_dir(out)
    if gallery is not None:
        _check_out_dir(gallery)
    try:
        with SweepBar("time-step study") as bar:
            rows = run_timestep(
                cfg, out, engines=eng, heights_h=hs, seeds=seeds, transition=transition,
                before=before, nudge=nudge, jobs=jobs, progress=bar.update,
                say=lambda text, err=False: typer.echo(text, err=err),
            )  # fmt: skip
    except SweepInputError as exc:
        fail(str(exc))
    md = out / "timestep.md"
    md.write_text(markdown(rows, cfg.h_m))
    paths = figure(rows, out / "figures")
    typer.echo(f"{len(rows)} trials -> {out}/timestep.parquet, {md}, {paths[0]}")
    publish(
        paths, "timestep", gallery, report, lambda rel: section(rows, cfg.h_m, rel), splice,
        "Time step",
    )  # fmt: skip
