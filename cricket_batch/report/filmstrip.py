"""Side-view filmstrips of a gait climbing a step, rendered headlessly (TinyRenderer)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from ..model.config import Config, height_label, load_config  # noqa: E402
from ..study.trial import run_trial  # noqa: E402


def render_frames(
    cfg: Config,
    gait: str,
    height_m: float,
    n_frames: int = 8,
    seed: int = 0,
    width: int = 360,
    height: int = 220,
):
    """Run the trial once, keeping frames every ``frame_dt``; returns (row, [(t, rgb)])."""
    frames: list[tuple[float, object]] = []
    every = [None]

    def observe(ctx):
        if every[0] is None:
            every[0] = 0.0
        if ctx.t_s + 1e-9 >= every[0]:
            pos, _ = ctx.sim.body_pose()
            cx = float(pos[0])
            img = ctx.sim.render_rgb(
                eye=(cx, -3.4, 0.32), target=(cx, 0.0, 0.16), width=width, height=height, fov_deg=22
            )
            hgt = img.shape[0]
            frames.append((ctx.t_s, img[int(0.18 * hgt) : int(0.78 * hgt)]))  # robot band
            every[0] += 0.25

    res = run_trial(cfg, gait, height_m, seed, observer=observe)
    if len(frames) > n_frames:
        idx = [round(i * (len(frames) - 1) / (n_frames - 1)) for i in range(n_frames)]
        frames = [frames[i] for i in idx]
    return res.row, frames


def filmstrip(cfg: Config, gait: str, height_m: float, out: Path, n_frames: int = 8):
    row, frames = render_frames(cfg, gait, height_m, n_frames)
    cols = 4
    rows = (len(frames) + cols - 1) // cols
    fig, axs = plt.subplots(rows, cols, figsize=(7.0, 0.85 * rows + 0.45))
    for ax in getattr(axs, "flat", [axs]):
        ax.axis("off")
    for ax, (t, img) in zip(getattr(axs, "flat", [axs]), frames, strict=False):
        ax.imshow(img)
        ax.set_title(f"t = {t:.1f} s", fontsize=7)
    status = "success" if row["success"] else f"failed ({row['failure_reason']})"
    fig.suptitle(
        f"{gait.replace('_', '-')} at {height_label(height_m, cfg.h_m)}: {status}, "
        f"{row['energy_total_j']:.0f} J, {row['duration_s']:.1f} s",
        fontsize=8,
    )
    fig.tight_layout()
    out.mkdir(parents=True, exist_ok=True)
    name = f"filmstrip_{gait}_{height_label(height_m, cfg.h_m)}"
    paths = []
    for ext in ("png", "pdf"):
        p = out / f"{name}.{ext}"
        fig.savefig(p, dpi=150, bbox_inches="tight")
        paths.append(p)
    plt.close(fig)
    return paths


def filmstrips_for(results: Path, out: Path, config: Path | None = None) -> list[Path]:
    from ..control.base import GaitUnavailable
    from ..control.registry import GAITS, make_controller

    cfg = load_config(config)
    paths = []
    for gait in GAITS:
        try:
            make_controller(gait, cfg, 2 * cfg.h_m)
        except GaitUnavailable:
            continue
        paths += filmstrip(cfg, gait, 2 * cfg.h_m, out)
    return paths
