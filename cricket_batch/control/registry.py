"""The gaits, registered in one place: what the CLI offers, the sweep runs, the table and
the figures read.  A new gait is one :func:`register` call here (and its controller)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from ..model.config import Config
from .base import Controller, GaitUnavailable, Rolling


@dataclass(frozen=True)
class Gait:
    name: str
    label: str  # for figures and reports
    walking: bool  # lifts legs (a candidate of the transition)
    energy_gait: str  # what the row's energy_gait_j holds for this gait
    make: Callable[[Config, float | None], Controller]


REGISTRY: dict[str, Gait] = {}


def register(gait: Gait) -> Gait:
    if gait.name in REGISTRY:
        raise ValueError(f"gait '{gait.name}' is registered twice")
    REGISTRY[gait.name] = gait
    return gait


def _walking(name: str) -> Callable[[Config, float | None], Controller]:
    def make(cfg: Config, step_height_m: float | None = None) -> Controller:
        from . import gaits  # the walking gaits load on first use (a lighter CLI start)

        return gaits.make_gait(name, cfg, step_height_m)

    return make


register(
    Gait(
        "rolling",
        "rolling",
        False,
        "the whole trial's energy (= energy_total_j)",
        lambda cfg, step_height_m=None: Rolling(cfg),
    )
)
register(
    Gait(
        "whole_body",
        "whole-body gait",
        True,
        "the whole trial's energy (= energy_total_j)",
        _walking("whole_body"),
    )
)
register(
    Gait(
        "rear_body",
        "rear-body gait",
        True,
        "the energy from the start of the back-up (phase `prepare`) to the end",
        _walking("rear_body"),
    )
)

GAITS: tuple[str, ...] = tuple(REGISTRY)  # in registration order
WALKING: tuple[str, ...] = tuple(g.name for g in REGISTRY.values() if g.walking)
# the autonomous transition (control.supervisor): built by the trial with its threshold
# table, so it is not a registered gait; energy_gait_j = energy_total_j
TRANSITION = "transition"

# The walking gaits' behaviour revision, part of their trials' ids (study.row.trial_id):
# raise it whenever a change to the gait code changes walking trials, so that a resumed
# sweep or `make reproduce` into an old results folder reruns them instead of keeping
# rows of the old gaits.  tests/test_gaits.py pins a short walking trial to catch a change.
# Rolling has none: its trials keep their ids.
WALKING_REVISION = 10


def revision(gait: str) -> int | None:
    """The behaviour revision in a trial id of ``gait`` (None: rolling's, none)."""
    return WALKING_REVISION if gait in WALKING or gait == TRANSITION else None


def choices(sep: str = ", ") -> str:
    """The gait names for messages and help texts."""
    return sep.join(GAITS)


def gait_name(text: str) -> str:
    """A gait as a user may write it (``whole-body``, ``Whole_Body``, ``rear body``) ->
    its registered name; :class:`ValueError` naming the nearest one when there is none."""
    key = "_".join(str(text).strip().lower().replace("-", " ").replace("_", " ").split())
    if key in REGISTRY:
        return key
    import difflib

    near = difflib.get_close_matches(key, GAITS, n=1, cutoff=0.5)
    hint = f"did you mean {near[0]}? " if near else ""
    raise ValueError(f"unknown gait '{text}' ({hint}choose {choices()})")


def make_controller(gait: str, cfg: Config, step_height_m: float | None = None) -> Controller:
    try:
        entry = REGISTRY[gait]
    except KeyError:
        raise GaitUnavailable(f"unknown gait '{gait}' (choose {choices()})") from None
    return entry.make(cfg, step_height_m)
