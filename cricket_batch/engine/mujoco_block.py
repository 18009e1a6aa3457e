"""MuJoCo in blocks: many engine steps in one call, with every step's meter feed.

A trial whose controller commands nothing between samples (rolling, the settle) needs no
Python between engine steps, except for three per-step rules of :mod:`mujoco_drives`: the
servos' speed rule, the belts' drive limits, and the belt metering from the contacts.  A
block runs ``n`` steps in C (``mujoco.rollout``) with sensors that record, at each step,
what those rules read (actuator forces and speeds, each pod's contacts and lateral axis,
the track tips, contact with each world geom), and checks afterwards that no rule would
have acted inside the block:

* no joint faster than the speed limit at the start of a step (the speed rule is idle);
* every belt's drive force within its limits at the command (the belts stay at their
  command), and no pod with more contacts than the sensor's slots.

Then the block is exactly the per-step loop (same ``mj_step`` calls on the same states
and controls, same warm starts), and its records are the per-step loop's.  If a rule
would have acted, the state is put back as it was before the block and the caller steps
that span one step at a time.  The sensors are switched off outside blocks, so the
per-step path pays nothing for them.
"""

from __future__ import annotations

import functools

import mujoco
import numpy as np
from mujoco import rollout as _rollout

from ..model.config import LEGS
from .base import StepBlock
from .mujoco_drives import N_LEG_JOINTS, substep_reports

# a pod contact sensor's slot: found (1), force (3, contact frame), normal (3), tangent (3)
_CON_DATA = (
    (1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND))
    | (1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE))
    | (1 << int(mujoco.mjtConDataField.mjCONDATA_NORMAL))
    | (1 << int(mujoco.mjtConDataField.mjCONDATA_TANGENT))
)
_SLOT = 10
_FOUND_ONLY = 1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND)
_DSBL_SENSOR = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
_S = mujoco.mjtSensor
_O = mujoco.mjtObj


def add_robot_sensors(spec: mujoco.MjSpec, slots: int) -> None:
    """The block's sensors on the robot, in this order: 16 actuator forces, 16 actuator
    speeds, each pod's z axis (4 x 3), each track tip's position (4 x 3), and each pod's
    contacts (4 x ``slots`` x 10)."""
    for kind in (_S.mjSENS_ACTUATORFRC, _S.mjSENS_ACTUATORVEL):
        for leg in LEGS:
            for i in range(1, 5):
                spec.add_sensor(type=kind, objtype=_O.mjOBJ_ACTUATOR, objname=f"{leg}_a{i}")
    for leg in LEGS:
        spec.add_sensor(type=_S.mjSENS_FRAMEZAXIS, objtype=_O.mjOBJ_XBODY, objname=f"{leg}_l4")
    for leg in LEGS:
        spec.add_sensor(type=_S.mjSENS_FRAMEPOS, objtype=_O.mjOBJ_XBODY, objname=f"{leg}_track_tip")
    for leg in LEGS:
        spec.add_sensor(
            name=f"{leg}_pod_contacts",
            type=_S.mjSENS_CONTACT,
            objtype=_O.mjOBJ_BODY,
            objname=f"{leg}_l4",
            intprm=[_CON_DATA, 0, slots],
        )


def add_touch_sensor(spec: mujoco.MjSpec, geom_name: str) -> None:
    """Whether the robot touches a world geom (the number of its contacts), per step."""
    spec.add_sensor(
        name=f"touch_{geom_name}",
        type=_S.mjSENS_CONTACT,
        objtype=_O.mjOBJ_GEOM,
        objname=geom_name,
        intprm=[_FOUND_ONLY, 0, 1],
    )


def sensors_off(model: mujoco.MjModel) -> None:
    model.opt.disableflags |= _DSBL_SENSOR


class BlockRunner:
    """Runs blocks on one engine's model and data (see the module's docstring)."""

    FULL = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    CTRL = int(mujoco.mjtState.mjSTATE_CTRL)

    def __init__(self, eng, slots: int, touch_geoms: dict[int, int]):
        self.eng = eng
        m = eng.m
        self.slots = slots
        self.nstate = mujoco.mj_stateSize(m, self.FULL)
        self._roll = _rollout.Rollout(nthread=0)
        adr = m.sensor_adr
        self.a_frc = int(adr[0])
        self.a_vel = int(adr[N_LEG_JOINTS])
        self.a_lat = int(adr[2 * N_LEG_JOINTS])
        self.a_tip = int(adr[2 * N_LEG_JOINTS + 4])
        self.a_con = int(adr[m.sensor(f"{LEGS[0]}_pod_contacts").id])
        self.touch = {
            body: int(adr[m.sensor(f"touch_{m.geom(g).name}").id])
            for body, g in touch_geoms.items()
        }
        self._state0 = np.empty((1, self.nstate))
        self._warm0 = np.empty((1, m.nv))
        self._mid_state = np.empty((1, self.nstate))
        self._mid_warm = np.empty((1, m.nv))
        self._n = 0
        self._held_report = None  # with physics substeps: the report before the block
        self._reports = None  # and each of its steps' reports
        self._alloc(1)

    def _alloc(self, n: int) -> None:
        m = self.eng.m
        self._n = n
        self._ctrl = np.empty((1, n, m.nu))
        self._state = np.empty((1, n, self.nstate))
        self._sens = np.empty((1, n, m.nsensordata))

    def run(self, n: int, every: int = 1, ctrl: np.ndarray | None = None) -> StepBlock | None:
        """``n`` steps (``k = eng.physics_substeps`` physics steps each: ``n k`` engine
        steps in one call), or None where a per-step rule would act (state unchanged).
        ``ctrl`` (n, 16): the leg servos' controls at each step (default: as they are)."""
        eng = self.eng
        m, d = eng.m, eng.d
        k = eng.physics_substeps
        servos, belts = eng._servos, eng._belts
        if not self._servos_idle(d.qvel[servos.vs], servos):
            return None  # the speed rule acts on the first step: step by step
        n_phys = n * k
        planned = belt_speeds(belts, n_phys)
        if planned is None:
            return None  # a drive limit acts on the first step
        speeds, ramp_steps = planned
        held_tau, held_om = self._held()
        if n_phys != self._n:
            self._alloc(n_phys)
        mujoco.mj_getState(m, d, self._state0[0], self.FULL)
        self._warm0[0] = d.qacc_warmstart
        # what the servo reports before the next step (the last step's): kept for restore
        self._held_act = (d.actuator_force.copy(), d.actuator_velocity.copy())
        self._held_report = eng._report
        self._belts0 = (belts.speed.copy(), belts.force.copy(), belts._steady)
        self._ctrl[0] = d.ctrl
        self._ctrl0 = d.ctrl.copy()  # a planned block's controls change it: for restore
        if ctrl is not None:
            self._ctrl[0, :, :N_LEG_JOINTS] = np.repeat(ctrl, k, axis=0)
        self._speeds, self._ramp_steps = speeds, ramp_steps
        ramp = ramp_steps > 0
        m.opt.disableflags &= ~_DSBL_SENSOR
        try:
            # step by step while the belts ramp; in one call from where they are on
            self.ramp_steps(ramp_steps, speeds, belts)
            if ramp_steps < n_phys:
                self.engine_steps(n_phys - ramp_steps, ramp_steps)
        finally:
            sensors_off(m)
        sens = self._sens[0]
        ok = not d.warning.number.any()  # MuJoCo warned: a rollout stops stepping there
        if ok:
            force, ok = self._belt_forces(sens, belts, speeds, ramp)
            vel = sens[:, self.a_vel : self.a_vel + N_LEG_JOINTS]
            ok = ok and self._servos_idle(vel[1:], servos)
        if not ok:
            self.restore()
            return None
        belts.speed = speeds[-1].copy()
        belts._steady = bool(np.array_equal(belts.speed, belts.command))
        belts._applied = belts.speed.copy()
        belts.force = force[-1].copy()
        self._force = force
        eng.steps += n
        if k == 1:
            om_prev = np.concatenate([belts._applied[None], speeds[:-1]]) / belts.radius
            return self._block(sens, force, held_tau, held_om, om_prev, belts, every)
        return self._sub_block(sens, force, speeds, belts, n, k, every, held_tau, held_om)

    def engine_steps(self, n: int, start: int = 0) -> None:
        """The block's steps ``start`` to ``start + n`` from the data's state, in one call:
        MuJoCo's rollout, in C (the bench times this)."""
        eng = self.eng
        m, d = eng.m, eng.d
        s0, w0 = self._state0, self._warm0
        if start:
            s0, w0 = self._mid_state, self._mid_warm
            mujoco.mj_getState(m, d, s0[0], self.FULL)
            w0[0] = d.qacc_warmstart
        end = start + n
        self._roll.rollout_.rollout(  # the C++ call itself: no checks, no allocation
            [m], [d], n, self.CTRL, s0, w0, self._ctrl[:, start:end],
            self._state[:, start:end], self._sens[:, start:end], None,
        )  # fmt: skip

    def ramp_steps(self, n: int, speeds: np.ndarray, belts) -> None:
        """The block's steps while the belts ramp onto their command: the belt surface
        speeds change each step (a model parameter: no rollout), so each step is one
        ``mj_step`` with its sensors and state copied out."""
        if n == 0:
            return
        eng = self.eng
        m, d = eng.m, eng.d
        lo, hi = int(belts.gids.min()), int(belts.gids.max()) + 1  # the geoms from belt to belt
        surf = m.geom_surfacevel[lo:hi]  # a view of MuJoCo's array, held for the loop
        sv = np.broadcast_to(surf, (n, *surf.shape)).copy()  # those geoms', step by step
        sv[:, belts.gids - lo] = belts.unit[None] * speeds[:n, belts.pod_of_geom, None]
        step, get, full = eng.mj_step, mujoco.mj_getState, self.FULL
        sens, state, sd = self._sens[0], self._state[0], d.sensordata
        ctrl, dc = self._ctrl[0], d.ctrl  # the controls step by step (a planned block's)
        for i in range(n):
            surf[:] = sv[i]
            dc[:] = ctrl[i]
            step(m, d)
            sens[i] = sd
            get(m, d, state[i], full)

    def redo(self, i: int) -> None:
        """The state after the last block's step ``i - 1`` (``i`` >= 1), stepped again from
        the block's start: the same calls on the same states and controls as the block
        (and as step by step), so the data is exactly as after that step, warm start
        included; the belts and the meter's report as after it."""
        eng = self.eng
        m, d = eng.m, eng.d
        belts = eng._belts
        n_phys = i * eng.physics_substeps
        mujoco.mj_setState(m, d, self._state0[0], self.FULL)
        d.qacc_warmstart[:] = self._warm0[0]
        speed0, force0, steady0 = self._belts0
        belts.speed, belts.force, belts._steady = speed0.copy(), force0.copy(), steady0
        belts._apply_speed()
        ramped = min(self._ramp_steps, n_phys)
        self.ramp_steps(ramped, self._speeds, belts)
        if n_phys > ramped:
            self.engine_steps(n_phys - ramped, ramped)
        belts.speed = self._speeds[n_phys - 1].copy()
        belts._steady = bool(np.array_equal(belts.speed, belts.command))
        belts._applied = belts.speed.copy()
        belts.force = self._force[n_phys - 1].copy()
        if eng.physics_substeps > 1:  # else the servo and the drive read data and belts
            rt, ro = self._reports
            eng._report = (rt[i - 1].copy(), ro[i - 1].copy())

    @staticmethod
    def _servos_idle(qd: np.ndarray, servos) -> bool:
        """The speed rule leaves the controls alone at these joint speeds (any shape)."""
        return not servos._cut and not (np.abs(qd) > servos.vmax).any()

    def _held(self) -> tuple[np.ndarray, np.ndarray]:
        """What the servo and the belt drive report before the block's first step (the last
        step's torques and speeds), as one row of the meter's order."""
        eng = self.eng
        if eng._report is not None:  # physics substeps: the last control step's report
            return eng._report
        d, belts = eng.d, eng._belts
        tau_d, om_d = belts.drive_torque_speed()
        return (
            np.concatenate([d.actuator_force[:N_LEG_JOINTS], tau_d]),
            np.concatenate([d.actuator_velocity[:N_LEG_JOINTS], om_d]),
        )

    def _belt_forces(self, sens: np.ndarray, belts, speeds, ramp) -> tuple[np.ndarray, bool]:
        """Each step's drive forces (n, 4) from the pod contact sensors, as
        ``MujocoBelts.after_step`` computes them (the same products, summed in the same
        order); and whether the block is valid for the belts (slots enough, forces within
        the limits at the command before each step)."""
        n, k = sens.shape[0], self.slots
        con = sens[:, self.a_con : self.a_con + 4 * k * _SLOT].reshape(n, 4, k, _SLOT)
        used = int(con[:, :, 0, 0].max())  # the most contacts any pod had
        if used > k:
            return None, False
        if used == 0:
            f = np.zeros((n, 4))
            return f, _within(f, speeds, belts, ramp)
        # the used slots' force (x, y), normal and tangent, gathered field by field into
        # contiguous (pod, slot, step) arrays; the products in place, in after_step's order
        cols = _slot_columns(self.a_con, self.slots, used)
        X = np.ascontiguousarray(sens[:, cols].T).reshape(8, 4, used, n)
        fx, fy, nx, ny, nz, tx, ty, tz = X
        lat = sens[:, self.a_lat : self.a_lat + 12].reshape(n, 4, 3) * belts._sign3
        lx, ly, lz = (v[:, None] for v in np.ascontiguousarray(lat.transpose(2, 1, 0)))
        lt1 = tx * lx  # t1 . l
        lt1 += ty * ly
        lt1 += tz * lz
        # t2 . l with t2 = n x t1, as MuJoCo's contact frame has it
        per = ny * tz
        per -= nz * ty
        per *= lx
        b = nz * tx
        b -= nx * tz
        b *= ly
        c = nx * ty
        c -= ny * tx
        c *= lz
        per += b
        per += c
        per *= fx  # f1 (t2 . l) - f2 (t1 . l): (pod, slot, step); empty slots are zeros
        lt1 *= fy
        per -= lt1
        # summed slot after slot from zero (contact order), as after_step's bincount sums
        f = np.zeros((4, n))
        for j in range(used):
            f += per[:, j]
        f = f.T
        return f, _within(f, speeds, belts, ramp)

    def _sub_block(self, sens, force, speeds, belts, n, k, every, held_tau, held_om) -> StepBlock:
        """The block's record with ``k`` physics steps per step: each step's meter row is
        the report of the step before it (:func:`substep_reports` of its physics steps, as
        ``run_substeps`` gives it), the poses after the last physics step of each sample."""
        c = N_LEG_JOINTS + 4
        tau_p = np.empty((n * k, c))
        om_p = np.empty_like(tau_p)
        tau_p[:, :N_LEG_JOINTS] = sens[:, self.a_frc : self.a_frc + N_LEG_JOINTS]
        om_p[:, :N_LEG_JOINTS] = sens[:, self.a_vel : self.a_vel + N_LEG_JOINTS]
        tau_p[:, N_LEG_JOINTS:] = force * belts.radius
        om_p[:, N_LEG_JOINTS:] = speeds / belts.radius
        rep_tau, rep_om = substep_reports(tau_p.reshape(n, k, c), om_p.reshape(n, k, c))
        self._reports = (rep_tau, rep_om)
        tau = np.empty((n, c))
        om = np.empty_like(tau)
        tau[0], om[0] = held_tau, held_om  # the report before the block
        tau[1:], om[1:] = rep_tau[:-1], rep_om[:-1]
        self.eng._report = (rep_tau[-1].copy(), rep_om[-1].copy())
        return self._record(sens, tau, om, slice(every * k - 1, None, every * k))

    def _block(self, sens, force, held_tau, held_om, om_prev, belts, every) -> StepBlock:
        n = sens.shape[0]
        tau = np.empty((n, N_LEG_JOINTS + 4))
        om = np.empty_like(tau)
        tau[0], om[0] = held_tau, held_om
        tau[1:, :N_LEG_JOINTS] = sens[:-1, self.a_frc : self.a_frc + N_LEG_JOINTS]
        om[1:, :N_LEG_JOINTS] = sens[:-1, self.a_vel : self.a_vel + N_LEG_JOINTS]
        tau[1:, N_LEG_JOINTS:] = force[:-1] * belts.radius
        om[1:, N_LEG_JOINTS:] = om_prev[1:]
        # each step's report after it (a replay's): the next step's row, and the last's
        # as the data and the belts now give it
        rt, ro = np.empty_like(tau), np.empty_like(om)
        rt[:-1], ro[:-1] = tau[1:], om[1:]
        rt[-1, :N_LEG_JOINTS] = sens[-1, self.a_frc : self.a_frc + N_LEG_JOINTS]
        ro[-1, :N_LEG_JOINTS] = sens[-1, self.a_vel : self.a_vel + N_LEG_JOINTS]
        rt[-1, N_LEG_JOINTS:], ro[-1, N_LEG_JOINTS:] = belts.drive_torque_speed()
        self._reports = (rt, ro)
        return self._record(sens, tau, om, slice(every - 1, None, every))

    def _record(self, sens, tau, om, rows: slice) -> StepBlock:
        """The block's record: the meter's rows, and the poses after the engine steps
        ``rows`` (the samples)."""
        st = self._state[0, rows]
        # FULLPHYSICS: time, then qpos (the free joint first), then qvel (views: the block
        # is valid until the next one)
        q = st[:, 1:8]
        nq = self.eng.m.nq
        v = st[:, 1 + nq : 1 + nq + 6]
        quat = q[:, [4, 5, 6, 3]]
        sr = sens[rows]
        return StepBlock(
            torque_nm=tau,
            speed_rad_s=om,
            body_pos_m=q[:, 0:3],
            body_quat_xyzw=quat,
            body_vel_m_s=v[:, 0:3],
            body_rate_rad_s=_rotate(quat, v[:, 3:6]),
            tip_pos_m=sr[:, self.a_tip : self.a_tip + 12].reshape(-1, 4, 3),
            touching={b: sr[:, a] > 0 for b, a in self.touch.items()},
        )

    def restore(self, row: int | None = None) -> None:
        """Back to the state before the last block (``row`` None), or to the state after its
        step ``row`` (its kinematics recomputed): where a trial that ends inside a block
        stopped."""
        eng = self.eng
        m, d = eng.m, eng.d
        if row is None:
            mujoco.mj_setState(m, d, self._state0[0], self.FULL)
            d.qacc_warmstart[:] = self._warm0[0]
            d.ctrl[:] = self._ctrl0
            d.actuator_force[:], d.actuator_velocity[:] = self._held_act
            eng._report = self._held_report
            eng._belts._apply_speed()  # the belts' surfaces as they were (a ramp moved them)
            return
        k = eng.physics_substeps
        mujoco.mj_setState(m, d, self._state[0, row * k + k - 1], self.FULL)
        mujoco.mj_forward(m, d)
        if k > 1:
            eng._report = (self._reports[0][row].copy(), self._reports[1][row].copy())
        eng.steps -= self._n // k - 1 - row


@functools.lru_cache(maxsize=64)
def _slot_columns(a: int, k: int, used: int) -> np.ndarray:
    """The sensor columns of the first ``used`` contact slots of each of the 4 pods (``k``
    slots a pod from column ``a``): force x, y, normal, tangent (fields 2-9), in (field,
    pod, slot) order; cached (the same for every trial of a model; read-only)."""
    cols = np.array(
        [a + (p * k + s) * _SLOT + f for f in range(2, 10) for p in range(4) for s in range(used)]
    )
    cols.setflags(write=False)
    return cols


def belt_speeds(belts, n: int) -> tuple[np.ndarray, int] | None:
    """The belt speeds (n, 4) that ``MujocoBelts.before_step`` applies in the next ``n``
    steps if no drive limit acts in them, and how many of those steps change them: the
    command when the belts are at it (none), else the ramp onto it (the same arithmetic,
    in floats, step by step; then the command).  None when a limit acts on the first step
    (the last forces outside the drive's limits)."""
    v, f = belts.speed, belts.force
    if belts._steady:
        if (f <= belts._hi_cmd).all() and (f >= belts._lo_cmd).all():
            return np.broadcast_to(v, (n, 4)), 0
        return None
    hi, lo = belts.limits(v)
    if (f > hi).any() or (f < lo).any():
        return None
    return _ramp(tuple(v.tolist()), tuple(belts.command.tolist()), float(belts.alpha), n)


@functools.lru_cache(maxsize=64)
def _ramp(v: tuple, cmd: tuple, alpha: float, n: int) -> tuple[np.ndarray, int]:
    """The ramp of :func:`belt_speeds` (a pure function of its arguments: a sweep's
    trials start the same ramps; the array is read-only)."""
    out = np.empty((n, 4))
    x, c_ = list(v), list(cmd)
    ramped = n
    for i in range(n):
        if x == c_:  # at the command from step i on: steps 0..i-1 ramped
            out[i:] = c_
            ramped = i
            break
        x = [a + alpha * (c - a) for a, c in zip(x, c_, strict=True)]
        if all(abs(a - c) < 1e-9 for a, c in zip(x, c_, strict=True)):
            x = list(c_)
        out[i] = x
    out.setflags(write=False)
    return out, ramped


def _within(f: np.ndarray, speeds: np.ndarray, belts, ramp: bool) -> bool:
    """Were the drive forces of steps 0..n-2 within the limits at the speeds of those steps
    (so that before_step of steps 1..n-1 changed nothing but the ramp)?"""
    g = f[:-1]
    if not ramp:
        return bool((g <= belts._hi_cmd).all() and (g >= belts._lo_cmd).all())
    hi, lo = belts.limits(speeds[:-1])
    return bool((g <= hi).all() and (g >= lo).all())


def _rotate(quat_xyzw: np.ndarray, vec: np.ndarray) -> np.ndarray:
    """Rotate body-frame vectors into the world frame by the body's quaternions, row by
    row (the free joint's angular velocity is in the body frame): v + 2w (u x v) +
    2 u x (u x v)."""
    ux, uy, uz, w = quat_xyzw.T
    vx, vy, vz = vec.T
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    return np.stack(
        [
            vx + w * tx + (uy * tz - uz * ty),
            vy + w * ty + (uz * tx - ux * tz),
            vz + w * tz + (ux * ty - uy * tx),
        ],
        axis=1,
    )
