"""``cricket replay``: a recorded trial as a video, rendered headless."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from .common import ConfigOpt, _check_out_dir, _config, app, fail
from .guards import _kind_of, _not_a_file


def _positive(value: float) -> float:
    if not value > 0 or value != value or value == float("inf"):
        raise typer.BadParameter(f"must be a positive number, got {value}")
    return value


@app.command()
def replay(
    results: Annotated[Path, typer.Argument(help="sweep folder holding the trial")],
    trial: Annotated[
        str, typer.Option("--trial", help="the trial's id (trial_id; a unique start will do)")
    ],
    out: Annotated[Path, typer.Option("--out", help="the video: .mp4 or .gif")] = Path("trial.mp4"),
    fps: Annotated[float, typer.Option(help="frames per second", callback=_positive)] = 10.0,
    speed: Annotated[
        float, typer.Option(help="playback speed: 2 = twice real time", callback=_positive)
    ] = 2.0,
    width: Annotated[int, typer.Option(help="pixels")] = 480,
    height: Annotated[int, typer.Option(help="pixels")] = 180,
    config: ConfigOpt = None,
) -> None:
    """Render a recorded trial as a video (MP4 or GIF), without a display.

    The trial runs again from the config, --set values and seed its sweep recorded (a
    trial is deterministic; one whose config, URDF or threshold table changed since is
    refused), seen from the left side.  --config is for a folder of `cricket trial`,
    which records no config.  Trial ids are in OUT/trials.parquet (column trial_id).

    Example: cricket replay results/transition --trial 970ba593 --out switch.mp4

    Example: cricket replay results/try/sweep --trial 3f2a --out t.gif --fps 5 --width 320
    """
    os.environ.setdefault("MUJOCO_GL", "egl")  # MuJoCo's renderer without a display
    from ..engine import SimError
    from ..report.replay import VIDEO_EXTS, ReplayError, is_replay_file
    from ..report.replay import replay as run_replay

    if out.suffix.lower() not in VIDEO_EXTS:
        fail(f"--out {out}: a video is .mp4 or .gif, not '{out.suffix or 'no extension'}'")
    kind = _kind_of(out)
    if kind not in (None, "file"):
        _not_a_file("--out", out, kind)
    if kind == "file" and not is_replay_file(out):
        fail(f"{out} exists and is not a replay this tool wrote: remove it or choose another --out")
    if not 16 <= width <= 4096 or not 16 <= height <= 4096:
        fail(f"--width and --height must be 16-4096 pixels, got {width} x {height}")
    if not results.is_dir():
        fail(f"{results} is not a folder (give the sweep folder that holds the trial)")
    cfg = _config(config) if config is not None else None
    _check_out_dir(out.parent)
    w, h = width - width % 2, height - height % 2  # the MP4 encoder wants even sizes
    try:
        rep = run_replay(results, trial, out, fps=fps, speed=speed, width=w, height=h, config=cfg)
    except (ReplayError, SimError) as exc:
        fail(str(exc))
    r = rep.row
    status = "success" if r["success"] else f"failed ({r['failure_reason']})"
    typer.echo(
        f"{r['gait']} at {r['step_label']}, seed {r['seed']}: {status}, "
        f"{r['energy_total_j']:.1f} J (whole trial), {r['duration_s']:.2f} s -> {out} "
        f"({rep.n_frames} frames at {rep.fps:g} fps, {speed:g}x real time)"
    )
