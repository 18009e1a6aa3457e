"""The robot's decision judged against an oracle (pure functions, no physics).

For every condition (step height x terrain x seed) the study runs each mode alone from the
same start - rolling (the baseline) and each registered walking gait - beside
the autonomous transition trial.  In hindsight the best choice is the cheapest mode that
climbed: the **oracle**.  The autonomous rule "roll until what rolling has spent equals
what walking would cost, then walk" is the break-even strategy of ski rental (Karlin,
Manasse, Rudolph, Sleator 1988), which never spends more than twice the hindsight optimum;
here the robot also pays for the preparation (backing up) before the gait, so the bound a
condition is held to is ``2 * oracle_energy_j + preparation_energy_j`` (another criterion:
its own ``competitive_ratio``, :mod:`cricket_batch.control.criteria`).

Decision labels (``decision``), in this order of precedence:

``should have stopped``
    No mode climbed alone: the oracle is ``stop`` (stopping where rolling alone stalled
    costs what rolling had spent by then, ``baseline_stall_energy_j``), and the robot
    neither stopped nor climbed (it kept rolling, or switched to a gait that failed).
``none works``
    No mode climbed alone and there is no stop cost either (rolling alone was not run).
``stopped needlessly``
    Some mode climbed alone and the robot stopped (a criterion that decides no mode will
    climb, and was wrong).
``switched needlessly``
    The oracle is rolling (rolling alone climbed and no gait was cheaper) and the robot
    switched to a gait.
``should have switched``
    The oracle is a walking gait (rolling alone failed, or a gait cost less) and the robot
    never switched.
``switched too late``
    The oracle is a walking gait, the robot switched, and did not climb: by the time the
    criterion fired, the gait could no longer finish from where rolling had left the robot
    (or the trial ran out of time).
``right``
    Otherwise: the oracle is rolling and the robot kept rolling, the oracle is a
    walking gait and the robot switched and climbed, or the oracle is ``stop`` and the
    robot stopped (or climbed after all).  Whether it switched to the oracle's
    gait and how much it paid for the delay is in ``energy_ratio_to_oracle``.

``energy_ratio_to_oracle`` is the robot's energy over the oracle's (both whole trials from
the same start); it is NaN when the robot did not climb or there is no oracle.  Where the
oracle is ``stop`` it is the robot's energy over the stop cost, whatever the robot did.
"""

from __future__ import annotations

import math

import pandas as pd

from ..control.criteria import DEFAULT_CRITERION, STOP, criterion_entry
from ..control.registry import GAITS, WALKING

MODES = GAITS  # the registered gaits (control/registry.py)
DECISIONS = (
    "right",
    "switched needlessly",
    "switched too late",
    "should have switched",
    "stopped needlessly",
    "should have stopped",
    "none works",
)
STOP_MODE = STOP  # the oracle where no mode climbs: stop where rolling stalled
STOP_COLUMN = "baseline_stall_energy_j"  # what stopping costs (rolling alone's stall)
# the default criterion's bound (the paper's rule: deterministic ski rental, 2x)
COMPETITIVE_RATIO = criterion_entry(DEFAULT_CRITERION).competitive_ratio
CRITERION_COLUMN = "transition.criterion"  # a row's criterion, when criteria were crossed
BASELINE = "baseline"  # the columns of rolling alone: baseline_success, baseline_energy_j


def mode_columns() -> dict[str, tuple[str, str]]:
    """The columns holding each mode alone in a merged transition table, (success,
    energy) per registered gait: rolling's are ``baseline_*``, a walking gait's are named
    after it (``<gait>_success``, ``<gait>_energy_j``)."""
    out = {}
    for m in MODES:
        stem = m if m in WALKING else BASELINE
        out[m] = (f"{stem}_success", f"{stem}_energy_j")
    return out


def _ok(v) -> bool:
    """A success flag that may be missing (NaN / None / pd.NA): missing is not success."""
    if v is None or v is pd.NA:
        return False
    if isinstance(v, float) and math.isnan(v):
        return False
    return bool(v)


def _num(v) -> float:
    if v is None or v is pd.NA:
        return math.nan
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def oracle(modes: dict[str, tuple[object, object]]) -> tuple[str | None, float]:
    """The cheapest mode that climbed: ``modes`` maps a mode to ``(success, energy_j)``.
    Returns ``(mode, energy_j)``, or ``(None, nan)`` when none climbed.  A mode that
    climbed with an unknown energy is not a candidate.  Ties go to the mode listed first
    in :data:`MODES` (rolling before the gaits: no switch needed)."""
    best, best_e = None, math.inf
    for m in MODES:
        if m not in modes:
            continue
        ok, e = modes[m]
        e = _num(e)
        if _ok(ok) and math.isfinite(e) and e < best_e:
            best, best_e = m, e
    return (best, best_e) if best is not None else (None, math.nan)


def decision(switched: bool, climbed: bool, oracle_gait: str | None, stopped: bool = False) -> str:
    """The label of one condition (see the module docstring for the definitions)."""
    if oracle_gait is None:
        return "none works"
    if oracle_gait == STOP_MODE:
        return "right" if (stopped or climbed) else "should have stopped"
    if oracle_gait not in MODES:
        raise ValueError(f"unknown oracle mode {oracle_gait!r}")
    if stopped:
        return "stopped needlessly"
    if oracle_gait == "rolling":
        return "switched needlessly" if switched else "right"
    if not switched:
        return "should have switched"
    return "right" if climbed else "switched too late"


def energy_ratio(energy_j: float, climbed: bool, oracle_energy_j: float) -> float:
    """The robot's energy over the oracle's; NaN unless the robot climbed and an oracle
    exists with a positive energy."""
    e, o = _num(energy_j), _num(oracle_energy_j)
    if not climbed or not (math.isfinite(e) and math.isfinite(o)) or o <= 0:
        return math.nan
    return e / o


def competitive_bound_j(
    oracle_energy_j: float, preparation_energy_j: float = 0.0, ratio: float = COMPETITIVE_RATIO
) -> float:
    """``ratio x oracle + preparation``: what a criterion of that competitive ratio may
    spend (the break-even rule: 2x; NaN, no oracle)."""
    o = _num(oracle_energy_j)
    p = _num(preparation_energy_j)
    if not math.isfinite(o):
        return math.nan
    return ratio * o + (p if math.isfinite(p) else 0.0)


def judge(row: dict, criterion: str = DEFAULT_CRITERION) -> dict:
    """The oracle columns of one merged transition row (a dict with ``success``,
    ``energy_total_j``, ``switched``, ``preparation_energy_j`` and the columns of
    :func:`mode_columns`; a missing mode column means that mode was not run)."""
    cols = mode_columns()
    modes = {m: (row[s], row[e]) for m, (s, e) in cols.items() if s in row and e in row}
    gait, e_or = oracle(modes)
    climbed = _ok(row.get("success"))
    switched = _ok(row.get("switched"))
    stopped = row.get("switch_gait") == STOP_MODE
    stop_j = _num(row.get(STOP_COLUMN))
    if gait is None and math.isfinite(stop_j) and stop_j > 0:
        gait, e_or = STOP_MODE, stop_j
    ratio = energy_ratio(row.get("energy_total_j"), climbed or gait == STOP_MODE, e_or)
    name = row.get(CRITERION_COLUMN)  # the row's own, when criteria were crossed
    cr = criterion_entry(name if isinstance(name, str) and name else criterion).competitive_ratio
    bound = competitive_bound_j(e_or, row.get("preparation_energy_j", 0.0), cr)
    e = _num(row.get("energy_total_j"))
    judged = climbed or gait == STOP_MODE
    within = bool(e <= bound) if judged and math.isfinite(bound) else None
    return {
        "oracle_gait": gait,
        "oracle_energy_j": e_or,
        "energy_ratio_to_oracle": ratio,
        "decision": decision(switched, climbed, gait, stopped),
        "competitive_bound_j": bound,
        "within_bound": within,
    }


def add_decisions(merged: pd.DataFrame, criterion: str = DEFAULT_CRITERION) -> pd.DataFrame:
    """``merged`` with the oracle columns of :func:`judge` added (a copy); ``criterion``:
    the config's (a row's own ``transition.criterion`` column wins)."""
    out = merged.copy()
    judged = [judge(r, criterion) for r in out.to_dict("records")]
    cols = ["oracle_gait", "oracle_energy_j", "energy_ratio_to_oracle", "decision"]
    cols += ["competitive_bound_j", "within_bound"]
    for c in cols:
        out[c] = [j[c] for j in judged]
    out["within_bound"] = out["within_bound"].astype("object")
    return out


def by_criterion(trans: pd.DataFrame) -> dict[str, pd.DataFrame]:
    """A study's rows per criterion, in the order they come (rows without the criterion
    column: all of them, the default criterion's)."""
    if CRITERION_COLUMN not in trans:
        return {DEFAULT_CRITERION: trans}
    names = list(dict.fromkeys(trans[CRITERION_COLUMN].dropna()))
    return {n: trans[trans[CRITERION_COLUMN] == n] for n in names}


def some_mode_climbs_share(judged: pd.DataFrame) -> tuple[int, int]:
    """Of the conditions where some mode climbed alone: ``(robot climbed too, all)``."""
    has = judged["oracle_gait"].notna() & (judged["oracle_gait"] != STOP_MODE)
    ok = judged.loc[has, "success"].map(_ok)
    return int(ok.sum()), int(has.sum())


def decision_lines(merged) -> list[str]:
    """One line per decision label, and the climb share (for the CLI to print)."""
    if "decision" not in merged:
        return []
    counts = merged["decision"].value_counts()
    ok, n = some_mode_climbs_share(merged)
    line = ", ".join(f"{k}: {v}" for k, v in counts.items())
    share = f"{ok}/{n} ({100 * ok / n:.0f} %)" if n else "no condition"
    return [f"decisions: {line}", f"some mode climbs and the robot climbs too: {share}"]
