"""Spike: CPU time of a MuJoCo rolling trial (2h, seeds 0-2) at one and two physics steps per
control step, with blocks and without (mujoco.block_samples = 0).
Run: python spikes/blocks_substeps_cost.py
Measured (2-core EPYC): substeps 1: 0.099 s without blocks, 0.043 with; substeps 2: 0.262
without, 0.080 with (the same energies with and without: blocks are exact)."""
import time, sys
from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.trial import run_trial
base = apply_overrides(load_config('configs/paper.toml'), [('sim.engine', 'mujoco')])
for k in (1, 2):
    for bs in (0, None):
        ov = [('mujoco.physics_substeps', k)] + ([('mujoco.block_samples', bs)] if bs is not None else [])
        cfg = apply_overrides(base, ov)
        run_trial(cfg, 'rolling', 2 * cfg.h_m, 0)
        t = time.process_time(); 
        for s in range(3): r = run_trial(cfg, 'rolling', 2 * cfg.h_m, s)
        dt = (time.process_time() - t) / 3
        print(f"substeps {k} blocks {'off' if bs == 0 else 'on'}: {dt:.3f} CPU s per trial, sim {r.row['duration_s']:.2f} s, E {r.row['energy_total_j']:.2f}")
