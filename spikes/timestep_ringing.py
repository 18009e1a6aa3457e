"""Spike: per-step ringing of the track traction and the leg servo torques (PyBullet).

usage: python spikes/timestep_ringing.py GAIT HEIGHT_H DT_MS [DT_MS ...]
For each dt: per actuator group, the RMS of the step-to-step torque change, the share of
steps where that change flips sign (a period-2 oscillation flips every step), and the
mean |torque|; for the tracks also the share of contact forces at the saturation."""

import sys

import numpy as np

from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.robot import robot as robot_mod
from cricket_batch.study.trial import run_trial


def stats(x):
    x = np.asarray(x)
    d = np.diff(x, axis=0)
    flips = (d[1:] * d[:-1] < 0).mean()
    return np.sqrt((d**2).mean()), flips, np.abs(x).mean()


def main():
    gait, hh = sys.argv[1], float(sys.argv[2])
    dts = [float(x) for x in sys.argv[3:]]
    base = load_config()
    for dt_ms in dts:
        cfg = apply_overrides(base, (("sim.dt_s", dt_ms / 1000),))
        rec_t, rec_j = [], []
        orig_apply = robot_mod.TractionTracks.apply
        orig_servo = robot_mod.Robot.servo_step

        def apply(self, v, _o=orig_apply):
            tau, om = _o(self, v)
            rec_t.append(tau)
            return tau, om

        def servo(self, _o=orig_servo):
            tau, qd = _o(self)
            rec_j.append(tau)
            return tau, qd

        robot_mod.TractionTracks.apply = apply
        robot_mod.Robot.servo_step = servo
        try:
            res = run_trial(cfg, gait, hh * cfg.h_m, 0)
        finally:
            robot_mod.TractionTracks.apply = orig_apply
            robot_mod.Robot.servo_step = orig_servo
        t = np.array(rec_t)
        j = np.array(rec_j)
        print(f"dt={dt_ms}ms E={res.row['energy_total_j']:.2f} steps={len(t)}")
        r, f, m = stats(t)
        print(f"  tracks: rms dtau {r:.3f} N m, flips {f:.2f}, mean|tau| {m:.3f}")
        for k in range(4):
            cols = [4 * leg + k for leg in range(4)]
            r, f, m = stats(j[:, cols])
            print(f"  j{k+1}: rms dtau {r:.3f} N m, flips {f:.2f}, mean|tau| {m:.3f}")
        np.savez(f"/tmp/timestep_ring_{gait}_{dt_ms}.npz", tracks=t, joints=j)


if __name__ == "__main__":
    main()
