"""Shared fixtures: the repo root, the default config, the URDF, a PyBullet Sim factory,
and the `cricket` executable."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

from cricket_batch.model.config import load_config

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_CONFIG = ROOT / "configs" / "default.toml"

settings.register_profile(
    "cricket",
    deadline=None,
    max_examples=60,
    # the IK tests keep only targets ahead of the j1 axis (assume): about half the draws
    suppress_health_check=[
        HealthCheck.too_slow,
        HealthCheck.function_scoped_fixture,
        HealthCheck.filter_too_much,
    ],
)
settings.register_profile("ci", parent=settings.get_profile("cricket"), derandomize=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "cricket"))


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def cfg():
    return load_config(DEFAULT_CONFIG)


@pytest.fixture(scope="session")
def urdf_path(cfg) -> Path:
    return cfg.urdf_path


@pytest.fixture
def make_sim():
    """``make_sim(dt)`` -> a fresh DIRECT :class:`Sim`, closed after the test."""
    from cricket_batch.engine.bullet import Sim

    sims = []

    def _make(dt_s: float = 0.002, solver_iterations: int = 50):
        s = Sim(dt_s, solver_iterations)
        sims.append(s)
        return s

    yield _make
    for s in sims:
        s.close()


@pytest.fixture(scope="session")
def cricket_exe() -> Path:
    exe = ROOT / ".venv" / "bin" / "cricket"
    if not exe.exists():
        pytest.skip(f"{exe} is missing: run `make install`")
    return exe
