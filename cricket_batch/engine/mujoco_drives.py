"""MuJoCo at run time: the robot's servos, its belts and their drives, the meter's feed.

Per step the Python work is a few numpy operations on MuJoCo's own arrays, never a loop
over joints: the leg servos are MuJoCo position actuators (the PD law of
``Robot.servo_step``, see :class:`MujocoServos`), the belts are surface velocities, and the
drives are metered from the contact forces (:class:`MujocoBelts`).
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np

from ..model.config import LEGS, Config
from .mujoco_model import belt_geoms

N_LEG_JOINTS = 16


class MujocoServos:
    """The leg servos of ``Robot.servo_step``: ``tau = kp (q* - q) + kd (qd* - qd)``,
    clipped to +-torque limit; above the speed limit a joint gets no torque that would
    speed it up further.

    As MuJoCo position actuators (``kp``, ``kv = kd``, ``forcerange``), with the control
    ``q* + kd qd* / kp``: ``kp (q* + kd qd*/kp - q) - kd qd`` is the same law.  The speed
    rule is checked each step on the joint speeds (two reductions); only when a joint is
    past the limit are the controls of the joints it concerns rewritten to give zero
    torque for that step, ``q + kd qd / kp``."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, cfg: Config):
        self.m, self.d = model, data
        mot = cfg.motors
        self.kp, self.kd = mot.kp_nm_per_rad, mot.kd_nm_s_per_rad
        self.tau_max = mot.leg.torque_limit_nm
        self.vmax = mot.leg.speed_limit_rad_s
        dof = model.jnt_dofadr[model.actuator_trnid[:N_LEG_JOINTS, 0]]
        qadr = model.jnt_qposadr[model.actuator_trnid[:N_LEG_JOINTS, 0]]
        if not (np.all(np.diff(dof) == 1) and np.all(np.diff(qadr) == 1)):
            raise ValueError("leg joints must be consecutive in the MuJoCo model")
        self.qs = slice(int(qadr[0]), int(qadr[0]) + N_LEG_JOINTS)
        self.vs = slice(int(dof[0]), int(dof[0]) + N_LEG_JOINTS)
        self.ctrl = np.zeros(N_LEG_JOINTS)
        self._cut = False

    def hold(self, q_rad, qd_rad_s=None) -> None:
        q = np.asarray(q_rad, dtype=float)
        if qd_rad_s is None:
            self.ctrl = q.copy()
        else:
            self.ctrl = q + (self.kd / self.kp) * np.asarray(qd_rad_s, dtype=float)
        self.d.ctrl[:N_LEG_JOINTS] = self.ctrl
        self._cut = False

    def before_step(self) -> None:
        qd = self.d.qvel[self.vs]
        vmax = self.vmax
        # |qd|^2 <= vmax^2: no joint past the limit (one dot product, the common case)
        if qd @ qd > vmax * vmax and (qd.max() > vmax or qd.min() < -vmax):
            q = self.d.qpos[self.qs]
            tau = self.kp * (self.ctrl - q) - self.kd * qd
            cut = (np.abs(qd) > vmax) & (tau * qd > 0.0)
            self.d.ctrl[:N_LEG_JOINTS] = np.where(cut, q + (self.kd / self.kp) * qd, self.ctrl)
            self._cut = True
        elif self._cut:
            self.d.ctrl[:N_LEG_JOINTS] = self.ctrl
            self._cut = False


def substep_reports(tau: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One report (torques N m, speeds rad/s) per control step from its physics steps
    (``tau``, ``omega``: (control steps, physics steps, actuators)), for a meter that
    integrates one value per control step: the RMS torque signed as the mean torque, and
    the speed that gives the mean positive power with it, so that the meter's
    ``max(tau w, 0)`` and ``tau^2`` are the means over the physics steps exactly (where the
    RMS torque is 0, the first physics step's speed).  The step-by-step path and blocks
    both report through this function (the same arithmetic, bit for bit)."""
    k = tau.shape[-2]  # means as numpy's mean takes them (a sum, then / k), without its
    add = np.add.reduce  # Python wrapper: one control step's report is on the hot path
    rms = np.sqrt(add(tau * tau, axis=-2) / k)
    sign = np.where(add(tau, axis=-2) < 0.0, -1.0, 1.0)
    pos = add(np.maximum(tau * omega, 0.0), axis=-2) / k
    safe = np.where(rms > 0.0, rms, 1.0)
    return sign * rms, np.where(rms > 0.0, sign * pos / safe, omega[..., 0, :])


def substep_report(tau: np.ndarray, omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`substep_reports` of one control step (rows: physics steps)."""
    t, o = substep_reports(tau[None], omega[None])
    return t[0], o[0]


def use_substeps(eng, n: int) -> None:
    """``MujocoEngine`` ``eng`` with ``n`` physics steps of ``dt_s / n`` per :meth:`step`
    (``mujoco.physics_substeps``; 1: as it is).  Blocks run the same physics steps
    (``mujoco_block``: ``n`` physics steps per control step, reported alike)."""
    if n == 1:
        return
    eng.set_physics_substeps(n)
    eng.physics_substeps = n
    eng._report = (np.zeros(N_LEG_JOINTS + 4), np.zeros(N_LEG_JOINTS + 4))
    eng.step = functools.partial(run_substeps, eng, n)


def run_substeps(eng, n: int) -> None:
    """``n`` physics steps of ``MujocoEngine`` ``eng`` (its model's step ``dt_s / n``): the
    servo targets, belt commands and applied forces held, the servos' speed rule and the
    belts before and after each; the meter's report of them in ``eng._report`` (the leg
    actuators' and drives' torques and speeds, :func:`substep_report`), which the servo
    and the drive return before the next step as they return a single physics step's."""
    servos = None if eng._servos is None or eng._python_servo else eng._servos
    belts, m, d, mj_step = eng._belts, eng.m, eng.d, eng.mj_step
    c = N_LEG_JOINTS if belts is None else N_LEG_JOINTS + 4
    taus, oms = np.empty((1, n, c)), np.empty((1, n, c))  # the physics steps' rows
    for i in range(n):
        if servos is not None:
            servos.before_step()
        if belts is not None:
            belts.before_step()
        mj_step(m, d)
        tau, om = taus[0, i], oms[0, i]
        tau[:N_LEG_JOINTS] = d.actuator_force[:N_LEG_JOINTS]
        om[:N_LEG_JOINTS] = d.actuator_velocity[:N_LEG_JOINTS]
        if belts is not None:
            belts.after_step()
            tau[N_LEG_JOINTS:], om[N_LEG_JOINTS:] = belts.drive_torque_speed()
    if eng._pending_force:
        d.xfrc_applied[:] = 0.0
        eng._pending_force = False
    rep_tau, rep_om = substep_reports(taus, oms)
    eng._report = (rep_tau[0], rep_om[0])
    eng.steps += 1


class MujocoBelts:
    """The four belts: surface velocities on the pod geoms, set each step from the belt
    speeds, and their drives metered from the contact forces.

    After a step, each contact of a pod geom with the world gives the force ``F`` on the
    pod (elliptic cones: ``efc_force`` holds the contact-frame force).  The belt's surface
    direction there is ``t = lateral x n`` (``n`` the pod's outward normal, ``lateral`` the
    leg's link z axis signed to point to the robot's left), as on PyBullet; the drive's
    force is ``f = -F . t`` summed over its contacts (positive: pushing the robot forward),
    its torque ``f r`` (``r`` the sprocket radius), its speed ``v / r``, so its mechanical
    power is ``f v``.

    The drive's limits: a force beyond ``torque_limit / r``, or beyond the DC motor's line
    ``kf (V r / kt - v)`` (``kf = kt^2 / (Ra r^2)``, joint-side ``kt``), means the drive
    cannot keep the belt at its command.  The belt's speed then relaxes (time constant
    ``mujoco.belt_response_s``) onto the limit: to the speed on the motor's line that gives
    the force the contacts take (DC motor), or in proportion ``f_max / f`` (torque limit);
    with the load gone it relaxes back to the command.  A braked belt (command 0, within
    the limits) is a surface at rest: plain static friction holds it."""

    def __init__(self, model: mujoco.MjModel, data: mujoco.MjData, cfg: Config):
        self.m, self.d = model, data
        bg = belt_geoms(model)
        self.unit = bg.unit_surfacevel
        self.gids = bg.geom_ids
        self.pod_lookup = np.full(model.ngeom, 4, dtype=int)  # 4: not a pod geom
        self._lat = np.zeros((5, 3))  # signed lateral axes of the pods, and a zero row
        self._ar12 = np.arange(1, 3)
        self.pod_lookup[bg.geom_ids] = bg.pod_of_geom
        self._lookup: list | None = None  # pod_lookup as a list (after_step's)
        self.pod_of_geom = bg.pod_of_geom
        self.pod_bodies = np.array([model.body(f"{leg}_l4").id for leg in LEGS], dtype=int)
        self.sign = np.array([1.0 if leg in ("fl", "rl") else -1.0 for leg in LEGS])
        self._sign3 = self.sign[:, None]
        pb = self.pod_bodies  # evenly spaced bodies (one leg after another): a view, no copy
        step = int(pb[1] - pb[0])
        even = step > 0 and np.array_equal(pb, pb[0] + step * np.arange(4))
        self._pod_rows = slice(int(pb[0]), int(pb[-1]) + 1, step) if even else pb
        drv = cfg.motors.track
        self.radius = drv.sprocket_radius_m
        self.f_max = drv.torque_limit_nm / self.radius
        self.dc = drv.drive == "dc_motor"
        if self.dc:
            kt, r = drv.kt_joint_nm_per_a, self.radius
            self.v_noload = drv.supply_voltage_v * r / kt
            self.force_per_speed = kt * kt / (drv.ra_ohm * r * r)
        physics_dt_s = cfg.sim.dt_s / cfg.mujoco.physics_substeps
        self.alpha = min(1.0, physics_dt_s / cfg.mujoco.belt_response_s)
        self.command = np.zeros(4)
        self._cmd_list = [0.0] * 4
        self._set_cmd_limits()
        self._steady = True  # belts at their command and within the drive's limits
        self.speed = np.zeros(4)  # the belts' actual surface speeds (m/s)
        self.force = np.zeros(4)  # drive forces of the last step (N)
        self._applied = None
        self._apply_speed()

    def _apply_speed(self) -> None:
        self.m.geom_surfacevel[self.gids] = self.unit * self.speed[self.pod_of_geom, None]
        self._applied = self.speed.copy()

    def command_speeds(self, speed_m_s) -> None:
        if speed_m_s == self._cmd_list:  # the common case: a list equal to the last one
            return
        self._cmd_list = list(speed_m_s)
        cmd = np.array(speed_m_s, dtype=float)
        if not np.array_equal(cmd, self.command):
            self.command = cmd
            self._set_cmd_limits()
            self._steady = False

    def _set_cmd_limits(self) -> None:
        self._hi_cmd, self._lo_cmd = self.limits(self.command)
        # |f|^2 below this: every drive within its limits at the command (quick test)
        self._f_in2 = float(min(self._hi_cmd.min(), -self._lo_cmd.max(), 1e300)) ** 2
        if self._hi_cmd.min() <= 0 or self._lo_cmd.max() >= 0:
            self._f_in2 = -1.0

    def limits(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Largest forward and backward drive force at belt speeds ``v`` (N)."""
        if not self.dc:
            return np.full(4, self.f_max), np.full(4, -self.f_max)
        kf, v0 = self.force_per_speed, self.v_noload
        return np.minimum(self.f_max, kf * (v0 - v)), np.maximum(-self.f_max, -kf * (v0 + v))

    def before_step(self) -> None:
        """Belt speeds for the coming step from the last step's drive forces."""
        f, v = self.force, self.speed
        if self._steady and (
            f @ f <= self._f_in2 or ((f <= self._hi_cmd).all() and (f >= self._lo_cmd).all())
        ):
            return
        hi, lo = self.limits(v)
        over, under = f > hi, f < lo
        if over.any() or under.any() or not np.array_equal(v, self.command):
            target = self.command.copy()
            if self.dc:
                kf, v0 = self.force_per_speed, self.v_noload
                line_hi = np.minimum(v0 - f / kf, v)  # speed on the line at this force
                line_lo = np.maximum(-v0 - f / kf, v)
                target = np.where(over, line_hi, np.where(under, line_lo, target))
            else:
                fa = np.maximum(np.abs(f), 1e-12)
                target = np.where(over | under, v * (self.f_max / fa), target)
            self.speed = v + self.alpha * (target - v)
            if np.all(np.abs(self.speed - self.command) < 1e-9):
                self.speed = self.command.copy()
        self._steady = bool(np.array_equal(self.speed, self.command))
        if not np.array_equal(self.speed, self._applied):
            self._apply_speed()

    def after_step(self) -> None:
        """Drive forces of the step just taken, from its contacts.

        With ``n`` the contact normal (from geom1 to geom2), ``t1, t2`` its tangents
        (``n x t1 = t2``) and ``(fn, f1, f2)`` the contact-frame force on geom2, the belt
        direction ``t = L x n_out`` gives ``f = -F_pod . t = f1 (L . t2) - f2 (L . t1)``
        whichever geom the pod is (``L`` the pod's signed lateral axis).  In plain Python
        on the step's handful of contacts (:meth:`after_step_arrays`: the same sums in the
        same order, on arrays)."""
        d = self.d
        if d.ncon == 0:
            self.force = np.zeros(4)
            return
        con = d.contact
        lookup = self._lookup
        if lookup is None:
            lookup = self._lookup = self.pod_lookup.tolist()
        force = [0.0, 0.0, 0.0, 0.0]
        rows = efc = None
        lat: list = [None, None, None, None]
        for i, (g1, g2) in enumerate(con.geom.tolist()):
            k1, k2 = lookup[g1], lookup[g2]
            k = k1 if k1 < k2 else k2
            if k == 4:
                continue  # not a pod's contact
            if rows is None:
                rows = con.frame.tolist()
                adr = con.efc_address.tolist()
                efc = d.efc_force
                zax = (d.xmat[self._pod_rows, 2::3] * self._sign3).tolist()
            L = lat[k]
            if L is None:
                L = lat[k] = zax[k]
            lx, ly, lz = L
            fr = rows[i]
            lt1 = fr[3] * lx + fr[4] * ly + fr[5] * lz  # L . t1
            lt2 = fr[6] * lx + fr[7] * ly + fr[8] * lz  # L . t2
            a = adr[i]
            f1, f2 = float(efc[a + 1]), float(efc[a + 2])
            force[k] += f1 * lt2 - f2 * lt1
        self.force = np.array(force)

    def after_step_arrays(self) -> None:
        """:meth:`after_step` on arrays (the reference its plain-Python form is tested
        against, bit for bit)."""
        d = self.d
        if d.ncon == 0:
            self.force = np.zeros(4)
            return
        con = d.contact
        kk = self.pod_lookup[con.geom].min(axis=1)  # pod index 0..3, or 4: not a pod
        lat = self._lat
        np.multiply(d.xmat[self._pod_rows, 2::3], self._sign3, out=lat[:4])
        fr = con.frame.reshape(-1, 3, 3)[:, 1:, :]  # t1, t2
        lt = (fr * lat[kk][:, None, :]).sum(axis=2)  # (L . t1, L . t2)
        fc = d.efc_force[con.efc_address[:, None] + self._ar12]  # f1, f2
        f = fc[:, 0] * lt[:, 1] - fc[:, 1] * lt[:, 0]
        self.force = np.bincount(kk, weights=f, minlength=5)[:4]

    def drive_torque_speed(self) -> tuple[np.ndarray, np.ndarray]:
        """Drive torques (N m) and speeds (rad/s) of the last step."""
        return self.force * self.radius, self._applied / self.radius
