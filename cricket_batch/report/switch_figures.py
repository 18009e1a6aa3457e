"""Transition figures: the energy over time of a negotiation (like the paper's Figs. 11-13)
and the decision map of the transition study.

Every curve of an energy-over-time figure is the same quantity on the same clock: energy
and time since the start of the step negotiation (the moment the range sensor saw the face
close enough).  Rolling alone is drawn as that quantity too, from the switch on (its meter
minus the energy at the same instant: until the switch the two runs are the same
simulation, so it is E_Rw there).  Curves differ in colour, line style and marker.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..control.registry import REGISTRY, walking_gaits
from ..study.decision import STOP_MODE
from .style import COL_W_IN, GAIT_COLOR, _label, _save, plt

NO_MODE_COLOR = "#bbbbbb"


STOP_COLOR = "#222222"  # the stop mode (no mode climbs: stop where rolling stalled)


def mode_color(mode) -> str:
    """A mode's colour (its gait's), grey for none."""
    if mode == STOP_MODE:
        return STOP_COLOR
    return GAIT_COLOR[mode] if mode in REGISTRY else NO_MODE_COLOR


def _threshold_tex(name: str) -> str:
    """``T_wb`` -> ``$T_{wb}$`` (a threshold's name as the figures write it)."""
    head, _, sub = name.partition("_")
    return f"${head}_{{{sub}}}$" if sub else name


def mode_short(mode) -> str:
    """A mode's letter (its gait's ``short``), '-' for none."""
    if mode is None:
        return "-"
    if mode == STOP_MODE:
        return "S"
    return REGISTRY[mode].short if mode in REGISTRY else "?"


DECISION_SHORT = {  # written in a cell under the ratio ("none works": the grey triangle)
    "switched needlessly": "needless",
    "switched too late": "late",
    "should have switched": "should",
    "stopped needlessly": "stopped",
    "should have stopped": "stop!",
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


E_RW_STYLE = dict(color="#d62728", ls="-", lw=1.1, marker="o", ms=2.5)
E_RR_STYLE = dict(color="#2ca02c", ls="--", lw=1.1, marker="s", ms=2.5)
ALONE_STYLE = dict(color=GAIT_COLOR["rolling"], ls="-.", lw=1.2, marker="^", ms=3)
MARKS = 12  # markers per curve


def _every(n: int) -> int:
    return max(1, n // MARKS)


def _rolling_alone(ax, r, roll: pd.DataFrame | None, t0: float, ts: float | None):
    """Rolling alone, as energy since the negotiation started, from the switch on (until
    then it is E_Rw itself: the same simulation).  Returns its end (t, J) or None."""
    if roll is None or not len(roll) or ts is None:
        return None
    e0 = float(r.get("negotiation_start_energy_j", math.nan))
    if not math.isfinite(e0):
        e0 = float(np.interp(t0, roll.t_s, roll.energy_total_j))
    rm = roll.t_s >= t0 + ts
    tr, er = roll.t_s[rm] - t0, roll.energy_total_j[rm] - e0
    if not len(tr):
        return None
    ax.plot(tr, er, markevery=max(1, len(tr) // 4), **ALONE_STYLE)
    return float(tr.iloc[-1]), float(er.iloc[-1])


def _alone_outcome(r) -> str:
    fr = r.get("baseline_failure_reason")
    if _ok(r.get("baseline_success")):
        return "climbed"
    return fr if isinstance(fr, str) else "failed"


def draw_negotiation(ax, r, s: pd.DataFrame, roll: pd.DataFrame | None) -> None:
    """E_Rw, E_Rr, the thresholds, the switch, the preparation and the gait (shaded), and
    rolling alone after the switch, all as energy since the negotiation started, on
    ``ax``; one clock (time since the negotiation started) for the axis and the words."""
    t0 = negotiation_start(s)
    if not math.isfinite(t0):
        t0 = 0.0
    m = s.t_s >= t0
    t = s.t_s[m] - t0
    switched = _ok(r.get("switched"))
    ts = float(r.switch_time_s) - t0 if switched else None
    ax.plot(t, s.E_Rw_j[m], markevery=_every(len(t)), **E_RW_STYLE)
    ax.plot(t, s.E_Rr_j[m], markevery=_every(len(t)), **E_RR_STYLE)
    alone_end = _rolling_alone(ax, r, roll, t0, ts)
    if alone_end is not None:
        ax.plot(*alone_end, "X", color=ALONE_STYLE["color"], ms=5)
    lines = [  # each walking gait's threshold: (value J, its name, its colour)
        (float(r.get(g.threshold_column, math.nan)), _threshold_tex(g.threshold), g.color)
        for g in walking_gaits()
    ]
    for v, _, c in lines:
        if math.isfinite(v):
            ax.axhline(v, color=c, ls=":", lw=1.0)
    x_end = max([float(t.iloc[-1]) if len(t) else 1.0] + ([alone_end[0]] if alone_end else []))
    if switched:
        ax.axvline(ts, color="k", lw=0.8)
        prep = s[m & (s.phase == "prepare")]
        after = s[m & (s.t_s - t0 > ts)]
        g0 = ts
        if len(prep):
            p0, g0 = float(prep.t_s.iloc[0]) - t0, float(prep.t_s.iloc[-1]) - t0
            ax.axvspan(p0, g0, color=PREP_COLOR, alpha=0.45, lw=0)
        if len(after):
            ax.axvspan(g0, float(after.t_s.iloc[-1]) - t0, color=GAIT_SPAN_COLOR, alpha=0.18, lw=0)
    ax.set_xlabel(f"time since the negotiation started (s; it started {t0:.1f} s into the trial)")
    ax.set_ylabel("energy since the negotiation\nstarted (J)")
    ax.set_xlim(0, x_end * 1.02)
    tops = [v for v, _, _ in lines if math.isfinite(v)]
    hi = max([ax.get_ylim()[1], *(1.12 * v for v in tops)]) * 1.12
    ax.set_ylim(0, hi)
    box = {"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.85}
    for v, name, c in lines:
        if math.isfinite(v):
            ax.text(0.01 * x_end, v, f"{name} = {v:.0f} J", color=c, fontsize=6.5,
                    va="bottom", bbox=box)  # fmt: skip
    if switched:
        gait = str(r.switch_gait).replace("_", "-")
        right = ts > 0.6 * x_end
        ax.text(ts + (-0.01 if right else 0.01) * x_end, hi * 0.97,
                f"switch to {gait} at {ts:.1f} s", fontsize=6.5, va="top",
                ha="right" if right else "left", bbox=box)  # fmt: skip
    if alone_end is not None:  # its name above its end, kept inside the frame
        side = (
            "right"
            if alone_end[0] > 0.6 * x_end
            else "left"
            if alone_end[0] < 0.3 * x_end
            else "center"
        )
        ax.annotate(
            f"rolling alone: {_alone_outcome(r)}, {alone_end[1]:.0f} J",
            alone_end, xytext=(0, 8), textcoords="offset points", fontsize=6.5,
            color=ALONE_STYLE["color"], ha=side, va="bottom", bbox=box,
        )  # fmt: skip


def _legend_below(ax, switched: bool) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [
        Line2D([], [], label="$E_{Rw}$ whole robot (online)", **E_RW_STYLE),
        Line2D([], [], label="$E_{Rr}$ rear legs (online)", **E_RR_STYLE),
        Line2D([], [], color="k", ls=":", lw=1.0, label="thresholds from the table"),
    ]
    if switched:
        handles += [
            Line2D([], [], label="rolling alone (= $E_{Rw}$ until the switch)", **ALONE_STYLE),
            Patch(color=PREP_COLOR, alpha=0.45, label="preparation (backing up)"),
            Patch(color=GAIT_SPAN_COLOR, alpha=0.25, label="walking gait"),
        ]
    ax.legend(
        handles=handles,
        frameon=False,
        loc="upper center",
        bbox_to_anchor=(0.5, -0.22),
        ncol=2 if switched else 3,
        fontsize=6.5,
    )


def fig_negotiation(folder: Path, r, out: Path, name: str, wide: bool = False) -> list[Path]:
    s = _series(folder, r.trial_id)
    if s is None or "E_Rw_j" not in s:
        return []
    roll = _series(folder, r.get("baseline_trial_id"))
    w = 2 * COL_W_IN if wide else COL_W_IN * 1.3
    fig, ax = plt.subplots(figsize=(w, 3.0 if wide else 3.1))
    draw_negotiation(ax, r, s, roll)
    _legend_below(ax, _ok(r.get("switched")))
    status = "climbed" if _ok(r.success) else f"failed ({r.failure_reason})"
    short = {"world.ground_friction": "floor $\\mu$", "world.step_friction": "step $\\mu$"}
    terrain = "".join(
        f", {short.get(k, k.split('.')[-1])} {r[k]:g}"
        for k in r.index
        if k.startswith("world.") and r[k] == r[k]
    )
    e0 = float(r.get("negotiation_start_energy_j", math.nan))
    since = f"; {r.energy_total_j - e0:.0f} J since the negotiation" if math.isfinite(e0) else ""
    did = "kept rolling" if not _ok(r.get("switched")) else "switched"
    ax.set_title(
        f"Transition at {_label(r)}{terrain}, seed {r.seed}: {did}, {status}\n"
        f"whole trial {r.energy_total_j:.0f} J, {r.duration_s:.1f} s{since}"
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


AXIS_NAME = {
    "world.ground_friction": "floor friction $\\mu$",
    "world.step_friction": "step friction $\\mu$",
}


def axis_name(key: str | None) -> str:
    """A swept config key in words for an axis label (the key itself when unknown)."""
    if key is None:
        return ""
    return AXIS_NAME.get(key, key.split(".")[-1].replace("_", " "))


def _decision_cell(ax, r, x0: float, y0: float) -> None:
    """One condition's cell, filled with the colour of what the robot did (hatched white
    when it failed), its letter and the ratio; where the oracle's mode differs from the
    robot's, a corner in the oracle's colour with its letter."""
    from matplotlib.patches import Polygon, Rectangle

    robot = r.switch_gait if _ok(r.switched) else "rolling"
    # stopping is not a failed climb: the cell shows the decision, filled
    ok = _ok(r.success) or robot == STOP_MODE
    oracle = r.oracle_gait if isinstance(r.oracle_gait, str) else None
    ax.add_patch(
        Rectangle(
            (x0, y0), 1, 1,
            facecolor=mode_color(robot) if ok else "#ffffff",
            edgecolor=mode_color(robot), hatch=None if ok else "////", lw=0 if ok else 1.2,
        )
    )  # fmt: skip
    box = {"boxstyle": "round,pad=0.12", "fc": "white", "ec": "none", "alpha": 0.9}
    if oracle != robot or not ok:
        corner = [(x0, y0 + 1), (x0 + 0.45, y0 + 1), (x0, y0 + 0.55)]
        ax.add_patch(Polygon(corner, facecolor=mode_color(oracle), edgecolor="k", lw=0.6))
        ax.text(x0 + 0.04, y0 + 0.96, mode_short(oracle), fontsize=6, va="top")
    ax.add_patch(Rectangle((x0, y0), 1, 1, fill=False, edgecolor="white", lw=1.5))
    ax.text(x0 + 0.95, y0 + 0.06, mode_short(robot), fontsize=6.5, ha="right",
            va="bottom", bbox=box)  # fmt: skip
    ratio = r.get("energy_ratio_to_oracle", math.nan)
    txt = f"{ratio:.2f}" if ratio == ratio else "-"
    ax.text(x0 + 0.5, y0 + 0.55, txt, ha="center", va="center", fontsize=7.5, weight="bold",
            bbox=box)  # fmt: skip
    if r.decision in DECISION_SHORT:
        code = DECISION_SHORT[r.decision]
        ax.text(x0 + 0.5, y0 + 0.22, code, ha="center", va="center", fontsize=6, bbox=box)


def _decision_legend(ax, n_rows: int, stop: bool = False, fig=None) -> None:
    """The map's legend under ``ax`` (or, with ``fig``, at the figure's foot)."""
    from matplotlib.patches import Patch

    handles = [
        Patch(color=mode_color(m), label=f"{mode_short(m)} {m.replace('_', '-')}")
        for m in GAIT_COLOR
    ]
    if stop:
        handles.append(Patch(color=STOP_COLOR, label="S stop (no mode climbs)"))
    handles += [
        Patch(color=NO_MODE_COLOR, label="- no mode climbs alone"),
        Patch(facecolor="white", edgecolor="k", hatch="////", label="robot failed"),
    ]
    where = {"loc": "upper center", "ncol": 5, "fontsize": 7, "frameon": False}
    if fig is not None:
        fig.legend(handles=handles, bbox_to_anchor=(0.5, 0.0), **where)
        return
    ax.legend(handles=handles, bbox_to_anchor=(0.5, -0.14 if n_rows > 2 else -0.24), **where)


def decision_grid(ax, rows: pd.DataFrame, hs, seeds, row_of, labels, fontsize=7) -> None:
    """A decision map's cells on ``ax``: heights ``hs`` across (the ``seeds`` side by
    side), ``labels`` down; ``row_of[i]``: the row of ``rows``' i-th condition."""
    ns = len(seeds)
    for (_, r), y in zip(rows.iterrows(), row_of, strict=True):
        x0 = hs.index(round(r.step_height_h, 4)) * (ns + 0.4) + seeds.index(r.seed)
        _decision_cell(ax, r, x0, y)
    ax.set_xlim(-0.2, len(hs) * (ns + 0.4))
    ax.set_ylim(0, len(labels))
    ax.set_xticks([i * (ns + 0.4) + ns / 2 for i in range(len(hs))])
    ax.set_xticklabels([f"{h:g}h" for h in hs], fontsize=fontsize)
    ax.set_yticks([i + 0.5 for i in range(len(labels))])
    ax.set_yticklabels(labels, fontsize=fontsize)


def fig_decision_map(
    t: pd.DataFrame, out: Path, axis: str | None, name: str = "decision_map"
) -> list[Path]:
    """Height x terrain value, one cell per condition (seeds side by side): the cell is
    what the robot did, its corner the oracle's mode where that differs, the ratio
    written in."""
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
    fig, ax = plt.subplots(figsize=(2 * COL_W_IN, 1.3 + 0.75 * len(ys)))
    rows = t[t["_y"] == t["_y"]]
    labels = [f"{y:g}" for y in ys] if axis else [""]
    decision_grid(ax, rows, hs, seeds, [ys.index(y) for y in rows["_y"]], labels, fontsize=8)
    ax.set_ylabel(axis_name(axis), fontsize=8)
    seeds_txt = f"each cell a seed: {', '.join(str(s) for s in seeds)}, left to right; "
    ax.set_xlabel(
        f"step height ({seeds_txt if ns > 1 else ''}late = switched too late, should = "
        "should have switched, needless = switched needlessly)",
        fontsize=7,
    )
    ax.grid(False)
    ax.set_title(
        "Decision map: colour and letter = what the robot did; corner = the oracle (the\n"
        "cheapest mode that climbed alone) where it differs; number = robot's energy / "
        "oracle's",
        fontsize=8,
    )
    _decision_legend(ax, len(ys))
    return _save(fig, out, name)


def transition_figures(trans: Path, out: Path, config=None, prefix: str = "") -> dict:
    """The transition figures of a study folder: one per paper height (1h-3h) and per
    height where the robot switched (seed 0, the config's terrain), the real switch
    (Fig. 12-like) and the decision map.  ``transition_switched`` lists the per-height
    figures where the robot switched, but for the real switch's own (the gallery's)."""
    from ..model.config import load_config
    from .switch import axis_columns, default_terrain

    f = trans / "trials.parquet"
    none = {
        "transition": [],
        "transition_switched": [],
        "switch": [],
        "decision_map": [],
        "criteria": None,
    }
    if not f.is_file():
        return none
    t = pd.read_parquet(f)
    if not {"seed", "step_height_h", "switched", "trial_id"} <= set(t.columns):
        return none
    from ..study.decision import by_criterion

    cfg = load_config(config)
    groups = by_criterion(t)
    everyone, t = t, groups.get(cfg.transition.criterion, t)  # the paper's rule's rows
    axes = axis_columns(t, cfg)
    base = default_terrain(t, cfg)
    made, switched = [], []
    paper = base.step_height_h.round(6).isin([1.0, 2.0, 3.0])
    rows = base[(base.seed == 0) & (paper | base.switched.map(_ok))]
    sw = pick_switch(t)
    for _, r in rows.sort_values("step_height_m").iterrows():
        paths = fig_negotiation(trans, r, out, f"{prefix}transition_{_label(r)}")
        made += paths
        if _ok(r.switched) and (sw is None or r.trial_id != sw.trial_id):
            switched += paths  # (the switch figure shows that one wide)
    switch = (
        fig_negotiation(trans, sw, out, f"{prefix}transition_switch", wide=True)
        if sw is not None
        else []
    )
    dmap = fig_decision_map(t, out, axes[0] if axes else None, f"{prefix}decision_map")
    several = len(groups) > 1 and "decision" in everyone
    return {
        "transition": made,
        "transition_switched": switched,
        "switch": switch,
        "decision_map": dmap,
        "criteria": everyone if several else None,  # for the criteria figures (figures.py)
    }
