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

import numpy as np

from .registry import walking_gaits


@dataclass(frozen=True)
class Decision:
    gait: str  # the walking gait switched to (a registered one)
    reason: str  # the threshold passed, e.g. "E_Rr>T_rb"
    t_s: float
    threshold_j: float
    from_scratch: bool = False  # back up off the step first, then the gait from its start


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

    # optional: ``uses_terrain = True`` and ``retable(thresholds, whole, success)``, the
    # table's outlook again once the floor's friction is estimated (and at the start):
    # ``whole`` each walking gait's whole-trial energy, ``success`` each mode's share of
    # the table's trials that climbed there (rolling's too); ``sense(signals)`` (:class:`Signals`),
    # what rolling shows besides energy, at every sample before ``update``

    def update(self, t_s: float, energies: Mapping[str, float], front_up: bool) -> Decision | None:
        """The decision, once it fires (and from then on), else None."""


@dataclass(frozen=True)
class Signals:
    """What rolling shows besides its energy, each from the robot's own sensors: no
    progress over the stall window (odometry) with the belts driving; the body's pitch
    (IMU); the floor's friction once estimated (:mod:`.estimate`), else None."""

    stalled: bool = False
    pitch_deg: float = 0.0
    friction: float | None = None


STOP = "stop"  # the decision that no mode will climb: the robot stops where it is
# the table predicts that a mode fails where fewer than this share of its trials climbed
FAILS_BELOW = 0.5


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


def registered_criteria() -> list[str]:
    """Every registered criterion's name, in the order registered (the paper's first)."""
    return list(CRITERIA)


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
    uses_terrain = False  # its thresholds are the table's own terrain's, always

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

    def retable(self, thresholds: Mapping[str, float], whole=None, success=None) -> None:
        """New thresholds (e.g. at an estimated terrain); the paper's rule keeps its own."""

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


class TerrainEnergyCriterion(EnergyCriterion):
    """The paper's rule with its thresholds at the terrain the robot estimates it is on
    (:mod:`.estimate`): until the estimate is made, the table's own terrain's; from then on
    the table's values at the estimated floor friction.  Break-even: at most 2x."""

    uses_terrain = True

    def retable(self, thresholds: Mapping[str, float], whole=None, success=None) -> None:
        if self.decision is None:
            self.t = {g.name: float(thresholds.get(g.threshold, math.nan)) for g in self.gaits}


def randomized_fraction(seed: int) -> float:
    """The fraction of the break-even threshold at which randomized ski rental buys,
    drawn from the trial's seed: density ``e^a / (e - 1)`` on [0, 1] (Karlin et al. 1988),
    by its inverse distribution function ``a = ln(1 + u (e - 1))``."""
    u = float(np.random.default_rng([int(seed), 1988]).random())
    return math.log1p(u * (math.e - 1.0))


class RandomizedCriterion(TerrainEnergyCriterion):
    """The break-even rule (at the estimated terrain) with every threshold scaled by one
    fraction drawn from the trial's seed (:func:`randomized_fraction`): e/(e-1) = 1.58x
    the oracle in expectation against any step."""

    def __init__(self, thresholds, persistence_s: float, seed: int, gaits=None):
        self.fraction = randomized_fraction(seed)
        super().__init__(self._scaled(thresholds), persistence_s, gaits)

    def _scaled(self, thresholds: Mapping[str, float]) -> dict[str, float]:
        return {k: float(v) * self.fraction for k, v in thresholds.items()}

    def retable(self, thresholds: Mapping[str, float], whole=None, success=None) -> None:
        super().retable(self._scaled(thresholds), whole, success)


# the stall rule's trust in its prediction, and the nose-up pitch it reads as tipping;
# part of the rule (its name is its identity: other values are another criterion).  The
# pitch: rolling climbs (1h-3.25h) reach 24 degrees, the one that tipped passed 40 on its
# way to 76 (docs/RESULTS.md, urdf/cricket/README.md)
STALL_LAMBDA = 0.1
PITCH_GUARD_DEG = 40.0
# after a stall, how long the rule waits for the floor's estimate before it chooses
ESTIMATE_WAIT_S = 1.0


def _share(v) -> float:
    """A success share that may be unknown (NaN: the table has no row): counted as 1."""
    return 1.0 if v is None or math.isnan(v) else float(v)


class StallCriterion:
    """A learning-augmented break-even rule that trusts what rolling shows.

    A prediction that rolling will fail: the table's (rolling failed in most of its trials
    at this height on the estimated terrain), or rolling's own signals: no progress over
    the stall window with the belts driving (a stall), or the body pitched past
    ``pitch_guard_deg`` (about to tip).  Without that prediction it is the break-even
    rule at the estimated terrain (:class:`TerrainEnergyCriterion`).  With it, it buys
    early: the cheapest gait from here at the estimated terrain (a front-up-first gait
    with the front up costs its threshold, any other gait its whole trial, started after
    backing up) once rolling has spent ``lam`` times that cost; where the table gives no
    gait at that terrain, it stops (:data:`STOP`).  Purohit, Svitkina and Kumar (NeurIPS
    2018): ``1 + lam`` times the oracle when the prediction is right, ``1 + 1/lam`` when
    it is wrong (its bound)."""

    reads = ("total", "rear")
    uses_terrain = True

    def __init__(
        self,
        thresholds: Mapping[str, float],
        whole: Mapping[str, float] | None,
        lam: float,
        pitch_guard_deg: float,
        persistence_s: float = 0.0,
        gaits=None,
    ):
        self.fallback = TerrainEnergyCriterion(thresholds, persistence_s, gaits)
        self.gaits = self.fallback.gaits
        self.lam = float(lam)
        self.pitch_guard_deg = float(pitch_guard_deg)
        self._tables(thresholds, whole)
        self.predicted = False
        self._predicted_at = math.nan
        self.estimate_wait_s = ESTIMATE_WAIT_S
        self.signals = Signals()
        self.decision: Decision | None = None

    def sense(self, signals: Signals) -> None:
        self.signals = signals

    def _tables(self, thresholds, whole, success=None) -> None:
        self.t = {g.name: float(thresholds.get(g.threshold, math.nan)) for g in self.gaits}
        whole = whole or {}
        self.whole = {g.name: float(whole.get(g.name, math.nan)) for g in self.gaits}
        # the table's prediction: each mode's share of trials that climbed here (NaN: none)
        success = success or {}
        self.success = {m: float(success.get(m, math.nan)) for m in ("rolling", *self.whole)}

    def retable(self, thresholds: Mapping[str, float], whole=None, success=None) -> None:
        if self.decision is None:
            self.fallback.retable(thresholds)
            self._tables(thresholds, whole, success)

    @property
    def table_predicts_failure(self) -> bool:
        """Did rolling fail in most of the table's trials at this height and terrain?"""
        return self.success["rolling"] < FAILS_BELOW  # NaN (no rolling rows) predicts nothing

    @property
    def alternatives(self) -> bool:
        return True  # it can always decide: a gait, or to stop

    def can_fire(self, energies: Mapping[str, float]) -> bool:
        return self.decision is None

    def needs_front(self, energies: Mapping[str, float]) -> bool:
        return self.predicted or self.fallback.needs_front(energies)

    def costs(self, front_up: bool) -> dict[str, float]:
        """What each gait would cost from here (NaN: the table gives none)."""
        return {
            g.name: (self.t[g.name] if g.front_up_first and front_up else self.whole[g.name])
            for g in self.gaits
        }

    def update(self, t_s: float, energies: Mapping[str, float], front_up: bool):
        if self.decision is not None:
            return self.decision
        s = self.signals
        tipping = -s.pitch_deg > self.pitch_guard_deg  # nose up is a negative pitch
        if not self.predicted:
            if s.stalled or tipping or self.table_predicts_failure:
                self.predicted = True  # decided from the next step, with the front sensed
                self._predicted_at = t_s
                return None
            self.decision = self.fallback.update(t_s, energies, front_up)
            return self.decision
        front_first = {g.name: g.front_up_first for g in self.gaits}
        if (
            not tipping
            and s.friction is None
            and t_s - self._predicted_at < self.estimate_wait_s
            and not self.table_predicts_failure
        ):
            return None  # a stall: the floor's estimate comes within moments; wait for it
        costs = {k: v for k, v in self.costs(front_up).items() if math.isfinite(v)}
        if not costs:
            why = "tipping" if tipping else ("stalled" if s.stalled else "table")
            self.decision = Decision(STOP, f"{why}, no gait here", t_s, math.nan)
            return self.decision
        # the most reliable gait here first (a failed climb is no saving), then the cheapest
        best = min(costs, key=lambda g: (-_share(self.success.get(g)), costs[g]))
        rent = self.lam * costs[best]
        if tipping or energies["total"] >= rent:
            why = "tipping" if tipping else ("stalled" if s.stalled else "table")
            scratch = not (front_up and front_first[best])
            self.decision = Decision(
                best, f"{why}: E_Rw>{self.lam:g}x{best}", t_s, rent, from_scratch=scratch
            )
        return self.decision


register_criterion(
    "energy-terrain",
    lambda thresholds, cfg, seed: TerrainEnergyCriterion(thresholds, cfg.transition.persistence_s),
    "the paper's rule with the thresholds at the floor friction the robot estimates while rolling",
    competitive_ratio=2.0,
)
register_criterion(
    "randomized",
    lambda thresholds, cfg, seed: RandomizedCriterion(
        thresholds, cfg.transition.persistence_s, seed
    ),
    "energy-terrain with the thresholds scaled by a fraction drawn from the trial's seed "
    "(randomized ski rental)",
    competitive_ratio=math.e / (math.e - 1.0),  # in expectation, Karlin et al. 1988
)
register_criterion(
    "stall",
    lambda thresholds, cfg, seed: StallCriterion(
        thresholds, None, STALL_LAMBDA, PITCH_GUARD_DEG, cfg.transition.persistence_s
    ),
    "energy-terrain until rolling stalls or pitches toward tipping, then the cheapest gait "
    "from here once rolling has spent lambda x its cost, or stop where no gait climbs",
    competitive_ratio=1.0 + 1.0 / STALL_LAMBDA,  # when the prediction is wrong
)
