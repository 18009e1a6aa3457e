"""The task's terrain: a course of steps in front of the robot, made from the config.

A :class:`Course` owns what the world builds, what the judge calls success and what the
row records of the terrain: a sequence of :class:`Step` (each a riser up from the step
before, the ground for the first, and a tread), the x of the first riser's face (the
start: the robot's foremost point ``world.step_distance_m`` before it), the success line
and the top's height.  Today's ``[world]`` keys give a one-step course (the step of
``world.step_depth_m``); ``world.steps = n`` (and ``world.tread_m``) gives a uniform
flight of ``n`` risers of the trial's step height, each tread ``world.tread_m`` deep but
the top one (``world.step_depth_m``).  Pure: numbers only, no engine."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Step:
    riser_m: float  # height of its riser above the step before (the ground for the first)
    tread_m: float  # depth of its top, from its riser's face along x
    friction: float  # of its faces and top


@dataclass(frozen=True)
class Course:
    """A course of steps, the first riser's face at ``face_x_m``."""

    steps: tuple[Step, ...]
    face_x_m: float  # x of the first riser's face
    width_m: float  # across (y), every step alike, centred on y = 0
    success_margin_m: float  # every track tip this far past the last riser's face: on top

    def __post_init__(self):
        if not self.steps:
            raise ValueError("a course needs at least one step")
        for k, s in enumerate(self.steps):
            if not (s.riser_m > 0 and s.tread_m > 0 and s.friction > 0):
                raise ValueError(f"step {k + 1} of the course: {s} (every number > 0)")

    @classmethod
    def of(cls, cfg, step_height_m: float, face_x_m: float, friction: float) -> Course:
        """The course of ``cfg``'s ``[world]``: ``world.steps`` risers of
        ``step_height_m``, treads of ``world.tread_m`` (unset: ``world.step_depth_m``)
        and a top of ``world.step_depth_m``, every step of ``friction``."""
        w = cfg.world
        tread = w.step_depth_m if w.tread_m is None else w.tread_m
        depths = [float(tread)] * (int(w.steps) - 1) + [float(w.step_depth_m)]
        steps = tuple(Step(float(step_height_m), d, float(friction)) for d in depths)
        return cls(steps, float(face_x_m), float(w.step_width_m), float(cfg.trial.success_margin_m))

    @property
    def n_steps(self) -> int:
        return len(self.steps)

    @property
    def faces_x_m(self) -> tuple[float, ...]:
        """x of each riser's face, first to last."""
        out, x = [], self.face_x_m
        for s in self.steps:
            out.append(x)
            x = x + s.tread_m
        return tuple(out)

    @property
    def tops_z_m(self) -> tuple[float, ...]:
        """Height of each step's top above the ground, first to last."""
        out, z = [], 0.0
        for s in self.steps:
            z = z + s.riser_m
            out.append(z)
        return tuple(out)

    @property
    def rise_m(self) -> float:
        """The course's total rise: the top's height above the ground."""
        return self.tops_z_m[-1]

    @property
    def success_x_m(self) -> float:
        """The success line: past the last riser's face by the success margin."""
        return self.faces_x_m[-1] + self.success_margin_m

    @property
    def riser_heights_m(self) -> tuple[float, ...]:
        """The heights a sensor can see ahead: each riser's."""
        return tuple(s.riser_m for s in self.steps)

    def boxes(self) -> list[tuple[tuple[float, float, float], tuple[float, float, float]]]:
        """Each step as a box from the ground up to its top: (half extents, centre), m."""
        out = []
        for x, z, s in zip(self.faces_x_m, self.tops_z_m, self.steps, strict=True):
            half = (s.tread_m / 2, self.width_m / 2, z / 2)
            out.append((half, (x + half[0], 0.0, half[2])))
        return out

    def columns(self) -> dict:
        """The row's course columns: none for one step (the row as before), else the
        number of steps and the total rise."""
        if self.n_steps == 1:
            return {}
        return {"course_steps": self.n_steps, "course_rise_m": float(self.rise_m)}


def flight_refusal(who: str, cfg, axes=()) -> str | None:
    """The one-line refusal of a controller (``who``) that climbs one step when the course
    of ``cfg`` (or of a point of the ``--set`` ``axes``) has more, else None."""
    from .overrides import apply_overrides, points

    for p in points(tuple(axes)):
        n = int((apply_overrides(cfg, p) if p else cfg).world.steps)
        if n > 1:
            return f"the {who} climbs one step; this course has {n} (world.steps)"
    return None
