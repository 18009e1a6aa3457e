"""The cross-engine section of ``RESULTS.md``: PyBullet (traction forces applied from
Python) beside MuJoCo (native belts, ``geom/surfacevel``), same config, generated from the
result files of ``cricket reproduce`` (``OUT/paper``, ``OUT/dense``, ``OUT/transition``
and ``OUT/mujoco/...``)."""

from __future__ import annotations

import math
from pathlib import Path

import pandas as pd

from ..control.registry import walking_gaits
from ..model.config import Config, height_label
from ..study.layout import CROSS_SWEEP, DENSE, MUJOCO, PAPER, TRANSITION, TRIALS
from ..study.row import read_rows

DISAGREE_FRAC = 0.15  # energies further apart than this are called a disagreement


def _read(p: Path) -> pd.DataFrame | None:
    return read_rows(p) if p.is_file() else None


def _cat(*frames) -> pd.DataFrame | None:
    have = [f for f in frames if f is not None and len(f)]
    return pd.concat(have, ignore_index=True) if have else None


def rolling_limit(rows: pd.DataFrame | None, h_m: float) -> tuple[float, float, float]:
    """(highest height every seed climbed with every lower height too, highest any seed
    climbed, lowest height some seed failed), in units of h; NaN where none."""
    if rows is None:
        return (math.nan,) * 3
    g = rows[rows.gait == "rolling"]
    if g.empty:
        return (math.nan,) * 3
    rate = g.groupby((g.step_height_m / h_m).round(4))["success"].mean().sort_index()
    all_ok = rate[(rate == 1).cumprod().astype(bool)]
    top_all = float(all_ok.index[-1]) if len(all_ok) else math.nan
    top_any = float(rate.index[rate > 0].max()) if (rate > 0).any() else math.nan
    fails = rate.index[rate < 1]
    return top_all, top_any, float(fails.min()) if len(fails) else math.nan


def _gait_energy(rows, gait: str, k: float, h_m: float, col: str) -> tuple[float, int, int]:
    """Mean of ``col`` over the successful seeds at ``k`` h; (mean, successes, trials)."""
    if rows is None:
        return math.nan, 0, 0
    g = rows[(rows.gait == gait) & ((rows.step_height_m / h_m).round(4) == round(k, 4))]
    ok = g[g.success]
    return (float(ok[col].mean()) if len(ok) else math.nan), len(ok), len(g)


def _e(v: float, n: int, total: int) -> str:
    if total == 0:
        return "not run"
    if not math.isfinite(v):
        return f"failed ({n}/{total})"
    return f"{v:.0f} J ({n}/{total})"


def _lim(t: tuple[float, float, float]) -> str:
    a, b, c = t
    if not math.isfinite(b):
        return "none climbed"
    first = f"; first failure {c:g}h" if math.isfinite(c) else "; no failure in the grid"
    some = f", some seed {b:g}h" if b != a else ""
    return f"every seed up to {a:g}h{some}{first}"


PARTS = (
    ("energy_joints_j", "the leg joints"),
    ("energy_tracks_j", "the track drives"),
)


def _where(pb, mj, gait: str, k: float, h_m: float) -> str:
    """Where a gait's energy difference sits: the trial's duration and its split into the
    leg joints (and their copper loss: holding torque) and the track drives."""
    vals = {}
    for col in ("duration_s", "energy_joints_j", "energy_heat_j", "energy_tracks_j"):
        vals[col] = (_gait_energy(pb, gait, k, h_m, col)[0], _gait_energy(mj, gait, k, h_m, col)[0])
    if not all(math.isfinite(a) and math.isfinite(b) for a, b in vals.values()):
        return ""
    d, j, q, t = (
        vals[c] for c in ("duration_s", "energy_joints_j", "energy_heat_j", "energy_tracks_j")
    )
    big = max(PARTS, key=lambda p: abs(vals[p[0]][1] - vals[p[0]][0]))
    return (
        f"Duration {d[0]:.1f} s vs {d[1]:.1f} s; leg joints {j[0]:.0f} J vs "
        f"{j[1]:.0f} J (copper loss of all drives {q[0]:.0f} J vs {q[1]:.0f} J), track "
        f"drives {t[0]:.0f} J vs {t[1]:.0f} J: most of the difference is in {big[1]} "
        "(whole trials, PyBullet vs MuJoCo)."
    )


def _switch(trans, k: float, h_m: float) -> tuple[str, dict | None]:
    if trans is None:
        return "not run", None
    r = trans[
        (trans.gait == "transition")
        & (trans.seed == 0)
        & ((trans.step_height_m / h_m).round(4) == round(k, 4))
    ]
    if r.empty:
        return "not run", None
    r = r.iloc[0]
    if r.switched:
        txt = f"{r.switch_gait} at {r.switch_time_s:.1f} s"
    else:
        txt = "no switch (rolled)"
    if not r.success:
        txt += f", failed ({r.failure_reason})"
    return txt, r.to_dict()


def _nominal(rows: pd.DataFrame | None, cfg: Config) -> pd.DataFrame | None:
    """The rows at the config's own values of any swept axis (columns named like
    ``world.ground_friction`` or ``transition.criterion``: a ``--set`` axis of the sweep;
    a key the config leaves unset: the rows that left it unset too)."""
    if rows is None:
        return None
    keep = pd.Series(True, index=rows.index)
    for col in (c for c in rows.columns if "." in c):
        section, _, key = col.partition(".")
        part = getattr(cfg, section, None)
        if part is None or not hasattr(part, key):
            continue
        value = getattr(part, key)
        if isinstance(value, bool | str):
            keep &= rows[col].astype(object) == value  # e.g. transition.criterion
        elif isinstance(value, int | float):
            keep &= (pd.to_numeric(rows[col], errors="coerce") - value).abs() < 1e-9
        elif value is None:  # unset in the config (a wet step's step_friction): unset rows
            keep &= rows[col].isna()
    return rows[keep]


def cross_engine_markdown(results: Path, cfg: Config) -> list[str]:
    results = Path(results)
    h = cfg.h_m
    pb = _cat(_read(results / PAPER / TRIALS), _read(results / DENSE / TRIALS))
    mj = _read(results / MUJOCO / CROSS_SWEEP / TRIALS)
    pbt = _nominal(_read(results / TRANSITION / TRIALS), cfg)
    mjt = _nominal(_read(results / MUJOCO / TRANSITION / TRIALS), cfg)
    out = ["", "## Cross-engine check: PyBullet beside MuJoCo", ""]
    if mj is None:
        return out + ["(no MuJoCo trials: `cricket reproduce` on PyBullet runs them)"]
    mj_hash = str(mj.config_hash.iloc[0]) if "config_hash" in mj else "-"
    out += [
        "The same config on two engines. PyBullet has no belt: traction is a force law "
        "applied at each pod contact from Python (`robot.TractionTracks`). MuJoCo has belts: "
        "each pod's surface moves at the belt speed (`geom/surfacevel`) and the solver's "
        "soft, elliptic-cone Coulomb friction drives whatever it touches. Servos, masses, "
        "the meter, the gaits and the supervisor are the same code. MuJoCo trials: "
        f"`OUT/mujoco/` (config `{mj_hash}`), seeds 0-{int(mj.seed.max())}; energies are "
        "means over the seeds that succeeded (successes/trials).",
        "",
        "| finding | PyBullet | MuJoCo |",
        "|---|---|---|",
    ]
    lp, lm = rolling_limit(pb, h), rolling_limit(mj, h)
    out.append(f"| rolling limit | {_lim(lp)} | {_lim(lm)} |")
    rows, disagree, switches = _rows(pb, mj, pbt, mjt, h)
    out += rows
    out += ["", "Where the engines agree and disagree:", ""]
    return out + _notes(pb, mj, lp, lm, disagree, switches, h)


def _energy_rows() -> list[tuple[str, str, str]]:
    """(gait, row column, label) of the energies compared: rolling's, each walking gait's
    (its gait phase where that is its threshold's source)."""
    out = [("rolling", "energy_total_j", "rolling energy")]
    for g in walking_gaits():
        name = g.label.removesuffix(" gait")
        if g.threshold_source == "energy_gait_mean_j":
            out.append((g.name, "energy_gait_j", f"{name} gait energy ({g.threshold}'s source)"))
        else:
            out.append((g.name, "energy_total_j", f"{name} gait energy"))
    return out


def _rows(pb, mj, pbt, mjt, h: float) -> tuple[list[str], list, list]:
    """The table's energy, threshold and switch rows; the energy disagreements and the
    switches found."""
    out: list[str] = []
    disagree = []
    for gait, col, label in _energy_rows():
        for k in (1.0, 2.0, 3.0):
            ep, ne, te = _gait_energy(pb, gait, k, h, col)
            em, nm, tm = _gait_energy(mj, gait, k, h, col)
            out.append(f"| {label} at {k:g}h | {_e(ep, ne, te)} | {_e(em, nm, tm)} |")
            if math.isfinite(ep) and math.isfinite(em) and abs(em / ep - 1) > DISAGREE_FRAC:
                disagree.append((label, k, ep, em, gait))
            elif (te and tm) and (math.isfinite(ep) != math.isfinite(em)):
                disagree.append((label, k, ep, em, gait))
    for k in (2.0, 3.0):
        cells = []
        for t in (pbt, mjt):
            _, r = _switch(t, k, h)
            if r is None:
                cells.append("not run")
            else:
                cells.append(f"E_Rr {r['E_Rr_final_j']:.0f} J vs T_rb {r['T_rb_j']:.0f} J")
        out.append(f"| E_Rr against T_rb at {k:g}h (seed 0) | {cells[0]} | {cells[1]} |")
    switches = []
    for k in (1.0, 2.0, 3.0):
        sp, _ = _switch(pbt, k, h)
        sm, _ = _switch(mjt, k, h)
        out.append(f"| where the robot switches, {k:g}h (seed 0) | {sp} | {sm} |")
        switches.append((k, sp, sm))
    return out, disagree, switches


def _notes(pb, mj, lp, lm, disagree, switches, h: float) -> list[str]:
    notes = []
    if lp == lm and math.isfinite(lp[1]):
        notes.append(
            f"- They agree on the rolling limit (every seed up to {lp[0]:g}h, first failure "
            f"{lp[2]:g}h) although their traction laws differ."
        )
    if all(sp.split(" at ")[0] == sm.split(" at ")[0] for _, sp, sm in switches):
        notes.append(
            "- They agree on where the robot switches: "
            + "; ".join(f"{k:g}h {sp}" for k, sp, _ in switches)
            + "."
        )
    if lp[1] != lm[1] or lp[2] != lm[2]:
        notes.append(
            f"- The rolling limit: PyBullet climbs {lp[1]:g}h (some seed), MuJoCo {lm[1]:g}h; "
            f"first failures {lp[2]:g}h and {lm[2]:g}h. At the face, traction is the "
            "contact's friction on both engines, by different laws: on PyBullet "
            "mu N sat(slip / slip_velocity) per contact along the belt, the pod's sum "
            "clipped to the drive's force limit; on MuJoCo Coulomb friction (soft contact, "
            "elliptic cone, impratio 10) against a surface moving at belt speed. Which of "
            "these differences moves the limit is not isolated here."
        )
    for label, k, ep, em, gait in disagree:
        if math.isfinite(ep) and math.isfinite(em):
            notes.append(
                f"- {label} at {k:g}h: PyBullet {ep:.0f} J, MuJoCo {em:.0f} J "
                f"({em / ep - 1:+.0%}). {_where(pb, mj, gait, k, h)}"
            )
        else:
            notes.append(
                f"- {label} at {k:g}h: succeeded on "
                f"{'PyBullet' if math.isfinite(ep) else 'MuJoCo'} only."
            )
    for k, sp, sm in switches:
        if sp.split(" at ")[0] != sm.split(" at ")[0]:
            notes.append(f"- The switch at {k:g}h: PyBullet {sp}, MuJoCo {sm}.")
    if not disagree:
        notes.append(f"- No energy differs by more than {DISAGREE_FRAC:.0%}.")
    top = max((v for v in (lp[1], lm[1]) if math.isfinite(v)), default=math.nan)
    if math.isfinite(top):
        notes.append(
            f"- Heights are multiples of h = {h} m; the highest rolled, "
            f"{height_label(top * h, h)}, is {top * h:.3f} m."
        )
    return notes
