"""Spike: MuJoCo with the physics step halved under the fixed 2 ms control period.

usage: python spikes/timestep_mj_physics.py GAIT HEIGHT_H SEED N ...
Patches MujocoEngine.step to make N mj_steps of dt_s / N per control step (servos are
MuJoCo actuators: their PD law at every physics step; the belts' relaxation at the physics
step), no blocks; the meter gets the RMS torque and the mean positive power of the physics steps."""

import sys
import time

import numpy as np

from cricket_batch.engine import mujoco as mj
from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study.trial import run_trial

N = 1
_orig = mj.MujocoEngine.step


ROWS = {}


def step(self):
    if N > 1 and self.m.opt.timestep != self.dt_s / N:
        self.set_physics_substeps(N)
        if self._belts is not None:
            self._belts.alpha = min(1.0, self.dt_s / N / self.cfg.mujoco.belt_response_s)
    taus, oms = [], []
    for _ in range(N):
        _orig(self)
        if MEAN and N > 1:
            d = self.d
            tau = d.actuator_force[:16].copy()
            om = d.actuator_velocity[:16].copy()
            if self._belts is not None:
                bt, bo = self._belts.drive_torque_speed()
                tau, om = np.concatenate([tau, bt]), np.concatenate([om, bo])
            taus.append(tau)
            oms.append(om)
    if taus:
        t, o = np.array(taus), np.array(oms)
        rms = np.sqrt((t * t).mean(0))
        pos = np.maximum(t * o, 0).mean(0)
        sp = np.where(rms > 0, pos / np.where(rms > 0, rms, 1), o[0])
        ROWS[id(self)] = (rms, sp)
    self.steps -= N - 1


def servo(self):
    r = ROWS.get(id(self.eng))
    if r is None:
        return _servo(self)
    return r[0][:16].tolist(), r[1][:16].tolist()


def belt(self, v):
    r = ROWS.get(id(self.eng))
    if r is None:
        return _belt(self, v)
    self.eng._belts.command_speeds(v)
    return r[0][16:].tolist(), r[1][16:].tolist()


_servo, _belt = mj._ServoDrive.step, mj._BeltDrive.apply
MEAN = True
mj._ServoDrive.step = servo
mj._BeltDrive.apply = belt


mj.MujocoEngine.step = step
gait, hh, seed = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])
for arg in sys.argv[4:]:
    N = int(arg)
    cfg = apply_overrides(load_config(), (("sim.engine", "mujoco"), ("mujoco.block_samples", 0)))
    t0 = time.process_time()
    r = run_trial(cfg, gait, hh * cfg.h_m, seed).row
    cpu = time.process_time() - t0
    print(
        f"mujoco {gait} {hh}h s{seed} physics {2 / N:g} ms: E={r['energy_total_j']:.2f} "
        f"joints={r['energy_joints_j']:.2f} tracks={r['energy_tracks_j']:.2f} "
        f"T={r['duration_s']:.3f} ok={r['success']} {r['failure_reason']} cpu={cpu:.1f}s",
        flush=True,
    )
