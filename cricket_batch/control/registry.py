"""The gaits, registered in one place: what the CLI offers, the sweep runs, the table and
the figures read.  A new gait is one :func:`register` call here (and its controller)."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ..model.config import Config
from .base import Controller, GaitUnavailable, Rolling


@dataclass(frozen=True)
class Gait:
    """A gait, registered once: everything downstream (the sweep, the threshold table, the
    transition's criterion, the oracle, the decision labels, the row's threshold columns,
    the report) reads these fields, never a gait's name.

    A walking gait's threshold: the table's ``threshold`` (e.g. ``T_wb``) at a height is its
    ``threshold_source`` column there (``energy_mean_j``: the trial total;
    ``energy_gait_mean_j``: its own gait phase); the energy criterion compares it with the
    rolling energy it ``reads`` since the negotiation started (``total``: the whole robot's
    E_Rw; ``rear``: the rear legs' E_Rr).  ``front_up_first``: the gait starts once the
    front pods are on the step (the criterion picks it only with the front up; a gait
    without it is picked with the front below, after backing up from a stalled front)."""

    name: str
    label: str  # for figures and reports
    walking: bool  # lifts legs (a candidate of the transition)
    energy_gait: str  # what the row's energy_gait_j holds for this gait
    make: Callable[[Config, float | None], Controller]
    revision: int | None = None  # behaviour revision, part of its trials' ids
    threshold: str | None = None  # a walking gait's threshold name in the table
    threshold_source: str = "energy_mean_j"  # the table column its threshold is
    reads: str = "total"  # the rolling energy compared with it: total (E_Rw) or rear (E_Rr)
    front_up_first: bool = False
    short: str = "?"  # one letter for compact figures
    color: str = "#7f7f7f"  # its colour in every figure
    plot: tuple = ()  # its line style in the table figure: (("marker", "s"), ("ls", "--"), ...)
    figure: str | None = None  # the report's figure of its energy (fig09_whole_body, ...)
    title: str | None = None  # that figure's title
    lifts: tuple = ()  # its leg lifts, in order: ((leg, legs standing on the top), ...)
    tune: tuple = ()  # the [gait] keys `cricket tune` searches by default (study.tune_params)
    tune_own: tuple = ()  # the [gait] keys that only this gait uses: tunable for it alone

    @property
    def threshold_column(self) -> str:
        """The row and series column of its threshold at the perceived height (J)."""
        return f"{self.threshold}_j"

    @property
    def energy_symbol(self) -> str:
        """The rolling energy its threshold is compared with (E_Rw or E_Rr)."""
        return ENERGY_SYMBOLS[self.reads]

    @property
    def switch_reason(self) -> str:
        return f"{self.energy_symbol}>{self.threshold}"


ENERGY_SYMBOLS = {"total": "E_Rw", "rear": "E_Rr"}  # the paper's names
REGISTRY: dict[str, Gait] = {}


def register(gait: Gait) -> Gait:
    if gait.name in REGISTRY:
        raise ValueError(f"gait '{gait.name}' is registered twice")
    if gait.walking and not gait.threshold:
        raise ValueError(f"walking gait '{gait.name}' needs a threshold name")
    if gait.reads not in ENERGY_SYMBOLS:
        raise ValueError(f"gait '{gait.name}': reads must be one of {sorted(ENERGY_SYMBOLS)}")
    REGISTRY[gait.name] = gait
    return gait


def unregister(name: str) -> None:
    """Remove a registered gait (for tests that register one of their own)."""
    REGISTRY.pop(name, None)


def lazy(module: str, cls: str) -> Callable[[Config, float | None], Controller]:
    """A factory that imports ``cricket_batch.control.<module>`` on first use (the walking
    gaits load only when a walking trial runs: a lighter CLI start)."""

    def make(cfg: Config, step_height_m: float | None = None) -> Controller:
        import importlib

        return getattr(importlib.import_module(f"{__package__}.{module}"), cls)(cfg, step_height_m)

    return make


class _Names(Sequence):
    """The names of the registered gaits that ``keep`` selects, in registration order,
    read afresh at each use (a gait registered later is in it)."""

    def __init__(self, keep: Callable[[Gait], bool]):
        self._keep = keep

    def _names(self) -> tuple[str, ...]:
        return tuple(n for n, g in REGISTRY.items() if self._keep(g))

    def __getitem__(self, i):
        return self._names()[i]

    def __len__(self) -> int:
        return len(self._names())

    def __contains__(self, name) -> bool:
        return name in self._names()

    def __eq__(self, other) -> bool:
        return tuple(self) == tuple(other)

    def __hash__(self) -> int:
        return hash(self._names())

    def __repr__(self) -> str:
        return repr(self._names())


GAITS: Sequence[str] = _Names(lambda g: True)  # in registration order
WALKING: Sequence[str] = _Names(lambda g: g.walking)
# the autonomous transition (control.supervisor): built by the trial with its threshold
# table, so it is not a registered gait; energy_gait_j = energy_total_j
TRANSITION = "transition"
TRANSITION_MARKER = "D"  # its marker in figures that set it beside the gaits

# The walking gaits' behaviour revision, part of their trials' ids (study.row.trial_id):
# raise it whenever a change to the gait code changes walking trials, so that a resumed
# sweep or `make reproduce` into an old results folder reruns them instead of keeping
# rows of the old gaits.  tests/test_gaits.py pins a short walking trial to catch a change.
# Rolling has none: its trials keep their ids.
WALKING_REVISION = 10


def walking_gaits() -> list[Gait]:
    """The registered walking gaits, in registration order."""
    return [g for g in REGISTRY.values() if g.walking]


def revision(gait: str) -> int | None:
    """The behaviour revision in a trial id of ``gait`` (None: none, rolling's).  The
    transition's is the highest of the walking gaits' (it runs them)."""
    if gait == TRANSITION:
        revs = [g.revision for g in walking_gaits() if g.revision is not None]
        return max(revs) if revs else None
    entry = REGISTRY.get(gait)
    return entry.revision if entry is not None else None


register(
    Gait(
        "rolling",
        "rolling",
        False,
        "the whole trial's energy (= energy_total_j)",
        lambda cfg, step_height_m=None: Rolling(cfg),
        short="R",
        color="#1f77b4",
        plot=(("marker", "o"), ("ls", "-"), ("lw", 2.6), ("ms", 4.5), ("alpha", 0.55)),
    )
)
register(
    Gait(
        "whole_body",
        "whole-body gait",
        True,
        "the whole trial's energy (= energy_total_j)",
        lazy("gaits", "WholeBody"),
        revision=WALKING_REVISION,
        threshold="T_wb",
        threshold_source="energy_mean_j",
        reads="total",
        front_up_first=False,
        short="W",
        color="#d62728",
        plot=(("marker", "s"), ("ls", "--"), ("lw", 1.2), ("ms", 3.0), ("alpha", 1.0)),
        figure="fig09_whole_body",
        title="Whole-body climbing gait",
        lifts=(("fr", ()), ("fl", ("fr",)), ("rl", ("fl", "fr")), ("rr", ("fl", "fr", "rl"))),
        tune=(
            "move_time_s",
            "joint_accel_rad_s2",
            "settle_time_s",
            "track_speed_m_s",
            "sway_m",
            "body_raise_m",
            "sway_target_margin_m",
            "lift_clearance_m",
            "stride_m",
            "rear_on_step_m",
            "land_pitch_deg",
            "front_shoulder_over_step_m",
        ),
        tune_own=(
            "stride_m",
            "approach_gap_m",
            "front_shoulder_over_step_m",
            "raise_pitch_max_deg",
        ),
    )
)
register(
    Gait(
        "rear_body",
        "rear-body gait",
        True,
        "the energy from the start of the back-up (phase `prepare`) to the end",
        lazy("gaits", "RearBody"),
        revision=WALKING_REVISION,
        threshold="T_rb",
        threshold_source="energy_gait_mean_j",
        reads="rear",
        front_up_first=True,
        short="B",
        color="#2ca02c",
        plot=(("marker", "^"), ("ls", "-"), ("lw", 1.0), ("ms", 3.0), ("alpha", 1.0)),
        figure="fig10_rear_body",
        title="Rear-body climbing gait",
        lifts=(("rl", ("fl", "fr")), ("rr", ("fl", "fr", "rl"))),
        tune=(
            "move_time_s",
            "joint_accel_rad_s2",
            "settle_time_s",
            "backup_speed_m_s",
            "sway_m",
            "body_raise_m",
            "sway_target_margin_m",
            "lift_clearance_m",
            "backup_clearance_m",
            "rear_on_step_m",
            "land_pitch_deg",
        ),
    )
)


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


def check_gait_sections(cfg: Config, keys=None) -> None:
    """Refuse a per-gait section (``[gaits.NAME]``, or a ``--set gaits.NAME.KEY`` among
    ``keys``) whose NAME is not a walking gait: :class:`ConfigError`, one line."""
    from ..model.config import ConfigError

    names = list(cfg.gaits) + [k.split(".")[1] for k in keys or () if k.startswith("gaits.")]
    walking = [g.name for g in REGISTRY.values() if g.walking]
    for name in names:
        if name not in walking:
            raise ConfigError(
                f"[gaits.{name}]: '{name}' is not a walking gait (choose {', '.join(walking)})"
            )


def make_controller(gait: str, cfg: Config, step_height_m: float | None = None) -> Controller:
    """Gait ``gait``'s controller, reading the config as that gait does
    (:meth:`Config.for_gait`: its own ``[gaits.NAME]`` values over ``[gait]``)."""
    try:
        entry = REGISTRY[gait]
    except KeyError:
        raise GaitUnavailable(f"unknown gait '{gait}' (choose {choices()})") from None
    check_gait_sections(cfg)
    return entry.make(cfg.for_gait(gait), step_height_m)
