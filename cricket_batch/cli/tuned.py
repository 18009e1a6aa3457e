"""``cricket tuned`` (registered on the app of :mod:`cricket_batch.cli`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from .common import ConfigOpt, JobsOpt, SweepBar, _check_out_dir, _config, app, fail, publish


@app.command()
def tuned(
    tuned: Annotated[Path, typer.Option(help="the tuned config (beside --config's gaits)")] = Path(
        "configs/tuned.toml"
    ),
    config: ConfigOpt = None,
    out: Annotated[Path, typer.Option(help="output folder")] = Path("results/tuned"),
    heights: Annotated[str, typer.Option(help="the grid's heights")] = "0.5h:4.5h:0.25h",
    seeds: Annotated[int, typer.Option(help="seeds 0 .. N-1 on the grid")] = 5,
    transition_heights: Annotated[
        str, typer.Option(help="the transition study's heights")
    ] = "1h:4.5h:0.5h",
    transition_seeds: Annotated[int, typer.Option(help="seeds of the transition study")] = 3,
    margin_m: Annotated[
        float, typer.Option(help="the least measured margin a climb should keep (m)")
    ] = 0.015,  # report.tuned.MARGIN_M
    mujoco_heights: Annotated[
        str, typer.Option(help="the walking gaits on MuJoCo at these heights, seed 0")
    ] = "1h,2h,3h",
    report: Annotated[
        Path | None, typer.Option(help="a report whose 'Tuned gaits' section to (re)write")
    ] = None,
    gallery: Annotated[
        Path | None, typer.Option(help="also write a small PNG copy of the figure here")
    ] = None,
    reuse: Annotated[
        list[Path] | None,
        typer.Option(help="sweep folder of either config whose trials are reused (repeatable)"),
    ] = None,
    jobs: JobsOpt = None,
) -> None:
    """The tuned gaits beside the hand-tuned ones: for each config, rolling and both
    walking gaits over the grid, the threshold table built from it, the transition study
    with that table on the config's floor (beside each mode alone), and the walking gaits
    on MuJoCo; writes OUT/tuned.md and OUT/figures/tuned_gaits.png (resumable).

    Example: cricket tuned --out results/try/tuned --heights 1h,2h,3h --seeds 2

    Example: cricket tuned --out results/tuned --report docs/RESULTS.md --gallery docs/gallery
    """
    from ..model.config import parse_heights_for
    from ..study.sweep import SweepInputError
    from ..study.tuned import TunedStudy, run_tuned_study

    hand = _config(config)
    tcfg = _config(tuned)
    if tcfg.robot_hash() == hand.robot_hash():
        fail(f"--tuned {tuned} runs the same gaits as --config: nothing to compare")
    try:
        study = TunedStudy(
            tuple(parse_heights_for(hand, heights)), seeds,
            tuple(parse_heights_for(hand, transition_heights)), transition_seeds,
            tuple(parse_heights_for(hand, mujoco_heights)),
        )  # fmt: skip
    except ValueError as exc:
        fail(str(exc))
    for name, n in (("--seeds", seeds), ("--transition-seeds", transition_seeds)):
        if not 1 <= n <= 100:
            fail(f"{name} must be between 1 and 100, got {n}")
    for r in reuse or ():
        if not r.is_dir():
            fail(f"--reuse {r} is not a folder")
    if report is not None and not report.is_file():
        fail(f"--report {report}: no such file (a report to put the section into)")
    _check_out_dir(out)
    if gallery is not None:
        _check_out_dir(gallery)
    try:
        rows = run_tuned_study(
            {"hand": hand, "tuned": tcfg}, out, study, jobs=jobs, bar=SweepBar,
            say=typer.echo, reuse=tuple(reuse or ()),
        )  # fmt: skip
    except SweepInputError as exc:
        fail(str(exc))
    _write(rows, out, hand.h_m, margin_m, report, gallery)


def _write(rows, out: Path, h_m: float, margin_m: float, report, gallery) -> None:
    """OUT/tuned.md, the figure, its gallery copy and the report's section."""
    from ..report.tuned import figure, section, splice

    paths = figure(rows, out / "figures", margin_m=margin_m)
    lines = section(rows, h_m, margin_m, None)
    md = out / "tuned.md"
    md.write_text("\n".join(lines).strip("\n") + "\n")
    typer.echo(f"-> {md}, {paths[0]}")
    publish(
        paths, "tuned_gaits", gallery, report, lambda rel: section(rows, h_m, margin_m, rel),
        splice, "Tuned gaits",
    )  # fmt: skip
