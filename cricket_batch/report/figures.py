"""Figures from result files: the paper's Figs. 9-13 and more (PNG and PDF).

``make_figures(results_dir, out_dir)`` reads what ``cricket reproduce`` wrote:
``RESULTS/paper`` and ``RESULTS/dense`` (sweeps), ``RESULTS/table.parquet`` and
``RESULTS/transition``; a figure whose inputs are missing is skipped and reported.
Sized for a paper's column (3.5 in wide), 8 pt text.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from ..control.registry import REGISTRY, walking_gaits
from ..study.layout import (
    DENSE,
    PAPER,
    ROWS,
    SERIES,
    THRESHOLD_TABLE,
    TRANSITION,
    TRIALS,
)
from .style import COL_W_IN, GAIT_COLOR, GAIT_LABEL, _label, _save, matplotlib, plt  # noqa: F401


def _read(f: Path) -> pd.DataFrame | None:
    """A Parquet file, or None when it is missing or damaged (a figure is then skipped or
    drawn without it, never a traceback)."""
    try:
        return pd.read_parquet(f) if f.is_file() else None
    except Exception:  # noqa: BLE001 - empty, garbled, truncated: not drawable
        return None


def _trials(folder: Path) -> pd.DataFrame | None:
    """A folder's trials: its trials.parquet, else (a sweep stopped before writing it)
    the row files that read."""
    t = _read(folder / TRIALS)
    if t is None and (folder / ROWS).is_dir():
        rows = [_read(p) for p in sorted((folder / ROWS).glob("*.parquet"))]
        rows = [r for r in rows if r is not None and len(r) == 1]
        t = pd.concat(rows, ignore_index=True) if rows else None
    need = {"trial_id", "gait", "step_height_m", "seed", "success"}
    return t if t is not None and need <= set(t.columns) else None


def _series(folder: Path, trial_id: str) -> pd.DataFrame | None:
    s = _read(folder / SERIES / f"{trial_id}.parquet")
    return s if s is not None and {"t_s", "energy_total_j"} <= set(s.columns) else None


LINESTYLES = ("-", "--", "-.", (0, (1, 1)))
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")  # a line is told apart without colour


def fig_gait_energy(
    sweep: Path, gait: str, out: Path, name: str, title: str, gait_phase=False, seed: int = 0
):
    """Cumulative energy over time of one gait, one line per height, of one seed (named in
    the title).  Heights get distinct colours (tab10), line styles and markers; a failed
    trial ends in a cross and names its reason."""
    t = _trials(sweep)
    if t is None:
        return []
    rows = t[(t.gait == gait) & (t.seed == seed)].sort_values("step_height_m")
    if rows.empty:
        return []
    fig, ax = plt.subplots(figsize=(COL_W_IN, 2.4))
    cmap = plt.get_cmap("tab10")
    drawn = 0
    for i, (_, r) in enumerate(rows.iterrows()):
        s = _series(sweep, r.trial_id)
        if s is None:
            continue
        drawn += 1
        e = s["energy_total_j"].to_numpy()
        tt = s["t_s"].to_numpy()
        if gait_phase and "gait_phase" in s:
            m = s["gait_phase"].astype(bool).to_numpy()
            if m.any():
                e = e - e[m.argmax()]
                tt = tt - tt[m.argmax()]
                e, tt = e[m], tt[m]
        ok = bool(r.success)
        lab = f"{_label(r)}" + ("" if ok else f" (failed: {r.failure_reason})")
        c = cmap(i % 10)
        ls = LINESTYLES[(i // len(MARKERS) + i) % len(LINESTYLES)]
        mk = MARKERS[i % len(MARKERS)]  # (marker, line style) differ for any two heights
        ax.plot(tt, e, linestyle=ls, color=c, label=lab, lw=1.2, marker=mk, ms=3,
                markevery=max(1, len(tt) // 8))  # fmt: skip
        if not ok and len(tt):
            ax.plot(tt[-1], e[-1], "x", color="k", ms=6, mew=1.5)
    if not drawn:  # no series files: no figure (reported as skipped)
        plt.close(fig)
        return []
    ax.set_xlabel("time (s)")
    ax.set_ylabel("cumulative energy (J)" + (", gait phase" if gait_phase else ", whole trial"))
    ax.set_title(f"{title} (seed {seed})")
    if drawn > 5:  # many heights: the legend beside the plot, not over the lines
        ax.legend(
            title="step height",
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            frameon=False,
            fontsize=6.5,
        )
    else:
        ax.legend(title="step height", loc="upper left", frameon=False)
    return _save(fig, out, name)


def table_style(gait: str) -> dict:
    """A gait's marker and line style in the table figure (its registry entry's ``plot``:
    colour, line style and marker tell the gaits apart)."""
    plot = dict(REGISTRY[gait].plot) if gait in REGISTRY else {}
    return {"marker": plot.get("marker", "o"), "ls": plot.get("ls", "-")}


def table_energy(gait: str) -> tuple[str, str, str]:
    """What the table figure draws of a gait: (label, column, spread column); a walking
    gait's is its threshold's source (the rear-body gait: its gait phase)."""
    entry = REGISTRY.get(gait)
    name = GAIT_LABEL.get(gait, gait).removesuffix(" gait")
    if entry is None or not entry.walking:
        return f"{name}, whole trial", "energy_mean_j", "energy_std_j"
    head, _, sub = entry.threshold.partition("_")
    tex = f"${head}_{{{sub}}}$" if sub else entry.threshold
    if entry.threshold_source == "energy_gait_mean_j":
        return f"{name}, gait phase ({tex})", "energy_gait_mean_j", "energy_gait_std_j"
    return f"{name}, whole trial ({tex})", "energy_mean_j", "energy_std_j"


def _table_gait(ax, gait: str, g: pd.DataFrame):
    """One gait's energy line, markers and seed band on ``ax`` (the rear-body gait: its
    gait phase, what T_rb is, and thin its whole trial).  Returns its legend handles and
    the band's top (J)."""
    g = g.sort_values("step_height_h")
    usable = g.usable.astype(bool)
    ok = g[usable]
    c = GAIT_COLOR.get(gait, None)
    st = table_style(gait)
    lab, col, sd = table_energy(gait)
    if col not in g:
        lab, col, sd = GAIT_LABEL.get(gait, gait), "energy_mean_j", "energy_std_j"
    y = g[col].where(usable)  # NaN breaks the line where it never succeeded
    e = g[sd].where(usable)
    ax.plot(g.step_height_h, y, color=c, ls=st["ls"], lw=1.3, zorder=3)
    full = ok[ok.success_rate >= 1]
    part = ok[ok.success_rate < 1]
    ax.plot(full.step_height_h, full[col], st["marker"], ms=3.5, color=c, zorder=4)
    ax.plot(part.step_height_h, part[col], st["marker"], ms=3.5, mfc="white", color=c, zorder=4)
    ax.fill_between(g.step_height_h, y - e, y + e, color=c, alpha=0.2, lw=0)
    Line2D = matplotlib.lines.Line2D
    handles = [Line2D([], [], color=c, ls=st["ls"], lw=1.3, marker=st["marker"], ms=3.5, label=lab)]
    if col != "energy_mean_j":  # the same gait's whole trial, for comparison
        ax.plot(g.step_height_h, g.energy_mean_j.where(usable), color=c, ls=":", lw=0.9,
                marker=st["marker"], ms=2, mfc="white", zorder=2)  # fmt: skip
        label = f"{GAIT_LABEL.get(gait, gait).split(' ')[0]}, whole trial"
        handles.append(Line2D([], [], color=c, ls=":", lw=0.9, marker=st["marker"], ms=2,
                              mfc="white", label=label))  # fmt: skip
    whole = g.energy_mean_j.where(usable).to_numpy(float)
    return handles, float(np.nanmax(np.r_[(y + e).to_numpy(float), whole], initial=0.0))


HATCHES = (None, "////", "....", "xx", "\\\\")  # by registry order: rolling plain


def _success_bars(ax, tab: pd.DataFrame, gaits: list[str]) -> None:
    """Success rate per height as bars side by side (one per gait), so that equal rates
    never hide each other."""
    hs = np.sort(tab.step_height_h.unique())
    gap = float(np.min(np.diff(hs))) if len(hs) > 1 else 1.0
    w = 0.8 * gap / max(len(gaits), 1)
    for i, gait in enumerate(gaits):
        g = tab[tab.gait == gait].sort_values("step_height_h")
        x = g.step_height_h + (i - (len(gaits) - 1) / 2) * w
        hatch = HATCHES[list(REGISTRY).index(gait) % len(HATCHES)] if gait in REGISTRY else None
        ax.bar(x, 100 * g.success_rate, width=w, color=GAIT_COLOR.get(gait), hatch=hatch,
               edgecolor="white", lw=0.3)  # fmt: skip
        zero = (g.success_rate == 0).to_numpy()  # 0 %: a cross, not an empty place
        ax.plot(x[zero], np.full(zero.sum(), 6.0), "x", color=GAIT_COLOR.get(gait), ms=4)


def _main_terrain(tab: pd.DataFrame) -> tuple[pd.DataFrame, str]:
    """A table over terrain: the rows of its most measured terrain (the config's floor,
    with the dense heights), and a title's note of it; a table of one terrain as it is."""
    if "ground_friction" not in tab or "step_friction" not in tab:
        return tab, ""
    g, st = (
        tab[c].astype(float).fillna(-1.0).round(9) for c in ("ground_friction", "step_friction")
    )
    keys = [(float(a), float(b)) for a, b in zip(g, st, strict=True)]
    if len(set(keys)) < 2:
        return tab, ""
    main = max(set(keys), key=keys.count)
    keep = [k == main for k in keys]
    return tab[keep], f" (floor {main[0]:g}, step {main[1]:g})"


def fig_table_terrain(
    table_path: Path | pd.DataFrame, out: Path, name: str = "table_over_terrain"
) -> list[Path]:
    """A table over terrain: each walking gait's threshold energy against the floor's
    friction, one line per paper height (1h-3h), open where not every seed climbed."""
    tab = table_path if isinstance(table_path, pd.DataFrame) else _read(Path(table_path))
    if tab is None or tab.empty or "ground_friction" not in tab:
        return []
    dry = tab[(tab.step_friction - tab.ground_friction).abs() < 1e-9]
    if dry.ground_friction.round(9).nunique() < 2:
        return []
    gaits = list(walking_gaits())
    fig, axes = plt.subplots(1, len(gaits), figsize=(COL_W_IN * 2, 2.6), squeeze=False)
    for ax, g in zip(axes[0], gaits, strict=True):
        col = g.threshold_source
        for k, h in enumerate((1.0, 2.0, 3.0)):
            r = dry[(dry.gait == g.name) & (dry.step_height_h.round(6) == h)]
            r = r.sort_values("ground_friction")
            if not len(r):
                continue
            ok = r.usable.astype(bool)
            color = ("#1f77b4", "#ff7f0e", "#2ca02c")[k]
            ax.plot(r.ground_friction[ok], r[col][ok], "-o", color=color, ms=3, lw=1,
                    label=f"{h:g}h")  # fmt: skip
            full = ok & (r.success_rate >= 1.0)
            ax.plot(r.ground_friction[ok & ~full], r[col][ok & ~full], "o", mfc="white",
                    color=color, ms=4)  # fmt: skip
        ax.set_title(f"{g.threshold} ({g.label})", fontsize=8)
        ax.set_xlabel("floor friction", fontsize=8)
        ax.set_ylabel("threshold energy (J)", fontsize=8)
        ax.legend(fontsize=7, title="step", title_fontsize=7, loc="best")
    fig.suptitle(
        "Table over terrain: thresholds against floor friction (no point: the gait never "
        "climbed there; open: some seeds failed)",
        fontsize=8,
    )
    fig.tight_layout()
    return _save(fig, out, name)


def fig_table(table_path: Path | pd.DataFrame, out: Path, name: str = "table_energy_vs_height"):
    """Energy against step height for every gait (seed spread as a band; each gait's
    threshold energy: the whole trial, the rear-body gait's phase) above the success
    rate, so a reader sees where each gait stops succeeding.  One legend for both panels."""
    tab = table_path if isinstance(table_path, pd.DataFrame) else _read(Path(table_path))
    need = {"gait", "step_height_h", "usable", "success_rate", "energy_mean_j", "energy_std_j"}
    if tab is None or tab.empty or not need <= set(tab.columns):
        return []
    tab, floor = _main_terrain(tab)
    fig, (ax, ax2) = plt.subplots(
        2,
        1,
        figsize=(COL_W_IN * 1.25, 4.2),
        sharex=True,
        gridspec_kw={"height_ratios": [3, 1.3]},
        layout="constrained",
    )
    top = 0.0
    order = {g: k for k, g in enumerate(GAIT_LABEL)}
    gaits = sorted(tab.gait.unique(), key=lambda g: order.get(g, 99))
    handles = []
    for gait in gaits:
        hs, g_top = _table_gait(ax, gait, tab[tab.gait == gait])
        handles += hs
        top = max(top, g_top)
    _success_bars(ax2, tab, gaits)
    ax.set_ylabel("energy (J)")
    ax.set_ylim(0, top * 1.08 if top > 0 else 1.0)
    ax2.set_ylabel("success (%)")
    ax2.set_ylim(0, 105)
    ax2.set_xlabel("step height (multiples of track height h)")
    fig.suptitle(
        f"Threshold table: energy per gait and step height{floor}\n"
        "(band: \u00b11 s.d. over seeds; open marker: some seeds failed)",
        fontsize=8,
    )
    fig.legend(
        handles=handles,
        loc="outside lower center",
        ncol=2,
        frameon=False,
        fontsize=6.5,
        handlelength=2.6,
        columnspacing=1.0,
    )
    return _save(fig, out, name)


def fig_breakdown(sweep: Path, out: Path, name: str = "energy_breakdown") -> list[Path]:
    """Energy per joint group (leg joints vs tracks, front vs rear) and mech vs heat, of
    the whole trial for every gait (the table's T_rb uses the rear-body gait phase only:
    said under the title)."""
    t = _trials(sweep)
    if t is None or t.empty:
        return []
    ok = t[t.success.astype(bool)]
    need = [
        f"energy_{leg}_{j}_j"
        for leg in ("fl", "fr", "rl", "rr")
        for j in ("j1", "j2", "j3", "j4", "track")
    ] + ["energy_mech_j", "energy_heat_j", "step_height_h"]
    if ok.empty or not set(need) <= set(ok.columns):
        return []
    parts = {}
    for side in ("front", "rear"):
        legs = ("fl", "fr") if side == "front" else ("rl", "rr")
        parts[f"{side} joints"] = sum(
            ok[[f"energy_{leg}_j{i}_j" for i in range(1, 5)]].sum(axis=1) for leg in legs
        )
        parts[f"{side} tracks"] = sum(ok[f"energy_{leg}_track_j"] for leg in legs)
    df = pd.DataFrame(parts)
    df["gait"], df["h"] = ok.gait.values, ok.step_height_h.values
    df["mech"], df["heat"] = ok.energy_mech_j.values, ok.energy_heat_j.values
    m = df.groupby(["gait", "h"]).mean().reset_index()
    order = {g: k for k, g in enumerate(GAIT_LABEL)}  # rolling, whole-body, rear-body
    m = m.sort_values(["gait", "h"], key=lambda c: c.map(order) if c.name == "gait" else c)
    m = m.reset_index(drop=True)
    labels = [f"{h:g}h" for h in m.h]
    # bars grouped by gait, a gap between groups, the gait's name under its group
    group = m.gait.map({g: k for k, g in enumerate(dict.fromkeys(m.gait))}).to_numpy()
    x = np.arange(len(m)) + 0.6 * group
    fig, axs = plt.subplots(2, 1, figsize=(COL_W_IN * 1.8, 4.2), sharex=True)
    bottom = np.zeros(len(m))
    colors = ["#d62728", "#ff9896", "#1f77b4", "#aec7e8"]
    for k, c in zip(
        ("front joints", "front tracks", "rear joints", "rear tracks"), colors, strict=True
    ):
        axs[0].bar(x, m[k], bottom=bottom, color=c, label=k, width=0.7)
        bottom += m[k].to_numpy()
    for a in axs:
        a.set_axisbelow(True)  # grid lines behind the bars
    axs[0].set_ylabel("energy (J)")
    axs[0].set_title(
        "Energy by joint group (mean over successful seeds), whole trial\n"
        "(rear-body too; the table's T_rb is its gait phase only)"
    )
    beside = dict(frameon=False, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=6.5)
    axs[0].legend(**beside)  # beside the bars, never over them
    axs[1].bar(x, m.mech, color="#555555", label="mechanical (positive work)", width=0.7)
    axs[1].bar(x, m.heat, bottom=m.mech, color="#bcbd22", label="copper loss (heat)", width=0.7)
    axs[1].set_ylabel("energy (J)")
    axs[1].set_title("Mechanical work vs heat")
    axs[1].legend(**beside)
    axs[1].set_xticks(x, labels)
    under = matplotlib.transforms.blended_transform_factory(axs[1].transData, axs[1].transAxes)
    for g in dict.fromkeys(m.gait):
        axs[1].text(
            x[(m.gait == g).to_numpy()].mean(),
            -0.16,
            GAIT_LABEL.get(g, g),
            transform=under,
            ha="center",
            va="top",
        )
    return _save(fig, out, name)


REPRODUCE_INPUTS = (PAPER, DENSE, THRESHOLD_TABLE, TRANSITION)


def is_sweep_folder(folder: Path) -> bool:
    """Does ``folder`` hold a sweep's or a trial's results (trials.parquet, rows/)?"""
    folder = Path(folder)
    return (folder / TRIALS).is_file() or (folder / ROWS).is_dir()


def sweep_folders(results: Path) -> list[Path]:
    """The sweep folders figures can be drawn from: ``results`` itself when it is one,
    else its sub-folders that are (sorted by name)."""
    results = Path(results)
    if is_sweep_folder(results):
        return [results]
    if not results.is_dir():
        return []
    return sorted(d for d in results.iterdir() if d.is_dir() and is_sweep_folder(d))


def has_results(results: Path) -> bool:
    """Anything to draw: what `cricket reproduce` writes, or any sweep folder."""
    results = Path(results)
    return (results / THRESHOLD_TABLE).is_file() or bool(sweep_folders(results))


def _table_of(sweep: Path) -> pd.DataFrame | None:
    """A threshold table built in memory from a sweep folder's trials (for its figure)."""
    from ..io import read_parquet_meta
    from ..study.table import build_table
    from ..study.terrain import SWEPT

    t = _trials(sweep)
    if t is None or "energy_total_j" not in t or "duration_s" not in t:
        return None
    t = t[t.gait.isin(list(GAIT_LABEL))]
    if t.empty or t.step_height_m.nunique() < 2:
        return None
    try:
        h_m = float(read_parquet_meta(sweep / TRIALS).get("track_height_m", "nan"))
    except Exception:  # noqa: BLE001
        h_m = float("nan")
    if not np.isfinite(h_m) and "step_height_h" in t:
        k = t.step_height_h.to_numpy(float)
        h_m = float(np.nanmedian(t.step_height_m.to_numpy(float) / k))
    pooled = t.drop(columns=[c for c in SWEPT if c in t])  # one curve per gait, as ever
    try:
        return build_table(pooled, h_m)
    except Exception:  # noqa: BLE001 - a table that cannot be built is a figure skipped
        return None


# the sub-folders of what `cricket reproduce` writes that are not drawn as plain sweeps
LAYOUT_DIRS = {PAPER, DENSE, TRANSITION, "mujoco", "figures"}


def _gait_figure(sweep: Path, gait: str, out: Path, prefix: str = "") -> tuple[str, list[Path]]:
    # one file name (and key) per figure, whatever folder it is drawn from
    entry = REGISTRY.get(gait)
    key = entry.figure if entry is not None and entry.figure else gait
    title = entry.title if entry is not None and entry.title else None
    if gait == "rolling":
        title = "Rolling only"
    title = f"{title or GAIT_LABEL.get(gait, gait)}: cumulative energy"
    name = f"{key}_energy"
    return f"{prefix}{key}", fig_gait_energy(sweep, gait, out, f"{prefix}{name}", title)


def _sweep_figures(
    sweep: Path, out: Path, prefix: str, table: bool = True
) -> dict[str, list[Path]]:
    """Every figure a sweep folder's trials allow: the energy of each gait it holds
    (seed 0), the energy breakdown, a table figure over its heights (unless ``table`` is
    False: a table beside it is drawn instead) and, for a folder of transition trials,
    the transition figures."""
    made: dict[str, list[Path]] = {}
    t = _trials(sweep)
    if t is None:
        return made
    gaits = [g for g in GAIT_LABEL if g in set(t.gait)]
    for g in gaits:
        key, paths = _gait_figure(sweep, g, out, prefix)
        made[key] = paths
    if gaits:
        made[f"{prefix}breakdown"] = fig_breakdown(sweep, out, f"{prefix}energy_breakdown")
        tab = _table_of(sweep) if table else None
        if table:
            made[f"{prefix}table"] = (
                fig_table(tab, out, f"{prefix}table_energy_vs_height") if tab is not None else []
            )
    if "transition" in set(t.gait):
        from .switch_figures import transition_figures

        made.update(_with_criteria(transition_figures(sweep, out, prefix=prefix), out, prefix))
    return made


def _with_criteria(tf: dict, out: Path, prefix: str = "") -> dict[str, list[Path]]:
    """The transition figures, and where criteria were compared their ECDF and maps."""
    from .criteria import fig_decision_maps, fig_ratio_ecdf

    rows = tf.pop("criteria", None)
    made = {f"{prefix}{k}": v for k, v in tf.items()}
    made[f"{prefix}criteria_ecdf"] = (
        fig_ratio_ecdf(rows, out, f"{prefix}criteria_ecdf") if rows is not None else []
    )
    made[f"{prefix}criteria_maps"] = (
        fig_decision_maps(rows, out, f"{prefix}criteria_maps") if rows is not None else []
    )
    return made


def _layout_figures(results: Path, out: Path, config: Path | None) -> dict[str, list[Path]]:
    """The figures of what `cricket reproduce` writes (those whose inputs are there)."""
    paper = results / PAPER
    made = {}
    for g in [*(w.name for w in walking_gaits()), "rolling"]:
        key, paths = _gait_figure(paper, g, out)
        made[key] = paths
    made["table"] = fig_table(results / THRESHOLD_TABLE, out)
    made["table_terrain"] = fig_table_terrain(results / THRESHOLD_TABLE, out)
    made["breakdown"] = fig_breakdown(paper, out)
    from .switch_figures import transition_figures

    made.update(_with_criteria(transition_figures(results / TRANSITION, out, config), out))
    return made


def make_figures(
    results: Path, out: Path, filmstrips: bool = True, config: Path | None = None
) -> dict[str, list[Path]]:
    """The figures of a results folder: the layout `cricket reproduce` writes (paper/,
    dense/, table.parquet, transition/), any sweep folder, or a folder of them (also
    beside that layout), each figure under one name whatever the folder: the sweeps'
    figures are prefixed by their folder's name when there are several, or beside a
    reproduce layout's paper/ sweep."""
    results, out = Path(results), Path(out)
    layout = any((results / f).exists() for f in REPRODUCE_INPUTS)
    made: dict[str, list[Path]] = _layout_figures(results, out, config) if layout else {}
    sweeps = sweep_folders(results)
    if layout:
        sweeps = [sw for sw in sweeps if sw != results and sw.name not in LAYOUT_DIRS]
    has_paper = _trials(results / PAPER) is not None
    for sw in sweeps:
        prefix = "" if len(sweeps) == 1 and not has_paper else f"{sw.name}_"
        # beside a table file its own table figure is that one's
        own_table = not (layout and not prefix and (results / THRESHOLD_TABLE).is_file())
        made.update(_sweep_figures(sw, out, prefix, table=own_table))
    if layout and filmstrips:
        from .filmstrip import filmstrips_for

        made["filmstrips"] = filmstrips_for(results, out, config)
    return made


def gallery_keys() -> tuple[str, ...]:
    """The headline figures, in order: each walking gait's, then the study's."""
    return (*(g.figure for g in walking_gaits() if g.figure), *GALLERY_STUDY)


GALLERY_STUDY = (  # the transition figures where the robot switched, not where nothing happens
    "table",
    "table_terrain",
    "transition_switched",
    "switch",
    "decision_map",
    "criteria_ecdf",
    "criteria_maps",
    "filmstrips",
)


def write_gallery(
    made: dict[str, list[Path]], folder: Path, width_px: int = 640, keys=None
) -> list[Path]:
    """Small PNG copies of the headline figures (``keys``: these of ``made`` instead),
    for the README (kept under docs/)."""
    from PIL import Image

    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    out = []
    for key in gallery_keys() if keys is None else keys:
        for p in made.get(key, []):
            if p.suffix != ".png":
                continue
            im = Image.open(p)
            if im.width > width_px:
                im = im.resize((width_px, round(im.height * width_px / im.width)))
            q = folder / p.name
            im.convert("RGB").save(q, optimize=True)
            out.append(q)
    return out
