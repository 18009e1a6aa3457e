"""The time-step study (``cricket timestep``): rolling, both gaits and the transition at a
few heights and seeds, at several time steps, on each engine; what halving the step
changes in energy, duration and outcome.

For each engine and step ``dt`` the config with ``sim.dt_s = dt`` runs its own sweep
(``OUT/<engine>/dt_<ms>ms/sweep``), its own threshold table from that sweep's walking
trials, and the transition trials with that table (``.../transition``): each step is a
study of its own, so a transition's switch follows the thresholds measured at its step.
The rows of every step are gathered into ``OUT/timestep.parquet`` (one row per engine,
gait, height, seed and step); :func:`compare` sets each step beside the next finer one.
The report layer (``report/timestep.py``) writes the markdown table and the figure.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..control.registry import GAITS, TRANSITION
from ..io import write_parquet
from ..model.config import Config
from ..model.overrides import apply_overrides
from .row import file_meta
from .sweep import Grid, SweepInputError, read_table, run_sweep
from .table import build_table, load_sweep_rows, write_table
from .transitions import run_transitions

ENGINES = ("pybullet", "mujoco")
DTS_S = (0.002, 0.001, 0.0005)
HEIGHTS_H = (1.0, 2.0, 3.0, 3.5)
SEEDS = 3
TOLERANCE_FRAC = 0.01  # the convergence criterion: at most 1 % energy per halving
PARQUET = "timestep.parquet"
COLUMNS = [
    "engine",
    "dt_s",
    "traction_substeps",
    "physics_dt_s",
    "gait",
    "step_height_m",
    "seed",
    "success",
    "failure_reason",
    "energy_total_j",
    "duration_s",
    "switched",
    "switch_gait",
]


def step_folder(out: Path, engine: str, dt_s: float, substeps: int | None = None) -> Path:
    tail = f"_substeps{substeps}" if substeps is not None else ""
    return Path(out) / engine / f"dt_{dt_s * 1000:g}ms{tail}"


def check_inputs(engines, dts_s, heights_h, seeds: int) -> None:
    """Refuse (SweepInputError) a study that cannot be compared."""
    bad = [e for e in engines if e not in ENGINES]
    if bad or not engines:
        raise SweepInputError(f"--engines: choose among {', '.join(ENGINES)}, got {bad or '[]'}")
    if len(dts_s) < 2 or any(not (0 < d <= 0.02) for d in dts_s):
        raise SweepInputError("--dts: at least two steps, each in (0, 20] ms")
    if not heights_h or any(h <= 0 for h in heights_h):
        raise SweepInputError("--heights: positive multiples of h")
    if seeds < 1:
        raise SweepInputError(f"--seeds must be >= 1, got {seeds}")


def run_timestep(
    cfg: Config,
    out: Path,
    *,
    engines=ENGINES,
    dts_s=DTS_S,
    heights_h=HEIGHTS_H,
    seeds: int = SEEDS,
    transition: bool = True,
    pybullet_substeps: tuple = (),
    jobs: int | None = None,
    progress=None,
    say=lambda text, err=False: None,
) -> pd.DataFrame:
    """Run the study into ``out`` (resumable like its sweeps); returns its rows (also
    written to ``out/timestep.parquet``).  ``pybullet_substeps``: more values of
    ``pybullet.traction_substeps`` run on PyBullet at the first (coarsest) step: its
    physics step halved under the same control period."""
    check_inputs(engines, dts_s, heights_h, seeds)
    if any(int(k) < 1 for k in pybullet_substeps):
        raise SweepInputError("--pybullet-substeps: positive integers")
    out = Path(out)
    frames = []
    for engine in engines:
        extra = [int(k) for k in pybullet_substeps] if engine == "pybullet" else []
        for k in [None, *(k for k in extra if k != cfg.pybullet.traction_substeps)]:
            for dt in dts_s if k is None else dts_s[:1]:
                sets = [("sim.engine", engine), ("sim.dt_s", float(dt))]
                if k is not None:
                    sets.append(("pybullet.traction_substeps", k))
                scfg = apply_overrides(cfg, tuple(sets))
                frames.append(
                    _one_step(scfg, k, out, heights_h, seeds, transition, jobs, progress, say)
                )
    rows = pd.concat(frames, ignore_index=True)
    write_parquet(out / PARQUET, rows, file_meta(cfg.hash(), cfg.sim.engine))
    return rows


def _one_step(cfg: Config, k, out: Path, heights_h, seeds, transition, jobs, progress, say):
    engine, dt = cfg.sim.engine, cfg.sim.dt_s
    folder = step_folder(out, engine, dt, k)
    heights = tuple(round(k * cfg.h_m, 9) for k in heights_h)
    res = run_sweep(
        cfg, Grid(heights, tuple(GAITS), seeds, ()), folder / "sweep", jobs=jobs, progress=progress
    )
    say(f"{engine} dt {dt * 1000:g} ms: {res.manifest['counts']['total']} trials -> {folder}")
    frames = [read_table(folder / "sweep")]
    if transition:
        rows, chash = load_sweep_rows([folder / "sweep"])
        tpath = write_table(
            folder / "table.parquet", build_table(rows, cfg.h_m), chash, cfg.h_m, cfg
        )
        run_transitions(
            cfg,
            tpath,
            heights,
            seeds,
            folder / "transition",
            baseline=False,
            jobs=jobs,
            progress=progress,
        )
        t = read_table(folder / "transition")
        frames.append(t[t["gait"] == TRANSITION])
    df = pd.concat(frames, ignore_index=True)
    df["engine"] = engine
    df["dt_s"] = dt
    df["traction_substeps"] = cfg.pybullet.traction_substeps if engine == "pybullet" else 1
    df["physics_dt_s"] = dt / df["traction_substeps"]
    for c in COLUMNS:
        if c not in df:
            df[c] = None
    return df[COLUMNS]


def compare(rows: pd.DataFrame) -> pd.DataFrame:
    """Each run beside the one with half its step, for every engine, gait, height and
    seed: ``halving = "step"`` (``dt_s`` halved, the control period and the physics step
    together) or ``"physics"`` (the same ``dt_s``, twice the PyBullet traction substeps).
    Columns: the energies and durations of both, ``energy_change_frac = E(half) / E - 1``,
    and whether the outcome (success, failure reason, the switch and its gait) is the
    same; ``label`` names the pair."""
    keys = ["engine", "gait", "step_height_m", "seed"]
    runs = rows[["engine", "dt_s", "traction_substeps"]].drop_duplicates()
    runs = runs.sort_values(["engine", "traction_substeps", "dt_s"], ascending=[True, True, False])
    out = []
    for r in runs.itertuples():
        for halving, fine_dt, fine_k in (
            ("step", r.dt_s / 2, r.traction_substeps),
            ("physics", r.dt_s, 2 * r.traction_substeps),
        ):
            sel = runs[(runs.engine == r.engine) & (runs.traction_substeps == fine_k)]
            sel = sel[(sel.dt_s - fine_dt).abs() < 1e-12]
            if sel.empty:
                continue
            a = _run_rows(rows, r.engine, r.dt_s, r.traction_substeps).set_index(keys)
            b = _run_rows(rows, r.engine, fine_dt, fine_k).set_index(keys)
            ms = f"{r.dt_s * 1000:g}"
            if halving == "step":
                label = f"{ms} -> {fine_dt * 1000:g} ms"
            else:
                label = f"{ms} ms, physics {r.dt_s / r.traction_substeps * 1000:g} -> "
                label += f"{fine_dt / fine_k * 1000:g} ms"
            out += _pairs(
                a.join(b, how="inner", rsuffix="_fine"),
                keys,
                halving,
                label,
                r.dt_s,
                r.traction_substeps,
            )
    return pd.DataFrame(out)


def _run_rows(rows, engine, dt_s, k):
    return rows[
        (rows.engine == engine) & ((rows.dt_s - dt_s).abs() < 1e-12) & (rows.traction_substeps == k)
    ]


def _pairs(j: pd.DataFrame, keys, halving, label, dt_s, k) -> list[dict]:
    out = []
    for key, r in j.iterrows():
        same = (
            bool(r["success"]) == bool(r["success_fine"])
            and _same(r["failure_reason"], r["failure_reason_fine"])
            and _same(r["switched"], r["switched_fine"])
            and _same(r["switch_gait"], r["switch_gait_fine"])
        )
        e0, e1 = float(r["energy_total_j"]), float(r["energy_total_j_fine"])
        out.append(
            dict(
                zip(keys, key, strict=True),
                halving=halving,
                label=label,
                dt_s=dt_s,
                traction_substeps=k,
                energy_j=e0,
                fine_energy_j=e1,
                energy_change_frac=e1 / e0 - 1.0 if e0 > 0 else float("nan"),
                duration_s=float(r["duration_s"]),
                fine_duration_s=float(r["duration_s_fine"]),
                success=bool(r["success"]),
                failure_reason=r["failure_reason"],
                same_outcome=same,
            )
        )
    return out


def _same(a, b) -> bool:
    na = a is None or (isinstance(a, float) and a != a)
    nb = b is None or (isinstance(b, float) and b != b)
    return (na and nb) or (not na and not nb and a == b)
