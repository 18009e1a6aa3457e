"""The report's "Criteria side by side": every decision criterion of the transition study
on the same conditions (each mode alone run once and shared), held to its own bound, and
the online friction estimate's error; the ratio's ECDF and a decision map per criterion.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..control.criteria import criterion_entry
from ..study.decision import CRITERION_COLUMN, STOP_MODE, by_criterion
from .style import COL_W_IN, _save, plt
from .switch import _ok

# what the study's best criterion is held to (docs/RESULTS.md states them)
TARGET_CLIMB = 0.98
TARGET_WORST = 1.5
TARGET_MEAN = 1.15
TARGET_STOP = 1.5
TARGET_ESTIMATE_ERROR = 0.1
TARGET_ESTIMATE_SHARE = 0.9
CRITERION_COLORS = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b")


def terrain_label(r) -> str:
    """A condition's terrain as the report names it: the floor's friction, or a wet step."""
    step = r.get("world.step_friction")
    if step is not None and step == step:
        return f"wet step {float(step):g}"
    g = r.get("world.ground_friction")  # the axis value (the row's own is seed-perturbed)
    return f"floor {float(g):g}" if g is not None and g == g else "the config's floor"


def summary(t: pd.DataFrame) -> dict:
    """One criterion's figures over the study's conditions (see the module docstring)."""
    climbable = t.oracle_gait.notna() & (t.oracle_gait != STOP_MODE)
    stop = t.oracle_gait == STOP_MODE
    climbed = t.success.map(_ok)
    ratios = t.loc[climbable & climbed, "energy_ratio_to_oracle"].astype(float).dropna()
    stops = t.loc[stop, "energy_ratio_to_oracle"].astype(float).dropna()
    judged = t.within_bound.map(lambda v: v is True or v is False or v in (0, 1))
    within = t.within_bound.map(lambda v: v is True or v == 1)
    stall_j = t.get("baseline_stall_energy_j", pd.Series(math.nan, index=t.index))
    wasted = (t.loc[stop, "energy_total_j"] - stall_j[stop]).astype(float)
    return {
        "conditions": len(t),
        "climbable": int(climbable.sum()),
        "climbed": int((climbable & climbed).sum()),
        "ratio_mean": float(ratios.mean()) if len(ratios) else math.nan,
        "ratio_median": float(ratios.median()) if len(ratios) else math.nan,
        "ratio_worst": float(ratios.max()) if len(ratios) else math.nan,
        "within": int(within.sum()),
        "judged": int(judged.sum()),
        "no_mode": int(stop.sum()),
        "stop_ratio_mean": float(stops.mean()) if len(stops) else math.nan,
        "stop_ratio_worst": float(stops.max()) if len(stops) else math.nan,
        "wasted_mean_j": float(wasted.mean()) if len(wasted) else math.nan,
        "decisions": t.decision.value_counts().to_dict(),
    }


def _f(v, spec=".2f") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def targets_met(s: dict) -> int:
    """How many of the study's targets (:func:`_targets`) a criterion's summary meets."""
    return sum(ok for _, ok, _ in _checks(s))


def best_criterion(sums: dict[str, dict]) -> str | None:
    """The criterion that meets the most targets, then climbs most often, then with the
    lowest mean ratio."""
    if not sums:
        return None
    return min(
        sums,
        key=lambda n: (-targets_met(sums[n]), -sums[n]["climbed"], sums[n]["ratio_mean"]),
    )


def criteria_section(trans: pd.DataFrame | None) -> list[str]:
    out = ["", "## Criteria side by side", ""]
    if trans is None or not len(trans) or "decision" not in trans:
        return out + ["(no transition study with the oracle)"]
    groups = by_criterion(trans)
    sums = {n: summary(t) for n, t in groups.items()}
    out += [
        "Every condition (step height x terrain x seed) ran once with each criterion, "
        "beside each mode alone (run once, shared). Where no mode climbs alone the oracle "
        "is **stop**: it costs what rolling alone had spent when it stalled "
        "(`baseline_stall_energy_j`). Each criterion is held to its own bound: its "
        "competitive ratio x oracle + preparation. Ratios are over the conditions where "
        "some mode climbs and the criterion climbed.",
        "",
        "| criterion | bound | conditions | climbed where some mode climbs | ratio mean | "
        "median | worst | within its bound | no mode climbs: ratio to stop (mean / worst) "
        "| wasted there (J, mean) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for n, s in sums.items():
        share = f"{s['climbed']}/{s['climbable']}"
        if s["climbable"]:
            share += f" ({100 * s['climbed'] / s['climbable']:.0f}%)"
        out.append(
            f"| `{n}` | {criterion_entry(n).competitive_ratio:.3g}x | {s['conditions']} | "
            f"{share} | {_f(s['ratio_mean'])} | {_f(s['ratio_median'])} | "
            f"{_f(s['ratio_worst'])} | {s['within']}/{s['judged']} | "
            f"{_f(s['stop_ratio_mean'])} / {_f(s['stop_ratio_worst'])} | "
            f"{_f(s['wasted_mean_j'], '.0f')} |"
        )
    out += ["", "Decisions per criterion:", ""]
    for n, s in sums.items():
        out.append(f"- `{n}`: " + ", ".join(f"{k} {v}" for k, v in s["decisions"].items()))
    best = best_criterion(sums)
    if best is not None:
        out += ["", *_targets(best, sums[best])]
    out += _misses(groups.get(best)) if best else []
    out += friction_lines(trans)
    return out


def _targets(name: str, s: dict) -> list[str]:
    lines = [f"The best criterion here is `{name}` (it meets the most of the study's targets):"]
    for text, ok, target in _checks(s):
        lines.append(f"- {text} (target {target}: {'met' if ok else 'not met'})")
    return lines


def _checks(s: dict) -> list[tuple[str, bool, str]]:
    share = s["climbed"] / s["climbable"] if s["climbable"] else math.nan
    checks = [
        (f"climbs where some mode climbs: {_f(100 * share, '.0f')}%", share >= TARGET_CLIMB,
         f">= {100 * TARGET_CLIMB:.0f}%"),
        (f"worst ratio {_f(s['ratio_worst'])}", s["ratio_worst"] <= TARGET_WORST,
         f"<= {TARGET_WORST}"),
        (f"mean ratio {_f(s['ratio_mean'])}", s["ratio_mean"] <= TARGET_MEAN,
         f"<= {TARGET_MEAN}"),
    ]  # fmt: skip
    if s["no_mode"]:
        checks.append(
            (
                f"where no mode climbs, worst {_f(s['stop_ratio_worst'])}x what rolling "
                "alone spent before stalling",
                s["stop_ratio_worst"] <= TARGET_STOP,
                f"<= {TARGET_STOP}",
            )
        )
    return checks


def _misses(t: pd.DataFrame | None) -> list[str]:
    if t is None:
        return []
    climbable = t.oracle_gait.notna() & (t.oracle_gait != STOP_MODE)
    bad = t[climbable & ~t.success.map(_ok)]
    worst = t[climbable & t.success.map(_ok)].sort_values("energy_ratio_to_oracle").tail(3)
    out = []
    for _, r in bad.iterrows():
        out.append(
            f"- not climbed: {r.step_height_h:g}h, {terrain_label(r)}, seed {r.seed}: "
            f"{r.decision} (oracle {r.oracle_gait}, switch_reason {r.switch_reason})"
        )
    for _, r in worst.iloc[::-1].iterrows():
        out.append(
            f"- a dear climb: {r.step_height_h:g}h, {terrain_label(r)}, seed {r.seed}: ratio "
            f"{_f(float(r.energy_ratio_to_oracle))} ({r.energy_total_j:.0f} J against the "
            f"oracle's {r.oracle_energy_j:.0f} J, {r.oracle_gait}; {r.switch_reason})"
        )
    stops = t[t.oracle_gait == STOP_MODE]
    for _, r in stops.sort_values("energy_ratio_to_oracle").iloc[::-1].head(3).iterrows():
        chose = r.switch_gait if isinstance(r.switch_gait, str) else "rolled on"
        out.append(
            f"- no mode climbs: {r.step_height_h:g}h, {terrain_label(r)}, seed {r.seed}: "
            f"{_f(float(r.energy_ratio_to_oracle))}x ({r.energy_total_j:.0f} J against "
            f"stopping's {r.oracle_energy_j:.0f} J; chose {chose}: {r.switch_reason})"
        )
    return out


def friction_lines(trans: pd.DataFrame) -> list[str]:
    """The online friction estimate's error over the study (every criterion's trials make
    the same estimate on the same condition: counted once per condition)."""
    if "friction_estimate" not in trans:
        return []
    first = by_criterion(trans)
    t = next(iter(first.values()))
    made = t[t.friction_estimate.astype(float).notna()]
    if not len(made):
        return ["", "The friction estimate: no trial made one."]
    err = (made.friction_estimate.astype(float) - made.ground_friction.astype(float)).abs()
    within = int((err <= TARGET_ESTIMATE_ERROR + 1e-12).sum())
    share = within / len(made)
    when = made.friction_estimate_time_s.astype(float)
    return [
        "",
        "### The friction estimate",
        "",
        "While rolling stalls at the step the rear belts slip; the robot divides what the "
        "belt drives pull (their currents) by what the rear pods carry (from the rear legs' "
        "joint torques, by their statics), over the belt's own friction. It reads no "
        "configured friction and no contact force.",
        "",
        f"Conditions where it made one: {len(made)} of {len(t)} (the rest never stalled "
        "with the rear belts slipping on the floor). Error against the floor's true "
        f"friction: median {_f(float(err.median()), '.3f')}, worst {_f(float(err.max()), '.3f')}; "
        f"within {TARGET_ESTIMATE_ERROR} in {within} of {len(made)} ({100 * share:.0f}%, "
        f"target {100 * TARGET_ESTIMATE_SHARE:.0f}%: "
        f"{'met' if share >= TARGET_ESTIMATE_SHARE else 'not met'}). Made at "
        f"{_f(float(when.median()), '.1f')} s into the trial (median; "
        f"{_f(float(when.min()), '.1f')}-{_f(float(when.max()), '.1f')} s).",
    ]


def fig_ratio_ecdf(trans: pd.DataFrame, out: Path, name: str = "criteria_ecdf") -> list[Path]:
    """The distribution of the energy ratio to the oracle per criterion, over the
    conditions where some mode climbs and it climbed (a step at every condition)."""

    if trans is None or "energy_ratio_to_oracle" not in trans:
        return []
    fig, ax = plt.subplots(figsize=(COL_W_IN * 1.3, COL_W_IN * 0.95))
    for i, (n, t) in enumerate(by_criterion(trans).items()):
        climbable = t.oracle_gait.notna() & (t.oracle_gait != STOP_MODE)
        r = np.sort(t.loc[climbable & t.success.map(_ok), "energy_ratio_to_oracle"].astype(float))
        if not len(r):
            continue
        total = int(climbable.sum())
        y = np.arange(1, len(r) + 1) / max(total, 1)
        color = CRITERION_COLORS[i % len(CRITERION_COLORS)]
        ax.step(np.r_[1.0, r], np.r_[0.0, y], where="post", color=color,
                label=f"{n} ({len(r)}/{total} climbed)")  # fmt: skip
        bound = criterion_entry(n).competitive_ratio
        if bound <= 3:
            ax.axvline(bound, color=color, lw=0.8, ls=":")
    ax.axvline(TARGET_WORST, color="#555555", lw=0.8, ls="--")
    ax.text(TARGET_WORST, 0.02, " 1.5x", fontsize=7, color="#555555")
    ax.set_xlabel("energy / oracle's energy (dotted: each criterion's bound)", fontsize=8)
    ax.set_ylabel("share of the conditions where some mode climbs", fontsize=8)
    ax.set_ylim(0, 1.02)
    ax.set_title("Criteria side by side: ratio to the oracle (ECDF)", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    return _save(fig, out, name)


def fig_decision_maps(trans: pd.DataFrame, out: Path, name: str = "criteria_maps") -> list[Path]:
    """One decision map per criterion: heights x seeds across, terrains down."""
    from .switch_figures import _decision_legend, decision_grid

    if trans is None or "decision" not in trans:
        return []
    groups = by_criterion(trans)
    t = trans.copy()
    t["_terrain"] = [terrain_label(r) for r in t.to_dict("records")]
    terrains = list(dict.fromkeys(sorted(t["_terrain"], key=_terrain_order)))
    hs = sorted(t.step_height_h.round(4).unique())
    seeds = sorted(t.seed.unique())
    fig, axes = plt.subplots(
        len(groups), 1, figsize=(3 * COL_W_IN, 0.6 + (0.9 + 0.6 * len(terrains)) * len(groups)),
        squeeze=False,
    )  # fmt: skip
    for ax, (n, _) in zip(axes[:, 0], groups.items(), strict=True):
        sub = t[t[CRITERION_COLUMN] == n] if CRITERION_COLUMN in t else t
        decision_grid(ax, sub, hs, seeds, [terrains.index(x) for x in sub["_terrain"]], terrains)
        ax.grid(False)
        ax.set_title(f"criterion {n}", fontsize=8, loc="left")
    _decision_legend(axes[0, 0], len(terrains), stop=True, fig=fig)
    fig.subplots_adjust(hspace=0.35, bottom=0.06, top=0.98)
    axes[-1, 0].set_xlabel(
        f"step height (each cell a seed {', '.join(map(str, seeds))}, left to right); "
        "colour and letter: what the robot did (S: stopped), corner: the oracle where it "
        "differs, number: energy / oracle's",
        fontsize=7,
    )
    return _save(fig, out, name)


def _terrain_order(label: str) -> tuple:
    kind, _, v = label.rpartition(" ")
    try:
        return (kind != "floor", float(v))
    except ValueError:
        return (True, 0.0)
