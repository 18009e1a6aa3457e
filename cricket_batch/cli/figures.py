"""``cricket figures`` and ``reach`` (registered on the app of :mod:`cricket_batch.cli`,
after the study's commands of :mod:`.study`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from ..model.config import parse_height_for
from .common import ConfigOpt, _check_out_dir, _config, app, fail


def _path_exists(path: Path) -> bool:
    try:
        return path.exists()
    except OSError:
        return False


@app.command()
def figures(
    results: Annotated[
        Path,
        typer.Option(
            help="folder `cricket reproduce` wrote, or any sweep folder (or a folder of them)"
        ),
    ] = Path("results"),
    out: Annotated[Path, typer.Option(help="folder for the PNG and PDF figures")] = Path(
        "results/figures"
    ),
    filmstrips: Annotated[bool, typer.Option(help="render side-view filmstrips (slower)")] = True,
    gallery: Annotated[
        Path | None, typer.Option(help="also write small PNG copies here (the README gallery)")
    ] = None,
    replay: Annotated[
        bool,
        typer.Option(
            help="also render a replay of a real switch (OUT/replay_switch.gif; runs the "
            "trial again, about a minute)"
        ),
    ] = False,
) -> None:
    """Draw the paper's figures 9-13 and more from result files (PNG and PDF): from what
    `cricket reproduce` wrote, or from any sweep folder (every figure its trials allow).

    Example: cricket figures --results results --out results/figures

    Example: cricket figures --results results/try/sweep --out results/try/figures
    """
    from ..report.figures import has_results, make_figures

    if _path_exists(results) and not results.is_dir():
        fail(f"--results {results} is a file, not a folder")
    if not results.is_dir():
        fail(f"results folder {results} does not exist (run `make reproduce` first)")
    if not has_results(results):
        fail(
            f"{results} holds no results: neither what `cricket reproduce` writes (paper/, "
            "dense/, table.parquet, transition/) nor a sweep folder (trials.parquet, rows/)"
        )
    _check_out_dir(out)
    if gallery is not None:
        _check_out_dir(gallery)
    from ..io import UnsafeName

    try:
        made = make_figures(results, out, filmstrips=filmstrips)
    except UnsafeName as exc:
        fail(f"{results}: a figure's name {exc}")
    n = len({p for paths in made.values() for p in paths if p.suffix == ".png"})
    for name, paths in made.items():
        pngs = [p for p in paths if p.suffix == ".png"]
        typer.echo(
            f"{name}: " + (", ".join(p.name for p in pngs) if pngs else "skipped (no input)")
        )
    typer.echo(f"{n} figures -> {out}")
    if replay:
        _replay_switch(results, out)
    if gallery is not None:
        from ..report.figures import write_gallery

        g = write_gallery(made, gallery)
        typer.echo(f"{len(g)} gallery images -> {gallery}")


def _replay_switch(results: Path, out: Path) -> None:
    from ..engine import SimError
    from ..report.replay import ReplayError, replay_switch

    try:
        made = replay_switch(results, out)
    except (ReplayError, SimError) as exc:  # e.g. the table moved since: said, not fatal
        typer.echo(f"replay: skipped ({exc})")
        return
    typer.echo(f"replay: {made[0]}" if made else "replay: skipped (no switch that climbed)")


@app.command()
def reach(
    config: ConfigOpt = None,
    pose_at: Annotated[
        str | None,
        typer.Option(
            "--pose-at",
            help="also print, per lift, the pose with the largest support margin found "
            "at this step height (metres, or a multiple of h: 4.5h)",
        ),
    ] = None,
    payload_kg: Annotated[
        float,
        typer.Option(
            "--payload-kg",
            help="payload at the body's origin in the mass model (the gaits' model carries "
            "the trial's seed-drawn payload: none for seed 0, up to [seeds] payload_kg)",
        ),
    ] = 0.0,
    theta1_max_deg: Annotated[
        float | None,
        typer.Option(
            "--theta1-max-deg",
            help="hold every shoulder yaw (theta1) within this of 0 (0: the legs stay in "
            "their sagittal planes; default: the joint range)",
        ),
    ] = None,
) -> None:
    """Print the highest step each walking gait can reach in principle, kinematic and
    statically stable side by side (the D-H table, joint ranges, shoulders, body box,
    pod radius and links; the config's mass model, the centre of mass over the standing
    pods with gait.stability_margin_m), per leg lift, and the lift that limits each.
    Takes about 20 s (a line per lift searched on stderr).

    Example: cricket reach --pose-at 4.5h
    """
    from ..model.reach_stable import describe_pose, lift_pose_at, reach_limits

    cfg = _config(config)
    h = cfg.h_m
    at_m = None
    if not 0.0 <= payload_kg < 1e3:
        fail(f"--payload-kg must be >= 0 kg (got {payload_kg})")
    if theta1_max_deg is not None and not 0.0 <= theta1_max_deg <= 180.0:
        fail(f"--theta1-max-deg must be within 0-180 deg (got {theta1_max_deg})")
    yaw = None if theta1_max_deg is None else math.radians(theta1_max_deg)
    if pose_at is not None:
        try:
            at_m = parse_height_for(cfg, pose_at)
        except ValueError as exc:
            fail(str(exc))

    def fmt(v: float) -> str:
        return f"{v:.3f} m ({v / h:.2f}h)"

    def progress(done: int, total: int, lift) -> None:
        typer.echo(f"  searched the {lift.leg} lift ({done}/{total})", err=True)

    from ..control.registry import walking_gaits

    gaits = {g.name: g.lifts for g in walking_gaits() if g.lifts}
    lims = reach_limits(cfg, gaits, payload_kg=payload_kg, progress=progress, theta1_max_rad=yaw)
    for lim in lims:
        typer.echo(
            f"{lim.gait}: kinematic {fmt(lim.kinematic_m)}, limited by the "
            f"{lim.kinematic_leg} lift; statically stable {fmt(lim.stable_m)}, limited by "
            f"the {lim.stable_leg} lift"
        )
        for leg, r in lim.lifts.items():
            typer.echo(f"  lift {leg}: kinematic {fmt(r.kinematic_m)}, stable {fmt(r.stable_m)}")
    if at_m is not None:
        done = set()
        for lim in lims:
            for r in lim.lifts.values():
                if r.lift in done:
                    continue
                done.add(r.lift)
                p = lift_pose_at(cfg, r.lift, at_m, r, payload_kg, yaw)
                typer.echo(f"at {fmt(at_m)}, lift {r.lift.leg}: " + describe_pose(cfg, p))
