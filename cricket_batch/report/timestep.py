"""The time-step study's report: a markdown table and a figure (``cricket timestep``).

Reads the rows of :func:`cricket_batch.study.timestep.run_timestep` (``timestep.parquet``)
and sets each step beside the next finer one (:func:`~cricket_batch.study.timestep.compare`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..control.registry import GAITS, REGISTRY, TRANSITION, TRANSITION_MARKER
from ..study.timestep import TOLERANCE_FRAC, compare
from .style import COL_W_IN, _save, plt


def gait_order() -> tuple[str, ...]:
    """The registered gaits in registration order, then the transition."""
    return (*GAITS, TRANSITION)


def gait_marker(gait: str) -> str:
    """A gait's marker: its registry entry's (its ``plot`` style), the transition's."""
    if gait == TRANSITION:
        return TRANSITION_MARKER
    return dict(REGISTRY[gait].plot).get("marker", "o")


def summary(rows: pd.DataFrame) -> pd.DataFrame:
    """Per engine and halving: the largest |energy change| and where, the trials, those
    within the tolerance, and the outcomes that differ."""
    c = compare(rows)
    out = []
    for (eng, label), g in c.groupby(["engine", "label"], sort=False):
        w = g.loc[g["energy_change_frac"].abs().idxmax()]
        out.append(
            dict(
                engine=eng,
                halving=label,
                trials=len(g),
                max_abs_energy_change_frac=float(abs(w["energy_change_frac"])),
                worst=f"{w['gait']} {w['step_height_m']:.3g} m seed {w['seed']}",
                within_tolerance=int((g["energy_change_frac"].abs() <= TOLERANCE_FRAC).sum()),
                outcome_changes=int((~g["same_outcome"]).sum()),
            )
        )
    return pd.DataFrame(out)


def _run_label(dt_s: float, k: int, base_k: int) -> str:
    ms = f"{dt_s * 1000:g} ms"
    return ms if k == base_k else f"{ms} (physics {dt_s / k * 1000:g} ms)"


def markdown(rows: pd.DataFrame, h_m: float) -> str:
    """The summary and the per-trial table (energy of every run, change per halving)."""
    s = summary(rows)
    lines = [
        f"| engine | halved | trials | largest energy change | where | within {TOLERANCE_FRAC:.0%} "
        "| outcome changes |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in s.itertuples():
        lines.append(
            f"| {r.engine} | {r.halving} | {r.trials} | {r.max_abs_energy_change_frac:.2%} | "
            f"{r.worst} | {r.within_tolerance} | {r.outcome_changes} |"
        )
    base = rows.groupby("engine")["traction_substeps"].min().to_dict()  # the config's
    runs = rows[["engine", "dt_s", "traction_substeps"]].drop_duplicates()
    runs = runs.sort_values(["traction_substeps", "dt_s"], ascending=[True, False])
    heads = []
    for e, d, k in runs.itertuples(index=False):
        h = _run_label(float(d), int(k), int(base[e]))
        if h not in heads:
            heads.append(h)
    lines += [
        "",
        f"| engine | gait | height | seed | outcome | {' | '.join(heads)} | change per halving |",
        "|---|---|---|---|---|" + "---|" * len(heads) + "---|",
    ]
    keys = ["engine", "gait", "step_height_m", "seed"]
    c = compare(rows)
    for k, g in rows.groupby(keys, sort=True):
        cells = {}
        for r in g.itertuples():
            cells[_run_label(r.dt_s, int(r.traction_substeps), int(base[r.engine]))] = r
        top = g.sort_values("dt_s", ascending=False).iloc[0]
        outcome = "climbs" if bool(top["success"]) else str(top["failure_reason"])
        if top["gait"] == "transition" and bool(top["switched"]):
            outcome += f", to {top['switch_gait']}"
        es = " | ".join(f"{cells[h].energy_total_j:.2f}" if h in cells else "-" for h in heads)
        m = c[(c.engine == k[0]) & (c.gait == k[1]) & (c.step_height_m == k[2]) & (c.seed == k[3])]
        ch = [
            f"{r.label}: {r.energy_change_frac:+.2%}" + ("" if r.same_outcome else " (outcome!)")
            for r in m.itertuples()
        ]
        lines.append(
            f"| {k[0]} | {k[1]} | {k[2] / h_m:g}h | {k[3]} | {outcome} | {es} | {'; '.join(ch)} |"
        )
    return "\n".join(lines) + "\n"


def figure(rows: pd.DataFrame, out: Path, name: str = "timestep") -> list[Path]:
    """Energy change per halving, one panel per engine, one column per halving; the band
    is the 1 % tolerance."""
    c = compare(rows)
    engines = list(dict.fromkeys(c["engine"]))
    fig, axes = plt.subplots(
        1, len(engines), figsize=(COL_W_IN * 2, 2.6), sharey=True, squeeze=False
    )
    rng = np.random.default_rng(0)
    order = gait_order()
    offset = {g: 0.2 * (i - (len(order) - 1) / 2) for i, g in enumerate(order)}
    for ax, eng in zip(axes[0], engines, strict=True):
        g = c[c["engine"] == eng]
        labels = list(dict.fromkeys(g["label"]))
        pos = {lab: i for i, lab in enumerate(labels)}
        ax.axhspan(-100 * TOLERANCE_FRAC, 100 * TOLERANCE_FRAC, color="0.88", zorder=0)
        for gait in order:
            s = g[g["gait"] == gait]
            if s.empty:
                continue
            x = np.array([pos[lab] + offset[gait] for lab in s["label"]])
            x = x + 0.03 * rng.standard_normal(len(s))
            ax.scatter(
                x, 100 * s["energy_change_frac"], s=10, marker=gait_marker(gait), label=gait,
                alpha=0.8,
            )  # fmt: skip
        ax.set_xticks(range(len(labels)))
        ax.set_xticklabels([lab.replace(", ", "\n") for lab in labels])
        ax.set_xlim(-0.6, len(labels) - 0.4)
        ax.set_xlabel("halved")
        ax.set_title(eng)
    axes[0][0].set_ylabel("energy change (%)")
    axes[0][-1].legend(loc="best")
    return _save(fig, out, name)
