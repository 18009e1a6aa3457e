"""Decision criteria of the transition: when to stop rolling and which gait to walk.

A :class:`Criterion` is pure (no physics) and unit-tested on synthetic traces.  The
transition supervisor builds one when the step is sensed near (the start of the
negotiation), from the thresholds the table gives at the sensed height, the config and
the trial's seed; then at every engine step it hands it what it reads (:attr:`reads`):
the rolling energies spent since the negotiation started, by the names the walking gaits
compare theirs with (``total``: the whole robot's E_Rw; ``rear``: the rear legs' E_Rr;
see :class:`~cricket_batch.control.registry.Gait`), and whether the front pods are up.

Criteria are registered by name (:func:`register_criterion`, one call) and chosen by
``transition.criterion`` in the config (``--set transition.criterion=a,b`` crosses them
in one study).  Each declares its competitive bound: it never spends more than
``competitive_ratio`` times the hindsight optimum (the oracle), plus the preparation.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Protocol

from .registry import walking_gaits


@dataclass(frozen=True)
class Decision:
    gait: str  # the walking gait switched to (a registered one)
    reason: str  # the threshold passed, e.g. "E_Rr>T_rb"
    t_s: float
    threshold_j: float


class Criterion(Protocol):
    """What the transition supervisor asks a criterion (see the module docstring)."""

    reads: tuple[str, ...]  # the energies it reads each engine step (and front_up)
    decision: Decision | None

    @property
    def alternatives(self) -> bool:
        """Is there any walking gait it could pick here (a threshold the table gives)?"""

    def can_fire(self, energies: Mapping[str, float]) -> bool:
        """Can it still fire (so stalled rolling is waiting, not failing)?"""

    def needs_front(self, energies: Mapping[str, float]) -> bool:
        """Does its next answer depend on where the front is (worth sensing it)?"""

    def update(self, t_s: float, energies: Mapping[str, float], front_up: bool) -> Decision | None:
        """The decision, once it fires (and from then on), else None."""


@dataclass(frozen=True)
class CriterionEntry:
    name: str
    make: Callable  # (thresholds {name: J}, cfg, seed) -> Criterion
    description: str  # one line, for `cricket run-transition --help`
    competitive_ratio: float  # spends at most this x the oracle's energy (+ preparation)


CRITERIA: dict[str, CriterionEntry] = {}
DEFAULT_CRITERION = "energy"


def register_criterion(
    name: str,
    make: Callable,
    description: str,
    competitive_ratio: float,
) -> CriterionEntry:
    """Register a criterion: ``make(thresholds, cfg, seed)`` builds one for a trial
    (``thresholds``: threshold name -> J at the sensed height, NaN where the table gives
    none).  One call; the config, the CLI's help and the decision's bound then know it.
    Its name is its identity (in the config hash when not the default): a criterion whose
    behaviour changes is registered under a new name (``energy2``), never redefined."""
    if name in CRITERIA:
        raise ValueError(f"criterion '{name}' is registered twice")
    if not (math.isfinite(competitive_ratio) and competitive_ratio >= 1):
        raise ValueError(f"criterion '{name}': competitive_ratio must be >= 1")
    entry = CriterionEntry(name, make, description, float(competitive_ratio))
    CRITERIA[name] = entry
    return entry


def unregister_criterion(name: str) -> None:
    """Remove a registered criterion (for tests that register one of their own)."""
    CRITERIA.pop(name, None)


def criterion_choices() -> str:
    return ", ".join(CRITERIA)


def criterion_entry(name: str) -> CriterionEntry:
    try:
        return CRITERIA[name]
    except KeyError:
        raise ValueError(
            f"unknown transition.criterion '{name}' (choose {criterion_choices()})"
        ) from None


def make_criterion(name: str, thresholds: Mapping[str, float], cfg, seed: int) -> Criterion:
    return criterion_entry(name).make(dict(thresholds), cfg, int(seed))


def criteria_help() -> str:
    """One line per registered criterion (name, bound, description)."""
    return "; ".join(
        f"{e.name} (at most {e.competitive_ratio:g}x the oracle): {e.description}"
        for e in CRITERIA.values()
    )


class EnergyCriterion:
    """The paper's rule: online energy with a persistence window (CLAWAR 2016).

    For each registered walking gait, the rolling energy it reads (E_Rw or E_Rr) is held
    against its threshold; a gait that needs the front up first (the rear-body gait) fires
    only with the front up, a gait that does not (the whole-body gait) only with the
    front below - unless the table gives no threshold of the other kind here, then
    wherever the front is.  The first threshold exceeded continuously for
    ``persistence_s`` picks its gait (the front-up-first gaits are asked first); a NaN
    threshold never fires.  The break-even rule of ski rental: at most twice the oracle."""

    reads = ("total", "rear")

    def __init__(self, thresholds: Mapping[str, float], persistence_s: float = 0.0, gaits=None):
        gaits = list(walking_gaits() if gaits is None else gaits)
        # asked in this order: the front-up-first gaits, then the others (stable)
        self.gaits = sorted(gaits, key=lambda g: not g.front_up_first)
        self.t = {g.name: float(thresholds.get(g.threshold, math.nan)) for g in self.gaits}
        self.persistence_s = persistence_s
        self._since: dict[str, float | None] = {g.name: None for g in self.gaits}
        self.decision: Decision | None = None

    def _has(self, front_up_first: bool) -> bool:
        return any(
            not math.isnan(self.t[g.name]) for g in self.gaits if g.front_up_first == front_up_first
        )

    def _held(self, key: str, exceeded: bool, t_s: float) -> bool:
        if not exceeded:
            self._since[key] = None
            return False
        if self._since[key] is None:
            self._since[key] = t_s
        return t_s - self._since[key] >= self.persistence_s - 1e-12

    @property
    def alternatives(self) -> bool:
        return not all(math.isnan(t) for t in self.t.values())

    def can_fire(self, energies: Mapping[str, float]) -> bool:
        if self.decision is not None:
            return False
        return any(bool(energies[g.reads] <= self.t[g.name]) for g in self.gaits)

    def needs_front(self, energies: Mapping[str, float]) -> bool:
        return any(bool(energies[g.reads] > self.t[g.name]) for g in self.gaits)

    def update(self, t_s: float, energies: Mapping[str, float], front_up: bool):
        if self.decision is not None:
            return self.decision
        has_up, has_below = self._has(True), self._has(False)
        held = {}
        for g in self.gaits:
            # the front-up-first gait needs the front up (a front stall defeats it) unless
            # no other kind is here; the other kind is for a front still below
            if g.front_up_first:
                where = front_up or not has_below
            else:
                where = not front_up or not has_up
            over = bool(energies[g.reads] > self.t[g.name])
            held[g.name] = self._held(g.name, over and where, t_s)
        for g in self.gaits:
            if held[g.name]:
                self.decision = Decision(g.name, g.switch_reason, t_s, self.t[g.name])
                break
        return self.decision


register_criterion(
    "energy",
    lambda thresholds, cfg, seed: EnergyCriterion(thresholds, cfg.transition.persistence_s),
    "switch when the rolling energy passes a walking gait's energy at the sensed height "
    "(the paper's rule)",
    competitive_ratio=2.0,  # deterministic ski rental (break-even), Karlin et al. 1988
)
