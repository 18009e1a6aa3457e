"""The Python API: importable from cricket_batch itself, lazily (import stays light and
the BLAS pin runs before numpy), and the example of docs/API.md runs."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
API_MD = (ROOT / "docs" / "API.md").read_text()


def example() -> str:
    return API_MD.split("```python", 1)[1].split("```", 1)[0]


def _run(code: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if not k.startswith(("CRICKET_", "RAY_"))}
    env.pop("OPENBLAS_CORETYPE", None)
    return subprocess.run(
        [sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, env=env,
        timeout=900,
    )  # fmt: skip


def test_import_is_light_and_the_api_is_there():
    code = (
        "import sys, cricket_batch as cb\n"
        "assert 'numpy' not in sys.modules and 'pandas' not in sys.modules\n"
        "assert callable(cb.config) and callable(cb.lookup)\n"
        "assert 'numpy' not in sys.modules\n"
        "import os, numpy\n"
        "print(os.environ.get('OPENBLAS_CORETYPE'))\n"
        "assert set(cb.__all__) >= {'config', 'trial', 'sweep', 'rows', 'series', 'table'}\n"
    )
    r = _run(code, ROOT)
    assert r.returncode == 0, r.stderr
    with open("/proc/cpuinfo") as f:
        flags = next((ln for ln in f if ln.startswith("flags")), "").split()
    if "avx2" in flags and "fma" in flags:
        assert r.stdout.strip() == "Haswell"


def test_config_overrides_are_validated():
    import cricket_batch as cb
    from cricket_batch.model.config import ConfigError

    cfg = cb.config(overrides={"world.ground_friction": 0.5}, engine="mujoco")
    assert cfg.world.ground_friction == 0.5 and cfg.sim.engine == "mujoco"
    with pytest.raises(ConfigError, match="world.nope"):
        cb.config(overrides={"world.nope": 1})
    with pytest.raises(ConfigError, match="robot.body_mass_kg"):
        cb.config(overrides={"robot.body_mass_kg": 1e-6})


def test_the_example_of_docs_api_runs_rolling_only(tmp_path):
    code = example().replace('GAITS = "rolling,whole_body,rear_body"', 'GAITS = "rolling"')
    assert 'GAITS = "rolling"\n' in code
    r = _run(code, tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert (tmp_path / "results" / "try" / "api_table.parquet").is_file()
    assert "'T_wb': nan" in r.stdout  # no walking gait in this table


@pytest.mark.slow
def test_the_example_of_docs_api_runs(tmp_path):
    r = _run(example(), tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    assert "'T_wb'" in r.stdout and "'T_wb': nan" not in r.stdout
