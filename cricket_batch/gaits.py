"""Walking gaits (whole_body, rear_body)."""

from __future__ import annotations

from .config import Config
from .controllers import GaitUnavailable


def make_gait(gait: str, cfg: Config, step_height_m: float | None = None):
    raise GaitUnavailable(f"gait '{gait}' is not available yet")
