"""Filmstrips of a gait climbing a step, rendered headlessly (TinyRenderer).

A side view from the robot's left from a fixed camera (the start, the step's face and its
top in every frame), each leg in its own colour (so one sees which leg lifts), a scale bar
on the step's top and the step height marked at its face.  The
marks are drawn over the image at the projection of their world points (the camera's own
pinhole model), so they are as true as the picture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..model.config import Config, height_label, load_config  # noqa: E402
from ..study.trial import run_trial  # noqa: E402

LEG_COLOR = {  # front: warm, rear: cool; left darker than right
    "fl": "#d62728",
    "fr": "#ff9f1c",
    "rl": "#1f5fb4",
    "rr": "#17becf",
}
LEG_NAME = {"fl": "front left", "fr": "front right", "rl": "rear left", "rr": "rear right"}
SCALE_BAR_M = 0.2


@dataclass(frozen=True)
class Camera:
    """A pinhole camera as PyBullet's computeViewMatrix/ProjectionMatrixFOV build it."""

    eye: tuple[float, float, float]
    target: tuple[float, float, float]
    fov_deg: float
    width: int
    height: int
    up: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def project(self, points) -> np.ndarray:
        """World points (N x 3, metres) -> image pixels (N x 2: column, row from the top)."""
        pts = np.atleast_2d(np.asarray(points, float))
        eye, tgt, up = (np.asarray(v, float) for v in (self.eye, self.target, self.up))
        f = (tgt - eye) / np.linalg.norm(tgt - eye)
        s = np.cross(f, up)
        s /= np.linalg.norm(s)
        u = np.cross(s, f)
        d = pts - eye
        x, y, z = d @ s, d @ u, d @ f
        t = math.tan(math.radians(self.fov_deg) / 2)
        aspect = self.width / self.height
        col = (x / (z * t * aspect) + 1) / 2 * self.width
        row = (1 - y / (z * t)) / 2 * self.height
        return np.stack([col, row], axis=1)


def camera_for(x_m: float, z_m: float, width: int = 640, height: int = 240) -> Camera:
    """A side view from the robot's left (its left legs near, the front-left leg in
    full view; the robot climbs from right to left), looking at ``(x_m, 0, z_m)`` from
    far away and 8 deg above (little perspective), about 2.1 m of the course wide."""
    dist = 5.0
    return Camera(
        eye=(x_m, dist, z_m + dist * math.tan(math.radians(8.0))),
        target=(x_m, 0.0, z_m),
        fov_deg=math.degrees(2 * math.atan(1.05 / dist * height / width)),
        width=width,
        height=height,
    )


def course_camera(world, width: int = 640, height: int = 240) -> Camera:
    """The fixed camera of a trial: centred a little behind the step's face, so the
    robot's start, the face and the step's top stay in the picture while it climbs."""
    return camera_for(world.step_x_m - 0.25, 0.12 + world.step_height_m / 3, width, height)


@dataclass
class Frame:
    t_s: float
    image: np.ndarray
    camera: Camera
    phase: str = ""


def _shade(hex_color: str, k: float) -> tuple[float, float, float, float]:
    r, g, b = (int(hex_color[i : i + 2], 16) / 255 for i in (1, 3, 5))
    return (r * k, g * k, b * k, 1.0)


def _colour_legs(sim) -> None:
    for leg, c in LEG_COLOR.items():
        for k in (1, 2, 3):
            sim.set_link_rgba(sim.link_index(f"{leg}_l{k}"), _shade(c, 1.0))
        sim.set_link_rgba(sim.link_index(f"{leg}_l4"), _shade(c, 0.45))  # the track pod


def render_frames(
    cfg: Config,
    gait: str,
    height_m: float,
    n_frames: int | None = 8,
    seed: int = 0,
    width: int = 640,
    height: int = 240,
    every_s: float = 0.25,
    overrides: tuple = (),
):
    """Run the trial once (through the engine's renderer, headless), keeping a frame every
    ``every_s`` of trial time from a fixed side camera (:func:`course_camera`); returns
    ``(row, frames, world)``, with ``n_frames`` frames spread over the trial (None: all)."""
    frames: list[Frame] = []
    state = {"next": 0.0, "world": None, "camera": None}

    def observe(ctx):
        if state["world"] is None:
            state["world"] = ctx.world
            state["camera"] = course_camera(ctx.world, width, height)
            _colour_legs(ctx.sim)
        if ctx.t_s + 1e-9 >= state["next"]:
            cam = state["camera"]
            img = ctx.sim.render_rgb(
                eye=cam.eye, target=cam.target, width=width, height=height, fov_deg=cam.fov_deg
            )
            frames.append(Frame(ctx.t_s, img, cam, ctx.phase))
            state["next"] += every_s

    res = run_trial(cfg, gait, height_m, seed, observer=observe, overrides=overrides)
    if n_frames is not None and len(frames) > n_frames:
        idx = [round(i * (len(frames) - 1) / (n_frames - 1)) for i in range(n_frames)]
        frames = [frames[i] for i in idx]
    return res.row, frames, state["world"]


def _marks(ax, frame: Frame, world, h_m: float, label: bool) -> None:
    """The step height at the face (a dimension line) and a scale bar on the ground
    (near the camera, behind the robot's start)."""
    cam = frame.camera
    y = 0.55  # between the camera and the robot's left legs
    x0, hh = world.step_x_m, world.step_height_m
    (c0, r0), (c1, r1) = cam.project([(x0, y, 0.0), (x0, y, hh)])
    ax.plot([c0, c1], [r0, r1], color="#c00000", lw=1.6, solid_capstyle="butt")
    for c, r in ((c0, r0), (c1, r1)):
        ax.plot([c - 6, c + 6], [r, r], color="#c00000", lw=1.0)
    if label:
        ax.text(
            min(c0, c1) - 8,
            (r0 + r1) / 2,
            f"{hh:.2f} m\n({height_label(hh, h_m)})",
            color="#c00000",
            fontsize=6.5,
            va="center",
            ha="right",
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8},
        )
    xs = x0 - 1.0  # on the ground in the near corner, clear of the robot
    (a0, b0), (a1, b1) = cam.project([(xs, 0.9, 0.0), (xs + SCALE_BAR_M, 0.9, 0.0)])
    ax.plot([a0, a1], [b0, b1], color="k", lw=2.2, solid_capstyle="butt")
    if label:
        ax.text(
            (a0 + a1) / 2,
            min(b0, b1) - 5,
            f"{SCALE_BAR_M:g} m",
            fontsize=6.5,
            ha="center",
            va="bottom",
        )


def filmstrip(cfg: Config, gait: str, height_m: float, out: Path, n_frames: int = 8):
    row, frames, world = render_frames(cfg, gait, height_m, n_frames)
    cols = 2
    rows = (len(frames) + cols - 1) // cols
    w, h = frames[0].camera.width, frames[0].camera.height
    top, bottom = 0, h
    fig_w = 7.0
    frame_h = fig_w / cols * (bottom - top) / w
    fig, axs = plt.subplots(rows, cols, figsize=(fig_w, frame_h * rows + 0.75), squeeze=False)
    for ax in axs.flat:
        ax.axis("off")
    for k, (ax, fr) in enumerate(zip(axs.flat, frames, strict=False)):
        ax.imshow(fr.image)
        _marks(ax, fr, world, cfg.h_m, label=k == 0)
        ax.set_xlim(0, w)
        ax.set_ylim(bottom, top)
        ax.set_title(f"t = {fr.t_s:.1f} s", fontsize=7, pad=2)
    status = "success" if row["success"] else f"failed ({row['failure_reason']})"
    fig.suptitle(
        f"{gait.replace('_', '-')} at {height_label(height_m, cfg.h_m)} ({height_m:.2f} m), "
        f"seed 0: {status}, {row['energy_total_j']:.0f} J, {row['duration_s']:.1f} s",
        fontsize=8,
    )
    handles = [
        matplotlib.patches.Patch(color=c, label=LEG_NAME[leg]) for leg, c in LEG_COLOR.items()
    ]
    handles += [
        matplotlib.lines.Line2D([], [], color="#c00000", lw=1.6, label="step height"),
        matplotlib.lines.Line2D([], [], color="k", lw=2.2, label=f"{SCALE_BAR_M:g} m scale"),
    ]
    fig.legend(
        handles=handles,
        loc="lower center",
        ncol=6,
        frameon=False,
        fontsize=6.5,
        bbox_to_anchor=(0.5, 0.0),
    )
    fig.tight_layout(rect=(0, 0.04, 1, 0.97), h_pad=0.4, w_pad=0.3)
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
