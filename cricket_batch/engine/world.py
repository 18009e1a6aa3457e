"""The world: a ground plane and the course's steps (rigid boxes), built from the course
(:class:`~cricket_batch.model.course.Course`, made from the config; not in the URDF)."""

from __future__ import annotations

from dataclasses import dataclass

from ..model.course import Course
from .base import Engine


@dataclass(frozen=True)
class World:
    ground: int
    step: int  # the first step's body (its riser is the one the robot meets first)
    step_x_m: float  # x of the first step's vertical face
    step_height_m: float  # the first riser's height
    step_depth_m: float  # the first step's tread
    friction: float  # the ground's
    step_friction: float  # the first step's faces and top
    course: Course
    steps: tuple[int, ...]  # every step's body, first to last

    @property
    def surface_friction(self) -> dict[int, float]:
        out = {self.ground: self.friction}
        for body, s in zip(self.steps, self.course.steps, strict=True):
            out[body] = s.friction
        return out


def build_world(sim: Engine, course: Course, friction: float) -> World:
    """The ground (``friction``) and every step of ``course`` (each of its own friction),
    a box from the ground up to its top."""
    ground = sim.add_ground(friction)
    bodies = tuple(
        sim.add_box(half, centre, s.friction)
        for (half, centre), s in zip(course.boxes(), course.steps, strict=True)
    )
    first = course.steps[0]
    return World(
        ground,
        bodies[0],
        course.face_x_m,
        first.riser_m,
        first.tread_m,
        friction,
        first.friction,
        course,
        bodies,
    )
