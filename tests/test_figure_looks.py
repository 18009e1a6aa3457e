"""What a reader of the figures sees, checked on synthetic data: one clock and an axis that
ends with the data in the transition figures, rolling alone only where it differs, every
word inside the frame; the decision map's axis in words; the breakdown's legends beside
the bars; one file name per figure whatever the folder, sweeps kept beside a table; the
gallery shows a switch; filmstrips from the robot's left side."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from test_figures_checks import fake_sweep as series_sweep  # a sweep with series files

from cricket_batch.report import figures as F
from cricket_batch.report import switch_figures as S


@pytest.fixture
def figs(monkeypatch):
    caught = {}

    def save(fig, out, name):
        caught[name] = fig
        return [out / f"{name}.png"]

    monkeypatch.setattr(S, "_save", save)
    monkeypatch.setattr(F, "_save", save)
    yield caught
    F.plt.close("all")


def _negotiation(tmp_path, switch_at_s: float | None, t_end_s: float = 12.0):
    """A transition folder with one trial (negotiation from 1 s) and its baseline."""
    t = np.round(np.arange(0, t_end_s + 1e-9, 0.05), 3)
    neg = t >= 1.0
    e_rw = np.where(neg, 20.0 * (t - 1.0), 0.0)
    phase = np.where(t < 1.0, "approach", "rolling").astype(object)
    if switch_at_s is not None:
        phase[(t >= switch_at_s) & (t < switch_at_s + 0.5)] = "prepare"
        phase[t >= switch_at_s + 0.5] = "lift_rl"
    s = pd.DataFrame(
        dict(t_s=t, E_Rw_j=e_rw, E_Rr_j=0.6 * e_rw, phase=phase, energy_total_j=e_rw + 5.0)
    )
    roll_t = t[t <= (switch_at_s or t_end_s) + 1.5]
    roll = pd.DataFrame(dict(t_s=roll_t, energy_total_j=np.interp(roll_t, t, e_rw) * 1.1 + 5))
    (tmp_path / "series").mkdir(parents=True, exist_ok=True)
    s.to_parquet(tmp_path / "series" / "tr.parquet")
    roll.to_parquet(tmp_path / "series" / "base.parquet")
    row = pd.Series(
        dict(
            trial_id="tr", baseline_trial_id="base", seed=0, step_height_h=4.0,
            step_label="4h", success=True, failure_reason=None,
            switched=switch_at_s is not None, switch_gait="rear_body",
            switch_time_s=switch_at_s if switch_at_s is not None else math.nan,
            energy_total_j=float(s.energy_total_j.iloc[-1]), duration_s=t_end_s,
            negotiation_start_energy_j=5.0, T_wb_j=150.0, T_rb_j=60.0,
            baseline_success=False, baseline_failure_reason="stuck",
        )
    )  # fmt: skip
    return row


def _texts_inside(fig, ax) -> None:
    fig.canvas.draw()
    frame = ax.get_window_extent()
    for txt in ax.texts:
        bb = txt.get_window_extent()
        assert frame.x0 - 1 <= bb.x0 and bb.x1 <= frame.x1 + 1, txt.get_text()
        assert frame.y0 - 1 <= bb.y0 and bb.y1 <= frame.y1 + 1, txt.get_text()


@pytest.mark.parametrize("switch_at_s", [None, 3.0, 10.0])
def test_a_transition_figure_has_one_clock_and_ends_with_its_data(switch_at_s, tmp_path, figs):
    row = _negotiation(tmp_path, switch_at_s)
    assert S.fig_negotiation(tmp_path, row, tmp_path, "tr")
    fig = figs["tr"]
    ax = fig.axes[0]
    data_end = 12.0 - 1.0  # the negotiation started at 1 s
    lo, hi = ax.get_xlim()
    assert lo == 0 and data_end <= hi <= 1.05 * data_end  # no empty 40 % to the right
    _texts_inside(fig, ax)
    title = ax.get_title()
    whole = row.energy_total_j
    assert f"whole trial {whole:.0f} J" in title
    assert f"{whole - 5.0:.0f} J since the negotiation" in title
    alone = [ln for ln in ax.get_lines() if ln.get_color() == S.ALONE_STYLE["color"]]
    if switch_at_s is None:
        assert not alone  # the robot's run is rolling alone: not drawn twice
        return
    ts = switch_at_s - 1.0
    assert all(np.min(ln.get_xdata()) >= ts - 1e-9 for ln in alone)  # from the switch on
    words = [t.get_text() for t in ax.texts]
    assert any(f"at {ts:.1f} s" in w for w in words)  # the axis's clock, not the trial's
    assert not any("into the trial" in w for w in words)
    assert "into the trial" in ax.get_xlabel()  # the offset said once, on the axis


def test_transition_curves_differ_without_colour(tmp_path, figs):
    S.fig_negotiation(tmp_path, _negotiation(tmp_path, 3.0), tmp_path, "tr")
    ax = figs["tr"].axes[0]
    curves = [ln for ln in ax.get_lines() if len(ln.get_xdata()) > 2]
    styles = {(ln.get_linestyle(), ln.get_marker()) for ln in curves}
    assert len(curves) == 3 and len(styles) == 3


def _decisions(axis: str):
    recs = []
    for y in (0.5, 0.9):
        for k, oracle, robot_sw in ((1.0, "rolling", None), (4.0, "rear_body", "rear_body")):
            recs.append(
                dict(trial_id=f"{y}{k}", seed=0, step_height_h=k, step_height_m=0.06 * k,
                     switched=robot_sw is not None, switch_gait=robot_sw, success=True,
                     oracle_gait=oracle if y == 0.9 else "whole_body",
                     energy_ratio_to_oracle=1.2, decision="right", **{axis: y})
            )  # fmt: skip
    return pd.DataFrame(recs)


@pytest.mark.parametrize(
    ("axis", "words"),
    [("world.ground_friction", "floor friction"), ("world.step_friction", "step friction"),
     ("motors.track.speed_limit_rad_s", "speed limit rad s")],
)  # fmt: skip
def test_the_decision_map_names_its_axis_in_words(axis, words, tmp_path, figs):
    S.fig_decision_map(_decisions(axis), tmp_path, axis)
    ax = figs["decision_map"].axes[0]
    assert words in ax.get_ylabel() and "." not in ax.get_ylabel()
    assert min(t.get_fontsize() for t in ax.texts) >= 6  # readable at gallery size
    # a corner (a triangle patch) only where the oracle differs from what the robot did
    corners = [p for p in ax.patches if type(p).__name__ == "Polygon"]
    assert len(corners) == 2  # at 0.5: the oracle whole-body, the robot not


def test_breakdown_legends_beside_the_bars(fake_sweep, tmp_path, figs):
    fake_sweep(tmp_path)
    F.fig_breakdown(tmp_path, tmp_path)
    fig = figs["energy_breakdown"]
    fig.canvas.draw()
    for ax in fig.axes:
        leg = ax.get_legend()
        assert leg is not None
        assert leg.get_window_extent().x0 >= ax.get_window_extent().x1  # never over a bar


@pytest.mark.parametrize(
    "source",
    ["sweep", "reproduce", pytest.param("sweeps_beside_a_table", marks=pytest.mark.slow)],
)
def test_one_name_per_figure_whatever_the_folder(source, tmp_path):
    from cricket_batch.study.table import build_table, write_table

    res = tmp_path / "r"
    if source == "sweep":
        series_sweep(res)
    elif source == "reproduce":
        series_sweep(res / "paper")
    else:
        series_sweep(res / "sweep")
        series_sweep(res / "more")
        rows = pd.read_parquet(res / "sweep" / "trials.parquet")
        write_table(res / "table.parquet", build_table(rows, 0.06), "x", 0.06)
    made = F.make_figures(res, tmp_path / "f", filmstrips=False)
    names = {p.name for paths in made.values() for p in paths if p.suffix == ".png"}
    prefix = {"sweep": "", "reproduce": "", "sweeps_beside_a_table": "sweep_"}[source]
    for name in ("fig09_whole_body_energy", "fig10_rear_body_energy", "rolling_energy",
                 "energy_breakdown"):  # fmt: skip
        assert f"{prefix}{name}.png" in names, names
    if source == "sweeps_beside_a_table":  # both sweeps kept, and the table's figure
        assert "more_fig09_whole_body_energy.png" in names
        assert "table_energy_vs_height.png" in names


def test_the_gallery_shows_a_switch_not_a_height_where_nothing_happens():
    assert "transition_switched" in F.gallery_keys() and "transition" not in F.gallery_keys()
    assert "switch" in F.gallery_keys()


def test_filmstrips_look_from_the_left_side():
    from cricket_batch.report.filmstrip import camera_for

    cam = camera_for(0.3, 0.2)
    assert cam.eye[0] == cam.target[0] and cam.eye[1] > 1.0  # from the left (+y), square on
    down = math.degrees(math.atan2(cam.eye[2] - cam.target[2], cam.eye[1] - cam.target[1]))
    assert 0 < down < 20


def test_filmstrip_front_left_leg_in_view(make_sim, cfg):
    from cricket_batch.report.filmstrip import LEG_COLOR, _colour_legs, camera_for

    sim = make_sim()
    sim.load_robot(str(cfg.urdf_path), (0.0, 0.0, 0.4))
    _colour_legs(sim)
    cam = camera_for(0.0, 0.3, 400, 160)
    img = sim.render_rgb(cam.eye, cam.target, width=400, height=160, fov_deg=cam.fov_deg)
    rgb = np.array([int(LEG_COLOR["fl"][i : i + 2], 16) for i in (1, 3, 5)])
    assert (np.abs(img.astype(int) - rgb).sum(axis=2) < 40).sum() > 20
