"""Spike: whole-body 1h, seed 0, PyBullet: the control period against the physics step.

usage: python spikes/timestep_wb1h.py GAIT HEIGHT_H DT_MS:SUBSTEPS ..."""

import sys

from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.trial import run_trial

gait, hh = sys.argv[1], float(sys.argv[2])
for arg in sys.argv[3:]:
    dt, k = arg.split(":")
    cfg = apply_overrides(
        load_config(), (("sim.dt_s", float(dt) / 1000), ("pybullet.traction_substeps", int(k)))
    )
    r = run_trial(cfg, gait, hh * cfg.h_m, 0).row
    print(
        f"{gait} {hh}h control {dt} ms, physics {float(dt) / int(k):g} ms: "
        f"E={r['energy_total_j']:.2f} joints={r['energy_joints_j']:.2f} "
        f"tracks={r['energy_tracks_j']:.2f} T={r['duration_s']:.2f} ok={r['success']}",
        flush=True,
    )
