"""What the bench's figures share: one trial timed against its bare engine steps, and a
figure held to its target (used by :mod:`.bench` and :mod:`.bench_walking`)."""

from __future__ import annotations

import time


def _steps(cfg, row) -> int:
    """The trial's control steps (settle + trial), of ``sim.dt_s`` each."""
    dt = cfg.sim.dt_s
    return int(round(cfg.sim.settle_s / dt)) + int(round(row["duration_s"] / dt))


def trial_info(row, gait: str, height_m: float, seed: int) -> dict:
    """What the bench reports of the trial it timed."""
    return {
        "gait": gait,
        "step_height_m": height_m,
        "seed": seed,
        "success": bool(row["success"]),
        "failure_reason": row["failure_reason"],
        "duration_s": row["duration_s"],
    }


def _physics_steps(cfg, row) -> int:
    """The engine steps the trial kept: on PyBullet with the traction track model,
    ``pybullet.traction_substeps`` physics steps per control step."""
    per = 1
    if cfg.sim.engine == "pybullet" and cfg.track.model == "traction":
        per = cfg.pybullet.traction_substeps
    return _steps(cfg, row) * per


def _engine_steps_kept(cfg, row) -> int:
    """The bare engine steps of the trial, as the timed calls count them: PyBullet's
    ``stepSimulation`` (``pybullet.traction_substeps`` a control step with the traction
    track model), MuJoCo's physics steps (``mujoco.physics_substeps`` a control step:
    one ``mj_step`` each, and a block's rollout counts its physics steps)."""
    if cfg.sim.engine == "mujoco":
        return _steps(cfg, row) * cfg.mujoco.physics_substeps
    return _physics_steps(cfg, row)


def _timed_trial(cfg, gait: str, height_m: float, seed: int) -> tuple:
    """Run one trial, timing the whole of it and, separately, every bare engine step inside
    it (two clock reads a call, charged to the overhead): PyBullet's ``BulletEngine.step`` (one
    ``stepSimulation``); MuJoCo's ``mj_step`` (one step; the engine's own Python around
    it, servo speed rule and belt metering, counts as overhead) and a block's
    ``BlockRunner.engine_steps`` (its steps in one rollout call, the block's sensors
    included).

    Returns (wall, engine, cpu, row, loop span, engine steps taken).  A trial that ends
    inside a block has taken steps past its end: ``engine`` is then scaled to the steps
    the trial kept (the waste counts as overhead)."""
    from .trial import run_trial

    timed_calls = []  # (owner, name, steps per call: None = the call's n argument)
    if cfg.sim.engine == "mujoco":
        from ..engine.mujoco import MujocoEngine
        from ..engine.mujoco_block import BlockRunner

        timed_calls = [(MujocoEngine, "mj_step", 1), (BlockRunner, "engine_steps", None)]
    else:
        from ..engine.bullet import BulletEngine

        timed_calls = [(BulletEngine, "step", 1)]
    engine = [0.0, 0]  # seconds, steps
    span = [None, 0.0]  # first engine step's start, last one's end
    clock = time.perf_counter
    saved = []
    for owner, name, per_call in timed_calls:
        orig = owner.__dict__[name]
        static = isinstance(orig, staticmethod)
        inner = orig.__func__ if static else orig

        def timed(*args, _inner=inner, _per=per_call) -> None:
            t = clock()
            _inner(*args)
            t2 = clock()
            engine[0] += t2 - t
            engine[1] += _per if _per is not None else args[1]  # (self, n, ...)
            if span[0] is None:
                span[0] = t
            span[1] = t2

        saved.append((owner, name, orig))
        setattr(owner, name, staticmethod(timed) if static else timed)
    try:
        c0, t0 = time.process_time(), clock()
        res = run_trial(cfg, gait, height_m, seed)
        wall, cpu = clock() - t0, time.process_time() - c0
    finally:
        for owner, name, orig in saved:
            setattr(owner, name, orig)
    kept = _engine_steps_kept(cfg, res.row)
    engine_s = engine[0] * min(1.0, kept / engine[1]) if engine[1] else engine[0]
    return wall, engine_s, cpu, res.row, span[1] - span[0], engine[1]


class _TimedPyBullet:
    """Stands in for the ``pybullet`` module inside :mod:`cricket_batch.sim` and adds up
    the wall time of every call made through it (engine steps apart)."""

    def __init__(self, module):
        self._module = module
        self.api_s = 0.0
        self.engine_s = 0.0
        self.calls = 0
        self.stepping = False  # calls count from the first engine step on (not set-up)

    def __getattr__(self, name):
        attr = getattr(self._module, name)
        if not callable(attr) or name[0].isupper():
            return attr
        clock = time.perf_counter

        def timed(*args, **kwargs):
            t = clock()
            try:
                return attr(*args, **kwargs)
            finally:
                d = clock() - t
                if name == "stepSimulation":
                    self.engine_s += d
                    self.stepping = True
                elif self.stepping and name != "disconnect":
                    self.api_s += d
                    self.calls += 1

        return timed


def _verdict(figures: dict, targets: dict) -> dict:
    out = {}
    for key, (op, target) in targets.items():
        v = figures[key]
        ok = v <= target if op == "<=" else v >= target
        out[key] = {"value": round(v, 3), "target": f"{op} {target:g}", "met": bool(ok)}
    return out
