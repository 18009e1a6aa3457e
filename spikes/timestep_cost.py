"""Spike: CPU cost of the traction substeps (process time, robust to a loaded machine).

usage: python spikes/timestep_cost.py GAIT HEIGHT_H [REPEATS]
Alternates traction_substeps 1 and 2 (and dt 1 ms with 1 substep) and prints the CPU
seconds per simulated second and the ratio to substeps=1."""

import sys
import time

from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.trial import run_trial


def main():
    gait, hh = sys.argv[1], float(sys.argv[2])
    reps = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    base = load_config()
    settings = {
        "2 ms, 1 substep (explicit)": (("pybullet.traction_substeps", 1),),
        "2 ms, 2 substeps (default)": (),
        "1 ms, 1 substep": (("pybullet.traction_substeps", 1), ("sim.dt_s", 0.001)),
    }
    best = {}
    for _ in range(reps):
        for name, s in settings.items():
            cfg = apply_overrides(base, s)
            t0 = time.process_time()
            r = run_trial(cfg, gait, hh * cfg.h_m, 0).row
            cpu = time.process_time() - t0
            v = cpu / r["duration_s"]
            best[name] = min(best.get(name, 1e9), v)
    ref = best["2 ms, 1 substep (explicit)"]
    for name, v in best.items():
        print(f"{gait} {hh}h {name}: {v:.3f} CPU s per sim s, x{v / ref:.2f}")


if __name__ == "__main__":
    main()
