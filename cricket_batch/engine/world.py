"""The world: a ground plane and one rigid step, built from the config (not in the URDF)."""

from __future__ import annotations

from dataclasses import dataclass

from ..model.config import Config
from .base import Engine


@dataclass(frozen=True)
class World:
    ground: int
    step: int
    step_x_m: float  # x of the step's vertical face
    step_height_m: float
    step_depth_m: float
    friction: float  # the ground's
    step_friction: float  # the step's faces and top

    @property
    def surface_friction(self) -> dict[int, float]:
        return {self.ground: self.friction, self.step: self.step_friction}


def build_world(
    sim: Engine,
    cfg: Config,
    step_height_m: float,
    step_x_m: float,
    friction: float,
    step_friction: float | None = None,
) -> World:
    """The ground (``friction``) and the step (``step_friction``, default: the ground's)."""
    w = cfg.world
    sf = friction if step_friction is None else step_friction
    ground = sim.add_ground(friction)
    half = (w.step_depth_m / 2, w.step_width_m / 2, step_height_m / 2)
    step = sim.add_box(half, (step_x_m + half[0], 0.0, half[2]), sf)
    return World(ground, step, step_x_m, step_height_m, w.step_depth_m, friction, sf)
