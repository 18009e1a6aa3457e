"""Shared fixtures: the repo root, the default config, the URDF, a PyBullet engine factory,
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
    """``make_sim(dt)`` -> a fresh DIRECT :class:`BulletEngine`, closed after the test."""
    from cricket_batch.engine.bullet import BulletEngine

    sims = []

    def _make(dt_s: float = 0.002, solver_iterations: int = 50):
        s = BulletEngine(dt_s, solver_iterations)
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


def _write_fake_sweep(folder: Path, chash: str | None = None, failed: tuple = ()) -> None:
    """A sweep folder's trials.parquet without simulation: three gaits at 1h-3h, seed 0
    (``chash``: the config hash in its metadata, default the default config's); the
    (gait, k) in ``failed`` fail at kh."""
    import pandas as pd

    from cricket_batch.io import write_parquet

    chash = load_config().model_hash() if chash is None else chash
    recs = []
    for gait, base in (("whole_body", 300.0), ("rear_body", 120.0), ("rolling", 60.0)):
        for k in (1, 2, 3):
            recs.append(
                dict(
                    trial_id=f"{gait}{k}",
                    gait=gait,
                    step_height_m=0.06 * k,
                    step_height_h=float(k),
                    step_label=f"{k}h",
                    seed=0,
                    success=(gait, k) not in failed,
                    failure_reason="unstable" if (gait, k) in failed else None,
                    duration_s=10.0 + k,
                    energy_total_j=base + 5 * k,
                    energy_gait_j=base / 2 + 5 * k,
                    energy_mech_j=base / 2,
                    energy_heat_j=base / 2 + 5 * k,
                    **{
                        f"energy_{leg}_{j}_j": base / 20
                        for leg in ("fl", "fr", "rl", "rr")
                        for j in ("j1", "j2", "j3", "j4", "track")
                    },
                )
            )
    write_parquet(
        folder / "trials.parquet", pd.DataFrame(recs), {"config_hash": chash, "schema_version": "1"}
    )


@pytest.fixture(scope="session")
def fake_sweep():
    """``fake_sweep(folder, chash=None, failed=())`` writes a simulated-free sweep folder."""
    return _write_fake_sweep
