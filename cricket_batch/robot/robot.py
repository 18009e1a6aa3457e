"""The robot in an :class:`~cricket_batch.engine.base.Engine`: joint and link indices, the
home pose, the leg servos, the track drives and the names the energy meter reports.

Naming convention a URDF must follow (any robot, no code changes): legs ``fl fr rl rr``,
joints ``{leg}_j1`` .. ``{leg}_j4``, the track pod is the child link of ``{leg}_j4``, and a
fixed link ``{leg}_track_tip`` marks the track tip.  With the ``rollers`` track model the
rollers are continuous joints named ``{leg}_roller{k}_joint``.
"""

from __future__ import annotations

import math

import numpy as np

from ..engine.base import BASE_LINK, Engine, LinkDynamics
from ..model.config import LEGS, Config
from ..model.kinematics import home_angles, leg_lateral_sign


def actuator_names() -> list[str]:
    """The metered actuators: 16 leg joints then 4 track drives."""
    return [f"{leg}_j{i}" for leg in LEGS for i in range(1, 5)] + [f"{leg}_track" for leg in LEGS]


def actuator_groups() -> dict[str, list[str]]:
    groups: dict[str, list[str]] = {}
    for leg in LEGS:
        groups[leg] = [f"{leg}_j{i}" for i in range(1, 5)] + [f"{leg}_track"]
    groups["front"] = groups["fl"] + groups["fr"]
    groups["rear"] = groups["rl"] + groups["rr"]
    groups["joints"] = [f"{leg}_j{i}" for leg in LEGS for i in range(1, 5)]
    groups["tracks"] = [f"{leg}_track" for leg in LEGS]
    return groups


class Robot:
    """Binds a loaded URDF to the config: indices, home pose, servos, track drives."""

    def __init__(self, sim: Engine, cfg: Config):
        self.sim = sim
        self.cfg = cfg
        self.leg_joint_names = [f"{leg}_j{i}" for leg in LEGS for i in range(1, 5)]
        self.leg_joints = [sim.joint_index(n) for n in self.leg_joint_names]
        self.pod_links = [sim.joints[f"{leg}_j4"].link for leg in LEGS]
        self.tip_links = [sim.link_index(f"{leg}_track_tip") for leg in LEGS]
        self.home_q = np.concatenate([home_angles(cfg.robot, leg) for leg in LEGS])
        self.lateral_sign = [leg_lateral_sign(leg) for leg in LEGS]
        rollers = [
            [j for n, j in sorted(sim.joints.items()) if n.startswith(f"{leg}_roller")]
            for leg in LEGS
        ]
        self.rollers: list[list[int]] = [[j.index for j in rl] for rl in rollers]  # joints
        self.roller_links: list[list[int]] = [[j.link for j in rl] for rl in rollers]
        self.track_model = "rollers" if any(self.rollers) else "traction"
        m = cfg.motors
        self.kp = m.kp_nm_per_rad
        self.kd = m.kd_nm_s_per_rad
        self.tau_max = m.leg.torque_limit_nm
        self.speed_max = m.leg.speed_limit_rad_s
        self._native_servo = sim.servo_drive(self)  # None: the PD law in Python below
        if self._native_servo is not None:
            self.servo_step = self._native_servo.step
        self.hold(self.home_q)
        sim.disable_default_motors(self.leg_joints)
        leg_links = LinkDynamics(
            friction=cfg.robot.link_friction, linear_damping_1_s=0.0, angular_damping_1_s=0.0
        )
        for name in self.leg_joint_names:
            sim.set_link_dynamics(sim.joints[name].link, leg_links)
        sim.set_link_friction(BASE_LINK, cfg.robot.link_friction)
        tr = cfg.track
        s = tr.along_friction_scale
        pod = LinkDynamics(friction=tr.lateral_friction, anisotropic_friction=(s, s, 1.0))
        for link in self.pod_links:
            if self.track_model == "traction":
                sim.set_link_dynamics(link, pod)
        roller = LinkDynamics(friction=tr.friction)
        for rl in self.roller_links:
            for link in rl:
                sim.set_link_dynamics(link, roller)
        self.mass_kg = sim.total_mass_kg()

    # --------------------------------------------------------------- servos
    def hold(self, q_rad, qd_rad_s=None) -> None:
        """Set the servo targets (positions, and velocities for trajectory tracking)."""
        self.q_target = np.asarray(q_rad, dtype=float).copy()
        self.qd_target = (
            np.zeros_like(self.q_target) if qd_rad_s is None else np.asarray(qd_rad_s, float)
        )
        # plain lists for the per-step loop (numpy on 16 numbers costs more than it saves);
        # made when the Python servo first needs them (an engine's own servo does not)
        self._servo_targets = None
        if self._native_servo is not None:
            self._native_servo.hold(self.q_target, self.qd_target)

    def servo_step(self) -> tuple[list[float], list[float]]:
        """Read the leg joints and apply this step's PD servo torques (torque mode):
        ``kp (q* - q) + kd (qd* - qd)``, clipped to the torque limit; above the speed limit
        a joint gets no torque that would speed it up further.  Returns (torques N m,
        velocities rad/s) as lists: the torque is what the energy meter integrates.

        The hot path of every trial: one state read, one command, 16 scalar updates in
        plain Python (measured faster than numpy on 16 numbers; ``make bench``)."""
        q, qd_all, _ = self.sim.joint_states_lists(self.leg_joints)
        targets = self._servo_targets
        if targets is None:
            targets = self._servo_targets = list(
                zip(self.q_target.tolist(), self.qd_target.tolist(), strict=True)
            )
        kp, kd = self.kp, self.kd
        hi = self.tau_max
        lo = -hi
        vmax = self.speed_max
        tau: list[float] = []
        # 16 joints and 16 targets by construction (``hold``): zip's strict check costs
        for qj, qd, (qt, qdt) in zip(q, qd_all, targets, strict=False):
            t = kp * (qt - qj) + kd * (qdt - qd)
            if t > hi:
                t = hi
            elif t < lo:
                t = lo
            if (qd > vmax or qd < -vmax) and t * qd > 0.0:
                t = 0.0
            tau.append(t)
        self.sim.torque_control(self.leg_joints, tau)
        self._servo_tau = tau
        return tau, list(qd_all)

    def hold_servo_torques(self) -> None:
        """Command the last :meth:`servo_step` torques again, for one more physics step
        (torque commands last one step): the servo's zero-order hold over a control step
        of several physics steps (``TractionTracks``)."""
        self.sim.torque_control(self.leg_joints, self._servo_tau)

    def reset_pose(self, q_rad) -> None:
        self.sim.reset_joints(self.leg_joints, q_rad)

    def leg_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return self.sim.joint_states(self.leg_joints)

    def add_payload(self, payload_kg: float) -> None:
        if payload_kg:
            self.sim.set_link_mass_kg(BASE_LINK, self.sim.link_mass_kg(BASE_LINK) + payload_kg)
            self.mass_kg = self.sim.total_mass_kg()

    def tip_positions(self) -> np.ndarray:
        return np.array(self.sim.link_positions(self.tip_links))


def substep_report(tau_rows, omega_rows) -> tuple[list[float], list[float]]:
    """One report (torques N m, speeds rad/s) for the physics steps of a control step
    (rows: physics steps), for a meter that integrates one value per control step: the RMS
    torque, and the speed that gives the mean positive power with it, so that the meter's
    ``max(tau w, 0)`` and ``tau^2`` are the means over the rows exactly (where the RMS
    torque is 0, the first row's speed)."""
    n = len(tau_rows)
    if n == 2:
        return _report_two(tau_rows, omega_rows)
    taus, speeds = [], []
    for k in range(len(tau_rows[0])):
        sq = pos = 0.0
        for tau, om in zip(tau_rows, omega_rows, strict=True):
            t = tau[k]
            sq += t * t
            pw = t * om[k]
            if pw > 0.0:
                pos += pw
        rms = math.sqrt(sq / n)
        taus.append(rms)
        speeds.append(pos / n / rms if rms > 0.0 else omega_rows[0][k])
    return taus, speeds


def _report_two(tau_rows, omega_rows) -> tuple[list[float], list[float]]:
    """:func:`substep_report` of two rows (the default substeps), the same sums written
    out: ``(0 + a^2) + b^2`` and the positive powers added from 0 in row order."""
    taus, speeds = [], []
    for ta, tb, oa, ob in zip(*tau_rows, *omega_rows, strict=True):
        sq = 0.0 + ta * ta + tb * tb
        pos = 0.0
        pw = ta * oa
        if pw > 0.0:
            pos += pw
        pw = tb * ob
        if pw > 0.0:
            pos += pw
        rms = math.sqrt(sq / 2)
        taus.append(rms)
        speeds.append(pos / 2 / rms if rms > 0.0 else oa)
    return taus, speeds


class TractionTracks:
    """Rigid track pods plus traction forces applied at their contacts.

    Each step, for every contact of a pod with the world: the belt's surface direction at
    the contact is ``t = lateral x n`` (``n`` the pod's outward normal there, ``lateral``
    the body's left axis), so the belt runs backward under the pod, forward over it, down
    its front end and up its back end.  The belt slips on the surface at
    ``s = v_point . t + v_belt``; the traction on the robot is ``-mu N sat(s / s0) t``
    (``mu`` = belt friction x surface friction, ``s0`` the configured slip velocity).  A
    drive's force sum is clipped to ``torque_limit / sprocket_radius``.  The drive torque
    is that force times the sprocket radius and its speed ``v_belt / radius``, so the
    drive's mechanical power is traction force times belt speed.
    """

    def __init__(self, robot: Robot, surface_friction: dict[int, float]):
        self.robot = robot
        self.sim = robot.sim
        cfg = robot.cfg
        self.mu = cfg.track.friction
        self.s0 = cfg.track.slip_velocity_m_s
        self.shear_k = cfg.track.shear_modulus_m
        self.patch_min = cfg.track.min_patch_length_m
        self.radius = cfg.motors.track.sprocket_radius_m
        drv = cfg.motors.track
        self.f_max = drv.torque_limit_nm / self.radius
        self.dc = drv.drive == "dc_motor"
        if self.dc:
            # the DC motor's line in belt terms: force = (V - kt w) kt / (Ra r), w = v / r
            kt, r = drv.kt_joint_nm_per_a, self.radius
            self.v_noload = drv.supply_voltage_v * r / kt  # belt speed at no load (m/s)
            self.force_per_speed = kt * kt / (drv.ra_ohm * r * r)  # N per m/s on the line
        self.surface_friction = dict(surface_friction)
        self.slot = {link: k for k, link in enumerate(robot.pod_links)}
        self.links = robot.pod_links
        self.sign = robot.lateral_sign
        self.substeps = cfg.pybullet.traction_substeps
        if self.substeps > 1:
            self.sim.set_physics_substeps(self.substeps)

    def apply(self, belt_speed_m_s) -> tuple[list[float], list[float]]:
        """This control step's traction: drive torques (N m) and speeds (rad/s) for the
        meter.  With ``n = pybullet.traction_substeps > 1`` the engine's physics step is
        ``dt_s / n``: the traction is applied before each of the ``n`` physics steps (the
        caller makes the last, this makes the ``n - 1`` before it, holding the servo
        torques).  The traction is a stiff slip law (``mu N / slip_velocity``, about
        1,700 N s/m per pod against a pod's 1-2 kg along its belt) evaluated from the slip at
        the start of a physics step: at 2 ms it overshoots and chatters between +-mu N,
        at 1 ms it follows the continuous law (urdf/cricket/README.md, "Time step").

        The report over the ``n`` physics steps, for a meter that sums one value per
        control step: the RMS torque and the speed that gives the mean positive power,
        so ``max(tau w, 0)`` and ``tau^2`` are the means of the physics steps' exactly.
        The leg joints' report stays :meth:`Robot.servo_step`'s (the held torque and the
        speed at the start of the control step: resolving their speeds per physics step
        moved whole-body 2h by 0.04 %, for one more state read per physics step)."""
        if self.substeps == 1:
            return self.traction(belt_speed_m_s)
        hold, step, traction = self.robot.hold_servo_torques, self.sim.step, self.traction
        if self.substeps == 2:
            first = traction(belt_speed_m_s)
            step()
            hold()
            second = traction(belt_speed_m_s)
            return _report_two((first[0], second[0]), (first[1], second[1]))
        tau_rows, om_rows = [], []
        for i in range(self.substeps):
            if i:
                step()
                hold()
            tau, om = traction(belt_speed_m_s)
            tau_rows.append(tau)
            om_rows.append(om)
        return substep_report(tau_rows, om_rows)

    def traction(self, belt_speed_m_s) -> tuple[list[float], list[float]]:
        """Apply one physics step's traction; returns drive torques (N m), speeds (rad/s).

        The hot path of every trial, in plain Python on a handful of contacts: one contact
        query, one kinematics query (only when a pod touches), one force per contact, the
        forces applied in one engine call.  Speed-source belts without the shear law
        (the default) take one pass over the contacts; the DC motor's line and the shear
        law need every contact's slip first (:meth:`_traction_general`): the same
        arithmetic in the same order either way."""
        sim = self.sim
        slot = self.slot
        cps = [c for c in sim.contacts() if c[1] in slot]  # Contact.link
        r = self.radius
        if not cps:
            return [0.0, 0.0, 0.0, 0.0], [v / r for v in belt_speed_m_s]
        kin = sim.link_kinematics(self.links)
        if self.dc or self.shear_k > 0.0:
            return self._traction_general(belt_speed_m_s, cps, kin)
        lateral: list = [None, None, None, None]
        force = [0.0, 0.0, 0.0, 0.0]
        pending, items = [], []
        mu0, s0, sf, sign = self.mu, self.s0, self.surface_friction, self.sign
        speed = belt_speed_m_s
        for other_body, link, _other_link, pa, nb, normal_force in cps:
            k = slot[link]
            com, (x, y, z, qw), _, _, _, _, v, w = kin[k]
            lat = lateral[k]
            if lat is None:
                # lateral axis = link z axis (rotation matrix column 3) x side sign
                sg = sign[k]
                lat = lateral[k] = (
                    sg * 2 * (x * z + qw * y),
                    sg * 2 * (y * z - qw * x),
                    sg * (1 - 2 * (x * x + y * y)),
                )
            lx, ly, lz = lat
            nx, ny, nz = -nb[0], -nb[1], -nb[2]
            tx, ty, tz = ly * nz - lz * ny, lz * nx - lx * nz, lx * ny - ly * nx
            tn = math.sqrt(tx * tx + ty * ty + tz * tz)
            if tn < 0.5:
                continue
            tx, ty, tz = tx / tn, ty / tn, tz / tn
            rx, ry, rz = pa[0] - com[0], pa[1] - com[1], pa[2] - com[2]
            vx = v[0] + w[1] * rz - w[2] * ry
            vy = v[1] + w[2] * rx - w[0] * rz
            vz = v[2] + w[0] * ry - w[1] * rx
            u = vx * tx + vy * ty + vz * tz
            cap = mu0 * sf.get(other_body, 1.0) * normal_force
            sat = (u + speed[k]) / s0
            sat = 1.0 if sat > 1.0 else (-1.0 if sat < -1.0 else sat)
            f = cap * sat
            force[k] += f
            pending.append((k, link, f, tx, ty, tz, pa))
            # the force as applied when the drive is within its limit (scale 1: f * 1 = f)
            items.append((link, (-f * tx, -f * ty, -f * tz), pa))
        f_max = self.f_max
        if (
            -f_max <= force[0] <= f_max
            and -f_max <= force[1] <= f_max
            and -f_max <= force[2] <= f_max
            and -f_max <= force[3] <= f_max
        ):
            self.sim.apply_forces(items)
        else:
            self._apply(pending, force)
        return [f * r for f in force], [v / r for v in speed]

    def _apply(self, pending, force) -> None:
        """Clip each drive's force sum to its limit (``force`` scaled in place) and apply
        the contacts' forces, scaled alike, in one engine call."""
        f_max = self.f_max
        scale = [1.0, 1.0, 1.0, 1.0]
        for k in range(4):
            if abs(force[k]) > f_max:
                scale[k] = f_max / abs(force[k])
                force[k] *= scale[k]
        items = []
        for k, link, f, tx, ty, tz, pa in pending:
            f *= scale[k]
            items.append((link, (-f * tx, -f * ty, -f * tz), pa))
        self.sim.apply_forces(items)

    def _traction_general(self, belt_speed_m_s, cps, kin) -> tuple[list[float], list[float]]:
        """:meth:`traction` with DC-motor belts or the shear law: every contact's slip
        first, then the belt speeds and the shear factors, then the forces."""
        slot = self.slot
        force = [0.0, 0.0, 0.0, 0.0]
        lateral: list = [None, None, None, None]
        pending = []
        mu0, s0, sf = self.mu, self.s0, self.surface_friction
        for c in cps:
            k = slot[c.link]
            st = kin[k]
            lat = lateral[k]
            if lat is None:
                x, y, z, qw = st.com_orientation
                sg = self.sign[k]
                lat = lateral[k] = (
                    sg * 2 * (x * z + qw * y),
                    sg * 2 * (y * z - qw * x),
                    sg * (1 - 2 * (x * x + y * y)),
                )
            lx, ly, lz = lat
            nb = c.normal
            nx, ny, nz = -nb[0], -nb[1], -nb[2]
            tx, ty, tz = ly * nz - lz * ny, lz * nx - lx * nz, lx * ny - ly * nx
            tn = math.sqrt(tx * tx + ty * ty + tz * tz)
            if tn < 0.5:
                continue
            tx, ty, tz = tx / tn, ty / tn, tz / tn
            com, v, w = st.com_position_m, st.linear_velocity_m_s, st.angular_velocity_rad_s
            pa = c.position_m
            rx, ry, rz = pa[0] - com[0], pa[1] - com[1], pa[2] - com[2]
            vx = v[0] + w[1] * rz - w[2] * ry
            vy = v[1] + w[2] * rx - w[0] * rz
            vz = v[2] + w[0] * ry - w[1] * rx
            u = vx * tx + vy * ty + vz * tz
            cap = mu0 * sf.get(c.other_body, 1.0) * c.normal_force_n
            pending.append((k, c.link, cap, u, tx, ty, tz, pa, c))
        speed = self._dc_belt_speeds(belt_speed_m_s, pending) if self.dc else belt_speed_m_s
        shear = self._shear_factors(pending, speed) if self.shear_k > 0.0 else None
        out = []
        for j, (k, link, cap, u, tx, ty, tz, pa, _c) in enumerate(pending):
            sat = (u + speed[k]) / s0
            sat = 1.0 if sat > 1.0 else (-1.0 if sat < -1.0 else sat)
            f = cap * sat
            if shear is not None:
                f *= shear[j]
            force[k] += f
            out.append((k, link, f, tx, ty, tz, pa))
        self._apply(out, force)
        r = self.radius
        return [f * r for f in force], [v / r for v in speed]

    def _shear_factors(self, pending, speed) -> list[float]:
        """Janosi-Hanamoto factor of each pending contact: the share of ``mu N`` that a
        driven belt develops at its slip ratio over its contact patch.

        A belt element crossing a patch of length ``L`` at slip ratio ``i`` is sheared by
        ``j = i x`` at distance ``x`` from the patch's leading edge; with shear stress
        ``mu p (1 - exp(-j / K))`` the patch develops ``mu N (1 - (1 - exp(-X)) / X)`` with
        ``X = i L / K`` (Wong, Theory of Ground Vehicles, ch. 2, uniform pressure).  ``i``
        is the slip velocity over the belt speed: a braked belt (speed 0) keeps its elements
        in the patch, so it develops full friction (factor 1).  ``L``: the spread along the
        belt of a pod's contacts with one body and one normal, plus ``min_patch_length_m``
        (a point or line contact: the belt's indentation)."""
        k_mod, lmin = self.shear_k, self.patch_min
        patches: dict = {}
        keys = []
        for k, _link, _cap, _u, tx, ty, tz, pa, c in pending:
            nb = c.normal
            key = (k, c.other_body, c.other_link, round(nb[0], 1), round(nb[1], 1), round(nb[2], 1))
            a = pa[0] * tx + pa[1] * ty + pa[2] * tz
            lo_hi = patches.get(key)
            patches[key] = (a, a) if lo_hi is None else (min(lo_hi[0], a), max(lo_hi[1], a))
            keys.append(key)
        out = []
        for key, (_k, _link, _cap, u, *_) in zip(keys, pending, strict=True):
            v = abs(speed[key[0]])
            lo, hi = patches[key]
            big_x = abs(u + speed[key[0]]) * (hi - lo + lmin) / (k_mod * v) if v > 1e-9 else 1e9
            if big_x < 1e-3:  # the series: the closed form cancels to noise here
                out.append(big_x * (0.5 - big_x * (1.0 / 6.0 - big_x / 24.0)))
            elif big_x < 50.0:
                out.append(1.0 - (1.0 - math.exp(-big_x)) / big_x)
            else:
                out.append(1.0 - 1.0 / big_x)  # e^-X below double precision's reach
        return out

    def _dc_belt_speeds(self, command, pending) -> list[float]:
        """Belt speeds of DC-motor drives: the commanded one while the motor's line allows
        the traction it takes, else where traction meets the line.

        A drive's traction ``F(v) = sum_i cap_i sat((u_i + v) / s0)`` (its contacts) rises
        with the belt speed ``v``; the motor can give at most ``M+(v) = min(f_max,
        kf (v0 - v))`` forward and at least ``M-(v) = max(-f_max, -kf (v0 + v))`` (``v0``
        the no-load speed at the supply voltage, ``kf = kt^2 / (Ra r^2)``).  Both are
        piecewise linear, so the balance ``F(v) = M(v)`` is solved exactly between the
        breakpoints (no iteration)."""
        s0, f_max, v0, kf = self.s0, self.f_max, self.v_noload, self.force_per_speed
        out = [float(v) for v in command]
        by_pod: dict[int, list[tuple[float, float]]] = {}
        for k, _link, cap, u, *_ in pending:
            by_pod.setdefault(k, []).append((cap, u))
        for k, cu in by_pod.items():

            def traction(v, cu=cu):
                tot = 0.0
                for cap, u in cu:
                    x = (u + v) / s0
                    tot += cap * (1.0 if x > 1.0 else (-1.0 if x < -1.0 else x))
                return tot

            def m_hi(v):
                return min(f_max, kf * (v0 - v))

            def m_lo(v):
                return max(-f_max, -kf * (v0 + v))

            vc = out[k]
            fc = traction(vc)
            if fc > m_hi(vc):  # overloaded forward: slow down onto the line
                g = lambda v: traction(v) - m_hi(v)  # noqa: E731 - increasing in v
                direction = -1.0
            elif fc < m_lo(vc):  # overloaded backward
                g = lambda v: traction(v) - m_lo(v)  # noqa: E731
                direction = 1.0
            else:
                continue
            knots = [-u - s0 for _, u in cu] + [-u + s0 for _, u in cu]
            knots += [v0 - f_max / kf, -v0 + f_max / kf]
            if direction < 0:
                pts = sorted((x for x in knots if x < vc), reverse=True)
                pts.append((pts[-1] if pts else vc) - 1.0)
            else:
                pts = sorted(x for x in knots if x > vc)
                pts.append((pts[-1] if pts else vc) + 1.0)
            a, ga = vc, g(vc)
            for b in pts:
                gb = g(b)
                if (gb <= 0.0) if direction < 0 else (gb >= 0.0):
                    out[k] = a + (b - a) * ga / (ga - gb) if ga != gb else b
                    break
                a, ga = b, gb
        return out


class RollerTracks:
    """Comparison track model: a row of driven rollers on each pod, velocity-controlled at
    belt speed (PyBullet has no belt and no surface velocity).

    Every roller of a track gets a velocity motor at ``v_belt / r`` (signed per side: the
    roller joint axis is the leg's link z axis, which points to the robot's left on the
    left legs and to its right on the right legs).  One drive motor powers a real belt, so
    its torque limit is shared, not multiplied: each step the limit of a track,
    ``torque_limit`` (joint side, at a roller of the sprocket's radius), is split evenly
    among the rollers that carried torque on the previous step (at least one), so a pod
    standing on one roller can push with the whole drive and the sum over a track stays
    at the drive's limit.

    The drive of a track is metered as one motor: torque = sum of its roller torques
    (``appliedJointMotorTorque``, read before the step, i.e. one step old), speed = the
    power-equivalent roller speed ``sum(tau_i w_i) / sum(tau_i)`` (the belt speed over the
    roller radius while no roller is loaded)."""

    LOADED_FRAC = 0.02  # a roller carrying > 2 % of the drive limit counts as loaded

    def __init__(self, robot: Robot):
        self.robot = robot
        self.sim = robot.sim
        self.radius = robot.cfg.robot.track_tip_radius_m
        self.limit = robot.cfg.motors.track.torque_limit_nm
        self.flat = [j for rl in robot.rollers for j in rl]
        self.counts = [len(rl) for rl in robot.rollers]
        self.spans = []
        i = 0
        for n in self.counts:
            self.spans.append((i, i + n))
            i += n
        self.sign = np.concatenate(
            [np.full(n, float(robot.lateral_sign[k])) for k, n in enumerate(self.counts)]
        )
        self.sim.disable_default_motors(self.flat)
        # The drive's reflected rotor inertia (J_rotor G^2, config motors.track) turns with
        # the belt: shared evenly among the rollers of a track, added about each roller's
        # axis (thin-disc convention of urdfgen).  Without it a roller is a part of a few
        # grams and ~1e-6 kg m^2 against a 17 kg robot, and the solver (50 iterations)
        # cannot drive it: it stalls on a step edge below its torque limit (see
        # urdf/cricket/TRACK_MODELS.md).
        j_drive = robot.cfg.motors.track.reflected_inertia_kg_m2
        r, w = self.radius, robot.cfg.robot.track_width_m
        for k, rl in enumerate(robot.roller_links):
            for link in rl:
                m = self.sim.link_mass_kg(link)  # a solid cylinder, as urdfgen writes it
                ixx, izz = m * (3 * r * r + w * w) / 12, m * r * r / 2
                extra = j_drive / max(1, self.counts[k])
                inertia = (ixx + extra / 2, ixx + extra / 2, izz + extra)
                self.sim.set_link_dynamics(link, LinkDynamics(inertia_diagonal_kg_m2=inertia))
        self.n_loaded = [1] * len(self.counts)
        self._last: tuple | None = None

    def apply(self, belt_speed_m_s) -> tuple[list[float], list[float]]:
        """Command this step's roller motors; returns drive torques (N m), speeds (rad/s)."""
        vb = np.asarray(belt_speed_m_s, dtype=float)
        _, qd, tau = self.sim.joint_states(self.flat)
        tau = tau * self.sign  # forward-positive
        w = qd * self.sign
        eps = self.LOADED_FRAC * self.limit
        out_tau = np.zeros(len(self.counts))
        out_om = vb / self.radius
        loaded = []
        for k, (a, b) in enumerate(self.spans):
            tk = tau[a:b]
            loaded.append(max(1, int(np.count_nonzero(np.abs(tk) > eps))))
            s = float(tk.sum())
            out_tau[k] = s
            if abs(s) > 1e-6:
                out_om[k] = float(tk @ w[a:b]) / s
        key = (tuple(vb.tolist()), tuple(loaded))
        if key != self._last:
            tv, fm = [], []
            for k, n in enumerate(self.counts):
                tv += [self.robot.lateral_sign[k] * vb[k] / self.radius] * n
                fm += [self.limit / loaded[k]] * n
            self.sim.velocity_control(self.flat, tv, fm)
            self._last = key
        self.n_loaded = loaded
        return out_tau.tolist(), out_om.tolist()


def make_tracks(robot: Robot, surface_friction: dict[int, float]):
    """The track drive of this robot: the engine's own belts where it has them, else
    rollers (a URDF with roller joints) or traction forces applied from Python."""
    native = robot.sim.track_drive(robot, surface_friction)
    if native is not None:
        return native
    if robot.track_model == "rollers":
        return RollerTracks(robot)
    return TractionTracks(robot, surface_friction)
