"""The time-step study's report: a markdown table and a figure (``cricket timestep``).

Reads the rows of :func:`cricket_batch.study.timestep.run_timestep` (``timestep.parquet``)
and sets each step beside the next finer one (:func:`~cricket_batch.study.timestep.compare`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..study.timestep import TOLERANCE_FRAC, compare
from .style import COL_W_IN, _save, plt

GAIT_ORDER = ("rolling", "whole_body", "rear_body", "transition")
GAIT_MARK = {"rolling": "o", "whole_body": "s", "rear_body": "^", "transition": "D"}


def summary(rows: pd.DataFrame) -> pd.DataFrame:
    """Per engine and step pair: the largest |energy change| and where, the trials, and
    the outcomes that differ."""
    c = compare(rows)
    out = []
    for (eng, dt, fine), g in c.groupby(["engine", "dt_s", "fine_dt_s"], sort=False):
        i = g["energy_change_frac"].abs().idxmax()
        w = g.loc[i]
        out.append(
            dict(
                engine=eng,
                dt_ms=dt * 1000,
                fine_dt_ms=fine * 1000,
                trials=len(g),
                max_abs_energy_change_frac=float(abs(w["energy_change_frac"])),
                worst=f"{w['gait']} {w['step_height_m']:.3g} m seed {w['seed']}",
                within_tolerance=int((g["energy_change_frac"].abs() <= TOLERANCE_FRAC).sum()),
                outcome_changes=int((~g["same_outcome"]).sum()),
            )
        )
    return pd.DataFrame(out)


def markdown(rows: pd.DataFrame, h_m: float) -> str:
    """The summary and the per-trial table (energies at every step, change per halving)."""
    s = summary(rows)
    lines = [
        "| engine | step | half step | trials | largest energy change | where | "
        f"within {TOLERANCE_FRAC:.0%} | outcome changes |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in s.itertuples():
        lines.append(
            f"| {r.engine} | {r.dt_ms:g} ms | {r.fine_dt_ms:g} ms | {r.trials} | "
            f"{r.max_abs_energy_change_frac:.2%} | {r.worst} | {r.within_tolerance} | "
            f"{r.outcome_changes} |"
        )
    dts = sorted(rows["dt_s"].unique(), reverse=True)
    head = " | ".join(f"E at {d * 1000:g} ms" for d in dts)
    lines += [
        "",
        f"| engine | gait | height | seed | outcome | {head} | change per halving |",
        "|---|---|---|---|---|" + "---|" * len(dts) + "---|",
    ]
    keys = ["engine", "gait", "step_height_m", "seed"]
    c = compare(rows).set_index(keys + ["dt_s"])
    for k, g in rows.groupby(keys, sort=True):
        by = g.set_index("dt_s")
        top = by.loc[dts[0]]
        outcome = "climbs" if bool(top["success"]) else str(top["failure_reason"])
        if top["gait"] == "transition" and bool(top["switched"]):
            outcome += f", to {top['switch_gait']}"
        es = " | ".join(f"{by.loc[d, 'energy_total_j']:.2f}" if d in by.index else "-" for d in dts)
        ch = []
        for d in dts[:-1]:
            if (*k, d) in c.index:
                r = c.loc[(*k, d)]
                ch.append(f"{r['energy_change_frac']:+.2%}" + ("" if r["same_outcome"] else " (!)"))
        lines.append(
            f"| {k[0]} | {k[1]} | {k[2] / h_m:g}h | {k[3]} | {outcome} | {es} | {', '.join(ch)} |"
        )
    return "\n".join(lines) + "\n"


def figure(rows: pd.DataFrame, out: Path, name: str = "timestep") -> list[Path]:
    """Energy change per halving of the step against the step, one panel per engine; the
    band is the 1 % tolerance."""
    c = compare(rows)
    engines = list(dict.fromkeys(c["engine"]))
    fig, axes = plt.subplots(
        1, len(engines), figsize=(COL_W_IN * 2, 2.4), sharey=True, squeeze=False
    )
    rng = np.random.default_rng(0)
    pairs = sorted({(d, f) for d, f in zip(c["dt_s"], c["fine_dt_s"], strict=True)}, reverse=True)
    pos = {p: i for i, p in enumerate(pairs)}
    offset = {g: 0.2 * (i - 1.5) for i, g in enumerate(GAIT_ORDER)}
    for ax, eng in zip(axes[0], engines, strict=True):
        g = c[c["engine"] == eng]
        ax.axhspan(-100 * TOLERANCE_FRAC, 100 * TOLERANCE_FRAC, color="0.88", zorder=0)
        for gait in GAIT_ORDER:
            s = g[g["gait"] == gait]
            if s.empty:
                continue
            x = [pos[(d, f)] + offset[gait] for d, f in zip(s["dt_s"], s["fine_dt_s"], strict=True)]
            x = np.asarray(x) + 0.03 * rng.standard_normal(len(s))
            ax.scatter(
                x,
                100 * s["energy_change_frac"],
                s=10,
                marker=GAIT_MARK[gait],
                label=gait,
                alpha=0.8,
            )
        ax.set_xticks(range(len(pairs)))
        ax.set_xticklabels([f"{d * 1000:g} -> {f * 1000:g} ms" for d, f in pairs])
        ax.set_xlim(-0.6, len(pairs) - 0.4)
        ax.set_xlabel("time step halved")
        ax.set_title(eng)
    axes[0][0].set_ylabel("energy change (%)")
    axes[0][-1].legend(loc="best")
    return _save(fig, out, name)
