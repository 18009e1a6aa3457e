"""The controllers by gait name: :func:`make_controller`."""

from __future__ import annotations

from ..model.config import Config
from . import gaits
from .base import Controller, GaitUnavailable, Rolling


def make_controller(gait: str, cfg: Config, step_height_m: float | None = None) -> Controller:
    if gait == "rolling":
        return Rolling(cfg)
    if gait in ("whole_body", "rear_body"):
        return gaits.make_gait(gait, cfg, step_height_m)
    raise GaitUnavailable(f"unknown gait '{gait}' (choose rolling, whole_body or rear_body)")
