"""Transition figures: the energy over time of a negotiation (like the paper's Figs. 11-13)
and the decision map of the transition study.

Every curve of an energy-over-time figure is the same quantity: energy since the start of
the step negotiation (the moment the range sensor saw the face close enough).  Rolling
alone is drawn as that quantity too (its meter minus the energy at the same instant: the
two runs are the same simulation until the switch), and every curve is named at its end,
the labels spread so that none hides another.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..control.registry import REGISTRY, walking_gaits
from .style import COL_W_IN, GAIT_COLOR, _label, _save, plt

NO_MODE_COLOR = "#bbbbbb"


def mode_color(mode) -> str:
    """A mode's colour (its gait's), grey for none."""
    return GAIT_COLOR[mode] if mode in REGISTRY else NO_MODE_COLOR


def mode_short(mode) -> str:
    """A mode's letter (its gait's ``short``), '-' for none."""
    if mode is None:
        return "-"
    return REGISTRY[mode].short if mode in REGISTRY else "?"


DECISION_SHORT = {  # written in a cell under the ratio ("none works": the grey triangle)
    "switched needlessly": "needless",
    "switched too late": "late",
    "should have switched": "should",
}
PREP_COLOR = "#ffbf00"
GAIT_SPAN_COLOR = "#9467bd"


def _ok(v) -> bool:
    return bool(v) if v is not None and v is not pd.NA and v == v else False


def _series(folder: Path, tid) -> pd.DataFrame | None:
    if not isinstance(tid, str):
        return None
    for f in (folder / "series" / f"{tid}.parquet", folder / "alone" / "series" / f"{tid}.parquet"):
        if f.is_file():
            return pd.read_parquet(f)
    return None


def negotiation_start(s: pd.DataFrame) -> float:
    """Time the negotiation started: the last sample before ``E_Rw`` counts (NaN: never)."""
    if "E_Rw_j" not in s:
        return math.nan
    nz = np.flatnonzero(s.E_Rw_j.to_numpy() != 0)
    if not len(nz):
        return math.nan
    return float(s.t_s.iloc[max(nz[0] - 1, 0)])


def spread_labels(ys: list[float], min_gap: float) -> list[float]:
    """Label heights for curve ends at ``ys``: each at its curve, pushed up just enough to
    stay ``min_gap`` above the label below it (the order of the curves is kept)."""
    out = list(map(float, ys))
    last = -math.inf
    for i in np.argsort(ys, kind="stable"):
        out[i] = max(out[i], last + min_gap)
        last = out[i]
    return out


def _end_labels(ax, curves: list[tuple[float, float, str, str]], x_pad: float) -> None:
    """Name each curve ``(x_end, y_end, text, colour)`` at its end, spread apart."""
    if not curves:
        return
    lo, hi = ax.get_ylim()
    gap = 0.07 * (hi - lo)
    ys = spread_labels([c[1] for c in curves], gap)
    for (x, y, text, color), yl in zip(curves, ys, strict=True):
        ax.annotate(
            text,
            (x, y),
            xytext=(x + x_pad, yl),
            textcoords="data",
            fontsize=6.5,
            color=color,
            va="center",
            ha="left",
            bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.85},
            arrowprops={"arrowstyle": "-", "color": color, "lw": 0.5, "alpha": 0.7},
        )


def draw_negotiation(ax, r, s: pd.DataFrame, roll: pd.DataFrame | None) -> None:
    """E_Rw, E_Rr, the thresholds, the switch, the preparation and the gait (shaded), and
    rolling alone, all as energy since the start of the negotiation, on ``ax``."""
    t0 = negotiation_start(s)
    if not math.isfinite(t0):
        t0 = 0.0
    m = s.t_s >= t0
    t = s.t_s[m] - t0
    curves = []
    # rolling alone first (underneath, wide and light: it coincides with E_Rw until the
    # switch, because both runs are the same simulation until then)
    if roll is not None and len(roll):
        e0 = float(r.get("negotiation_start_energy_j", math.nan))
        if not math.isfinite(e0):
            e0 = float(np.interp(t0, roll.t_s, roll.energy_total_j))
        rm = roll.t_s >= t0
        tr, er = roll.t_s[rm] - t0, roll.energy_total_j[rm] - e0
        ax.plot(tr, er, color=GAIT_COLOR["rolling"], lw=3.2, alpha=0.35, solid_capstyle="butt")
        fr = r.get("baseline_failure_reason")
        outcome = (
            "climbed"
            if _ok(r.get("baseline_success"))
            else (fr if isinstance(fr, str) else "failed")
        )
        if len(tr):
            ax.plot(tr.iloc[-1], er.iloc[-1], "o", color=GAIT_COLOR["rolling"], ms=3)
            curves.append(
                (
                    float(tr.iloc[-1]),
                    float(er.iloc[-1]),
                    f"rolling alone ({outcome}) {er.iloc[-1]:.0f} J",
                    GAIT_COLOR["rolling"],
                )
            )
    ax.plot(t, s.E_Rw_j[m], color="#d62728", lw=1.0)
    ax.plot(t, s.E_Rr_j[m], color="#2ca02c", lw=1.0)
    if len(t):
        curves.append((float(t.iloc[-1]), float(s.E_Rw_j[m].iloc[-1]), "$E_{Rw}$", "#d62728"))
        curves.append((float(t.iloc[-1]), float(s.E_Rr_j[m].iloc[-1]), "$E_{Rr}$", "#2ca02c"))
    for g in walking_gaits():  # each gait's threshold, in its colour
        th = float(r.get(g.threshold_column, math.nan))
        if math.isfinite(th):
            ax.axhline(th, color=g.color, ls="--", lw=0.8)
    # phases after the switch: the preparation, then the gait
    if _ok(r.get("switched")):
        ts = float(r.switch_time_s) - t0
        ax.axvline(ts, color="k", lw=0.8)
        prep = s[m & (s.phase == "prepare")]
        after = s[m & (s.t_s - t0 > ts)]
        if len(prep):
            p0, p1 = float(prep.t_s.iloc[0]) - t0, float(prep.t_s.iloc[-1]) - t0
            ax.axvspan(p0, p1, color=PREP_COLOR, alpha=0.25, lw=0)
        if len(after):
            g0 = p1 if len(prep) else ts
            ax.axvspan(g0, float(after.t_s.iloc[-1]) - t0, color=GAIT_SPAN_COLOR, alpha=0.08, lw=0)
    ax.set_xlabel("time since the negotiation started (s)")
    ax.set_ylabel("energy since the negotiation started (J)")
    ax.set_xlim(left=0)
    ax.set_ylim(0, ax.get_ylim()[1] * 1.1)  # room above the top line for its name
    lo, hi = ax.get_ylim()
    # threshold names at the left, just above their lines (inside, never under a legend)
    for g in walking_gaits():
        v, c = float(r.get(g.threshold_column, math.nan)), g.color
        sub = g.threshold.split("_", 1)[-1]
        name = f"$T_{{{sub}}}$" if g.threshold.startswith("T_") else g.threshold
        if math.isfinite(v):
            ax.text(0.3, v + 0.015 * (hi - lo), f"{name} = {v:.0f} J", color=c, fontsize=6.5)
    if _ok(r.get("switched")):
        gait = str(r.switch_gait).replace("_", "-")
        ax.text(
            ts,
            hi * 0.97,
            f" switch to {gait}\n ({r.switch_time_s:.1f} s into the trial)",
            fontsize=6.5,
            va="top",
        )
    x_end = max(c[0] for c in curves) if curves else 1.0
    ax.set_xlim(0, x_end * 1.32 + 0.5)
    _end_labels(ax, curves, x_pad=0.03 * x_end + 0.1)


def _legend_below(ax, switched: bool) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Line2D([], [], color="#d62728", lw=1.0, label="$E_{Rw}$ whole robot (online)"),
        Line2D([], [], color="#2ca02c", lw=1.0, label="$E_{Rr}$ rear legs (online)"),
        Line2D([], [], color="k", ls="--", lw=0.8, label="thresholds from the table"),
        Line2D([], [], color=GAIT_COLOR["rolling"], lw=3.2, alpha=0.35, label="rolling alone"),
    ]
    if switched:
        handles += [
            Patch(color=PREP_COLOR, alpha=0.25, label="preparation (backing up)"),
            Patch(color=GAIT_SPAN_COLOR, alpha=0.15, label="walking gait"),
        ]
    ax.legend(
        handles=handles,
        frameon=False,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.2),
        ncol=2,
        fontsize=6.5,
    )


def fig_negotiation(folder: Path, r, out: Path, name: str, wide: bool = False) -> list[Path]:
    s = _series(folder, r.trial_id)
    if s is None or "E_Rw_j" not in s:
        return []
    roll = _series(folder, r.get("baseline_trial_id"))
    w = 2 * COL_W_IN if wide else COL_W_IN
    fig, ax = plt.subplots(figsize=(w, 2.9 if wide else 2.6))
    draw_negotiation(ax, r, s, roll)
    _legend_below(ax, _ok(r.get("switched")))
    status = "climbed" if _ok(r.success) else f"failed ({r.failure_reason})"
    short = {"world.ground_friction": "floor $\\mu$", "world.step_friction": "step $\\mu$"}
    terrain = "".join(
        f", {short.get(k, k.split('.')[-1])} {r[k]:g}"
        for k in r.index
        if k.startswith("world.") and r[k] == r[k]
    )
    ax.set_title(
        f"Transition at {_label(r)}{terrain}, seed {r.seed}: {status}, "
        f"{r.energy_total_j:.0f} J, {r.duration_s:.1f} s"
    )
    return _save(fig, out, name)


def pick_switch(t: pd.DataFrame) -> pd.Series | None:
    """The real switch to show: a climb after a switch, seed 0 first, then the lowest
    energy ratio to the oracle, then the lowest step."""
    sw = t[t.switched.map(_ok) & t.success.map(_ok)]
    if not len(sw):
        return None
    key = sw.assign(_s=sw.seed != 0, _r=sw.get("energy_ratio_to_oracle", 0).fillna(99))
    return key.sort_values(["_s", "_r", "step_height_m"]).iloc[0]


def _decision_cell(ax, r, x0: float, y0: float) -> None:
    """One condition's cell: the oracle's mode (upper-left triangle), the robot's (lower
    right, hatched when it failed), their letters, the ratio and a decision code."""
    from matplotlib.patches import Polygon, Rectangle

    robot = r.switch_gait if _ok(r.switched) else "rolling"
    robot_c = mode_color(robot) if _ok(r.success) else "#ffffff"
    oracle = r.oracle_gait if isinstance(r.oracle_gait, str) else None
    upper = [(x0, y0), (x0, y0 + 1), (x0 + 1, y0 + 1)]
    ax.add_patch(Polygon(upper, color=mode_color(oracle), alpha=0.55, lw=0))
    ax.add_patch(
        Polygon(
            [(x0, y0), (x0 + 1, y0), (x0 + 1, y0 + 1)],
            facecolor=robot_c,
            edgecolor=mode_color(robot),
            alpha=0.9,
            lw=1.2 if not _ok(r.success) else 0,
            hatch=None if _ok(r.success) else "////",
        )
    )
    ax.add_patch(Rectangle((x0, y0), 1, 1, fill=False, edgecolor="white", lw=1.5))
    ax.text(x0 + 0.06, y0 + 0.9, mode_short(oracle), fontsize=5, va="top")
    ax.text(x0 + 0.94, y0 + 0.08, mode_short(robot), fontsize=5, ha="right", va="bottom")
    ratio = r.get("energy_ratio_to_oracle", math.nan)
    txt = f"{ratio:.2f}" if ratio == ratio else "-"
    ax.text(x0 + 0.5, y0 + 0.5, txt, ha="center", va="center", fontsize=6, weight="bold")
    if r.decision in DECISION_SHORT:
        code = DECISION_SHORT[r.decision]
        ax.text(x0 + 0.5, y0 + 0.3, code, ha="center", va="center", fontsize=4.5)


def _decision_legend(ax, n_rows: int) -> None:
    from matplotlib.patches import Patch

    handles = [
        Patch(color=mode_color(m), alpha=0.8, label=f"{mode_short(m)} {m.replace('_', '-')}")
        for m in GAIT_COLOR
    ]
    handles += [
        Patch(color=NO_MODE_COLOR, alpha=0.6, label="no mode climbs alone"),
        Patch(facecolor="white", edgecolor="k", hatch="////", label="robot failed"),
    ]
    ax.legend(
        handles=handles,
        frameon=False,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.3 if n_rows > 2 else -0.5),
        ncol=5,
        fontsize=6.5,
    )


def fig_decision_map(t: pd.DataFrame, out: Path, axis: str | None) -> list[Path]:
    """Height x terrain value, one cell per condition (seeds side by side): the upper-left
    triangle is the oracle's mode, the lower-right the robot's, the ratio written in."""
    if t is None or not len(t) or "decision" not in t:
        return []
    t = t.copy()
    if axis is None or axis not in t:
        axis = None
        t["_y"] = 0.0
    else:
        t["_y"] = t[axis]
    hs = sorted(t.step_height_h.round(4).unique())
    ys = sorted(t["_y"].dropna().unique())
    seeds = sorted(t.seed.unique())
    ns = len(seeds)
    fig, ax = plt.subplots(figsize=(2 * COL_W_IN, 0.75 + 0.62 * len(ys)))
    for _, r in t.iterrows():
        x0 = hs.index(round(r.step_height_h, 4)) * (ns + 0.4) + seeds.index(r.seed)
        _decision_cell(ax, r, x0, ys.index(r._y))
    ax.set_xlim(-0.2, len(hs) * (ns + 0.4))
    ax.set_ylim(0, len(ys))
    ax.set_xticks([i * (ns + 0.4) + ns / 2 for i in range(len(hs))])
    ax.set_xticklabels([f"{h:g}h" for h in hs])
    ax.set_yticks([i + 0.5 for i in range(len(ys))])
    ax.set_yticklabels([f"{y:g}" for y in ys] if axis else [""])
    ax.set_ylabel(axis or "")
    ax.set_xlabel(
        f"step height (each cell: seeds {', '.join(str(s) for s in seeds)}, left to right)\n"
        "under the number, a decision other than right: late = switched too late, "
        "should = should have switched, needless = switched needlessly",
        fontsize=7,
    )
    ax.grid(False)
    ax.set_title(
        "Decision map. Upper-left triangle: the oracle (cheapest mode that climbed alone);\n"
        "lower-right: what the robot did (R rolling, W whole-body, B rear-body); "
        "number: the robot's energy / the oracle's",
        fontsize=7,
    )
    _decision_legend(ax, len(ys))
    return _save(fig, out, "decision_map")


def transition_figures(trans: Path, out: Path, config=None) -> dict[str, list[Path]]:
    """The transition figures of a study folder: one per paper height (seed 0, the
    config's terrain), the real switch (Fig. 12-like) and the decision map."""
    from ..model.config import load_config
    from .switch import axis_columns, default_terrain

    f = trans / "trials.parquet"
    if not f.is_file():
        return {"transition": [], "switch": [], "decision_map": []}
    t = pd.read_parquet(f)
    cfg = load_config(config)
    axes = axis_columns(t, cfg)
    base = default_terrain(t, cfg)
    made = []
    rows = base[(base.seed == 0) & base.step_height_h.round(6).isin([1.0, 2.0, 3.0])]
    for _, r in rows.sort_values("step_height_m").iterrows():
        made += fig_negotiation(trans, r, out, f"transition_{_label(r)}")
    sw = pick_switch(t)
    switch = (
        fig_negotiation(trans, sw, out, "transition_switch", wide=True) if sw is not None else []
    )
    dmap = fig_decision_map(t, out, axes[0] if axes else None)
    return {"transition": made, "switch": switch, "decision_map": dmap}
