"""Spike: which law's discretisation carries the error?  PyBullet at a fine physics step
with the servo and/or the track traction evaluated only every K steps (held between).

usage: python spikes/timestep_hold.py GAIT HEIGHT_H DT_MS HOLD_SERVO HOLD_TRACKS
e.g. dt 1 ms with the traction held 2 steps: the traction at a 2 ms period, the rest at 1 ms.
"""

import sys

from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.robot import robot as robot_mod
from cricket_batch.study.trial import run_trial


def main():
    gait, hh, dt_ms = sys.argv[1], float(sys.argv[2]), float(sys.argv[3])
    ks, kt = int(sys.argv[4]), int(sys.argv[5])
    cfg = apply_overrides(load_config(), (("sim.dt_s", dt_ms / 1000),))
    o_apply, o_servo = robot_mod.TractionTracks.apply, robot_mod.Robot.servo_step
    st = {"s": 0, "t": 0, "servo": None, "tr": None, "forces": []}

    def servo(self):
        n = st["s"]
        st["s"] += 1
        if n % ks == 0 or st["servo"] is None:
            st["servo"] = o_servo(self)
        else:
            tau, _ = st["servo"]
            self.sim.torque_control(self.leg_joints, tau)
            _, qd, _ = self.sim.joint_states(self.leg_joints)
            return tau, qd.tolist()
        return st["servo"]

    def apply(self, v):
        n = st["t"]
        st["t"] += 1
        if n % kt == 0 or st["tr"] is None:
            rec = []
            orig = self.sim.apply_force

            def rec_force(link, f, pos):
                rec.append((link, f, pos))
                orig(link, f, pos)

            self.sim.apply_force = rec_force
            try:
                st["tr"] = o_apply(self, v)
            finally:
                del self.sim.apply_force
            st["forces"] = rec
            return st["tr"]
        for link, f, pos in st["forces"]:
            self.sim.apply_force(link, f, pos)
        return st["tr"]

    robot_mod.TractionTracks.apply = apply
    robot_mod.Robot.servo_step = servo
    r = run_trial(cfg, gait, hh * cfg.h_m, 0).row
    print(f"{gait} {hh}h dt={dt_ms}ms servo/{ks} tracks/{kt}: ok={r['success']} "
          f"E={r['energy_total_j']:.2f} joints={r['energy_joints_j']:.2f} "
          f"tracks={r['energy_tracks_j']:.2f} T={r['duration_s']:.2f}")


if __name__ == "__main__":
    main()
