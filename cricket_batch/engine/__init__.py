"""The physics engine behind one seam: :func:`make_sim` and the types of
:mod:`cricket_batch.engine.base`.  Only the modules of this package import an engine."""

from __future__ import annotations

import importlib

from .base import (
    BASE_LINK,
    Contact,
    Engine,
    JointInfo,
    JointKind,
    JointStates,
    LinkDynamics,
    LinkState,
    RayHit,
    SimError,
    TrackDrive,
    display_available,
    display_problem,
    missing_members,
)

# engine name -> "module:class" (a second engine is one more entry and one more module)
ENGINES = {
    "pybullet": "cricket_batch.engine.bullet:BulletEngine",
    "mujoco": "cricket_batch.engine.mujoco:MujocoEngine",
}


def engine_class(name: str = "pybullet"):
    """The class of the engine ``name``, checked once to have every method of the
    protocol (:class:`Engine`)."""
    try:
        module, cls = ENGINES[name].split(":")
    except KeyError:
        raise SimError(f"unknown engine '{name}' (choose {', '.join(ENGINES)})") from None
    klass = getattr(importlib.import_module(module), cls)
    if klass not in _CHECKED:
        missing = missing_members(klass)
        if missing:
            raise SimError(f"engine '{name}' lacks {', '.join(missing)} of the protocol")
        _CHECKED.add(klass)
    return klass


_CHECKED: set[type] = set()


def make_sim(cfg, gui: bool = False, engine: str | None = None) -> Engine:
    """A fresh engine (``engine``, default the config's ``sim.engine``) with the config's
    step and solver settings (no world, no robot)."""
    name = cfg.sim.engine if engine is None else engine
    return engine_class(name)(cfg.sim.dt_s, cfg.sim.solver_iterations, gui=gui)


def engine_version(engine: str = "pybullet") -> str:
    return engine_class(engine).engine_version()


__all__ = [
    "BASE_LINK",
    "ENGINES",
    "Contact",
    "Engine",
    "JointInfo",
    "JointKind",
    "JointStates",
    "LinkDynamics",
    "LinkState",
    "RayHit",
    "SimError",
    "TrackDrive",
    "display_available",
    "display_problem",
    "engine_class",
    "engine_version",
    "make_sim",
]
