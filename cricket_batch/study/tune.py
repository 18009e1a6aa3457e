"""``cricket tune``: a walking gait's parameters tuned for energy by CMA-ES.

A parameter is a ``[gait]`` key as the tuned gait reads it: a candidate sets that gait's
own values (``[gaits.GAIT]``, :meth:`Config.for_gait`), so the other gait is untouched.

The search runs in [0, 1]^n (:mod:`.tune_params` maps it onto the parameters' bounds) with
the ``cma`` package's ask/tell interface.  One candidate is one parameter set for all the
run's heights; its *evaluation* runs the gait at every height and seed (``seeds`` perturb
friction, payload and start as in a sweep) and scores it by the energy its threshold
uses (``study.table.THRESHOLD_GAIT``: the rear-body gait's phase energy ``energy_gait_j``
for T_rb, the whole-body trial's ``energy_total_j`` for T_wb), averaged over the trials.
A trial that fails, or whose measured stability margin falls below the gait's
``stability_margin_m``, scores a penalty instead (:func:`score`), so the search moves away from it.
Evaluation 0 is the config's own parameters (the hand-tuned reference), not told to CMA.

A generation's trials are one batch for a sweep executor (local pool or Ray).  Every
finished trial is a row of ``OUT/trials.parquet`` and every finished evaluation one of
``OUT/evaluations.parquet`` (atomic rewrites).  Resuming replays: the same seed asks the
same candidates, whose trials are found in the rows by trial id (no pickled optimiser),
so an interrupted run ends where an uninterrupted one does.  After every generation
``OUT/tuned.toml`` (a config that ``extends`` the tuned one, with the best feasible set)
and ``OUT/energy_per_evaluation.png`` are rewritten.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from ..io import atomic_write_json, atomic_write_text, write_parquet
from ..model.config import Config, default_config_path, height_label
from .executors import TrialSpec, make_executor
from .row import file_meta, identify, is_broken
from .tune_params import Space

TRIALS_FILE = "trials.parquet"
EVALS_FILE = "evaluations.parquet"
SETTINGS_FILE = "tune.json"
TUNED_FILE = "tuned.toml"
FIGURE_FILE = "energy_per_evaluation.png"
TRIALS_EVERY_S = 2.0  # trials.parquet: rewritten when an evaluation ends, else at most this often
TABLE_TO_ROW = {"energy_mean_j": "energy_total_j", "energy_gait_mean_j": "energy_gait_j"}


class TuneInputError(ValueError):
    """The tuning cannot start as asked (one line: bad input, exit status 2)."""


def energy_column(gait: str) -> tuple[str, str]:
    """(threshold name, row column) of the energy a gait's threshold uses."""
    from .table import THRESHOLD_GAIT

    for name, (g, col) in THRESHOLD_GAIT.items():
        if g == gait:
            return name, TABLE_TO_ROW[col]
    known = ", ".join(g for g, _ in THRESHOLD_GAIT.values())
    raise TuneInputError(f"unknown gait '{gait}' to tune (choose {known})")


@dataclass(frozen=True)
class TuneSettings:
    gait: str
    heights_m: tuple[float, ...]
    seeds: int
    budget: int  # evaluations, the config's own (evaluation 0) included
    keys: tuple[str, ...]
    seed: int = 0  # of the search
    sigma0: float = 0.2  # CMA's initial step, in the [0, 1] box
    popsize: int | None = None  # None: CMA's default, 4 + 3 ln n
    penalty_j: float = 1000.0  # see score()

    def check(self) -> None:
        energy_column(self.gait)
        if self.budget < 1:
            raise TuneInputError(f"--budget must be at least 1 evaluation, got {self.budget}")
        if self.seeds < 1:
            raise TuneInputError(f"--seeds must be at least 1, got {self.seeds}")
        if not self.heights_m:
            raise TuneInputError("no step heights to tune on")
        if not self.sigma0 > 0 or not self.sigma0 <= 1:
            raise TuneInputError(f"--sigma must be in (0, 1], got {self.sigma0}")
        if self.popsize is not None and self.popsize < 2:
            raise TuneInputError(f"--popsize must be at least 2, got {self.popsize}")
        if not self.penalty_j > 0:
            raise TuneInputError(f"--penalty-j must be positive, got {self.penalty_j}")
        if not self.keys:
            raise TuneInputError("no parameters to tune")


@dataclass
class TuneProgress:
    """What the callback gets after every finished trial."""

    evaluations: int  # finished evaluations
    budget: int
    generation: int  # -1: the config's own parameters
    trials_done: int  # of this generation's batch (cached ones included)
    trials_total: int
    best_objective_j: float  # nan until an evaluation finished
    best_feasible: bool
    reference_objective_j: float  # evaluation 0 (the config's own)


@dataclass
class TuneResult:
    out: Path
    evaluations: pd.DataFrame
    best: dict | None  # the best feasible evaluation's row, None if none was feasible
    reference: dict | None  # evaluation 0
    trials_run: int = 0  # trials run by this call (not found in OUT)
    extra: dict = field(default_factory=dict)


# ------------------------------------------------------------------------ scoring
def score(row: dict, cfg: Config, gait: str, penalty_j: float) -> tuple[float, bool]:
    """(score, feasible) of one trial.  Feasible: it climbed and its measured margin
    (``stability_margin_min_m``; NaN: not measured) is at least the config's; its score
    is then its energy.  Short of margin: energy + P (1 + shortfall / margin).  Failed
    (or errored): 2 P + P (1 - distance / D), D = step distance + body length + pod
    length (a failure further along scores less).  P = ``penalty_j``."""
    _, col = energy_column(gait)
    m_cfg = cfg.for_gait(gait).gait.stability_margin_m
    if not row.get("success") or is_broken(row.get("failure_reason")):
        far = cfg.world.step_distance_m + cfg.robot.body_length_m + cfg.robot.dh[3].a_m
        d = _num(row.get("distance_m"))
        frac = min(1.0, max(0.0, d / far)) if math.isfinite(d) else 0.0
        return 2 * penalty_j + penalty_j * (1.0 - frac), False
    energy = _num(row.get(col))
    if not math.isfinite(energy):
        return 3 * penalty_j, False
    m = _num(row.get("stability_margin_min_m"))
    if math.isfinite(m) and m < m_cfg:
        scale = max(m_cfg, 0.1 * cfg.h_m)
        return energy + penalty_j * (1.0 + (m_cfg - m) / scale), False
    return energy, True


def _num(v) -> float:
    try:
        return float(v) if v is not None else math.nan
    except (TypeError, ValueError):
        return math.nan


# ------------------------------------------------------------------------ the output folder
def _settings_doc(cfg: Config, s: TuneSettings) -> dict:
    doc = asdict(s)
    doc["heights_m"] = list(s.heights_m)
    doc["keys"] = list(s.keys)
    doc["config_hash"] = cfg.hash()
    return doc


def check_out(out: Path, cfg: Config, s: TuneSettings, fresh: bool) -> None:
    """Refuse a folder holding a tuning of other settings (unless ``fresh``)."""
    f = out / SETTINGS_FILE
    if fresh or not f.exists():
        return
    try:
        old = json.loads(f.read_text())
    except (OSError, ValueError):
        raise TuneInputError(f"{f} does not read back: use --fresh or another --out") from None
    new = _settings_doc(cfg, s)
    diff = [k for k in new if k != "budget" and old.get(k) != new[k]]
    if diff:
        raise TuneInputError(
            f"{out} holds a tuning with other {', '.join(diff)}: use --fresh or another --out"
        )


def _prepare(out: Path, cfg: Config, s: TuneSettings, fresh: bool) -> dict[str, dict]:
    """Make ``out``, record the settings, return the finished trials by trial id."""
    check_out(out, cfg, s, fresh)
    if fresh:
        for name in (TRIALS_FILE, EVALS_FILE, SETTINGS_FILE, TUNED_FILE, FIGURE_FILE):
            (out / name).unlink(missing_ok=True)
    out.mkdir(parents=True, exist_ok=True)
    for tmp in out.glob(".*.tmp"):  # left by a killed writer
        tmp.unlink(missing_ok=True)
    atomic_write_json(out / SETTINGS_FILE, _settings_doc(cfg, s))
    path = out / TRIALS_FILE
    if not path.exists():
        return {}
    df = pd.read_parquet(path)
    return {r["trial_id"]: r for r in df.to_dict("records")}


# ------------------------------------------------------------------------ the search
def _make_es(space: Space, cfg: Config, s: TuneSettings):
    import cma

    rng = np.random.default_rng(s.seed)
    opts = {
        "bounds": [0.0, 1.0],
        "randn": lambda lam, n: rng.standard_normal((lam, n)),
        "seed": float("nan"),  # the randn above is the only randomness
        "verbose": -9,
        "verb_disp": 0,
        "verb_log": 0,
        "verb_filenameprefix": os.devnull,
        "maxfevals": float("inf"),
        "tolfun": 0.0,
        "tolx": 0.0,
        "tolfunhist": 0.0,
        "tolstagnation": 10**9,
    }
    if s.popsize is not None:
        opts["popsize"] = s.popsize
    return cma.CMAEvolutionStrategy(space.start(cfg), s.sigma0, opts)


class _Run:
    """The state of one call of :func:`tune`: the finished trials (by id), the
    evaluations, the files they go to, the progress callback."""

    def __init__(self, cfg, s, space, out, executor, progress, done):
        self.cfg, self.s, self.space, self.out = cfg, s, space, out
        self.executor, self.progress = executor, progress
        self.hash = cfg.hash()
        self.done: dict[str, dict] = done
        self.evals: list[dict] = []
        self.trials_run = 0
        self.figure_t = self.trials_t = time.monotonic()
        self.draw = None  # the figure's drawer (see :func:`tune`)
        self.threshold, self.col = energy_column(s.gait)

    def specs(self, x) -> list[TrialSpec]:
        ov = self.space.overrides(x)
        out = []
        for h in self.s.heights_m:
            for seed in range(self.s.seeds):
                tid = identify(self.cfg, self.s.gait, h, seed, ov).trial_id
                out.append(TrialSpec(tid, self.s.gait, h, seed, ov))
        return out

    def generation(self, gen: int, xs: list) -> list[float]:
        """Evaluate the candidates ``xs`` (one batch for the executor); their objectives."""
        per = [self.specs(x) for x in xs]
        todo = {sp.trial_id: sp for specs in per for sp in specs if sp.trial_id not in self.done}
        total = sum(len(p) for p in per)
        pending = set(range(len(xs)))
        base = len(self.evals)
        n_done = total - sum(1 for specs in per for sp in specs if sp.trial_id in todo)
        self._finish_ready(gen, base, xs, per, pending)
        self._tell_progress(gen, n_done, total)
        if not todo:
            return [self._objective(specs)[0] for specs in per]
        try:
            for oc in self.executor.run(self.cfg, self.hash, list(todo.values())):
                self.done[oc.spec.trial_id] = self._trial_row(dict(oc.row), oc.spec)
                self.trials_run += 1
                n_done += sum(1 for specs in per for sp in specs if sp.trial_id == oc.spec.trial_id)
                finished = len(pending)
                self._finish_ready(gen, base, xs, per, pending)
                if len(pending) < finished or time.monotonic() - self.trials_t > TRIALS_EVERY_S:
                    self._write_trials()
                self._tell_progress(gen, n_done, total)
        finally:  # interrupted too: what finished is kept for the resume
            self._write_trials()
        return [self._objective(specs)[0] for specs in per]

    def _trial_row(self, row: dict, spec: TrialSpec) -> dict:
        sc, ok = score(row, self.cfg, self.s.gait, self.s.penalty_j)
        keep = ("trial_id", "gait", "step_height_m", "step_height_h", "seed", "success")
        out = {k: row.get(k) for k in keep}
        out["step_height_m"] = float(spec.step_height_m)
        out["seed"] = int(spec.seed)
        for k in ("failure_reason", "failure_detail"):
            out[k] = None if row.get(k) is None else str(row.get(k))
        for k in (self.col, "energy_total_j", "duration_s", "stability_margin_min_m",
                  "planned_margin_min_m", "distance_m"):  # fmt: skip
            out[k] = _num(row.get(k))
        out["score_j"], out["feasible"] = float(sc), bool(ok)
        for key, v in spec.overrides:
            out[key] = float(v)
        return out

    def _objective(self, specs) -> tuple[float, dict]:
        rows = [self.done[sp.trial_id] for sp in specs]
        scores = [r["score_j"] for r in rows]
        energies = [_num(r.get(self.col)) for r in rows]
        margins = [_num(r.get("stability_margin_min_m")) for r in rows]
        fin = [m for m in margins if math.isfinite(m)]
        info = {
            "objective_j": float(np.mean(scores)),
            "feasible": bool(all(r["feasible"] for r in rows)),
            "successes": int(sum(bool(r["success"]) for r in rows)),
            "trials": len(rows),
            "energy_mean_j": float(np.mean(energies)) if rows else math.nan,
            "margin_min_m": float(min(fin)) if fin else math.nan,
            "duration_mean_s": float(np.mean([_num(r.get("duration_s")) for r in rows])),
        }
        return info["objective_j"], info

    def _finish_ready(self, gen, base, xs, per, pending) -> None:
        for i in sorted(pending):
            if all(sp.trial_id in self.done for sp in per[i]):
                pending.discard(i)
                _, info = self._objective(per[i])
                row = {"evaluation": base + i, "generation": gen, "candidate": i}
                row.update(info)
                for k, xi, v in zip(self.space.keys, xs[i], self.space.values(xs[i]), strict=True):
                    row[k] = v
                    row[f"x_{k}"] = float(xi)
                self.evals.append(row)
                self.evals.sort(key=lambda e: e["evaluation"])
                self._write_evals()

    def _write_trials(self) -> None:
        self.trials_t = time.monotonic()
        df = pd.DataFrame(list(self.done.values()))
        write_parquet(self.out / TRIALS_FILE, df, file_meta(self.hash, self.cfg.sim.engine))

    def _write_evals(self) -> None:
        df = pd.DataFrame(self.evals)
        write_parquet(self.out / EVALS_FILE, df, file_meta(self.hash, self.cfg.sim.engine))

    def best(self) -> dict | None:
        ok = [e for e in self.evals if e["feasible"]]
        return min(ok, key=lambda e: (e["objective_j"], e["evaluation"])) if ok else None

    def _tell_progress(self, gen: int, n_done: int, total: int) -> None:
        if self.progress is None:
            return
        best = self.best()
        anyb = min(self.evals, key=lambda e: e["objective_j"]) if self.evals else None
        pick = best or anyb
        ref = self.evals[0]["objective_j"] if self.evals else math.nan
        self.progress(
            TuneProgress(
                len(self.evals), self.s.budget, gen, n_done, total,
                pick["objective_j"] if pick else math.nan, best is not None, ref,
            )
        )  # fmt: skip


def tune(
    cfg: Config,
    s: TuneSettings,
    out: Path,
    *,
    executor: str | object = "local",
    jobs: int | None = None,
    fresh: bool = False,
    progress: Callable[[TuneProgress], None] | None = None,
    config_path: Path | None = None,
    command: str = "",
    draw: Callable[[pd.DataFrame, Path, str], object] | None = None,
) -> TuneResult:
    """Tune ``s.keys`` of ``cfg``'s ``[gait]`` for ``s.gait`` (see the module docstring).
    ``executor`` is ``local``, ``ray`` or an object with the executors' ``run``; ``draw``
    (evaluations, path, threshold name) draws the figure of energy per evaluation (the
    caller's: :func:`cricket_batch.report.tune_figure.energy_per_evaluation`)."""
    s.check()
    space = Space.of(cfg, s.keys, s.gait)
    space.check(cfg)
    out = Path(out)
    done = _prepare(out, cfg, s, fresh)
    ex = make_executor(executor, jobs) if isinstance(executor, str) else executor
    run = _Run(cfg, s, space, out, ex, progress, done)
    run.draw = draw
    es = _make_es(space, cfg, s)
    try:
        run.generation(-1, [space.start(cfg)])  # the config's own parameters
        gen = 0
        while len(run.evals) < s.budget:
            xs = [np.asarray(x, dtype=float) for x in es.ask()]
            left = s.budget - len(run.evals)
            f = run.generation(gen, xs[:left])
            if left >= len(xs):
                es.tell(xs, f)
            write_outputs(run, config_path, command, last=False)
            gen += 1
    finally:  # interrupted too: the best so far is in tuned.toml
        write_outputs(run, config_path, command)
    evals = pd.DataFrame(run.evals)
    return TuneResult(out, evals, run.best(), run.evals[0], run.trials_run)


# ------------------------------------------------------------------------ results
def extends_value(config_path: Path | None, out: Path) -> str:
    """What ``extends`` in ``OUT/tuned.toml`` says: ``cricket:NAME`` for a packaged config,
    else the config's path relative to ``out``."""
    path = Path(config_path).resolve() if config_path is not None else default_config_path()
    packaged = default_config_path().parent
    if path.parent == packaged:
        return f"cricket:{path.stem}"
    return os.path.relpath(path, Path(out).resolve())


def tuned_toml(run: _Run, config_path: Path | None, command: str) -> str | None:
    best = run.best()
    if best is None:
        return None
    s, cfg, ref = run.s, run.cfg, run.evals[0]
    hs = ", ".join(height_label(h, cfg.h_m) for h in s.heights_m)
    lines = [
        f"# {s.gait} gait parameters tuned for energy by CMA-ES ({run.threshold}: the row's",
        f"# {run.col}, mean over heights {hs} and seeds 0-{s.seeds - 1}, {cfg.sim.engine}).",
        f"# made by: {command}" if command else "# made by: cricket tune",
        f"# best of {len(run.evals)} evaluations: evaluation {best['evaluation']}, "
        f"{best['energy_mean_j']:.1f} J (the config's own: {ref['energy_mean_j']:.1f} J, "
        f"{'climbed' if ref['feasible'] else 'not feasible'}); least measured margin "
        f"{best['margin_min_m']:.3f} m.",
        f'extends = "{extends_value(config_path, run.out)}"',
        "",
        f"[gaits.{s.gait}]",
    ]
    lines += [f"{k} = {best[k]!r}" for k in s.keys]
    return "\n".join(lines) + "\n"


FIGURE_EVERY_S = 60.0  # during a run the figure is redrawn at most this often


def write_outputs(run: _Run, config_path: Path | None, command: str, last: bool = True) -> None:
    """``tuned.toml`` (when a feasible candidate exists) and the figure (at the end, and
    during the run at most every ``FIGURE_EVERY_S``)."""
    text = tuned_toml(run, config_path, command)
    if text is not None:
        atomic_write_text(run.out / TUNED_FILE, text)
    now = time.monotonic()
    if not last and now - run.figure_t < FIGURE_EVERY_S:
        return
    run.figure_t = now
    if run.evals and run.draw is not None:
        run.draw(pd.DataFrame(run.evals), run.out / FIGURE_FILE, run.threshold)


def clear(out: Path) -> None:
    """Remove a tuning folder's files (tests)."""
    shutil.rmtree(out, ignore_errors=True)
