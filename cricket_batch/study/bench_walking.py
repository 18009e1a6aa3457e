"""Walking in ``make bench``: both gaits at 2h on both engines, in the same run as rolling.

For each engine and gait (``engines.<name>.walking.<gait>`` in ``results/bench.json``):

- ``overhead_ratio``: the trial's wall time over the bare engine steps of that same trial
  (as for rolling: ``stepSimulation``; ``mj_step`` and a block's rollout call), medians of
  ``repeats`` runs, the engines alternated;
- ``real_time_factor``, ``python_per_step_frac``, ``us_per_step_*``: as for rolling;
- ``breakdown_s`` and ``breakdown_frac``: where the time of one more run goes, each call
  charged to the innermost part it runs in (a part's own time, not its callees'):
  ``engine`` (the bare steps), ``engine_python`` (the engine layer's own per-step Python
  around them: MuJoCo's belt metering; a block's record and checks), ``drives`` (servo
  and belt commands and reports),
  ``controller`` (the gait's own Python: scripts, plans, kinematics, margins),
  ``sensing`` (the engine queries a controller or the judge makes: contacts, link
  states, poses, rays), ``meter``, ``judge``, and ``loop`` (the rest: the trial's loop,
  samples, series, build).  The wrappers cost a little, so this run is slower than the
  timed ones; the fractions are what it is for.

``walking_targets`` holds the issue's targets: MuJoCo walking within 1.5x of its bare
engine steps, PyBullet within 2x, MuJoCo at least 3x faster than PyBullet on the same
trial (each gait).
"""

from __future__ import annotations

import statistics
import time

from ..control.registry import WALKING

WALKING_GAITS = WALKING  # the registered walking gaits, in registration order
WALKING_HEIGHT_H = 2.0  # step height of the walking trials, in h

WALKING_TARGETS = {
    "mujoco_overhead_ratio": ("<=", 1.5),
    "pybullet_overhead_ratio": ("<=", 2.0),
    "mujoco_speedup": (">=", 3.0),
}

_KEYS = (
    "real_time_factor",
    "overhead_ratio",
    "python_per_step_frac",
    "us_per_step_trial",
    "us_per_step_engine_in_trial",
    "us_per_step_python_in_loop",
    "trial_wall_s",
    "engine_steps_in_trial_s",
)

# engine query methods: "sensing" (both engines' classes have them)
_SENSING = (
    "contacts",
    "link_positions",
    "link_kinematics",
    "link_frames",
    "body_pose",
    "body_pose_raw",
    "body_velocity",
    "body_velocity_raw",
    "ray_test",
    "joint_states",
    "joint_states_lists",
    "rotation",
    "euler",
    "euler_rows",
)


class _Breakdown:
    """Exclusive wall time per part: wrapped methods charge their own time to their part,
    less the time of wrapped calls inside them."""

    def __init__(self):
        self.parts: dict[str, float] = {}
        self._stack: list[float] = []
        self._saved: list[tuple] = []

    def wrap(self, owner, name: str, part: str) -> None:
        orig = owner.__dict__.get(name)
        if orig is None:
            return
        static = isinstance(orig, staticmethod)
        inner = orig.__func__ if static else orig
        clock, stack, parts = time.perf_counter, self._stack, self.parts
        parts.setdefault(part, 0.0)

        def timed(*args, **kwargs):
            t = clock()
            stack.append(0.0)
            try:
                return inner(*args, **kwargs)
            finally:
                d = clock() - t
                parts[part] += d - stack.pop()
                if stack:
                    stack[-1] += d

        self._saved.append((owner, name, orig))
        setattr(owner, name, staticmethod(timed) if static else timed)

    def restore(self) -> None:
        for owner, name, orig in reversed(self._saved):
            setattr(owner, name, orig)
        self._saved.clear()


def _wrap_parts(bd: _Breakdown, engine: str) -> None:
    from ..control.base import Controller
    from ..control.gaits import WalkingGait
    from ..robot import robot as robmod
    from ..robot.energy import EnergyMeter
    from .judge import Judge

    if engine == "mujoco":
        from ..engine import mujoco as mj
        from ..engine import mujoco_drives
        from ..engine.mujoco_block import BlockRunner

        eng = mj.MujocoEngine
        bd.wrap(eng, "mj_step", "engine")
        bd.wrap(BlockRunner, "engine_steps", "engine")
        bd.wrap(eng, "step", "engine_python")
        # with physics substeps an engine's step is run_substeps (bound when it loads)
        bd.wrap(mujoco_drives, "run_substeps", "engine_python")
        bd.wrap(mj._ServoDrive, "step", "drives")
        bd.wrap(mj._ServoDrive, "hold", "drives")
        bd.wrap(mj._BeltDrive, "apply", "drives")
        # walking blocks: the block's own Python (its record, its checks, a redo) and the
        # reads the replay answers from the record
        from ..engine.mujoco_replay import READS, Replay

        for name in ("run", "redo"):
            bd.wrap(BlockRunner, name, "engine_python")
        for name in READS:
            bd.wrap(Replay, name, "sensing")
    else:
        from ..engine.bullet import BulletEngine as eng

        bd.wrap(eng, "step", "engine")
    for name in _SENSING:
        bd.wrap(eng, name, "sensing")
    bd.wrap(robmod.Robot, "servo_step", "drives")
    for cls in (robmod.TractionTracks, robmod.RollerTracks):
        bd.wrap(cls, "apply", "drives")
    bd.wrap(WalkingGait, "update", "controller")
    bd.wrap(Controller, "update", "controller")
    bd.wrap(EnergyMeter, "record", "meter")
    bd.wrap(EnergyMeter, "integrate_samples", "meter")
    bd.wrap(Judge, "__call__", "judge")
    bd.wrap(Judge, "block", "judge")


def breakdown(cfg, gait: str, height_m: float, seed: int) -> dict:
    """One trial with its parts timed (see the module docstring)."""
    from .trial import run_trial

    bd = _Breakdown()
    _wrap_parts(bd, cfg.sim.engine)
    try:
        t0 = time.perf_counter()
        run_trial(cfg, gait, height_m, seed)
        wall = time.perf_counter() - t0
    finally:
        bd.restore()
    parts = dict(bd.parts)
    parts["loop"] = wall - sum(parts.values())
    return {
        "wall_s": wall,
        "breakdown_s": {k: round(v, 4) for k, v in parts.items()},
        "breakdown_frac": {k: round(v / wall, 4) for k, v in parts.items()},
    }


def measure_walking(cfg, repeats: int, gaits=WALKING_GAITS, seed: int = 0) -> dict:
    """Each walking gait at ``WALKING_HEIGHT_H`` h on each engine: the figures of
    ``bench.measure_overhead`` (medians of ``repeats``, engines alternated) and one timed
    breakdown.  Returns ``{engine: {gait: figures}}`` and the targets' verdicts."""
    from ..engine import ENGINES
    from .bench_timing import _verdict

    height_m = WALKING_HEIGHT_H * cfg.h_m
    cfgs = {
        name: cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": name})})
        for name in ENGINES
    }
    runs: dict = {name: {g: [] for g in gaits} for name in ENGINES}
    for _ in range(repeats):
        for g in gaits:
            for name in ENGINES:
                runs[name][g].append(_one(cfgs[name], g, height_m, seed))
    out: dict = {name: {} for name in ENGINES}
    for name in ENGINES:
        for g in gaits:
            rs = runs[name][g]
            fig = {k: statistics.median(r[k] for r in rs) for k in _KEYS}
            fig["overhead_ratio_all"] = [round(r["overhead_ratio"], 4) for r in rs]
            fig["trial"] = rs[0]["trial"]
            fig["steps"] = rs[0]["steps"]
            fig.update(breakdown(cfgs[name], g, height_m, seed))
            out[name][g] = fig
    verdicts = {}
    if "mujoco" in out and "pybullet" in out:
        for g in gaits:
            mj, pb = out["mujoco"][g], out["pybullet"][g]
            speedup = pb["trial_wall_s"] / mj["trial_wall_s"]
            mj["mujoco_speedup"] = speedup
            verdicts[g] = _verdict(
                {
                    "mujoco_overhead_ratio": mj["overhead_ratio"],
                    "pybullet_overhead_ratio": pb["overhead_ratio"],
                    "mujoco_speedup": speedup,
                },
                WALKING_TARGETS,
            )
    return {"walking": out, "walking_targets": verdicts}


def _one(cfg, gait: str, height_m: float, seed: int) -> dict:
    """``measure_overhead`` without its bare-model baseline (one run)."""
    from .bench_timing import _steps, _timed_trial, trial_info

    wall, engine, _cpu, row, loop, _taken = _timed_trial(cfg, gait, height_m, seed)
    n = _steps(cfg, row)
    sim_s = n * cfg.sim.dt_s
    return {
        "trial": trial_info(row, gait, height_m, seed),
        "steps": n,
        "trial_wall_s": wall,
        "engine_steps_in_trial_s": engine,
        "overhead_ratio": wall / engine,
        "python_per_step_frac": (loop - engine) / engine,
        "real_time_factor": sim_s / wall,
        "us_per_step_trial": 1e6 * wall / n,
        "us_per_step_engine_in_trial": 1e6 * engine / n,
        "us_per_step_python_in_loop": 1e6 * (loop - engine) / n,
    }
