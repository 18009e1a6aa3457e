"""Spike: the front pods' force from the front legs' joint torques (statics of joints 2-4)
while rolling stalls at the step face, against the engine's contacts, and the belt pull over
the face's normal (the horizontal component): the step face's friction.
Run: python spikes/face_friction.py STEP_FRICTION HEIGHT_H [SEED ENGINE EVERY GROUND]

Found (PyBullet, floor 0.9): not a usable estimate.  On a wet step (0.3) at 3h the front
pods hop between the face alone (pull / push 0.22-0.36, the true 0.3) and the face with
the floor (the floor's traction adds to the pull: 0.9-5.8); their ends rise 0-2 mm off the
floor, too little to tell the two apart by kinematics.  On a dry step (0.9) at 3.5h-4.5h
the same ratio reads 0.24-0.51: the pull is not saturated there.  So the transition
supervisor does not measure the step face; after a stall it asks the table which measured
floor explains the stall instead (``Thresholds.stall_terrain``)."""
import sys
import numpy as np
from cricket_batch.model.config import load_config, LEGS
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study import trial as T
from cricket_batch.control.rolling_signals import RollingSignals

mu_s = float(sys.argv[1]); hh = float(sys.argv[2]); seed = int(sys.argv[3]) if len(sys.argv) > 3 else 0
eng = sys.argv[4] if len(sys.argv) > 4 else 'pybullet'
every = int(sys.argv[5]) if len(sys.argv) > 5 else 10
mu_g = float(sys.argv[6]) if len(sys.argv) > 6 else 0.9
cfg = load_config('configs/paper.toml')
cfg = apply_overrides(cfg, [('world.ground_friction', mu_g), ('world.step_friction', mu_s), ('sim.engine', eng)])
rec = []
orig = T.make_tracks
def mk(robot, sf):
    tr = orig(robot, sf)
    ap = tr.apply
    def apply(v):
        tau, om = ap(v)
        rec.append(tau)
        return tau, om
    tr.apply = apply
    return tr
T.make_tracks = mk
sig = RollingSignals(cfg)
obs = []
GEO = []
def observer(ctx):
    sim = ctx.sim; rob = ctx.robot
    if sig._links is None:
        sig._links = {k: [sim.joints[f"{LEGS[k]}_j{i}"].link for i in (2, 3, 4)] for k in range(4)}
        for k, links in sig._links.items():
            sig._masses[k] = [sim.link_mass_kg(j) for j in links] + [sim.link_mass_kg(rob.tip_links[k])]
    ctx.torques_nm = list(rob._servo_tau) + list(rec[-1] if rec else [0] * 4)
    cs = sim.contacts()
    pods = {l: k for k, l in enumerate(rob.pod_links)}
    pods.update({l: k for k, l in enumerate(rob.tip_links)})
    n_g = [0.0] * 4; n_s = [0.0] * 4; geo = []
    for c in cs:
        if c.link in pods:
            if c.other_body == ctx.world.step:
                n_s[pods[c.link]] += c.normal_force_n
                if pods[c.link] == 0 and c.normal_force_n > 1: geo.append((round(c.position_m[2], 3), tuple(round(v, 2) for v in c.normal), round(c.normal_force_n)))
            else: n_g[pods[c.link]] += c.normal_force_n
    GEO.append(geo)
    pos, orn = sim.body_pose_raw()
    v, w = sim.body_velocity_raw()
    F = [sig.leg_force(ctx, k) for k in (0, 1)]
    obs.append((ctx.t_s, pos[0], v[0], *n_g, *n_s, *ctx.torques_nm[16:20], *F[0], *F[1]))
res = T.run_trial(cfg, 'rolling', hh * cfg.h_m, seed, observer=observer)
r = res.row
print('success', r['success'], r['failure_reason'], 'E', round(r['energy_total_j'], 1), 'T', r['duration_s'])
rad = cfg.motors.track.sprocket_radius_m
print('belt friction', cfg.track.friction, 'eff mu step', cfg.track.friction * mu_s)
for i, row in list(enumerate(np.array(obs)))[::every]:
    t, x, vx = row[:3]; ng = row[3:7]; ns = row[7:11]; tau = row[11:15]; F0 = row[15:18]; F1 = row[18:21]
    D = np.array(tau) / rad
    est = [abs(D[k]) / max(abs(f[0]), 1e-9) / cfg.track.friction for k, f in ((0, F0), (1, F1))]
    print(f"{t:5.2f} x={x:6.3f} vx={vx:6.3f} Ng_f={np.round(ng[:2],1)} Ns_f={np.round(ns[:2],1)} "
          f"F0=({F0[0]:.1f},{F0[2]:.1f}) F1=({F1[0]:.1f},{F1[2]:.1f}) D={np.round(D[:2],1)} est={est[0]:.3f},{est[1]:.3f} {GEO[i]}")
