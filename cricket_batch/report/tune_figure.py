"""The figure of a tuning: energy per evaluation, the best-so-far, the config's own."""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numpy as np
import pandas as pd

from .style import COL_W_IN, plt


def energy_per_evaluation(evals: pd.DataFrame, path: Path, threshold: str) -> Path:
    """Feasible evaluations as dots (their mean energy), infeasible ones as crosses on the
    top edge, the best feasible so far as a step line, evaluation 0 (the config's own) as
    a dashed line.  Written atomically (PNG)."""
    ev = evals.sort_values("evaluation")
    n = ev["evaluation"].to_numpy()
    e = ev["energy_mean_j"].to_numpy(dtype=float)
    ok = ev["feasible"].to_numpy(dtype=bool)
    fig, ax = plt.subplots(figsize=(COL_W_IN * 1.6, COL_W_IN))
    top = float(np.nanmax(e[ok])) * 1.15 if ok.any() else 1.0
    bottom = float(np.nanmin(e[ok])) * 0.9 if ok.any() else 0.0
    ax.scatter(n[ok], e[ok], s=10, color="#2ca02c", label="climbed, margin kept", zorder=3)
    if (~ok).any():
        ax.scatter(
            n[~ok], np.full((~ok).sum(), top), marker="x", s=12, color="#d62728",
            label="failed or short of margin (penalised)", clip_on=False, zorder=3,
        )  # fmt: skip
    best = np.minimum.accumulate(np.where(ok, e, np.inf))
    shown = np.isfinite(best)
    if shown.any():
        ax.step(n[shown], best[shown], where="post", color="k", lw=1.0, label="best so far")
    ref = ev.iloc[0]
    if bool(ref["feasible"]) and math.isfinite(float(ref["energy_mean_j"])):
        ax.axhline(float(ref["energy_mean_j"]), ls="--", color="0.5", lw=0.8,
                   label="the config's own")  # fmt: skip
    ax.set_ylim(bottom, top * 1.02)
    ax.set_xlabel("evaluation")
    ax.set_ylabel(f"{threshold} energy (J), mean over heights and seeds")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, frameon=False)
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, format="png", bbox_inches="tight")
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        Path(tmp).unlink(missing_ok=True)
    return path
