"""`python -m cricket_batch.study.bench` runs end to end and writes every figure (tiny config)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

from cricket_batch.model.config import load_config
from cricket_batch.study import bench

ROOT = Path(__file__).resolve().parent.parent


def test_bench_writes_every_figure(tmp_path, capsys):
    urdf = tmp_path / "cricket.urdf"
    shutil.copy(load_config(None).urdf_path, urdf)
    cfg = tmp_path / "tiny.toml"
    cfg.write_text(
        f'extends = "{ROOT / "configs" / "default.toml"}"\n[robot]\nurdf = "{urdf}"\n'
        "[trial]\nmax_duration_s = 1.0\n[sim]\nsettle_s = 0.1\n"
    )
    out = tmp_path / "bench.json"
    assert (
        bench.main(
            [
                "--out",
                str(out),
                "--config",
                str(cfg),
                "--repeats",
                "1",
                "--trials",
                "8",
                "--sweep-repeats",
                "1",
            ]
        )
        == 0
    )
    report = json.loads(out.read_text())
    for key in (
        "python_per_step_frac",
        "api_floor_frac",
        "overhead_ratio",
        "real_time_factor",
        "parallel_speedup_2",
        "peak_rss_mb",
        "series_bytes_per_sim_s",
    ):
        assert report[key] > 0, key
    assert report["sweeps"]["grid"]["n_trials"] >= 8
    assert set(report["targets"]) == set(bench.TARGETS)
    assert set(report["engine_targets"]) == set(bench.ENGINE_TARGETS)
    for name in ("pybullet", "mujoco"):
        for key in (
            "real_time_factor",
            "overhead_ratio",
            "python_per_step_frac",
            "overhead_ratio_back_to_back",
        ):
            assert report["engines"][name][key] > 0, (name, key)
    assert report["mujoco_speedup"] > 0
    assert "python_per_step_frac" in capsys.readouterr().out
