"""The report's "Tuned gaits" section and its figure (``cricket tuned``): the tuned gaits
beside the hand-tuned ones, from the rows of :mod:`cricket_batch.study.tuned`."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from ..control.registry import REGISTRY, WALKING
from ..model.config import height_label
from ..study.tune import energy_column
from ..study.tuned import NAMES, TunedRows
from . import sections
from .style import COL_W_IN, GAIT_COLOR, _save, plt

SECTION = "## Tuned gaits"
PAPER_HEIGHTS_H = (1.0, 2.0, 3.0)
LABEL = {"hand": "hand-tuned", "tuned": "tuned"}
MARGIN_M = 0.015  # the least measured margin a climb is reported against (m)


def _h(rows: pd.DataFrame) -> pd.Series:
    return rows["step_height_h"].astype(float).round(6)


def _ok(rows: pd.DataFrame) -> pd.Series:
    return rows["success"].map(lambda v: v is True or v == 1 or v == 1.0)


def untuned(rows: TunedRows, gait: str) -> bool:
    """Whether the two configs ran gait ``gait`` alike (every grid energy the same: the
    tuned config leaves that gait as it was)."""
    a, b = (rows.sweep[n] for n in NAMES)
    key = ["step_height_h", "seed"]
    ea = a[a.gait == gait].set_index(key)["energy_total_j"].sort_index()
    eb = b[b.gait == gait].set_index(key)["energy_total_j"].sort_index()
    return len(ea) > 0 and ea.index.equals(eb.index) and bool((ea.values == eb.values).all())


def energy_table(rows: TunedRows, heights_h=PAPER_HEIGHTS_H) -> pd.DataFrame:
    """Per walking gait and height: each config's mean threshold energy (T_wb: the whole
    trial; T_rb: the gait phase) over the seeds that climbed, the change, the durations."""
    out = []
    for gait in WALKING:
        thr, col = energy_column(gait)
        for k in heights_h:
            rec = {"gait": gait, "threshold": thr, "step_height_h": k}
            for name in NAMES:
                t = rows.sweep[name]
                g = t[(t.gait == gait) & (_h(t) == round(k, 6))]
                ok = g[_ok(g)]
                rec[f"{name}_j"] = float(ok[col].mean()) if len(ok) else math.nan
                rec[f"{name}_s"] = float(ok["duration_s"].mean()) if len(ok) else math.nan
                rec[f"{name}_n"] = f"{len(ok)}/{len(g)}"
            rec["change_frac"] = rec["tuned_j"] / rec["hand_j"] - 1.0
            rec["untuned"] = untuned(rows, gait)
            if any(rec[f"{n}_n"] != "0/0" for n in NAMES):
                out.append(rec)
    return pd.DataFrame(out)


def grid_table(rows: TunedRows, margin_m: float) -> pd.DataFrame:
    """Per walking gait and config, over the whole grid: climbed, the least measured
    margin, the heights that failed or kept less than ``margin_m``."""
    out = []
    for gait in WALKING:
        for name in NAMES:
            t = rows.sweep[name]
            g = t[t.gait == gait]
            ok = _ok(g)
            m = g["stability_margin_min_m"].astype(float)
            short = sorted(set(_h(g[~ok | (m < margin_m)])))
            out.append(
                {
                    "gait": gait, "config": name, "climbed": int(ok.sum()), "trials": len(g),
                    "margin_min_m": float(m[ok].min()) if ok.any() else math.nan,
                    "short_h": short, "heights": len(set(_h(g))), "seeds": g.seed.nunique(),
                }
            )  # fmt: skip
    return pd.DataFrame(out)


def _decision_cell(g: pd.DataFrame) -> str:
    """One height's transitions: what the robot did, and how it went."""
    if g.empty:
        return "-"
    sw = g[g.switched.astype(bool)]
    parts = []
    if len(sw) < len(g):
        parts.append(f"rolled {len(g) - len(sw)}")
    for gait, s in sw.groupby("switch_gait"):
        parts.append(f"{REGISTRY[gait].short} {len(s)}")
    climbed = int(_ok(g).sum())
    r = g["energy_ratio_to_oracle"].astype(float)
    ratio = f", {r.mean():.2f}x" if r.notna().any() else ""
    return f"{', '.join(parts)}; {climbed}/{len(g)} up{ratio}"


def transition_table(rows: TunedRows) -> pd.DataFrame:
    """Per height: each config's transitions with its own table (what it did, climbed,
    mean ratio to the oracle), and the rear legs' rolling energy beside T_rb."""
    out = []
    hs = sorted(set().union(*(set(_h(t)) for t in rows.transition.values())))
    for k in hs:
        rec = {"step_height_h": k}
        for name in NAMES:
            t = rows.transition[name]
            g = t[(t.gait == "transition") & (_h(t) == k)]
            rec[name] = _decision_cell(g)
            rec[f"{name}_T_rb_j"] = float(g["T_rb_j"].astype(float).mean()) if len(g) else math.nan
            rec[f"{name}_E_Rr_j"] = (
                float(g["E_Rr_final_j"].astype(float).mean()) if len(g) else math.nan
            )
        out.append(rec)
    return pd.DataFrame(out)


def _seeds(n: int) -> str:
    return "seed 0" if n == 1 else f"seeds 0-{n - 1}"


def _grid_text(hs: list[float]) -> str:
    """The grid's heights in words: ``0.5h-4.5h every 0.25h``, or their list."""
    steps = {round(b - a, 6) for a, b in zip(hs, hs[1:], strict=False)}
    if len(hs) > 2 and len(steps) == 1:
        return f"{hs[0]:g}h-{hs[-1]:g}h every {steps.pop():g}h"
    return ", ".join(f"{k:g}h" for k in hs)


def _f(v, spec=".1f") -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else format(v, spec)


def _energy_lines(e: pd.DataFrame, seeds: int) -> list[str]:
    out = [
        "| gait (threshold) | height | hand-tuned (J) | tuned (J) | change | climbed, "
        "hand / tuned | duration, hand / tuned (s) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in e.itertuples():
        label = REGISTRY[r.gait].label.removesuffix(" gait")
        out.append(
            f"| {label} ({r.threshold}){' (not tuned)' if r.untuned else ''} | "
            f"{r.step_height_h:g}h | {_f(r.hand_j)} | "
            f"{_f(r.tuned_j)} | {_f(100 * r.change_frac, '+.0f')} % | {r.hand_n} / "
            f"{r.tuned_n} | {_f(r.hand_s)} / {_f(r.tuned_s)} |"
        )
    out += ["", f"Means over the seeds that climbed (of {_seeds(seeds)})."]
    return out


def _grid_lines(g: pd.DataFrame, h_m: float, margin_m: float) -> list[str]:
    out = [
        f"| gait | config | climbed | least measured margin | failed or below "
        f"{100 * margin_m:.1f} cm |",
        "|---|---|---|---|---|",
    ]
    for r in g.itertuples():
        label = REGISTRY[r.gait].label.removesuffix(" gait")
        short = ", ".join(height_label(k * h_m, h_m) for k in r.short_h) or "none"
        out.append(
            f"| {label} | {LABEL[r.config]} | {r.climbed}/{r.trials} | "
            f"{_f(100 * r.margin_min_m, '+.1f')} cm | {short} |"
        )
    return out


def _mujoco_lines(rows: TunedRows) -> list[str]:
    out = ["| gait | height | hand-tuned (J) | tuned (J) |", "|---|---|---|---|"]
    for gait in WALKING:
        _, col = energy_column(gait)
        label = REGISTRY[gait].label.removesuffix(" gait")
        hs = sorted(set(_h(rows.mujoco["tuned"])))
        for k in hs:
            cells = []
            for name in NAMES:
                t = rows.mujoco[name]
                g = t[(t.gait == gait) & (_h(t) == k)]
                if g.empty:
                    cells.append("-")
                elif _ok(g).all():
                    cells.append(_f(float(g[col].mean())))
                else:
                    cells.append(f"failed ({', '.join(map(str, g.failure_reason))})")
            out.append(f"| {label} | {k:g}h | {cells[0]} | {cells[1]} |")
    return out


def _transition_lines(t: pd.DataFrame, seeds: int) -> list[str]:
    out = [
        "| height | hand-tuned table | T_rb / E_Rr (J) | tuned table | T_rb / E_Rr (J) |",
        "|---|---|---|---|---|",
    ]
    for r in t.itertuples():
        out.append(
            f"| {r.step_height_h:g}h | {r.hand} | {_f(r.hand_T_rb_j)} / {_f(r.hand_E_Rr_j)} | "
            f"{r.tuned} | {_f(r.tuned_T_rb_j)} / {_f(r.tuned_E_Rr_j)} |"
        )
    shorts = ", ".join(f"{REGISTRY[g].short}: {REGISTRY[g].label}" for g in WALKING)
    out += [
        "",
        f"{_seeds(seeds).capitalize()} at each height, each config with the table built from "
        f"its own grid. A cell: what the robot did (rolled through, or switched to {shorts}), how "
        "many climbed, and the mean energy over the oracle's (the cheapest mode that "
        "climbed alone). T_rb: the rear-body threshold at the perceived height; E_Rr: what "
        "the rear legs had spent rolling when the trial ended or switched (means).",
    ]
    return out


def section(rows: TunedRows, h_m: float, margin_m: float, figure: str | None) -> list[str]:
    """The "Tuned gaits" section (lines)."""
    e = energy_table(rows)
    g = grid_table(rows, margin_m)
    seeds = int(g.seeds.max())
    t = transition_table(rows)
    tseeds = int(rows.transition["tuned"].seed.nunique())
    hs = sorted(set(_h(rows.sweep["tuned"])))
    out = [
        "",
        SECTION,
        "",
        "The climbing gaits tuned for energy by `cricket tune` (`configs/tuned.toml`, each "
        "gait's own section, the commands in its comment) beside the hand-tuned default, "
        "PyBullet, the same physics. Written by `make tuned`.",
        "",
        "### Energy at the paper's heights",
        "",
        *_energy_lines(e, seeds),
        "",
        f"### Over the grid ({_grid_text(hs)}, {_seeds(seeds)})",
        "",
        *_grid_lines(g, h_m, margin_m),
        "",
        "### The same configs on MuJoCo (seed 0)",
        "",
        *_mujoco_lines(rows),
        "",
        "### The transition with each table (default floor)",
        "",
        *_transition_lines(t, tseeds),
    ]
    if figure:
        out += ["", f"![Tuned gaits]({figure})"]
    return out


def results_section(results: Path, h_m: float, report_path: Path | None) -> list[str]:
    """The section from ``results/tuned`` (``make tuned``), its figure the gallery's copy
    beside the report; without that study, the section the report already has (or
    none)."""
    import os

    from ..study.tuned import read_tuned

    folder = Path(results) / "tuned"
    try:
        rows = read_tuned(folder)
    except (OSError, ValueError):
        rows = None
    if rows is None:
        if report_path is not None and Path(report_path).is_file():
            return existing_section(Path(report_path).read_text(errors="replace")) or []
        return []
    fig = None
    if report_path is not None:
        p = Path(report_path).parent / "gallery" / "tuned_gaits.png"
        if p.is_file():
            fig = os.path.relpath(p, Path(report_path).parent)
    return section(rows, h_m, MARGIN_M, fig)


def existing_section(text: str) -> list[str] | None:
    return sections.existing(text, SECTION)


def splice(text: str, lines: list[str]) -> str:
    return sections.splice(text, lines, SECTION)


def figure(
    rows: TunedRows, out: Path, name: str = "tuned_gaits", margin_m: float = MARGIN_M
) -> list[Path]:
    """Threshold energy and least measured margin per height, each walking gait, hand-
    tuned (dashed) beside tuned (solid; one line for a gait the tuned config leaves as it
    was); mean over seeds with the range as a band; the margin asked for dotted."""
    fig, axes = plt.subplots(2, 1, figsize=(COL_W_IN, 3.9), sharex=True)
    for gait in WALKING:
        thr, col = energy_column(gait)
        for cname, ls in zip(NAMES, ("--", "-"), strict=True):
            if cname == "tuned" and untuned(rows, gait):
                continue  # the same gait in both configs: one line
            t = rows.sweep[cname]
            g = t[t.gait == gait].assign(h=_h(t[t.gait == gait]))
            ok = g[_ok(g)]
            e = ok.groupby("h")[col].agg(["mean", "min", "max"])
            m = g.groupby("h")["stability_margin_min_m"].min() * 100
            who = "hand-tuned = tuned" if untuned(rows, gait) else LABEL[cname]
            label = f"{REGISTRY[gait].label.removesuffix(' gait')} ({thr}), {who}"
            c = GAIT_COLOR[gait]
            axes[0].plot(e.index, e["mean"], ls=ls, color=c, lw=1.1, label=label)
            axes[0].fill_between(e.index, e["min"], e["max"], color=c, alpha=0.12, lw=0)
            axes[1].plot(m.index, m.values, ls=ls, color=c, lw=1.0, marker=".", ms=3)
    axes[0].set_ylabel("threshold energy (J)")
    axes[0].legend(loc="upper left", ncol=1, frameon=False)
    axes[0].set_ylim(bottom=0)
    axes[1].axhline(0, color="k", lw=0.6)
    axes[1].axhline(100 * margin_m, color="0.4", lw=0.6, ls=":")
    axes[1].set_ylabel("least measured\nmargin (cm)")
    axes[1].set_xlabel("step height (h)")
    xs = np.arange(0, 5)
    axes[1].set_xticks(xs)
    fig.suptitle("Climbing gaits tuned for energy beside the hand-tuned ones", fontsize=8)
    fig.tight_layout()
    return _save(fig, Path(out), name)
