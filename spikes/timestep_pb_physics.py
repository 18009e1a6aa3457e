"""Spike: PyBullet with the physics step halved under the fixed 2 ms control period
(pybullet.traction_substeps N), CPU seconds per simulated second.

usage: python spikes/timestep_pb_physics.py GAIT HEIGHT_H SEED N ..."""

import sys
import time

from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.trial import run_trial

gait, hh, seed = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
for arg in sys.argv[4:]:
    cfg = apply_overrides(load_config(), (("pybullet.traction_substeps", int(arg)),))
    t0 = time.process_time()
    r = run_trial(cfg, gait, hh * cfg.h_m, seed).row
    cpu = time.process_time() - t0
    print(
        f"pybullet {gait} {hh}h s{seed} physics {2 / int(arg):g} ms: E={r['energy_total_j']:.2f}"
        f" joints={r['energy_joints_j']:.2f} tracks={r['energy_tracks_j']:.2f} "
        f"T={r['duration_s']:.3f} ok={r['success']} cpu/sim={cpu / r['duration_s']:.3f}",
        flush=True,
    )
