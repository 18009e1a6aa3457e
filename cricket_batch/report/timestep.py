"""The time-step study's report: tables, the "Time step" section and a figure
(``cricket timestep``; ``cricket reproduce`` takes the section from ``results/timestep``).

Reads the rows of :func:`cricket_batch.study.timestep.run_timestep` (``timestep.parquet``)
and sets the runs side by side (:func:`~cricket_batch.study.timestep.compare`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..control.registry import GAITS, REGISTRY, TRANSITION, TRANSITION_MARKER
from ..study.timestep import NUDGE_M, PAIRS, SUBSTEP_KEYS, TOLERANCE_FRAC, compare
from . import sections
from .style import COL_W_IN, _save, plt

SECTION = "## Time step"
HALVED = "default/half"
NUDGED = "default/nudged"
RUNS = ("before", "default", "half", "nudged")


def gait_order() -> tuple[str, ...]:
    """The registered gaits in registration order, then the transition."""
    return (*GAITS, TRANSITION)


def gait_marker(gait: str) -> str:
    """A gait's marker: its registry entry's (its ``plot`` style), the transition's."""
    if gait == TRANSITION:
        return TRANSITION_MARKER
    return dict(REGISTRY[gait].plot).get("marker", "o")


def _where(r) -> str:
    return f"{r['gait']} {r['step_height_m']:.3g} m seed {r['seed']}"


def summary(rows: pd.DataFrame) -> pd.DataFrame:
    """Per engine and pair of runs: the trials, those within the tolerance, the largest
    |energy change| and where, the outcomes that differ; for the halving also those
    within the tolerance or within the same trial's change when nudged."""
    c = compare(rows)
    out = []
    for (eng, pair), g in c.groupby(["engine", "pair"], sort=False):
        a = g["energy_change_frac"].abs()
        w = g.loc[a.idxmax()]
        floor = math.nan
        if pair == HALVED:
            n = c[(c.engine == eng) & (c.pair == NUDGED)].set_index(
                ["gait", "step_height_m", "seed"]
            )
            keyed = g.set_index(["gait", "step_height_m", "seed"])
            nudge = n["energy_change_frac"].abs().reindex(keyed.index)
            lim = np.maximum(TOLERANCE_FRAC, nudge.fillna(0.0).to_numpy())
            floor = int((keyed["energy_change_frac"].abs().to_numpy() <= lim).sum())
        means = _seed_means(g)
        mw = means.loc[means.abs().idxmax()] if len(means) else math.nan
        out.append(
            dict(
                engine=eng,
                pair=pair,
                label=str(w["label"]),
                trials=len(g),
                means=len(means),
                means_within_tolerance=int((means.abs() <= TOLERANCE_FRAC).sum()),
                worst_mean_change_frac=float(mw),
                within_tolerance=int((a <= TOLERANCE_FRAC).sum()),
                within_tolerance_or_nudge=floor,
                max_abs_energy_change_frac=float(a.max()),
                worst=_where(w),
                worst_change_frac=float(w["energy_change_frac"]),
                outcome_changes=int((~g["same_outcome"]).sum()),
            )
        )
    return pd.DataFrame(out)


def _seed_means(g: pd.DataFrame) -> pd.Series:
    """The change of the mean energy over the seeds, per gait and height (what a threshold
    table is built from)."""
    m = g.groupby(["gait", "step_height_m"])[["energy_j", "energy_2_j"]].mean()
    return m["energy_2_j"] / m["energy_j"] - 1.0


def _physics_ms(rows: pd.DataFrame, engine: str, run: str) -> str:
    r = rows[(rows.engine == engine) & (rows.run == run)]
    return "-" if r.empty else f"{float(r['physics_dt_s'].iloc[0]) * 1000:g} ms"


def markdown(rows: pd.DataFrame, h_m: float) -> str:
    """The summary table, the runs of each engine, and every trial's energies."""
    s = summary(rows)
    tol = f"{TOLERANCE_FRAC:.0%}"
    lines = [
        f"| engine | runs compared | trials | energies within {tol} | within {tol} or the "
        f"nudge's change | largest change | where | outcome changes | seed means within {tol} "
        "| largest change of a mean |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in s.itertuples():
        fl = r.within_tolerance_or_nudge
        fl = "-" if fl != fl else int(fl)
        lines.append(
            f"| {r.engine} | {r.label} | {r.trials} | {r.within_tolerance} | {fl} | "
            f"{r.worst_change_frac:+.2%} | {r.worst} | {r.outcome_changes} | "
            f"{r.means_within_tolerance} of {r.means} | {r.worst_mean_change_frac:+.2%} |"
        )
    engines = list(dict.fromkeys(rows["engine"]))
    lines += ["", "| engine | key | " + " | ".join(RUNS) + " |", "|---|---|" + "---|" * len(RUNS)]
    for e in engines:
        cells = " | ".join(_physics_ms(rows, e, run) for run in RUNS)
        lines.append(f"| {e} (physics step) | `{SUBSTEP_KEYS[e]}` | {cells} |")
    lines += [
        "",
        "| engine | gait | height | seed | outcome | "
        + " | ".join(f"{r} (J)" for r in RUNS)
        + " | halved | nudged |",
        "|---|---|---|---|---|" + "---|" * (len(RUNS) + 2),
    ]
    c = compare(rows)
    keys = ["engine", "gait", "step_height_m", "seed"]
    for k, g in rows.groupby(keys, sort=True):
        by = {r.run: r for r in g.itertuples()}
        top = by.get("default", g.iloc[0])
        outcome = "climbs" if bool(top.success) else str(top.failure_reason)
        if top.gait == TRANSITION and bool(top.switched):
            outcome += f", to {top.switch_gait}"
        es = " | ".join(f"{by[r].energy_total_j:.2f}" if r in by else "-" for r in RUNS)
        m = c[(c.engine == k[0]) & (c.gait == k[1]) & (c.step_height_m == k[2]) & (c.seed == k[3])]
        ch = []
        for pair in (HALVED, NUDGED):
            p = m[m.pair == pair]
            if p.empty:
                ch.append("-")
                continue
            mark = "" if bool(p.same_outcome.iloc[0]) else " (outcome!)"
            ch.append(f"{float(p.energy_change_frac.iloc[0]):+.2%}{mark}")
        lines.append(
            f"| {k[0]} | {k[1]} | {k[2] / h_m:g}h | {k[3]} | {outcome} | {es} | {' | '.join(ch)} |"
        )
    return "\n".join(lines) + "\n"


def section(rows: pd.DataFrame | None, h_m: float, figure_path: str | None = None) -> list[str]:
    """The report's "Time step" section (lines), from the study's rows (None: not run)."""
    out = ["", SECTION, ""]
    if rows is None:
        return out + ["(no time-step study: `make timestep` runs it into `results/timestep`)"]
    seeds = int(rows["seed"].max()) + 1
    heights = ", ".join(f"{x / h_m:g}h" for x in sorted(set(rows["step_height_m"])))
    out += [
        f"Rolling, both gaits and the transition at {heights}, seeds 0-{seeds - 1}, on both "
        "engines (`cricket timestep`). The control period is the paper's "
        f"{float(rows['dt_s'].iloc[0]) * 1000:g} ms throughout (gaits, servo targets, belt "
        "commands, the meter's records); what changes is the physics step under it: "
        "`before` one physics step per control step (the paper's single step), `default` "
        "the config's, `half` twice as many physics steps, `nudged` the default with the "
        f"step placed {NUDGE_M * 1e6:g} \u00b5m further (the trial's own sensitivity, far "
        "below any physical tolerance). Each run builds its own threshold table, so a "
        "transition's switch follows the thresholds measured at its setting. Converged "
        f"means: halving the physics step moves the energy by at most {TOLERANCE_FRAC:.0%} "
        "and the outcome (success, failure reason, switch and its gait) not at all. "
        f"`within {TOLERANCE_FRAC:.0%} or the nudge's change`: the halving moves the energy "
        f"by no more than {TOLERANCE_FRAC:.0%} or than the nudge moves the same trial's; "
        "`seed means`: the mean over the seeds of each gait and height (what a threshold "
        "table is built from). Why the step is what it is: `urdf/cricket/README.md`, "
        '"Time step".',
        "",
    ]
    out += markdown(rows, h_m).rstrip("\n").split("\n")
    if figure_path:
        out += ["", f"![Energy change per pair of runs]({figure_path})"]
    return out


def existing_section(text: str) -> list[str] | None:
    """A report's "Time step" section (lines, as :func:`section` gives them), or None."""
    return sections.existing(text, SECTION)


def splice(text: str, lines: list[str]) -> str:
    """``text`` (a report) with its "Time step" section replaced by ``lines``, or
    ``lines`` appended."""
    return sections.splice(text, lines, SECTION)


YTICKS = (-30, -10, -5, -2, -1, 0, 1, 2, 5)  # per cent
TICKS = {  # a pair's tick label in the figure
    "default/half": "default ->\nhalf the step",
    "before/default": "single 2 ms step\n-> default",
    "default/nudged": "default ->\n10 \u00b5m further",
}


def figure(rows: pd.DataFrame, out: Path, name: str = "timestep") -> list[Path]:
    """Energy change per pair of runs, one panel per engine, one column per pair; the
    band is the 1 % tolerance (the axis linear within +-2 %, logarithmic beyond)."""
    c = compare(rows)
    engines = list(dict.fromkeys(c["engine"]))
    fig, axes = plt.subplots(
        1, len(engines), figsize=(COL_W_IN * 2, 2.8), sharey=True, squeeze=False
    )
    rng = np.random.default_rng(0)
    order = gait_order()
    offset = {g: 0.15 * (i - (len(order) - 1) / 2) for i, g in enumerate(order)}
    pairs = [f"{a}/{b}" for a, b, _ in PAIRS if f"{a}/{b}" in set(c["pair"])]
    pos = {p: i for i, p in enumerate(pairs)}
    for ax, eng in zip(axes[0], engines, strict=True):
        g = c[c["engine"] == eng]
        ax.axhspan(-100 * TOLERANCE_FRAC, 100 * TOLERANCE_FRAC, color="0.88", zorder=0)
        ax.axhline(0.0, color="0.6", lw=0.5, zorder=0)
        for gait in order:
            s = g[g["gait"] == gait]
            if s.empty:
                continue
            x = np.array([pos[p] + offset[gait] for p in s["pair"]])
            x = x + 0.02 * rng.standard_normal(len(s))
            ax.scatter(
                x, 100 * s["energy_change_frac"], s=10, marker=gait_marker(gait), label=gait,
                alpha=0.8,
            )  # fmt: skip
        ax.set_xticks(range(len(pairs)))
        ax.set_xticklabels([TICKS.get(p, p) for p in pairs], fontsize=7)
        ax.set_xlim(-0.6, len(pairs) - 0.4)
        # linear within +-2 %, logarithmic beyond: the tolerance band and a 30 % error both
        ax.set_yscale("symlog", linthresh=2.0, linscale=2.0)
        ax.set_yticks(YTICKS)
        ax.set_yticklabels([f"{t:+g}" if t else "0" for t in YTICKS])
        ax.grid(False, axis="x")
        ax.set_title(eng)
    axes[0][0].set_ylabel("energy change (%)")
    handles, names = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, names, loc="lower center", ncol=len(names), fontsize=7,
               bbox_to_anchor=(0.5, -0.1), frameon=False)  # fmt: skip
    return _save(fig, out, name)
