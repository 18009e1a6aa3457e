"""Spike: the rear pods' ground force from the rear legs' joint torques (statics of joints 2-4)
against the engine's contact normal forces, and the belt pull over it, while rolling stalls.
Run: python spikes/friction_statics.py GROUND_FRICTION HEIGHT_H [SEED ENGINE GAIT EVERY]
e.g. 0.5 3 0 pybullet rolling 10 (at the stall: load within 1 %, pull/load 0.450 = 0.9 x 0.5)."""
import sys, math
import numpy as np
from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study import trial as T

mu = float(sys.argv[1]); hh = float(sys.argv[2]); seed = int(sys.argv[3]) if len(sys.argv)>3 else 0
eng = sys.argv[4] if len(sys.argv)>4 else 'pybullet'
gait = sys.argv[5] if len(sys.argv)>5 else 'rolling'
cfg = load_config('configs/paper.toml')
cfg = apply_overrides(cfg, [('world.ground_friction', mu), ('sim.engine', eng)])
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
G = np.array([0, 0, -9.81])
def leg_force(sim, robot, k):
    links = robot.leg_joints[4*k+1:4*k+4]
    frames = sim.link_frames(links)
    tau = robot._servo_tau[4*k+1:4*k+4]
    kin = sim.link_kinematics(links)
    masses = [sim.link_mass_kg(l) for l in links]
    axes = []; origins = []
    for (p, q) in frames:
        R = sim.rotation(q)
        axes.append(R[:, 2]); origins.append(np.asarray(p))
    a0 = axes[0]
    A = []; b = []
    e2 = np.array([0,0,1.0]) - a0 * a0[2]; e2 /= np.linalg.norm(e2)
    e1 = np.cross(e2, a0)
    for j in range(3):
        a = axes[j]; s = float(np.sign(a @ a0)); o = origins[j]
        grav = sum(a @ np.cross(np.asarray(kin[i].com_position_m) - o, masses[i]*G) for i in range(j, 3))
        rhs = -tau[j] - grav
        ao = np.cross(a, o)
        A.append([s, -(ao @ e1), -(ao @ e2)]); b.append(rhs)
    lam, f1, f2 = np.linalg.solve(np.array(A), np.array(b))
    F = f1*e1 + f2*e2
    return F
obs = []
def observer(ctx):
    sim = ctx.sim; rob = ctx.robot
    cs = sim.contacts()
    pods = {l: k for k, l in enumerate(rob.pod_links)}
    n_g = [0.0]*4; n_s = [0.0]*4
    for c in cs:
        if c.link in pods:
            if c.other_body == ctx.world.step: n_s[pods[c.link]] += c.normal_force_n
            else: n_g[pods[c.link]] += c.normal_force_n
    pos, orn = sim.body_pose_raw()
    v, w = sim.body_velocity_raw()
    F2 = leg_force(sim, rob, 2); F3 = leg_force(sim, rob, 3)
    obs.append((ctx.t_s, pos[0], v[0], *n_g, *n_s, *(rec[-1] if rec else [0]*4), *F2, *F3))
res = T.run_trial(cfg, gait, hh*cfg.h_m, seed, observer=observer)
r = res.row
print('success', r['success'], r['failure_reason'], 'E', round(r['energy_total_j'],1), 'T', r['duration_s'])
o = np.array(obs)
rad = cfg.motors.track.sprocket_radius_m
print('eff mu', cfg.track.friction*mu)
for row in o[::int(sys.argv[6]) if len(sys.argv)>6 else 10]:
    t,x,vx = row[:3]; ng=row[3:7]; ns=row[7:11]; tau=row[11:15]; F2=row[15:18]; F3=row[18:21]
    F = np.array(tau)/rad
    print(f"{t:5.2f} x={x:6.3f} vx={vx:6.3f} Ng_r={np.round(ng[2:],1)} est Fz={F2[2]:.1f},{F3[2]:.1f} Fx={F2[0]:.1f},{F3[0]:.1f} Fy={F2[1]:.1f} D={np.round(F[2:],1)} D/Fz={F[2]/F2[2]:.3f},{F[3]/F3[2]:.3f} Fx/Fz={F2[0]/F2[2]:.3f}")
