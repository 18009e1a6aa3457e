"""`python -m cricket_batch.study.bench` runs end to end and writes every figure (tiny config)."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from cricket_batch.model.config import load_config
from cricket_batch.study import bench, bench_walking

ROOT = Path(__file__).resolve().parent.parent


@pytest.mark.slow  # make bench runs it for real; test-all runs this smoke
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
                "--walking-repeats",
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
    # walking: both gaits on both engines, with where the time goes
    for name in ("pybullet", "mujoco"):
        walking = report["engines"][name]["walking"]
        assert set(walking) == set(bench_walking.WALKING_GAITS)
        for gait, fig in walking.items():
            assert fig["trial"]["gait"] == gait
            assert fig["trial"]["step_height_m"] > 0
            for key in ("overhead_ratio", "real_time_factor", "trial_wall_s", "steps"):
                assert fig[key] > 0, (name, gait, key)
            parts = fig["breakdown_s"]
            assert {"engine", "controller", "sensing", "meter", "judge", "loop"} <= set(parts)
            assert parts["engine"] > 0 and parts["controller"] > 0
            assert sum(parts.values()) == pytest.approx(fig["wall_s"], rel=1e-3, abs=1e-3)
    for gait in bench_walking.WALKING_GAITS:
        assert set(report["walking_targets"][gait]) == set(bench_walking.WALKING_TARGETS)
    out_text = capsys.readouterr().out
    assert "python_per_step_frac" in out_text
    assert "walking whole_body mujoco_overhead_ratio" in out_text


def test_breakdown_charges_each_call_to_its_innermost_part():
    """A part's own time excludes the wrapped calls inside it."""
    import time

    class Outer:
        def run(self, inner):
            time.sleep(0.02)
            inner.run()

    class Inner:
        def run(self):
            time.sleep(0.03)

    bd = bench_walking._Breakdown()
    bd.wrap(Outer, "run", "outer")
    bd.wrap(Inner, "run", "inner")
    try:
        Outer().run(Inner())
    finally:
        bd.restore()
    # outer alone would be >= 0.05 s with inner's time in it
    assert 0.018 < bd.parts["outer"] < 0.045
    assert bd.parts["inner"] > 0.028
    assert Outer.__dict__["run"].__name__ == "run"  # restored
