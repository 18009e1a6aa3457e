"""Compare the track models: highest step climbed in rolling, and engine speed.

``python -m cricket_batch.study.trackcompare --out results/track_models.json``

For every model (a config file: ``traction`` is ``configs/default.toml``, ``rollersN`` is
``configs/track_rollersN.toml``):

1. *Climb*: one rolling trial (seed 0) per step height of the grid (default 0.5h..4.5h in
   0.25h steps); the highest height that succeeds, and the first that fails.  The trials
   run in ``--jobs`` worker processes (one PyBullet DIRECT client each, one core each).
2. *Speed*, afterwards and alone, in this process (one core): a full rolling trial at
   ``--bench-height`` timed end to end (setup, settle and trial; its steps are the settle
   steps plus the trial's), with ``BulletEngine.step`` timed inside it (engine-only rate of the real
   loop), and a bare loop of ``--bare-steps`` ``sim.step()`` calls on the same loaded model
   standing at rest in front of the step (legs held at home by the engine's persistent
   position motors, tracks idle, no Python between steps).  Real-time factor = steps/s x
   dt.

Prints a Markdown table and writes everything to ``--out`` (JSON).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ..model.config import height_label, load_config, parse_height, parse_heights

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_MODELS = ("traction", "rollers4", "rollers6", "rollers8")


def model_config_path(name: str) -> Path:
    """``traction`` -> the default config; ``rollersN`` -> ``configs/track_rollersN.toml``;
    anything else is taken as a path to a config file."""
    if name == "traction":
        return ROOT / "configs" / "default.toml"
    if name.startswith("rollers") and name[7:].isdigit():
        return ROOT / "configs" / f"track_{name}.toml"
    return Path(name)


def describe_model(name: str) -> dict:
    """Static facts of a model: config, URDF, link and roller counts, mass."""
    from ..engine import make_sim
    from ..robot.robot import Robot

    cfg_path = model_config_path(name)
    cfg = load_config(cfg_path)
    sim = make_sim(cfg)
    try:
        sim.load_model(cfg, (0.0, 0.0, 1.0))
        robot = Robot(sim, cfg)
        n = len(robot.rollers[0])
        r = cfg.robot.track_tip_radius_m
        spacing = (
            (cfg.robot.dh[3].a_m + 2 * cfg.robot.track_overhang_m) / (n - 1) if n > 1 else None
        )
        # the belt line between two rollers: a notch (overlapping rollers) or a gap
        if spacing is None:
            packing = "smooth stadium pod"
        elif spacing < 2 * r:
            notch = r - math.sqrt(r * r - (spacing / 2) ** 2)
            packing = f"pitch {spacing * 1e3:.1f} mm, overlapping, notch {notch * 1e3:.1f} mm"
        else:
            packing = f"pitch {spacing * 1e3:.1f} mm, gaps of {(spacing - 2 * r) * 1e3:.1f} mm"
        return {
            "name": name,
            "config": _rel(cfg_path),
            "urdf": _rel(cfg.urdf_path),
            "track_model": robot.track_model,
            "rollers_per_pod": n,
            "roller_pitch_m": spacing,
            "packing": packing,
            "links": len(sim.joints) + 1,
            "robot_mass_kg": round(robot.mass_kg, 4),
            "config_hash": cfg.hash(),
        }
    finally:
        sim.close()


def _rel(p: Path | str) -> str:
    p = Path(p).resolve()
    try:
        return str(p.relative_to(ROOT))
    except ValueError:
        return str(p)


def climb_job(args: tuple[str, float]) -> dict:
    """One rolling trial, seed 0 (run in a worker process)."""
    from .row import error_reason
    from .trial import run_trial

    name, height_m = args
    t0 = time.perf_counter()
    try:
        cfg = load_config(model_config_path(name))
        res = run_trial(cfg, "rolling", height_m, 0)
    except Exception as exc:  # one broken trial must not kill the comparison
        return {
            "model": name,
            "height_m": height_m,
            "height": f"{height_m:.4g}m",
            "success": False,
            "failure_reason": error_reason(exc),
            "wall_s": round(time.perf_counter() - t0, 3),
        }
    wall = time.perf_counter() - t0
    row = res.row
    steps = int(round(cfg.sim.settle_s / cfg.sim.dt_s)) + int(
        round(row["duration_s"] / cfg.sim.dt_s)
    )
    return {
        "model": name,
        "height_m": height_m,
        "height": height_label(height_m, cfg.h_m),
        "success": bool(row["success"]),
        "failure_reason": row["failure_reason"],
        "duration_s": round(float(row["duration_s"]), 4),
        "final_x_m": round(float(row["final_x_m"]), 4),
        "energy_total_j": round(float(row["energy_total_j"]), 3),
        "energy_mech_j": round(float(row["energy_mech_j"]), 3),
        "wall_s": round(wall, 3),
        "steps": steps,
    }


def bench(name: str, height_m: float, bare_steps: int, repeats: int = 2) -> dict:
    """Speed of one model on this core: a full rolling trial and a bare ``sim.step`` loop."""
    from ..engine import bullet as simmod
    from .trial import run_trial, setup

    cfg = load_config(model_config_path(name))
    dt = cfg.sim.dt_s
    engine = {"n": 0, "t": 0.0}
    orig = simmod.BulletEngine.step

    def timed_step(self):
        t = time.perf_counter()
        orig(self)
        engine["t"] += time.perf_counter() - t
        engine["n"] += 1

    simmod.BulletEngine.step = timed_step
    best = None
    try:
        for _ in range(repeats):  # best of `repeats`: the machine may be shared
            engine["n"], engine["t"] = 0, 0.0
            t0 = time.perf_counter()
            res = run_trial(cfg, "rolling", height_m, 0)
            wall = time.perf_counter() - t0
            if best is None or wall < best[0]:
                best = (wall, engine["n"], engine["t"], res)
    finally:
        simmod.BulletEngine.step = orig
    wall, steps, t_engine, res = best
    trial_rate = steps / wall
    engine_rate = steps / t_engine

    sim, robot, _world, _pert = setup(cfg, height_m, 0)
    try:
        # the legs held at home by the engine's own (persistent) position motors, so the
        # loop is nothing but sim.step() on the standing robot; tracks idle
        n = len(robot.leg_joints)
        sim.position_control(
            robot.leg_joints, list(robot.home_q), [robot.tau_max] * n, kp=0.2, kd=1.0
        )
        for _ in range(250):  # settle
            sim.step()
        bare = math.inf
        for _ in range(repeats):
            t0 = time.perf_counter()
            for _ in range(bare_steps):
                sim.step()
            bare = min(bare, time.perf_counter() - t0)
        bare_rate = bare_steps / bare
    finally:
        sim.close()
    return {
        "model": name,
        "height": height_label(height_m, cfg.h_m),
        "trial_success": bool(res.row["success"]),
        "trial_failure_reason": res.row["failure_reason"],
        "trial_steps": steps,
        "trial_wall_s": round(wall, 3),
        "trial_steps_per_s": round(trial_rate, 1),
        "trial_realtime_factor": round(trial_rate * dt, 2),
        "engine_steps_per_s_in_trial": round(engine_rate, 1),
        "python_share_of_step": round(1.0 - trial_rate / engine_rate, 3),
        "bare_steps": bare_steps,
        "repeats_best_of": repeats,
        "bare_steps_per_s": round(bare_rate, 1),
        "bare_realtime_factor": round(bare_rate * dt, 2),
        "dt_s": dt,
        "solver_iterations": cfg.sim.solver_iterations,
    }


def summarise(models: list[dict], climbs: list[dict], benches: dict[str, dict]) -> list[dict]:
    out = []
    for m in models:
        rows = sorted((c for c in climbs if c["model"] == m["name"]), key=lambda c: c["height_m"])
        ok = [c for c in rows if c["success"]]
        best = ok[-1] if ok else None
        first_fail = next((c for c in rows if not c["success"]), None)
        b = benches.get(m["name"], {})
        out.append(
            {
                **m,
                "highest_climbed": best["height"] if best else "none",
                "highest_climbed_m": best["height_m"] if best else None,
                "first_failure": (
                    f"{first_fail['height']} ({first_fail['failure_reason']})"
                    if first_fail
                    else "none"
                ),
                "fails_below_highest": [
                    c["height"]
                    for c in rows
                    if best and c["height_m"] < best["height_m"] and not c["success"]
                ],
                "monotonic": all(
                    c["success"] for c in rows if best and c["height_m"] <= best["height_m"]
                ),
                "successes": [c["height"] for c in ok],
                **{
                    k: b.get(k)
                    for k in (
                        "trial_steps_per_s",
                        "trial_realtime_factor",
                        "engine_steps_per_s_in_trial",
                        "python_share_of_step",
                        "bare_steps_per_s",
                        "bare_realtime_factor",
                    )
                },
            }
        )
    return out


def markdown(summary: list[dict], h_m: float) -> str:
    head = (
        "| model | belt surface | links | highest step climbed | fails below it | "
        "first failure | trial steps/s (RTF) | engine steps/s in trial | "
        "bare `sim.step()`/s (RTF) |\n"
        "|---|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for s in summary:
        hc = s["highest_climbed"]
        if s["highest_climbed_m"] is not None:
            hc = f"{hc} ({s['highest_climbed_m']:.3f} m)"
        below = ", ".join(s["fails_below_highest"]) or "-"
        lines.append(
            f"| {s['name']} | {s['packing']} | {s['links']} | {hc} | {below} | "
            f"{s['first_failure']} | {_num(s['trial_steps_per_s'])} "
            f"({_num(s['trial_realtime_factor'], 1)}x) | "
            f"{_num(s['engine_steps_per_s_in_trial'])} | {_num(s['bare_steps_per_s'])} "
            f"({_num(s['bare_realtime_factor'], 1)}x) |"
        )
    return head + "\n".join(lines) + "\n"


def _num(v, nd: int = 0) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:,.{nd}f}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/track_models.json")
    ap.add_argument(
        "--models",
        default=",".join(DEFAULT_MODELS),
        help="comma list: traction, rollersN, or config paths",
    )
    ap.add_argument("--heights", default="0.5h:4.5h:0.25h")
    ap.add_argument(
        "--jobs",
        type=int,
        default=min(2, os.cpu_count() or 1),
        help="worker processes for the climb trials (speed is measured alone)",
    )
    ap.add_argument("--bench-height", default="1h")
    ap.add_argument("--bare-steps", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=2, help="speed runs: best of this many")
    a = ap.parse_args(argv)

    names = [m.strip() for m in a.models.split(",") if m.strip()]
    cfg0 = load_config(model_config_path(names[0]))
    h = cfg0.h_m
    heights = parse_heights(a.heights, h)
    bench_h = parse_height(a.bench_height, h)
    t_start = time.perf_counter()
    models = [describe_model(n) for n in names]

    jobs = [(n, hm) for n in names for hm in heights]
    # the slowest models first, so the pool ends evenly
    jobs.sort(key=lambda j: -models[names.index(j[0])]["links"])
    t0 = time.perf_counter()
    if a.jobs > 1:
        with ProcessPoolExecutor(max_workers=a.jobs) as ex:
            climbs = list(ex.map(climb_job, jobs))
    else:
        climbs = [climb_job(j) for j in jobs]
    climb_wall = time.perf_counter() - t0
    for c in sorted(climbs, key=lambda c: (names.index(c["model"]), c["height_m"])):
        print(
            f"  {c['model']:>10} {c['height']:>6}: {'ok' if c['success'] else c['failure_reason']}",
            file=sys.stderr,
        )

    load_before = os.getloadavg()
    benches = {n: bench(n, bench_h, a.bare_steps, a.repeats) for n in names}
    summary = summarise(models, climbs, benches)
    table = markdown(summary, h)
    result = {
        "command": "python -m cricket_batch.study.trackcompare "
        + " ".join(sys.argv[1:] if argv is None else argv),
        "date_utc": time.strftime("%Y-%m-%d %H:%M:%S", time.gmtime()),
        "engine": __import__("cricket_batch.engine", fromlist=["engine_version"]).engine_version(),
        "python": platform.python_version(),
        "machine": platform.machine(),
        "cpu_count": os.cpu_count(),
        "h_m": h,
        "heights_m": heights,
        "seed": 0,
        "jobs": a.jobs,
        "loadavg_before_bench": [round(x, 2) for x in load_before],
        "bench_height": height_label(bench_h, h),
        "climb_wall_s": round(climb_wall, 1),
        "total_wall_s": round(time.perf_counter() - t_start, 1),
        "summary": summary,
        "climbs": sorted(climbs, key=lambda c: (names.index(c["model"]), c["height_m"])),
        "bench": benches,
        "table_markdown": table,
    }
    out = Path(a.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=2) + "\n")
    print(table)
    print(
        f"climb trials {climb_wall:.0f} s on {a.jobs} processes; "
        f"total {result['total_wall_s']:.0f} s; wrote {out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
