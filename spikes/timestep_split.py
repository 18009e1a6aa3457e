"""Spike: where the time-step error of the energy sits (per actuator group, mech vs heat).

usage: python spikes/timestep_split.py ENGINE GAIT HEIGHT_H [DT_MS ...]
Prints, for each dt: success, duration, total, and the mech/heat split of leg joints
(per joint number j1..j4) and tracks."""

import sys
import time

import numpy as np

from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.robot.robot import actuator_names
from cricket_batch.study.trial import run_trial


def main():
    engine, gait, hh = sys.argv[1], sys.argv[2], float(sys.argv[3])
    dts = [float(x) for x in sys.argv[4:]] or [2.0, 1.0, 0.5]
    extra = []
    for a in list(dts):
        pass
    base = load_config()
    names = actuator_names()
    for dt_ms in dts:
        cfg = apply_overrides(base, (("sim.engine", engine), ("sim.dt_s", dt_ms / 1000)))
        last = {}

        def obs(ctx):
            last["mech"] = ctx.meter.mech_j.copy()
            last["heat"] = ctx.meter.heat_j.copy()

        t0 = time.time()
        res = run_trial(cfg, gait, hh * cfg.h_m, 0, observer=obs)
        wall = time.time() - t0
        r = res.row
        mech, heat = last["mech"], last["heat"]
        out = [f"dt={dt_ms}ms ok={r['success']} fail={r['failure_reason']} T={r['duration_s']:.2f}s"
               f" E={r['energy_total_j']:.2f} mech={r['energy_mech_j']:.2f} heat={r['energy_heat_j']:.2f}"
               f" wall={wall:.1f}s"]
        for j in range(1, 5):
            idx = [i for i, n in enumerate(names) if n.endswith(f"_j{j}")]
            out.append(f"  j{j}: mech {mech[idx].sum():7.2f} heat {heat[idx].sum():7.2f}")
        idx = [i for i, n in enumerate(names) if n.endswith("_track")]
        out.append(f"  tracks: mech {mech[idx].sum():7.2f} heat {heat[idx].sum():7.2f}")
        print("\n".join(out), flush=True)


if __name__ == "__main__":
    main()
