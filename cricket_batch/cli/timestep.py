"""``cricket timestep`` (registered on the app of :mod:`cricket_batch.cli`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .common import ConfigOpt, JobsOpt, SweepBar, _check_out_dir, _config, app, fail


@app.command()
def timestep(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/timestep"),
    config: ConfigOpt = None,
    engines: Annotated[str, typer.Option(help="engines, comma-separated")] = "pybullet,mujoco",
    dts: Annotated[str, typer.Option(help="time steps in ms, coarse to fine")] = "2,1,0.5",
    heights: Annotated[str, typer.Option(help="step heights in h")] = "1,2,3,3.5",
    seeds: Annotated[int, typer.Option(help="seeds 0 .. N-1")] = 3,
    transition: Annotated[bool, typer.Option(help="run the transition trials too")] = True,
    pybullet_substeps: Annotated[
        str,
        typer.Option(help="more pybullet.traction_substeps at the first step (physics halved): 4"),
    ] = "",
    jobs: JobsOpt = None,
) -> None:
    """The time-step study: rolling, both gaits and the transition (each step with its own
    threshold table) at every time step on each engine; writes OUT/timestep.parquet,
    OUT/timestep.md (each step beside half of it) and OUT/figures/timestep.png.

    Example: cricket timestep --out results/try/timestep --dts 2,1,0.5 --seeds 3

    Example: cricket timestep --out results/try/ts --dts 2,1 --seeds 1 --pybullet-substeps 4
    """
    from ..report.timestep import figure, markdown
    from ..study.sweep import SweepInputError
    from ..study.timestep import run_timestep

    cfg = _config(config)
    try:
        eng = tuple(e.strip() for e in engines.split(",") if e.strip())
        dts_s = tuple(float(x) / 1000 for x in dts.split(","))
        hs = tuple(float(x.strip().rstrip("h")) for x in heights.split(","))
        ks = tuple(int(x) for x in pybullet_substeps.split(",") if x.strip())
    except ValueError as exc:
        fail(f"--dts/--heights/--pybullet-substeps: {exc}")
    _check_out_dir(out)
    try:
        with SweepBar("time-step study") as bar:
            rows = run_timestep(
                cfg, out, engines=eng, dts_s=dts_s, heights_h=hs, seeds=seeds,
                transition=transition, pybullet_substeps=ks, jobs=jobs, progress=bar.update,
                say=lambda text, err=False: typer.echo(text, err=err),
            )  # fmt: skip
    except SweepInputError as exc:
        fail(str(exc))
    md = out / "timestep.md"
    md.write_text(markdown(rows, cfg.h_m))
    paths = figure(rows, out / "figures")
    typer.echo(f"{len(rows)} trials -> {out}/timestep.parquet, {md}, {paths[0]}")
