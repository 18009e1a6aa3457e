"""What rolling shows the transition supervisor besides energy, from the robot's own
sensors at the sample rate: a stall (odometry), the body's pitch (IMU), and the floor's
friction (:mod:`.estimate`: belt-drive currents over the rear legs' loads from their
joint torques)."""

from __future__ import annotations

import math

import numpy as np

from ..model.config import LEGS, Config
from .criteria import Signals
from .estimate import FrictionEstimator, gravity_moments, pitch_chain_force

REAR = (2, 3)  # the rear legs' places in LEGS (fl, fr, rl, rr)
ODOMETRY_WINDOW_S = 0.1  # the body's speed: its progress over this long
FACE_CLEARANCE_M = 0.03  # a rear pod this near the step face may touch it: no sample


class RollingSignals:
    """Fed once per sample while the robot rolls into the step (:meth:`sample`)."""

    def __init__(self, cfg: Config):
        self.cfg = cfg
        tr = cfg.transition
        self.window_s = tr.stall_window_s
        self.progress_m = cfg.trial.stuck_progress_m
        self.radius_m = cfg.motors.track.sprocket_radius_m
        self.tip_radius_m = cfg.robot.track_tip_radius_m
        self.estimator = FrictionEstimator(cfg.track.friction, tr.estimate_samples)
        self._anchor: tuple[float, float] | None = None  # (t, x) of the last progress
        self._links: dict[int, list[int]] | None = None
        self._masses: dict[int, list[float]] = {}
        self.stall_time_s = math.nan  # when the first stall was seen
        self.face_x_m = math.inf  # the step face, as the range sensor saw it (world x)
        self.clear_m = FACE_CLEARANCE_M
        self._xs: list[tuple[float, float]] = []  # (t, x) of the last samples: odometry
        self.last = Signals()

    def _leg_links(self, robot, sim) -> dict[int, list[int]]:
        if self._links is None:
            # a leg's pitch joints j2-j4, and the link each moves; its pod (j4's link)
            # carries the track tip
            self._links = {k: [sim.joints[f"{LEGS[k]}_j{i}"].link for i in (2, 3, 4)] for k in REAR}
            for k, links in self._links.items():
                tip = robot.tip_links[k]
                self._masses[k] = [sim.link_mass_kg(j) for j in links] + [sim.link_mass_kg(tip)]
        return self._links

    def leg_force(self, ctx, k: int) -> np.ndarray:
        """The ground's force on rear leg ``k``'s pod from its joint torques (statics)."""
        sim, robot = ctx.sim, ctx.robot
        links = self._leg_links(robot, sim)[k]
        frames = sim.link_frames(links)
        axes = [sim.rotation(q)[:, 2] for _, q in frames]
        origins = [np.asarray(p, float) for p, _ in frames]
        coms = [np.asarray(s.com_position_m, float) for s in sim.link_kinematics(links)]
        tip = np.asarray(sim.link_positions([robot.tip_links[k]])[0], float)
        # the tip link rides on the pod (j4's link): its weight counts for every joint
        g = gravity_moments(axes, origins, [*coms[:2], coms[2]], self._masses[k][:3])
        g_tip = gravity_moments(axes, origins, [tip, tip, tip], [0.0, 0.0, self._masses[k][3]])
        torques = [ctx.torques_nm[4 * k + j] for j in (1, 2, 3)]
        return pitch_chain_force(
            axes, origins, torques, [a + b for a, b in zip(g, g_tip, strict=True)]
        )

    def sample(self, ctx, t_s: float) -> Signals:
        sim = ctx.sim
        pos, orn = sim.body_pose_raw()
        x = float(pos[0])
        if self._anchor is None or abs(x - self._anchor[1]) >= self.progress_m:
            self._anchor = (t_s, x)
        stalled = t_s - self._anchor[0] >= self.window_s
        if stalled and math.isnan(self.stall_time_s):
            self.stall_time_s = t_s
        pitch_deg = math.degrees(float(sim.euler(orn)[1]))
        self._xs.append((t_s, x))
        while len(self._xs) > 2 and t_s - self._xs[1][0] >= ODOMETRY_WINDOW_S:
            self._xs.pop(0)
        friction = self._friction(ctx, t_s, orn)
        self.last = Signals(stalled=stalled, pitch_deg=pitch_deg, friction=friction)
        return self.last

    def _friction(self, ctx, t_s: float, orn) -> float | None:
        est = self.estimator
        if est.estimate is not None or ctx.torques_nm is None:
            return est.estimate
        R = ctx.sim.rotation(orn)
        fwd = np.array([R[0, 0], R[1, 0], 0.0])
        fwd /= max(float(np.linalg.norm(fwd)), 1e-9)
        (t0, x0), (t1, x1) = self._xs[0], self._xs[-1]
        speed = (x1 - x0) / (t1 - t0) if t1 > t0 else math.inf  # odometry over the window
        belt = float(np.mean([ctx.belt_speed_m_s[k] for k in REAR]))
        ends = [*ctx.robot.pod_links[2:], *ctx.robot.tip_links[2:]]  # each pod's two ends
        rear_x = max(float(p[0]) for p in ctx.sim.link_positions(ends))
        # a pod reaches its end roller's radius ahead of that end
        near_face = rear_x + self.tip_radius_m > self.face_x_m - self.clear_m
        if near_face or abs(speed) > est.max_speed_m_s or abs(belt) - abs(speed) < est.min_slip_m_s:
            return est.observe(t_s, speed, belt, ())  # at the face, moving, or no slip
        pods = []
        for k in REAR:
            f = self.leg_force(ctx, k)
            drive_n = ctx.torques_nm[16 + k] / self.radius_m
            pods.append((drive_n, float(f[2]), float(f @ fwd)))
        return est.observe(t_s, speed, belt, pods)
