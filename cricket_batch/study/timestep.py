"""The time-step study (``cricket timestep``): rolling, both gaits and the transition at a
few heights and seeds on each engine, at the default physics step, at half of it, and at
the paper's single 2 ms step; what halving the physics step changes in energy, duration
and outcome.

The control period is the config's ``sim.dt_s`` throughout (the paper's 2 ms: the gaits,
the servo targets, the belt commands and the meter's records); what varies is the number
of physics steps under it (:data:`SUBSTEP_KEYS`, one key per engine).  The runs of an
engine (:func:`settings`):

* ``before``: one physics step per control step (the paper's single 2 ms step);
* ``default``: the config's physics steps; ``half``: twice as many (half the step);
* ``nudged``: the default, with the step placed :data:`NUDGE_M` further: the trial's own
  sensitivity to a change far below any physical tolerance, the floor under any
  convergence test of a trial whose gait decides on contacts.

Each run is a study of its own (``OUT/<engine>/<run>/sweep``, its threshold table from
that sweep's walking trials, the transition trials with that table in ``.../transition``),
so a transition's switch follows the thresholds measured at its setting.  The rows of
every run are gathered into ``OUT/timestep.parquet``; :func:`compare` sets the runs side
by side; the report layer (``report/timestep.py``) writes the tables and the figure.
"""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from ..control.registry import GAITS, TRANSITION
from ..io import write_parquet
from ..model.config import Config
from ..model.overrides import apply_overrides
from .row import file_meta
from .sweep import Grid, SweepInputError, read_trials, run_sweep
from .table import build_table, load_sweep_rows, write_table
from .transitions import run_transitions

ENGINES = ("pybullet", "mujoco")
# physics steps per control step, per engine (urdf/cricket/README.md, "Time step")
SUBSTEP_KEYS = {"pybullet": "pybullet.traction_substeps", "mujoco": "mujoco.physics_substeps"}
MAX_SUBSTEPS = 16  # the config's bound on both keys
HEIGHTS_H = (1.0, 2.0, 3.0, 3.5)
SEEDS = 3
TOLERANCE_FRAC = 0.01  # the convergence criterion: at most 1 % energy when halved
NUDGE_M = 1e-5  # the nudged run: the step this much further from the robot (10 micrometres)
PARQUET = "timestep.parquet"
# (run, finer or changed run, label): the pairs :func:`compare` sets side by side
PAIRS = (
    ("default", "half", "physics step halved"),
    ("before", "default", "single 2 ms step -> default"),
    ("default", "nudged", "step 10 \u00b5m further"),
)
COLUMNS = [
    "engine",
    "run",
    "dt_s",
    "physics_substeps",
    "physics_dt_s",
    "nudge_m",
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


def physics_substeps(cfg: Config, engine: str) -> int:
    """The physics steps per control step of ``cfg`` on ``engine``."""
    section, _, key = SUBSTEP_KEYS[engine].partition(".")
    return int(getattr(getattr(cfg, section), key))


def settings(cfg: Config, engine: str, before: bool = True, nudge: bool = True) -> list:
    """The runs of one engine: ``(name, physics substeps, nudge m)``; ``before`` only
    where the default is not already one physics step per control step."""
    k = physics_substeps(cfg, engine)
    if 2 * k > MAX_SUBSTEPS:
        raise SweepInputError(
            f"{SUBSTEP_KEYS[engine]} = {k}: halving it needs {2 * k} (at most {MAX_SUBSTEPS})"
        )
    out = [("before", 1, 0.0)] if before and k > 1 else []
    out += [("default", k, 0.0), ("half", 2 * k, 0.0)]
    if nudge:
        out.append(("nudged", k, NUDGE_M))
    return out


def run_folder(out: Path, engine: str, name: str) -> Path:
    return Path(out) / engine / name


def check_inputs(engines, heights_h, seeds: int) -> None:
    """Refuse (SweepInputError) a study that cannot be compared."""
    bad = [e for e in engines if e not in ENGINES]
    if bad or not engines:
        raise SweepInputError(f"--engines: choose among {', '.join(ENGINES)}, got {bad or '[]'}")
    if not heights_h or any(h <= 0 for h in heights_h):
        raise SweepInputError("--heights: positive multiples of h")
    if seeds < 1:
        raise SweepInputError(f"--seeds must be >= 1, got {seeds}")


def run_timestep(
    cfg: Config,
    out: Path,
    *,
    engines=ENGINES,
    heights_h=HEIGHTS_H,
    seeds: int = SEEDS,
    transition: bool = True,
    before: bool = True,
    nudge: bool = True,
    jobs: int | None = None,
    progress=None,
    say=lambda text, err=False: None,
) -> pd.DataFrame:
    """Run the study into ``out`` (resumable like its sweeps); returns its rows (also
    written to ``out/timestep.parquet``)."""
    check_inputs(engines, heights_h, seeds)
    runs = {e: settings(apply_overrides(cfg, (("sim.engine", e),)), e, before, nudge)
            for e in engines}  # fmt: skip
    out = Path(out)
    frames = []
    for engine in engines:
        for name, k, nudge_m in runs[engine]:
            sets = [("sim.engine", engine), (SUBSTEP_KEYS[engine], k)]
            if nudge_m:
                sets.append(("world.step_distance_m", cfg.world.step_distance_m + nudge_m))
            scfg = apply_overrides(cfg, tuple(sets))
            folder = run_folder(out, engine, name)
            df = _one_run(scfg, folder, heights_h, seeds, transition, jobs, progress, say)
            df["engine"], df["run"], df["nudge_m"] = engine, name, nudge_m
            df["dt_s"], df["physics_substeps"] = scfg.sim.dt_s, k
            df["physics_dt_s"] = scfg.sim.dt_s / k
            frames.append(df[COLUMNS])
    rows = pd.concat(frames, ignore_index=True)
    write_parquet(out / PARQUET, rows, file_meta(cfg.hash(), cfg.sim.engine))
    return rows


def _one_run(cfg: Config, folder: Path, heights_h, seeds, transition, jobs, progress, say):
    heights = tuple(round(k * cfg.h_m, 9) for k in heights_h)
    res = run_sweep(
        cfg, Grid(heights, tuple(GAITS), seeds, ()), folder / "sweep", jobs=jobs, progress=progress
    )
    say(f"{cfg.sim.engine} {folder.name}: {res.manifest['counts']['total']} trials -> {folder}")
    frames = [read_trials(folder / "sweep")]
    if transition:
        rows, chash = load_sweep_rows([folder / "sweep"])
        tpath = write_table(
            folder / "table.parquet", build_table(rows, cfg.h_m, cfg), chash, cfg.h_m, cfg
        )
        run_transitions(
            cfg, tpath, heights, seeds, folder / "transition", baseline=False, jobs=jobs,
            progress=progress,
        )  # fmt: skip
        t = read_trials(folder / "transition")
        frames.append(t[t["gait"] == TRANSITION])
    df = pd.concat(frames, ignore_index=True)
    for c in COLUMNS:
        if c not in df:
            df[c] = None
    return df


def compare(rows: pd.DataFrame) -> pd.DataFrame:
    """The pairs of :data:`PAIRS` present, for every engine, gait, height and seed:
    ``pair`` (the first run's name and the second's), ``label``, the energies and durations
    of both, ``energy_change_frac = E(second) / E(first) - 1``, and whether the outcome
    (success, failure reason, the switch and its gait) is the same."""
    keys = ["engine", "gait", "step_height_m", "seed"]
    out = []
    for engine in dict.fromkeys(rows["engine"]):
        mine = rows[rows["engine"] == engine]
        for a, b, label in PAIRS:
            ra, rb = mine[mine["run"] == a], mine[mine["run"] == b]
            if ra.empty or rb.empty:
                continue
            j = ra.set_index(keys).join(rb.set_index(keys), how="inner", suffixes=("", "_2"))
            out += _pairs(j, keys, f"{a}/{b}", label)
    return pd.DataFrame(out)


def _pairs(j: pd.DataFrame, keys, pair: str, label: str) -> list[dict]:
    out = []
    for key, r in j.iterrows():
        same = (
            bool(r["success"]) == bool(r["success_2"])
            and _same(r["failure_reason"], r["failure_reason_2"])
            and _same(r["switched"], r["switched_2"])
            and _same(r["switch_gait"], r["switch_gait_2"])
        )
        e0, e1 = float(r["energy_total_j"]), float(r["energy_total_j_2"])
        out.append(
            dict(
                zip(keys, key, strict=True),
                pair=pair,
                label=label,
                energy_j=e0,
                energy_2_j=e1,
                energy_change_frac=e1 / e0 - 1.0 if e0 > 0 else float("nan"),
                duration_s=float(r["duration_s"]),
                duration_2_s=float(r["duration_s_2"]),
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
