"""Figures: drawn from any sweep folder, never a traceback on a damaged file, and the
fixes a reader asked for (one legend for both table panels, a y-axis fitted to the data,
"±", the seed named, distinct line colours, grid lines behind the bars, which energy each
bar is).  Pure matplotlib on synthetic result files: no physics."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import cricket_batch.report.figures as F
from cricket_batch.io import write_parquet
from cricket_batch.study.table import build_table

H = 0.06
LEGS = ("fl", "fr", "rl", "rr")
JOINTS = ("j1", "j2", "j3", "j4", "track")


def fake_sweep(folder, gaits=("rolling", "whole_body", "rear_body"), ks=(1, 2, 3), seeds=2):
    recs = []
    for gait, base in (("rolling", 60.0), ("whole_body", 300.0), ("rear_body", 120.0)):
        if gait not in gaits:
            continue
        for k in ks:
            for s in range(seeds):
                tid = f"{gait}-{k}-{s}"
                ok = not (gait == "rolling" and k == ks[-1] and s == 1)
                e = base + 5 * k + s
                recs.append(
                    dict(
                        trial_id=tid,
                        gait=gait,
                        step_height_m=H * k,
                        step_height_h=float(k),
                        step_label=f"{k:g}h",
                        seed=s,
                        success=ok,
                        failure_reason=None if ok else "stuck",
                        duration_s=10.0 + k,
                        energy_total_j=e,
                        energy_gait_j=e / 2,
                        energy_mech_j=e / 2,
                        energy_heat_j=e / 2,
                        **{f"energy_{leg}_{j}_j": e / 20 for leg in LEGS for j in JOINTS},
                    )
                )
                t = np.linspace(0, 10 + k, 50)
                write_parquet(
                    folder / "series" / f"{tid}.parquet",
                    pd.DataFrame({"t_s": t, "energy_total_j": e * t / t[-1]}),
                    {"config_hash": "x"},
                )
    write_parquet(folder / "trials.parquet", pd.DataFrame(recs), {"config_hash": "x"})
    return pd.DataFrame(recs)


@pytest.fixture
def figs(monkeypatch):
    """Capture the figures instead of saving them (``figs`` maps a name to the figure)."""
    caught = {}

    def save(fig, out, name):
        caught[name] = fig
        return [out / f"{name}.png"]

    monkeypatch.setattr(F, "_save", save)
    yield caught
    F.plt.close("all")


# ------------------------------------------------------------------ any sweep folder
@pytest.mark.parametrize(
    "layout",
    ["several", pytest.param("one", marks=pytest.mark.slow),
     pytest.param("nested_trailing_slash", marks=pytest.mark.slow)],
)  # fmt: skip
def test_figures_draw_what_any_sweep_folder_holds(tmp_path, layout):
    if layout == "one":
        fake_sweep(tmp_path / "custom")
        results = tmp_path / "custom"
    else:
        fake_sweep(tmp_path / "custom" / "a", gaits=("rolling",))
        fake_sweep(tmp_path / "custom" / "b", gaits=("whole_body", "rear_body"))
        results = tmp_path / "custom"
    if layout == "nested_trailing_slash":
        results = str(results) + "/"
    assert F.has_results(results)
    made = F.make_figures(results, tmp_path / "figs", filmstrips=False)
    pngs = {p.name for paths in made.values() for p in paths if p.suffix == ".png"}
    if layout == "one":
        assert {
            "rolling_energy.png",
            "fig09_whole_body_energy.png",
            "fig10_rear_body_energy.png",
            "energy_breakdown.png",
            "table_energy_vs_height.png",
        } <= pngs
    else:
        assert {
            "a_rolling_energy.png",
            "b_fig09_whole_body_energy.png",
            "b_energy_breakdown.png",
        } <= pngs
    for p in pngs:
        assert (tmp_path / "figs" / p).stat().st_size > 1000


@pytest.mark.parametrize("what", ["empty", "no_results", "a_file"])
def test_nothing_to_draw_is_said_not_a_traceback(tmp_path, what):
    target = tmp_path / "r"
    if what == "empty":
        target.mkdir()
    elif what == "no_results":
        (target / "sub").mkdir(parents=True)
        (target / "sub" / "notes.txt").write_text("x")
    else:
        target.write_text("x")
    assert not F.has_results(target)
    assert all(not v for v in F.make_figures(target, tmp_path / "f", filmstrips=False).values())


DAMAGE = {
    "empty": b"",
    "garbled": b"\x00\x01garbage" * 40,
    "text": b"trial_id,gait\n1,rolling\n",
    "truncated_parquet": None,  # the first half of a real file
}


# every damage to every file kind once (each case draws every figure: about 1 s), with 1
# to 6 series files damaged; each damage once in the fast suite (the file kinds in turn)
_CASES = [
    pytest.param(which, damage, 1 + i % 6, marks=[] if i in (0, 3, 5, 10) else [pytest.mark.slow])
    for i, (which, damage) in enumerate(
        (w, dm) for w in ("series", "trials", "both") for dm in sorted(DAMAGE)
    )
]


@pytest.mark.parametrize(("which", "damage", "n"), _CASES)
def test_damaged_files_never_make_figures_traceback(tmp_path_factory, which, damage, n):
    d = tmp_path_factory.mktemp("dmg")
    fake_sweep(d / "paper")
    files = []
    if which in ("series", "both"):
        files += sorted((d / "paper" / "series").glob("*.parquet"))[:n]
    if which in ("trials", "both"):
        files.append(d / "paper" / "trials.parquet")
    for f in files:
        data = DAMAGE[damage]
        if data is None:
            raw = f.read_bytes()
            data = raw[: len(raw) // 2]
        f.write_bytes(data)
    made = F.make_figures(d, d / "figs", filmstrips=False)  # must not raise
    if which == "series":
        assert made["breakdown"]  # the trials table is fine: what it alone gives is drawn


# ------------------------------------------------------------------ the table figure
def _table():
    return build_table(fake_sweep_rows(), H)


def fake_sweep_rows():
    recs = []
    for gait, base in (("rolling", 60.0), ("whole_body", 300.0), ("rear_body", 120.0)):
        for k in (0.5, 1, 1.5, 2, 2.5, 3, 3.5):
            for s in range(3):
                ok = k <= 3 or (gait == "rear_body" and s == 0)
                e = base + 10 * k + 3 * s
                recs.append(
                    dict(
                        trial_id=f"{gait}{k}{s}",
                        gait=gait,
                        step_height_m=H * k,
                        seed=s,
                        success=ok,
                        energy_total_j=e,
                        energy_gait_j=e / 2,
                        duration_s=10.0,
                    )
                )
    return pd.DataFrame(recs)


def test_table_figure_one_legend_fitted_axis_and_plus_minus(tmp_path, figs):
    tab = _table()
    F.fig_table(tab, tmp_path)
    fig = figs["table_energy_vs_height"]
    ax, ax2 = fig.axes
    assert len(fig.legends) == 1 and ax.get_legend() is None and ax2.get_legend() is None
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    assert labels == [
        "rolling, whole trial",
        "whole-body, whole trial ($T_{wb}$)",
        "rear-body, gait phase ($T_{rb}$)",
        "rear-body, whole trial",
    ]  # each line says which energy it is, and which threshold
    peak = max(
        (tab.energy_gait_mean_j + tab.energy_gait_std_j)[tab.gait == "rear_body"].max(),
        (tab.energy_mean_j + tab.energy_std_j)[tab.gait != "rear_body"].max(),
        tab.energy_mean_j[tab.gait == "rear_body"].max(),
    )
    lo, hi = ax.get_ylim()
    assert lo == 0 and peak <= hi <= 1.15 * peak
    title = fig._suptitle.get_text()
    assert "±" in title and "+-" not in title


def test_table_figure_success_bars_never_hide_each_other(tmp_path, figs):
    tab = _table()
    F.fig_table(tab, tmp_path)
    ax2 = figs["table_energy_vs_height"].axes[1]
    bars = [(p.get_x(), p.get_x() + p.get_width(), p.get_height()) for p in ax2.patches]
    assert len(bars) == len(tab)  # one bar per gait and height
    bars.sort()
    for (_a0, a1, _), (b0, _, _) in zip(bars, bars[1:], strict=False):
        assert a1 <= b0 + 1e-9  # side by side, not on top of each other
    heights = sorted(100 * tab.success_rate)
    assert sorted(h for _, _, h in bars) == pytest.approx(heights)
    zero = (tab.success_rate == 0).sum()
    assert sum(len(ln.get_xdata()) for ln in ax2.get_lines() if ln.get_marker() == "x") == zero


@given(st.floats(1, 5000), st.floats(0, 0.5))
@settings(max_examples=20)
def test_table_figure_axis_follows_the_data_at_any_scale(tmp_path_factory, scale, spread):
    rows = fake_sweep_rows()
    rows["energy_total_j"] = rows["energy_total_j"] * scale / 300 * (1 + spread * rows["seed"])
    rows["energy_gait_j"] = rows["energy_total_j"] / 2
    tab = build_table(rows, H)
    caught = {}
    F_save = F._save
    try:
        F._save = lambda fig, out, name: caught.setdefault(name, fig) and []
        F.fig_table(tab, tmp_path_factory.mktemp("t"))
    finally:
        F._save = F_save
    ax = caught["table_energy_vs_height"].axes[0]
    u = tab[tab.usable]
    peak = np.nanmax(
        np.where(
            u.gait == "rear_body",
            u.energy_gait_mean_j + u.energy_gait_std_j,
            u.energy_mean_j + u.energy_std_j,
        )
    )
    top = ax.get_ylim()[1]
    F.plt.close("all")
    assert peak <= top <= 1.15 * peak


# ------------------------------------------------------------------ gait energy, breakdown
@pytest.mark.parametrize("n_heights", [1, 3, 7, 10])
def test_gait_energy_names_the_seed_and_tells_heights_apart(tmp_path, figs, n_heights):
    fake_sweep(tmp_path, gaits=("whole_body",), ks=tuple(range(1, n_heights + 1)), seeds=1)
    F.fig_gait_energy(tmp_path, "whole_body", tmp_path, "wb", "Whole-body")
    ax = figs["wb"].axes[0]
    assert "seed 0" in ax.get_title()
    curves = [ln for ln in ax.get_lines() if ln.get_linestyle() not in ("None", "")]
    assert len(curves) == n_heights
    assert len({ln.get_color() for ln in curves}) == n_heights  # no two alike
    # ... and apart without colour too (grey print, colour blindness): marker and dashes
    assert len({(ln.get_marker(), str(ln.get_linestyle())) for ln in curves}) == n_heights
    assert all(ln.get_marker() not in ("None", None, "") for ln in curves)
    legend = ax.get_legend()
    assert legend is not None and len(legend.get_texts()) == n_heights


def test_gait_energy_marks_a_failed_trial(tmp_path, figs):
    fake_sweep(tmp_path, gaits=("rolling",), ks=(1, 2), seeds=2)
    F.fig_gait_energy(tmp_path, "rolling", tmp_path, "r", "Rolling", seed=1)
    ax = figs["r"].axes[0]
    assert "seed 1" in ax.get_title()
    assert any("failed: stuck" in t.get_text() for t in ax.get_legend().get_texts())
    assert any(ln.get_marker() == "x" for ln in ax.get_lines())


def test_breakdown_grid_behind_bars_and_says_which_energy(tmp_path, figs):
    fake_sweep(tmp_path)
    F.fig_breakdown(tmp_path, tmp_path)
    fig = figs["energy_breakdown"]
    assert all(a.get_axisbelow() is True for a in fig.axes)
    title = fig.axes[0].get_title()
    assert "whole trial" in title and "gait phase" in title
