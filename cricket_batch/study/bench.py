"""Benchmark: ``python -m cricket_batch.study.bench --out results/bench.json`` (``make bench``).

Measures, on the default config unless ``--config`` says otherwise:

- ``python_per_step_frac``: the per-step Python work over the engine's step time: the wall
  time of the trial's stepping loops (settle + trial, from the first engine step to the
  last) minus the engine steps inside them, divided by those engine steps.  This is the
  foundation issue's "per-step Python work" (target <= 0.25).
- ``api_floor_frac``: the part of that which is PyBullet's own API calls (reading 16
  joints, commanding 16 torques, querying contacts and pod kinematics, one force per pod
  contact), timed call by call in the same trial: the floor any Python loop on
  PyBullet's API pays, whatever its own code costs (see :func:`measure_api_floor`).
- ``overhead_ratio``: wall time of a whole trial (``run_trial``: build, settle, control,
  meter, judge, series) divided by the time its own engine steps took (``Engine.step``,
  the same model and number of steps, nothing else).  ``overhead_ratio_vs_bare_model``
  divides by bare ``sim.step()`` calls on the freshly built model instead (see
  :func:`measure_overhead` for why that one flatters).
- ``real_time_factor``: simulated seconds (settle + trial) per wall second, one core.
- ``parallel_speedup_2``: a sweep of ``--trials`` (>= 8) trials with ``--jobs 2`` against
  ``--jobs 1`` (whole sweeps: pool start-up and file writes included).
- ``engines.pybullet`` and ``engines.mujoco``: the same trial (rolling 1h, seed 0) on each
  engine in the same run, each with ``real_time_factor``, ``overhead_ratio`` (over its
  bare engine steps: ``stepSimulation``; ``mj_step`` and a block's rollout call, its
  sensors included) and ``python_per_step_frac``; steps a block took past the trial's
  end count as overhead.  These alternate the engines trial by trial; beside them,
  ``overhead_ratio_back_to_back`` is the same trial run ``--repeats`` times in a row on one
  engine after one unmeasured run, as a sweep's worker runs its trials (not a target);
  ``mujoco_speedup`` = PyBullet's trial wall time over MuJoCo's (targets in
  ``engine_targets``).
- ``engines.<name>.walking.<gait>``: both walking gaits at 2h on each engine, in the same
  run: the same figures, each with a breakdown of where its time goes (see
  :mod:`.bench_walking`); ``walking_targets`` their targets.
- ``peak_rss_mb``: the largest peak resident set of a worker process (MB).
- ``series_bytes_per_sim_s``: bytes of series Parquet per simulated (sampled) second.

A benchmark, not a test: it reports the figures and the targets, and exits 0 either way.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import tempfile
import time
from pathlib import Path

from .bench_timing import (
    _physics_steps,
    _steps,
    _timed_trial,
    _TimedPyBullet,
    _verdict,
    trial_info,
)

TARGETS = {
    "python_per_step_frac": ("<=", 0.25),
    "real_time_factor": (">=", 10.0),
    "parallel_speedup_2": (">=", 1.7),
    "peak_rss_mb": ("<=", 300.0),
}


def measure_api_floor(cfg, gait: str, height_m: float, seed: int) -> dict:
    """The same trial once more with every PyBullet call timed: ``api_floor_frac`` is the
    wall time of the PyBullet calls other than ``stepSimulation`` made while stepping
    (state reads, torque commands, contact queries, forces; not the set-up's) over the
    engine steps.
    Any Python loop on PyBullet's API pays at least this, whatever its own code costs."""
    from ..engine import bullet as simmod
    from .trial import run_trial

    timed = _TimedPyBullet(simmod.p)
    simmod.p = timed
    try:
        row = run_trial(cfg, gait, height_m, seed).row
    finally:
        simmod.p = timed._module
    n = _steps(cfg, row)
    return {
        "api_calls": timed.calls,
        "api_calls_per_step": timed.calls / n,
        "us_per_step_api": 1e6 * timed.api_s / n,
        "us_per_step_engine": 1e6 * timed.engine_s / n,
        "api_floor_frac": timed.api_s / timed.engine_s,
    }


def measure_overhead(cfg, gait: str, height_m: float, seed: int, repeats: int) -> dict:
    """A whole trial against the engine steps of that same trial (same model, same
    states, same number of steps), ``repeats`` times (medians kept).

    Also, as a second baseline, the same number of bare ``sim.step()`` calls on the model
    as ``setup`` leaves it; with torque-mode servos nobody commands, that robot slumps
    onto the ground and its steps are dearer than the trial's, so this ratio flatters."""
    from .trial import setup

    walls, engines, cpus, loops, taken = [], [], [], [], []
    row = None
    for _ in range(repeats):
        wall, engine, cpu, row, loop, steps = _timed_trial(cfg, gait, height_m, seed)
        walls.append(wall)
        engines.append(engine)
        cpus.append(cpu)
        loops.append(loop)
        taken.append(steps)
    n = _steps(cfg, row)
    setup_s, bare_s = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        sim, _robot, _world, _pert = setup(cfg, height_m, seed)
        physics = _physics_steps(cfg, row)
        if physics > n:  # the trial's physics steps, of dt_s / substeps each
            sim.set_physics_substeps(physics // n)
        t1 = time.perf_counter()
        step = sim.step
        for _ in range(physics):
            step()
        t2 = time.perf_counter()
        sim.close()
        setup_s.append(t1 - t0)
        bare_s.append(t2 - t1)
    trial, engine = statistics.median(walls), statistics.median(engines)
    su, bare = statistics.median(setup_s), statistics.median(bare_s)
    sim_s = n * cfg.sim.dt_s
    return {
        "trial": trial_info(row, gait, height_m, seed),
        "steps": n,
        "engine_steps_taken": max(taken),  # more than steps: a block ran past the end
        "simulated_s": sim_s,
        "trial_wall_s": trial,
        "engine_steps_in_trial_s": engine,
        "setup_wall_s": su,
        "bare_steps_wall_s": bare,
        "trial_wall_s_all": walls,
        "engine_steps_in_trial_s_all": engines,
        "bare_steps_wall_s_all": bare_s,
        "loop_wall_s": statistics.median(loops),
        "python_per_step_frac": statistics.median(
            (lw - e) / e for lw, e in zip(loops, engines, strict=True)
        ),
        "us_per_step_python_in_loop": 1e6
        * statistics.median((lw - e) for lw, e in zip(loops, engines, strict=True))
        / n,
        "overhead_ratio": statistics.median(w / e for w, e in zip(walls, engines, strict=True)),
        "overhead_ratio_vs_bare_model": trial / bare,
        "real_time_factor": sim_s / trial,
        "real_time_factor_cpu": sim_s / statistics.median(cpus),
        "engine_real_time_factor": sim_s / engine,
        "us_per_step_trial": 1e6 * trial / n,
        "us_per_step_engine_in_trial": 1e6 * engine / n,
        "us_per_step_bare_model": 1e6 * bare / n,
    }


def measure_sweeps(cfg, heights: str, seeds: int, workdir: Path, repeats: int) -> dict:
    """Whole sweeps with ``--jobs 1`` and ``--jobs 2``, alternated ``repeats`` times; the
    fastest of each is kept (the least disturbed by other work on the machine)."""
    from .layout import SERIES
    from .sweep import make_grid, run_sweep

    grid = make_grid(cfg, heights=heights, gaits="rolling", seeds=seeds)
    out = {"grid": grid.describe(cfg.h_m)}
    runs: dict[int, dict] = {}
    for _ in range(repeats):
        for jobs in (1, 2):
            folder = workdir / f"jobs{jobs}"
            t0 = time.perf_counter()
            res = run_sweep(cfg, grid, folder, jobs=jobs, fresh=True)
            wall = time.perf_counter() - t0
            rss = [float(o.stats.get("peak_rss_mb") or 0.0) for o in res.outcomes]
            series_bytes = sum(p.stat().st_size for p in (folder / SERIES).glob("*.parquet"))
            sampled_s = float(res.table["duration_s"].sum())
            prev = runs.get(jobs)
            runs[jobs] = {
                "wall_s": min(wall, prev["wall_s"]) if prev else wall,
                "wall_s_all": [*(prev["wall_s_all"] if prev else []), wall],
                "trials": len(res.outcomes),
                "successes": res.successes,
                "broken": res.errors + res.crashed,
                "worker_peak_rss_mb": max(rss + [prev["worker_peak_rss_mb"] if prev else 0.0]),
                "worker_peak_rss_mb_median": statistics.median(rss) if rss else None,
                "series_bytes": series_bytes,
                "sampled_sim_s": sampled_s,
            }
    for r in runs.values():
        r["sim_s_per_wall_s"] = (r["sampled_sim_s"] + r["trials"] * cfg.sim.settle_s) / r["wall_s"]
    out["jobs1"], out["jobs2"] = runs[1], runs[2]
    out["parallel_speedup_2"] = runs[1]["wall_s"] / runs[2]["wall_s"]
    out["peak_rss_mb"] = max(r["worker_peak_rss_mb"] or 0.0 for r in runs.values())
    out["series_bytes_per_sim_s"] = runs[1]["series_bytes"] / runs[1]["sampled_sim_s"]
    return out


ENGINE_TARGETS = {
    "mujoco_speedup": (">=", 3.0),
    "mujoco_overhead_ratio": ("<=", 1.25),
    "mujoco_python_per_step_frac": ("<=", 0.25),
}


def measure_engines(cfg, gait: str, height_m: float, seed: int, repeats: int) -> dict:
    """The same trial on each engine, in the same run: ``engines.<name>`` with its
    ``real_time_factor``, ``overhead_ratio`` (trial wall time over its bare engine steps)
    and ``python_per_step_frac``; ``mujoco_speedup`` = PyBullet's trial wall time over
    MuJoCo's (medians of ``repeats``, the engines alternated)."""
    from ..engine import ENGINES

    keys = (
        "real_time_factor",
        "overhead_ratio",
        "python_per_step_frac",
        "us_per_step_trial",
        "us_per_step_engine_in_trial",
        "us_per_step_python_in_loop",
        "trial_wall_s",
    )
    runs: dict[str, list[dict]] = {name: [] for name in ENGINES}
    for _ in range(repeats):
        for name in ENGINES:
            c = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": name})})
            runs[name].append(measure_overhead(c, gait, height_m, seed, 1))
    out: dict = {"engines": {}}
    for name, rs in runs.items():
        fig = {k: statistics.median(r[k] for r in rs) for k in keys}
        fig["trial"] = rs[0]["trial"]
        fig["steps"] = rs[0]["steps"]
        out["engines"][name] = fig
    # the same trial back to back on one engine, as a sweep's worker runs its trials (the
    # figures above alternate the engines, so each trial starts with the other's caches);
    # reported beside them, not in the targets
    for name in ENGINES:
        c = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": name})})
        runs_b2b = [_timed_trial(c, gait, height_m, seed)[:2] for _ in range(repeats + 1)]
        ratios = [wall / engine for wall, engine in runs_b2b[1:]]  # the first unmeasured
        out["engines"][name]["overhead_ratio_back_to_back"] = statistics.median(ratios)
    pb, mj = out["engines"]["pybullet"], out["engines"]["mujoco"]
    out["mujoco_speedup"] = pb["trial_wall_s"] / mj["trial_wall_s"]
    out["engine_targets"] = _verdict(
        {
            "mujoco_speedup": out["mujoco_speedup"],
            "mujoco_overhead_ratio": mj["overhead_ratio"],
            "mujoco_python_per_step_frac": mj["python_per_step_frac"],
        },
        ENGINE_TARGETS,
    )
    return out


def run(
    config: Path | None,
    repeats: int,
    trials: int,
    workdir: Path | None,
    sweep_repeats: int = 2,
    walking_repeats: int = 3,
    sweeps: bool = True,
) -> dict:
    from importlib import metadata

    from .._version import __version__
    from ..model.config import load_config

    cfg = load_config(config)
    h_m = cfg.h_m
    started = time.strftime("%Y-%m-%dT%H:%M:%S%z")
    load_before = os.getloadavg()
    over = measure_overhead(cfg, "rolling", h_m, 0, repeats)
    floor = measure_api_floor(cfg, "rolling", h_m, 0)
    engines = measure_engines(cfg, "rolling", h_m, 0, repeats)
    if walking_repeats:
        from .bench_walking import measure_walking

        walk = measure_walking(cfg, walking_repeats)
        for name, gaits in walk["walking"].items():
            engines["engines"][name]["walking"] = gaits
        engines["walking_targets"] = walk["walking_targets"]
    seeds = max(1, -(-trials // 2))  # two heights
    if sweeps:
        with tempfile.TemporaryDirectory(prefix="cricket-bench-", dir=workdir) as tmp:
            sw = measure_sweeps(cfg, "1h,2h", seeds, Path(tmp), sweep_repeats)
    else:
        nan = float("nan")
        sw = {"parallel_speedup_2": nan, "peak_rss_mb": nan, "series_bytes_per_sim_s": nan}
    figures = {
        "python_per_step_frac": over["python_per_step_frac"],
        "api_floor_frac": floor["api_floor_frac"],
        "overhead_ratio": over["overhead_ratio"],
        "real_time_factor": over["real_time_factor"],
        "parallel_speedup_2": sw["parallel_speedup_2"],
        "peak_rss_mb": sw["peak_rss_mb"],
        "series_bytes_per_sim_s": sw["series_bytes_per_sim_s"],
    }
    return {
        **{k: round(v, 4) for k, v in figures.items()},
        "overhead_ratio_vs_bare_model": round(over["overhead_ratio_vs_bare_model"], 4),
        "real_time_factor_cpu": round(over["real_time_factor_cpu"], 4),
        "targets": _verdict(figures, TARGETS),
        **engines,
        "overhead": over,
        "api_floor": floor,
        "sweeps": sw,
        "config_hash": cfg.hash(),
        "machine": {
            "cpu_count": os.cpu_count(),
            "python": platform.python_version(),
            "platform": platform.platform(),
            "pybullet": metadata.version("pybullet"),
            "cricket_batch": __version__,
            # other work on the machine skews every figure, the speed-up most
            "load_average_1m_before": round(load_before[0], 2),
            "load_average_1m_after": round(os.getloadavg()[0], 2),
        },
        "started_at": started,
        "finished_at": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m cricket_batch.study.bench",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("--out", type=Path, default=Path("results/bench.json"))
    ap.add_argument("--config", type=Path, default=None, help="default: configs/default.toml")
    ap.add_argument("--repeats", type=int, default=5, help="runs of each single-trial timing")
    ap.add_argument("--trials", type=int, default=16, help="trials of each timed sweep (>= 8)")
    ap.add_argument(
        "--sweep-repeats", type=int, default=2, help="alternated jobs-1/jobs-2 sweep pairs"
    )
    ap.add_argument(
        "--walking-repeats",
        type=int,
        default=3,
        help="runs of each walking timing (both gaits at 2h, both engines; 0: none)",
    )
    ap.add_argument(
        "--no-sweeps", action="store_true", help="skip the timed sweeps (single trials only)"
    )
    args = ap.parse_args(argv)
    if args.walking_repeats < 0:
        print("error: --walking-repeats must be >= 0", file=sys.stderr)
        return 2
    if min(args.repeats, args.trials, args.sweep_repeats) < 1:
        print("error: --repeats, --trials and --sweep-repeats must be >= 1", file=sys.stderr)
        return 2
    from ..io import atomic_write_json
    from ..model.config import ConfigError

    try:
        report = run(
            args.config,
            args.repeats,
            args.trials,
            None,
            args.sweep_repeats,
            args.walking_repeats,
            not args.no_sweeps,
        )
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    atomic_write_json(args.out, report)
    for key, v in {**report["targets"], **report["engine_targets"]}.items():
        print(
            f"{key:24s} {v['value']:>10.3f}  (target {v['target']}: "
            f"{'met' if v['met'] else 'NOT met'})"
        )
    for gait, verdicts in report.get("walking_targets", {}).items():
        for key, v in verdicts.items():
            print(
                f"walking {gait} {key:24s} {v['value']:>8.3f}  (target {v['target']}: "
                f"{'met' if v['met'] else 'NOT met'})"
            )
    b2b = report["engines"]["mujoco"]["overhead_ratio_back_to_back"]
    print(f"{'mujoco_overhead_ratio, trials back to back':24s} {b2b:>10.3f}  (not a target)")
    print(f"{'series_bytes_per_sim_s':24s} {report['series_bytes_per_sim_s']:>10.0f}")
    print(f"-> {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
