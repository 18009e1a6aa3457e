"""Spike: how much a trial's energy moves under a tiny change of the start (the step
placed 1e-6 .. 1e-3 m further), at a fixed time step: the trial's own sensitivity, the
floor under any time-step convergence test.

usage: python spikes/timestep_sensitivity.py ENGINE GAIT HEIGHT_H [SET=VALUE ...]"""

import sys

from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.trial import run_trial

engine, gait, hh = sys.argv[1], sys.argv[2], float(sys.argv[3])
extra = tuple((k, float(v) if "." in v else int(v)) for k, v in (a.split("=") for a in sys.argv[4:]))
base = apply_overrides(load_config(), (("sim.engine", engine), *extra))
d0 = base.world.step_distance_m
e0 = None
for dx in (0.0, 1e-6, 1e-5, 1e-4, 1e-3):
    cfg = apply_overrides(base, (("world.step_distance_m", d0 + dx),))
    r = run_trial(cfg, gait, hh * cfg.h_m, 0).row
    e = r["energy_total_j"]
    e0 = e if e0 is None else e0
    print(
        f"{engine} {gait} {hh}h {extra} +{dx:g} m: E={e:.2f} ({e / e0 - 1:+.2%}) "
        f"T={r['duration_s']:.3f} ok={r['success']}",
        flush=True,
    )
