"""The report section "Where the energy criterion switches", from the merged transition
table (``RESULTS/transition/trials.parquet`` with the oracle columns of :mod:`decision`)."""

from __future__ import annotations

import math

import pandas as pd

from ..control.registry import REGISTRY, walking_gaits
from ..model.config import Config, height_label
from ..study.decision import (
    COMPETITIVE_RATIO,
    CRITERION_COLUMN,
    DECISIONS,
    STOP_MODE,
    some_mode_climbs_share,
)

RATIO_TARGET = 2.5  # the study's acceptance figure for a climb after a switch
GAIT_EXCESS = 1.05  # a gait after the switch "cost more than from rest" beyond this factor
CLIMB_SHARE_TARGET = 0.9
NUMBER_WORDS = {2: "two", 3: "three", 4: "four", 5: "five", 6: "six"}


def gait_name(gait) -> str:
    """A gait as the report names it (its registry label without " gait")."""
    entry = REGISTRY.get(gait) if isinstance(gait, str) else None
    return entry.label.removesuffix(" gait") if entry is not None else str(gait)


def axis_columns(df: pd.DataFrame, cfg: Config) -> list[str]:
    """The swept config keys among the columns (``world.ground_friction``, ...)."""
    from ..model.overrides import get_key

    keys = []
    for c in df.columns:
        if "." not in c:
            continue
        try:
            get_key(cfg, c)
        except AttributeError:
            continue
        if c != CRITERION_COLUMN:  # the criterion is no terrain: reported side by side
            keys.append(c)
    return keys


def default_terrain(df: pd.DataFrame, cfg: Config) -> pd.DataFrame:
    """The rows of the config's own terrain (every swept key at the config's value)."""
    from ..model.overrides import get_key

    keep = pd.Series(True, index=df.index)
    for k in axis_columns(df, cfg):
        v = get_key(cfg, k)
        keep &= df[k].isna() | (df[k] == v)
    return df[keep]


def _climbs(t: pd.DataFrame) -> pd.Series:
    """The conditions where some mode climbed alone (an oracle that is not ``stop``)."""
    return t.oracle_gait.notna() & (t.oracle_gait != STOP_MODE)


def _f(v, spec=".0f") -> str:
    if v is None or v is pd.NA or (isinstance(v, float) and math.isnan(v)):
        return "-"
    return format(v, spec)


def _ok(v) -> bool:
    return bool(v) if v is not None and v is not pd.NA and v == v else False


def _did(r) -> str:
    if r.get("switch_gait") == STOP_MODE:
        return f"stopped at {r.switch_time_s:.1f} s ({r.switch_reason})"
    if _ok(r.get("switched")):
        s = f"switch to {gait_name(r.switch_gait)} at {r.switch_time_s:.1f} s"
    elif r.get("switch_reason") == "no walking alternative":
        s = "rolling only (no walking alternative)"
    else:
        s = "rolling only"
    out = "climbed" if _ok(r.success) else f"failed ({r.failure_reason})"
    return f"{s}; {out}"


def _alone(r, gait: str) -> str:
    from ..study.decision import mode_columns

    sc, ec = mode_columns()[gait]
    if (
        sc not in r
        or r.get(sc) is None
        or (isinstance(r.get(sc), float) and r.get(sc) != r.get(sc))
    ):
        return "-"
    return f"{_f(r.get(ec))} J" if _ok(r.get(sc)) else "fails"


def why_over(r) -> str:
    """Why a climb after a switch spent more than the bound (or the target ratio): the
    energy split into rolling before the negotiation, rolling until the switch (the
    'rent'), the preparation and the gait after it, against the oracle."""
    gait = r.switch_gait
    oracle_e = r.oracle_energy_j
    e0 = r.get("negotiation_start_energy_j", math.nan)
    rent = r.get("switch_energy_j", math.nan)
    prep = r.get("preparation_energy_j", math.nan)
    after = r.energy_total_j - e0 - rent - (prep if prep == prep else 0.0)
    alone_e = r.get(f"{gait}_energy_j", math.nan)
    parts = []
    if rent == rent and r.threshold_j == r.threshold_j and r.threshold_j > oracle_e:
        parts.append(
            f"the threshold ({r.threshold_j:.0f} J, from the table's terrain) is above what the "
            f"best mode costs here alone ({oracle_e:.0f} J), so rolling paid {rent:.0f} J of "
            "rent before the switch, more than the break-even"
        )
    if after == after and alone_e == alone_e and after > GAIT_EXCESS * alone_e:
        parts.append(
            f"the {gait_name(gait)} gait after the switch cost {after:.0f} J, more "
            f"than from rest ({alone_e:.0f} J)"
        )
    if gait != r.oracle_gait:
        parts.append(f"it switched to {gait_name(gait)}, the oracle is {gait_name(r.oracle_gait)}")
    if not parts:
        parts.append(
            f"{_f(e0)} J before the negotiation, {_f(rent)} J rolling until the switch, "
            f"{_f(prep)} J preparing, {_f(after)} J walking"
        )
    return "; ".join(parts)


def switch_section(trans: pd.DataFrame | None, cfg: Config) -> list[str]:
    out = ["", "## Where the energy criterion switches", ""]
    if trans is None or not len(trans) or "decision" not in trans:
        return out + ["(no transition study with the oracle: `cricket reproduce --oracle`)"]
    keys = axis_columns(trans, cfg)
    t = trans.sort_values([*keys, "step_height_m", "seed"], ignore_index=True)
    out += _conditions(t, keys, cfg.h_m)
    out += _climb_share(t, keys, cfg.h_m)
    out += _bound(t, keys, cfg.h_m)
    out += _default_terrain_lines(t, cfg)
    return out


def _where(r, keys, sep: str = ", ") -> str:
    """The swept keys of a condition (a key this condition left unset: not named)."""
    return "".join(f"{sep}{k} = {r[k]:g}" for k in keys if r[k] is not None and r[k] == r[k])


def _conditions(t: pd.DataFrame, keys: list[str], h: float) -> list[str]:
    """The definitions and one table row per condition."""
    walking = walking_gaits()
    runs = NUMBER_WORDS.get(2 + len(walking), str(2 + len(walking)))
    modes = ", ".join(["rolling", *(f"the {g.label}" for g in walking)])
    out = [
        f"Every condition (step height x terrain x seed) ran {runs} times from the same "
        f"start: the autonomous transition, and each mode alone ({modes}). The **oracle** "
        "is the cheapest mode that climbed alone. The "
        "**decision** labels (definitions in `cricket_batch/study/decision.py`): `right` "
        "(kept rolling where rolling is the oracle, or switched and climbed where a gait "
        "is), `switched needlessly` (switched where rolling is the oracle), `should have "
        "switched` (never switched where a gait is the oracle), `switched too late` "
        "(switched where a gait is the oracle and still failed), `none works` (no mode "
        "climbs alone). The ratio is the robot's energy over the oracle's, where the robot "
        "climbed.",
        "",
    ]
    head = [*(f"`{k}`" for k in keys), "height", "seed", "the robot did", "energy (J)"]
    head += ["rolling alone", *(f"{gait_name(g.name)} alone" for g in walking), "oracle", "ratio"]
    head += ["decision"]
    out += ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for _, r in t.iterrows():
        oracle = (
            f"{gait_name(r.oracle_gait)} {_f(r.oracle_energy_j)} J"
            if isinstance(r.oracle_gait, str)
            else "none"
        )
        cells = [*(_f(r[k], "g") for k in keys), height_label(r.step_height_m, h), str(r.seed)]
        cells += [_did(r), _f(r.energy_total_j), _alone(r, "rolling")]
        cells += [_alone(r, g.name) for g in walking]
        cells += [oracle, _f(r.energy_ratio_to_oracle, ".2f"), r.decision]
        out.append("| " + " | ".join(cells) + " |")
    counts = t["decision"].value_counts()
    out += ["", "Decisions: " + ", ".join(f"`{d}` {int(counts.get(d, 0))}" for d in DECISIONS)]
    return out


def _climb_share(t: pd.DataFrame, keys: list[str], h: float) -> list[str]:
    """Where some mode climbs alone, how often the robot climbs too (and the exceptions)."""
    ok, n = some_mode_climbs_share(t)
    if not n:
        return []
    share = ok / n
    verdict = "meets" if share >= CLIMB_SHARE_TARGET else "misses"
    out = [
        f"\nWhere some mode climbs alone ({n} conditions), the robot climbs too in {ok}: "
        f"**{share:.0%}** ({verdict} the {CLIMB_SHARE_TARGET:.0%} target)."
    ]
    for _, r in t[t.oracle_gait.isna() & t.success.map(_ok)].iterrows():
        out.append(
            f"- climbed where no mode climbs alone: {height_label(r.step_height_m, h)}"
            f"{_where(r, keys)}, seed {r.seed}: {_did(r)} ({r.energy_total_j:.0f} J)"
        )
    for _, r in t[_climbs(t) & ~t.success.map(_ok)].iterrows():
        out.append(
            f"- not climbed: {height_label(r.step_height_m, h)}{_where(r, keys)}, seed "
            f"{r.seed}: {_did(r)}; oracle {gait_name(r.oracle_gait)} ({r.decision})"
        )
    return out


def _bound(t: pd.DataFrame, keys: list[str], h: float) -> list[str]:
    """The climbs after a switch against 2 x oracle + preparation and the 2.5 target."""
    sw = t[t.switched.map(_ok) & t.success.map(_ok) & _climbs(t)]
    out = [
        "",
        "### Against the ski-rental bound",
        "",
        'The rule "roll until what rolling has spent equals what walking would cost, then '
        'walk" is the break-even strategy of ski rental (Karlin, Manasse, Rudolph, Sleator '
        f"1988): it never spends more than {COMPETITIVE_RATIO:g} times the best choice in "
        "hindsight, here plus the preparation (backing up) before the gait. The bound a "
        "condition is held to is 2 x oracle + preparation; the study's target for a climb "
        f"after a switch is a ratio of at most {RATIO_TARGET}.",
        "",
    ]
    if not len(sw):
        return out + ["No condition where the robot climbed after a switch."]
    worst = sw.loc[sw.energy_ratio_to_oracle.idxmax()]
    out.append(
        f"Climbs after a switch: {len(sw)}; ratio {sw.energy_ratio_to_oracle.min():.2f}-"
        f"{sw.energy_ratio_to_oracle.max():.2f}, worst at "
        f"{height_label(worst.step_height_m, h)}{_where(worst, keys)}, seed {worst.seed} "
        f"({worst.energy_total_j:.0f} J against {worst.oracle_energy_j:.0f} J; bound "
        f"{worst.competitive_bound_j:.0f} J)."
    )
    inside = int((sw.within_bound == True).sum())  # noqa: E712
    target = int((sw.energy_ratio_to_oracle <= RATIO_TARGET).sum())
    out.append(
        f"Within the bound: {inside} of {len(sw)}; ratio at most {RATIO_TARGET}: "
        f"{target} of {len(sw)}."
    )
    bad = sw[(sw.within_bound == False) | (sw.energy_ratio_to_oracle > RATIO_TARGET)]  # noqa: E712
    if not len(bad):
        return out + ["Every climb after a switch is within the bound and the target."]
    out += ["", "Where the bound or the target fails, and why:"]
    for _, r in bad.iterrows():
        out.append(
            f"- {height_label(r.step_height_m, h)}{_where(r, keys)}, seed {r.seed}: ratio "
            f"{r.energy_ratio_to_oracle:.2f}, {r.energy_total_j:.0f} J vs bound "
            f"{r.competitive_bound_j:.0f} J: {why_over(r)}."
        )
    return out


def _default_terrain_lines(t: pd.DataFrame, cfg: Config) -> list[str]:
    """The paper's grid on the config's own terrain: the decision and the headroom."""
    d = default_terrain(t, cfg)
    low = d[d.step_height_h.round(6) <= 3.0]
    if not len(low):
        return []
    sw_low = low[low.switched.map(_ok)]
    right = (low.decision == "right").sum()
    return [
        "",
        "### The default terrain (the paper's grid)",
        "",
        f"At 1h-3h on the default terrain ({len(low)} conditions) the robot switched "
        f"{len(sw_low)} times and decided `right` {right} times. "
        + _headroom(low)
        + "Why the paper's robot switched there and this one does not is in 'Where we "
        "differ, and why' above.",
    ]


def _headroom(rows: pd.DataFrame) -> str:
    """How close the rolling energies came to the thresholds (largest share)."""
    parts = []
    for g in walking_gaits():
        e, t, name = f"{g.energy_symbol}_final_j", g.threshold_column, g.threshold
        if e in rows and t in rows:
            share = (rows[e] / rows[t]).replace([float("inf")], float("nan")).dropna()
            if len(share):
                parts.append(f"{share.max():.0%} of {name}")
    if not parts:
        return ""
    return (
        "Rolling alone climbs there and is the cheapest mode; the rolling energy since the "
        "start of the negotiation reached at most " + " and ".join(parts) + ". "
    )
