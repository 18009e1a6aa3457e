"""What a controller sees of a running trial: :class:`TrialContext`."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # pragma: no cover
    from ..engine.base import Engine
    from ..engine.world import World
    from ..model.config import Config
    from ..robot.energy import EnergyMeter
    from ..robot.robot import Robot


@dataclass
class TrialContext:
    """What a controller may touch: the sim, the robot, the belt command, the clock.

    ``world`` is for the judge and the sensors; controllers must not read the step
    height from it (the transition supervisor senses it)."""

    cfg: Config
    sim: Engine
    robot: Robot
    world: World
    meter: EnergyMeter
    belt_speed_m_s: list[float] = field(default_factory=lambda: [0.0] * 4)
    t_s: float = 0.0
    phase: str = "approach"
    sample_due: bool = True  # will the runner sample after this step? (set every step)
    extra: dict = field(default_factory=dict)  # per-sample scalars a controller records
    seed: int = 0  # the trial's seed (a randomized controller draws from it)
    # every actuator's torque (N m: 16 leg joints, then 4 belt drives) of the step before
    # the last sample: what the motor currents show (the runner sets it at each sample)
    torques_nm: list | None = None

    def set_belts(self, speed_m_s: float | list[float]) -> None:
        if isinstance(speed_m_s, int | float):
            self.belt_speed_m_s = [float(speed_m_s)] * 4
        else:
            self.belt_speed_m_s = [float(v) for v in speed_m_s]
