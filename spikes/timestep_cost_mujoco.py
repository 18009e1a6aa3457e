"""Spike: CPU cost of MuJoCo's physics substeps (process time per simulated second).

usage: python spikes/timestep_cost_mujoco.py GAIT HEIGHT_H [REPEATS]
mujoco.physics_substeps 1 (the physics at the 2 ms control period, blocks for rolling),
2 (1 ms physics, step by step) and 4; the ratio to 1."""

import sys
import time

from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.trial import run_trial


def main():
    gait, hh = sys.argv[1], float(sys.argv[2])
    reps = int(sys.argv[3]) if len(sys.argv) > 3 else 2
    base = apply_overrides(load_config(), (("sim.engine", "mujoco"),))
    best = {}
    for _ in range(reps):
        for n in (1, 2, 4):
            cfg = apply_overrides(base, (("mujoco.physics_substeps", n),))
            t0 = time.process_time()
            r = run_trial(cfg, gait, hh * cfg.h_m, 0).row
            best[n] = min(best.get(n, 1e9), (time.process_time() - t0) / r["duration_s"])
    for n, v in best.items():
        print(f"mujoco {gait} {hh}h substeps {n}: {v:.3f} CPU s per sim s, x{v / best[1]:.2f}")


if __name__ == "__main__":
    main()
