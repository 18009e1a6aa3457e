"""Controllers: what the robot does during a trial.

A controller is called every simulation step (``update``) and may set the belt speeds and
the leg servo targets through the :class:`~cricket_batch.control.context.TrialContext`.  The trial
runner owns the clock, the meter and the judge (success and failure).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ..model.config import Config

if TYPE_CHECKING:  # pragma: no cover
    from .context import TrialContext


class GaitUnavailable(ValueError):
    """The requested gait is not implemented (yet)."""


class Controller:
    """Base controller: holds the home pose, belts braked."""

    name = "idle"
    phase_after_contact = "climb"

    def __init__(self, cfg: Config):
        self.cfg = cfg
        self.done = False
        self.failure: str | None = None

    def start(self, ctx: TrialContext) -> None:
        ctx.robot.hold(ctx.robot.home_q)

    def update(self, ctx: TrialContext) -> None:  # noqa: B027 - optional hook
        pass

    def commands_constant(self) -> bool:
        """Does this controller command nothing between samples, and read nothing when
        judged?  True when ``update``, ``finished`` and ``expects_progress`` are this base
        class's (rolling): the trial may then step the engine in blocks."""
        cls = type(self)
        return (
            cls.update is Controller.update
            and cls.finished is Controller.finished
            and cls.expects_progress is Controller.expects_progress
        )

    def command_plan(self, ctx: TrialContext, n_max: int):
        """What this controller will command at the next steps, as far as it knows now
        (at most ``n_max`` of them): ``(q, qd)``, the leg servo targets (rad, rad/s; one row
        of 16 per step), the belts as they are commanded now; or None.  A guess that only
        saves time: a trial may step the engine through it in one block, and replays the
        controller on the block's record step by step, its commands compared with these
        (where they differ it goes on from that step one step at a time)."""
        return None

    def finished(self, ctx: TrialContext) -> bool:
        """May the judge end the trial as a success now (all tips already on top)?"""
        return True

    def expects_progress(self, ctx: TrialContext) -> bool:
        """Should the judge call the trial stuck when the body stops moving forward?"""
        return True

    def gait_energy_j(self, ctx: TrialContext) -> float:
        return ctx.meter.total_j

    def summary(self, ctx: TrialContext) -> dict:
        return {}


class Rolling(Controller):
    """Rolling: legs hold the home configuration, all four belts at the configured speed."""

    name = "rolling"

    def start(self, ctx: TrialContext) -> None:
        ctx.robot.hold(ctx.robot.home_q)
        ctx.set_belts(self.cfg.track.speed_m_s)
        ctx.phase = "approach"
