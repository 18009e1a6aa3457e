"""The same trial run twice in fresh processes gives identical numbers."""

from __future__ import annotations

import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parent.parent
DEFAULT = ROOT / "configs" / "default.toml"


def _short_config(tmp: Path) -> Path:
    cfg = tmp / "short.toml"
    cfg.write_text(
        f'extends = "{DEFAULT.as_posix()}"\n\n[trial]\nmax_duration_s = 1.0\n\n'
        "[sim]\nsettle_s = 0.1\n"
    )
    return cfg


def _assert_frames_identical(a: pd.DataFrame, b: pd.DataFrame, what: str) -> None:
    assert list(a.columns) == list(b.columns), what
    assert len(a) == len(b) > 0, what
    for col in a.columns:
        x, y = a[col].to_numpy(), b[col].to_numpy()
        if pd.api.types.is_numeric_dtype(a[col]) and not pd.api.types.is_bool_dtype(a[col]):
            # exactly equal, bit for bit (NaN where the other has NaN)
            np.testing.assert_array_equal(x, y, err_msg=f"{what}: column {col}")
        else:
            assert a[col].equals(b[col]), f"{what}: column {col}"


@pytest.mark.parametrize("height, seed", [("2h", 0), ("1h", 3)])
def test_same_trial_twice_in_fresh_processes_is_identical(cricket_exe, tmp_path, height, seed):
    cfg = _short_config(tmp_path)
    outs = [tmp_path / "a", tmp_path / "b"]

    def run(out: Path) -> subprocess.CompletedProcess:
        return subprocess.run(
            [
                str(cricket_exe),
                "trial",
                "--gait",
                "rolling",
                "--height",
                height,
                "--seed",
                str(seed),
                "--config",
                str(cfg),
                "--out",
                str(out),
            ],
            cwd=ROOT,
            capture_output=True,
            text=True,
            timeout=300,
        )

    with ThreadPoolExecutor(max_workers=2) as pool:
        results = list(pool.map(run, outs))
    for r in results:
        assert r.returncode == 0, r.stderr

    rows = [pd.read_parquet(o / "trials.parquet") for o in outs]
    assert len(rows[0]) == 1
    _assert_frames_identical(rows[0], rows[1], "trials.parquet")
    row = rows[0].iloc[0]
    assert row["seed"] == seed
    assert row["duration_s"] > 0 and row["energy_total_j"] > 0

    series = [pd.read_parquet(o / "series.parquet") for o in outs]
    _assert_frames_identical(series[0], series[1], "series.parquet")
    assert series[0]["t_s"].is_monotonic_increasing
