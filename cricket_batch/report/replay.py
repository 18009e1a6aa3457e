"""Replays: a recorded trial as a video (MP4 or GIF), rendered headless.

A trial's series holds the body's pose but not the joints' angles, so a replay runs the
trial again from its recorded config, ``--set`` values and seed (a trial is
deterministic), rendering a frame every ``speed / fps`` seconds of trial time through the
engine's renderer (:func:`.filmstrip.render_frames`: PyBullet's TinyRenderer, MuJoCo's
renderer where OpenGL is available).  Before running, the trial's id is computed again
from that config: a trial whose config, URDF or threshold table changed since is refused,
so a replay always shows the recorded trial.  Videos are encoded by imageio (GIF through
Pillow, MP4 through the ffmpeg binary its ``imageio-ffmpeg`` wheel ships).
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..model.config import Config, ConfigError, height_label, load_config
from ..study.layout import MANIFEST, ROWS, TRIALS

VIDEO_EXTS = (".mp4", ".gif")
MARK = "cricket-batch replay"  # in every video written (a GIF comment, MP4 metadata)
MARK_SCAN_BYTES = 64 * 2**20  # a file larger than this is no replay of ours
MIN_ID_PREFIX = 4  # characters of a trial id that may name it, when unique


class ReplayError(ValueError):
    """The trial cannot be replayed as asked (bad input: one line)."""


@dataclass(frozen=True)
class Replay:
    path: Path
    n_frames: int
    fps: float
    row: dict  # the replayed run's row (its energy equals the recorded one's)


def _folders(out: Path) -> list[Path]:
    """The sweep folders a trial id is looked up in: OUT and, for a transition study,
    OUT/alone (each mode alone)."""
    return [d for d in (out, out / "alone") if (d / TRIALS).is_file() or (d / ROWS).is_dir()]


def _rows(folder: Path) -> pd.DataFrame:
    if (folder / TRIALS).is_file():
        return pd.read_parquet(folder / TRIALS)
    parts = [pd.read_parquet(p) for p in sorted((folder / ROWS).glob("*.parquet"))]
    return pd.concat(parts, ignore_index=True) if parts else pd.DataFrame()


def find_trial(out: Path, trial_id: str) -> tuple[pd.Series, Path]:
    """The row of ``trial_id`` (or of a unique prefix of at least 4 characters) in the
    sweep folder ``out`` (or ``out/alone``), and the folder it is in."""
    out = Path(out)
    folders = _folders(out)
    if not folders:
        raise ReplayError(f"{out} is not a sweep folder (no trials.parquet, no rows/)")
    key = trial_id.strip().lower()
    hits: list[tuple[pd.Series, Path]] = []
    n = 0
    for folder in folders:
        try:
            t = _rows(folder)
        except Exception as exc:  # noqa: BLE001 - unreadable results are bad input here
            raise ReplayError(f"cannot read the trials of {folder}: {exc}") from None
        if "trial_id" not in t:
            continue
        n += len(t)
        ids = t.trial_id.astype(str)
        exact = t[ids == key]
        if len(exact):
            return exact.iloc[-1], folder
        if len(key) >= MIN_ID_PREFIX:
            hits += [(r, folder) for _, r in t[ids.str.startswith(key)].iterrows()]
    if len({str(r.trial_id) for r, _ in hits}) == 1:
        return hits[0]
    if hits:
        raise ReplayError(f"trial id '{trial_id}' is the start of {len(hits)} trials: give more")
    raise ReplayError(f"no trial '{trial_id}' among the {n} trials of {out}")


def trial_config(folder: Path, fallback: Config | None = None) -> Config:
    """The config a sweep folder's trials ran with (its manifest); a folder without one
    (``cricket trial``) uses ``fallback`` (default: the default config)."""
    try:
        dump = json.loads((folder / MANIFEST).read_text()).get("config")
    except (OSError, ValueError, AttributeError):
        dump = None
    if not isinstance(dump, dict):
        return fallback if fallback is not None else load_config(None)
    try:
        return Config.model_validate(dump)
    except Exception as exc:  # noqa: BLE001 - a manifest edited by hand
        raise ReplayError(f"the config in {folder / MANIFEST} does not validate: {exc}") from None


def trial_overrides(row: pd.Series, cfg: Config) -> tuple:
    """The ``--set`` values of a trial: its columns named after config keys."""
    from ..model.overrides import get_key

    out = []
    for col, v in row.items():
        if "." not in str(col) or v is None or (isinstance(v, float) and math.isnan(v)):
            continue
        try:
            get_key(cfg, str(col))
        except AttributeError:
            continue
        out.append((str(col), v.item() if isinstance(v, np.generic) else v))
    return tuple(out)


def check_same_trial(cfg: Config, row: pd.Series, overrides: tuple) -> None:
    """Refuse (:class:`ReplayError`) when ``cfg`` would not run the recorded trial: its id
    computed again differs (another config, URDF file or threshold table since)."""
    from ..study.row import identify

    try:
        tid = identify(
            cfg, str(row.gait), float(row.step_height_m), int(row.seed), overrides
        ).trial_id
    except (AttributeError, ConfigError) as exc:
        raise ReplayError(f"trial {row.trial_id}: {exc}") from None
    if tid != str(row.trial_id):
        raise ReplayError(
            f"trial {row.trial_id} was run with another config, URDF or threshold table than "
            f"the one found now (it would run as {tid}): pass the trial's --config"
        )


def _caption(img: np.ndarray, text: str) -> np.ndarray:
    from PIL import Image, ImageDraw

    im = Image.fromarray(np.ascontiguousarray(img[:, :, :3]))
    draw = ImageDraw.Draw(im)
    box = draw.textbbox((4, 3), text)
    draw.rectangle((box[0] - 2, box[1] - 2, box[2] + 2, box[3] + 2), fill=(255, 255, 255))
    draw.text((4, 3), text, fill=(0, 0, 0))
    return np.asarray(im)


def write_video(images: list[np.ndarray], path: Path, fps: float) -> Path:
    """Encode ``images`` (H x W x 3, uint8) as ``path`` (.gif or .mp4), written under a
    temporary name and renamed: a file is there complete or not at all."""
    import imageio.v2 as imageio

    path = Path(path)
    ext = path.suffix.lower()
    tmp = path.with_name(f".{path.stem}.partial{ext}")
    try:
        if ext == ".gif":
            imageio.mimsave(tmp, images, duration=1000.0 / fps, loop=0, comment=MARK.encode())
        else:
            params = ["-metadata", f"comment={MARK}"]
            with imageio.get_writer(
                tmp, fps=fps, codec="libx264", macro_block_size=2, output_params=params
            ) as w:
                for im in images:
                    w.append_data(im)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def is_replay_file(path: Path) -> bool:
    """Was ``path`` written by :func:`write_video` (its mark), so it may be replaced?"""
    try:
        if path.stat().st_size > MARK_SCAN_BYTES:
            return False
        return MARK.encode() in path.read_bytes()
    except OSError:
        return False


def replay(
    out: Path,
    trial_id: str,
    video: Path,
    fps: float = 10.0,
    speed: float = 2.0,
    width: int = 480,
    height: int = 180,
    config: Config | None = None,
) -> Replay:
    """Render the trial ``trial_id`` of the sweep folder ``out`` into ``video``: a frame
    every ``speed / fps`` s of trial time (``speed`` times real time when played)."""
    from .filmstrip import render_frames

    video = Path(video)
    if video.suffix.lower() not in VIDEO_EXTS:
        raise ReplayError(f"--out {video}: a video is .mp4 or .gif, not '{video.suffix}'")
    row, folder = find_trial(out, trial_id)
    cfg = trial_config(folder, config)
    overrides = trial_overrides(row, cfg)
    check_same_trial(cfg, row, overrides)
    label = height_label(float(row.step_height_m), cfg.h_m)
    ran, frames, _ = render_frames(
        cfg, str(row.gait), float(row.step_height_m), n_frames=None, seed=int(row.seed),
        width=width, height=height, every_s=speed / fps, overrides=overrides,
    )  # fmt: skip
    if not frames:
        raise ReplayError(f"trial {row.trial_id} gave no frame to render")
    gait = str(row.gait).replace("_", "-")
    images = [
        _caption(f.image, f"{gait} {label}, seed {row.seed}  t = {f.t_s:4.1f} s  {f.phase}")
        for f in frames
    ]
    video.parent.mkdir(parents=True, exist_ok=True)
    write_video(images, video, fps)
    return Replay(video, len(images), fps, ran)


def expected_frames(duration_s: float, fps: float, speed: float, dt_s: float) -> int:
    """Frames of a replay of a trial of ``duration_s``: one at 0 s and one every
    ``speed / fps`` s of trial time, up to the last sample (whose clock reads the last
    engine step's start, ``duration_s - dt_s``)."""
    return math.floor((duration_s - dt_s) / (speed / fps) + 1e-9) + 1


def replay_switch(results: Path, out_dir: Path, fps: float = 8.0, speed: float = 2.0) -> list[Path]:
    """The replay of a real switch (the trial :func:`.switch_figures.pick_switch` shows) as
    ``out_dir/replay_switch.gif``; none ([]) when no transition trial switched and climbed."""
    from .switch_figures import pick_switch

    results = Path(results)
    for folder in (results / "transition", results):
        f = folder / TRIALS
        if not f.is_file():
            continue
        t = pd.read_parquet(f)
        if "switched" not in t:
            continue
        sw = pick_switch(t)
        if sw is None:
            return []
        path = Path(out_dir) / "replay_switch.gif"
        return [replay(folder, str(sw.trial_id), path, fps=fps, speed=speed).path]
    return []
