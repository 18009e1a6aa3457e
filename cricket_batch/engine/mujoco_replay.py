"""MuJoCo walking in blocks: a planned control sequence stepped in one call, then the
trial's per-step Python replayed on the block's record.

A walking gait's commands are known ahead inside a keyframe move (the quintic's targets
at each step), a hold or a roll (the targets as they are): :meth:`MujocoEngine.run_plan`
steps that sequence in one block (``mujoco_block.BlockRunner.run`` with its control rows:
the same ``mj_step`` calls on the same states and controls, the servos' speed rule and the
belts' limits checked on the block's sensors as for rolling).  The gait's feedback rules (a
standing pod that loses contact reaches down, a touch-down ends a move, a roll ends where
its condition holds) are not checked by the engine: the trial replays its own loop on the
block, step by step, with the engine's read side (:data:`READS`) answering from the block's
record what the data would have said after each step, and compares each step's commands
with the planned ones.  Where they differ, :meth:`Replay.redo` steps the block again from
its start up to that step (in one call: exactly the state the step-by-step run has there)
and the trial goes on step by step.  So the controller, the meter, the sampler and the
judge run the same code on the same numbers as step by step, and the result is exactly the
step-by-step one.

What the data says after a step: ``qpos``, ``qvel`` of the state after it, and the
kinematics and contacts of the state before its last physics step (``mj_step`` computes them
before it integrates).  The block's sensors (:func:`add_replay_sensors`) record the base's
rotation, every body's frame and inertial position and each pod's contact points at every
physics step.  At the first read the record does not hold (a ray, link velocities, the
contacts' forces) or the first other command to the engine (a force, a reset:
:data:`WRITES`), the block is redone up to that point and the engine itself answers from
then on (:meth:`Replay._real`): the data is then exactly the step-by-step run's.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..model.config import LEGS
from .base import JointStates

_S = mujoco.mjtSensor
_O = mujoco.mjtObj
_POS_DATA = (1 << int(mujoco.mjtConDataField.mjCONDATA_FOUND)) | (
    1 << int(mujoco.mjtConDataField.mjCONDATA_POS)
)
_PT = 4  # a contact point slot: found, position (3)

# the engine's read side that a replay answers (the rest of the engine is as it is)
READS = (
    "body_pose",
    "body_pose_raw",
    "body_velocity",
    "body_velocity_raw",
    "link_positions",
    "link_com_positions",
    "link_contact_points",
    "contacts",
    "ray_test",
    "link_frames",
    "link_kinematics",
    "joint_states",
    "joint_states_lists",
)

# what else a controller may ask of the engine: made on the engine itself, once the block
# is redone up to that point (the data as it is there step by step)
WRITES = (
    "apply_force",
    "apply_forces",
    "torque_control",
    "reset_joints",
    "reset_base",
    "set_link_mass_kg",
    "set_link_friction",
    "set_link_dynamics",
)


def add_replay_sensors(spec: mujoco.MjSpec, slots: int) -> None:
    """The replay's sensors, after the block's: the base's x, y, z axes, each robot body's
    frame position then each one's inertial (CoM) position, each pod's contact points."""
    bodies = [b.name for b in spec.bodies if b.name != "world"]
    axes = (_S.mjSENS_FRAMEXAXIS, _S.mjSENS_FRAMEYAXIS, _S.mjSENS_FRAMEZAXIS)
    for ax, kind in zip("xyz", axes, strict=True):
        spec.add_sensor(name=f"replay_axis_{ax}", type=kind, objtype=_O.mjOBJ_XBODY, objname="body")
    for objtype in (_O.mjOBJ_XBODY, _O.mjOBJ_BODY):
        tag = "xpos" if objtype == _O.mjOBJ_XBODY else "xipos"
        for b in bodies:
            spec.add_sensor(
                name=f"replay_{tag}_{b}", type=_S.mjSENS_FRAMEPOS, objtype=objtype, objname=b
            )
    for leg in LEGS:
        spec.add_sensor(
            name=f"{leg}_pod_points",
            type=_S.mjSENS_CONTACT,
            objtype=_O.mjOBJ_BODY,
            objname=f"{leg}_l4",
            intprm=[_POS_DATA, 0, slots],
        )


def run_plan(eng, q_rad, qd_rad_s) -> Replay | None:
    """``MujocoEngine.run_plan``: the servo targets ``q_rad``, ``qd_rad_s`` ((n, 16) each)
    at the next ``n`` steps after this one, this step's as they are, the belt commands as
    they are: ``n + 1`` steps in one block, its :class:`Replay`; or None (nothing
    happened: step one at a time) where the engine cannot take them so (a per-step rule
    would act, the Python servo, applied forces)."""
    if eng._belts is None:
        return None
    if eng._python_servo or eng._pending_force:
        return None
    sv = eng._servos
    rows = np.asarray(q_rad, dtype=float) + (sv.kd / sv.kp) * np.asarray(qd_rad_s, float)
    ctrl = np.concatenate([sv.ctrl[None], rows])
    if eng._blocks is None:
        eng.run_block(0)  # makes the runner (no steps)
    n = len(ctrl)
    if eng._blocks.run(n, 1, ctrl) is None:
        return None
    return Replay(eng, eng._blocks, n, ctrl, eng.steps - n)


class _Columns:
    """Where the replay's sensors are in ``sensordata``."""

    def __init__(self, m: mujoco.MjModel, slots: int, pod_bodies):
        adr = m.sensor_adr
        self.axes = int(adr[m.sensor("replay_axis_x").id])  # x, y, z: nine in a row
        self.xpos = np.zeros((m.nbody, 3), dtype=int)
        self.xipos = np.zeros((m.nbody, 3), dtype=int)
        for b in range(1, m.nbody):
            for tag, cols in (("xpos", self.xpos), ("xipos", self.xipos)):
                a = int(adr[m.sensor(f"replay_{tag}_{m.body(b).name}").id])
                cols[b] = (a, a + 1, a + 2)
        start = [int(adr[m.sensor(f"{leg}_pod_points").id]) for leg in LEGS]
        self.points_start, self.points_len = start[0], 4 * slots * _PT
        if start != [start[0] + p * slots * _PT for p in range(4)]:
            raise ValueError("the pods' contact point sensors must be in a row")
        # where each pod's slots are in the four pods' list
        self.points = {int(body): a - start[0] for a, body in zip(start, pod_bodies, strict=True)}
        self.slots = slots


class Replay:
    """The record of one planned block, and the engine's read side answering from it
    (:meth:`start` to :meth:`stop`) at the step set by :meth:`at`."""

    def __init__(self, eng, runner, n: int, ctrl: np.ndarray, s0: int):
        self.eng, self.runner = eng, runner
        self.n, self.ctrl, self.s0 = n, ctrl, s0  # control steps, their rows, steps before
        self.k = eng.physics_substeps
        self.sens, self.state = runner._sens[0], runner._state[0]
        cols = getattr(runner, "_replay_cols", None)
        if cols is None:
            cols = runner._replay_cols = _Columns(eng.m, runner.slots, eng._belts.pod_bodies)
        self.cols = cols
        m = eng.m
        self.nq, self.nv = m.nq, m.nv
        self.dirty = False  # a read or a write needed the data: the block redone there
        self.row = None
        self._redone = None  # the block redone up to (before) this control step
        self._pod_of_link = {
            link: cols.points[body] for link, body in eng._link_body.items() if body in cols.points
        }

    # ------------------------------------------------------------------ the block's course
    def start(self) -> None:
        """The engine's read side answers from the record (until :meth:`stop`), and its
        other commands go to the engine itself after :meth:`_real`."""
        for name in READS:
            self.eng.__dict__[name] = getattr(self, name)
        for name in WRITES:
            self.eng.__dict__[name] = self._writer(name)

    def stop(self) -> None:
        for name in READS + WRITES:
            self.eng.__dict__.pop(name, None)

    def _writer(self, name: str):
        def write(*args):
            self._real()
            return getattr(self.eng, name)(*args)

        return write

    def _real(self) -> None:
        """From now on the engine itself: the block redone up to the step read now (the
        data exactly as step by step there), the record's reads off.  The trial then goes
        on step by step from its next update (:meth:`matches` is False)."""
        i = self.row // self.k + 1  # the state read now is the one after step i - 1
        if self._redone != i:
            self.runner.redo(i)
            self._redone = i
        self.stop()
        self.dirty = True

    def at(self, i: int) -> None:
        """Read as after the block's control step ``i``."""
        r = i * self.k + self.k - 1
        self.eng.steps = self.s0 + i + 1
        if r == self.row:
            return  # read as it was (a sample's row is the next update's)
        self.row = r
        self.srow = self.sens[r]
        st = self.state[r]
        self.qpos = st[1 : 1 + self.nq]
        self.qvel = st[1 + self.nq : 1 + self.nq + self.nv]
        self._xpos = self._points = None  # the row's lists, made when first read

    def matches(self, i: int) -> bool:
        """The servo controls now (the servos' targets after the controller's update before
        control step ``i``) are the block's at step ``i`` (bit for bit), and no read
        needed the data."""
        return not self.dirty and self.eng._servos.ctrl.tobytes() == self.ctrl[i].tobytes()

    def report(self, i: int) -> tuple[list, list]:
        """The meter's report of control step ``i``: what the servo and the drive return
        before the next step (their torques then their speeds, as the meter takes them;
        the belt command as it was: the drive would change nothing)."""
        rt, ro = self.runner._reports
        return rt[i].tolist(), ro[i].tolist()

    def redo(self, i: int) -> None:
        """The state after control step ``i - 1`` exactly (the block stepped again from its
        start, ``i`` control steps; unless :meth:`_real` did so), the controls as the
        controller set them since."""
        self.stop()
        eng = self.eng
        if self._redone != i:
            self.runner.redo(i)
            self._redone = i
        eng.d.ctrl[: self.ctrl.shape[1]] = eng._servos.ctrl  # the speed rule was idle
        eng.steps = self.s0 + i

    def finish(self) -> None:
        """The block ran to its end: the engine as after it (redone if a read after its
        last update needed the data)."""
        if self.dirty:
            self.redo(self.n)
            return
        self.stop()
        eng = self.eng
        eng.steps = self.s0 + self.n
        if self.k > 1:  # else the servo and the drive read the data and the belts
            rt, ro = self.runner._reports
            eng._report = (rt[-1].copy(), ro[-1].copy())

    def end(self, i: int) -> None:
        """The trial ended after control step ``i``: the state as after it."""
        self.stop()
        self.eng.steps = self.s0 + self.n
        self.eng.end_block(i)

    # ------------------------------------------------------------------ the read side
    def body_pose(self):
        q = self.qpos
        return q[0:3].copy(), np.array([q[4], q[5], q[6], q[3]])

    def body_pose_raw(self):
        q = self.qpos
        return (q[0], q[1], q[2]), (q[4], q[5], q[6], q[3])

    def body_velocity(self):
        v, w = self.body_velocity_raw()
        return np.array(v), np.array(w)

    def body_velocity_raw(self):
        v = self.qvel
        a = self.cols.axes
        R = np.empty((3, 3))
        R.T[:] = self.srow[a : a + 9].reshape(3, 3)  # the axes are the columns of xmat
        w = R @ v[3:6]
        return (v[0], v[1], v[2]), (w[0], w[1], w[2])

    def link_positions(self, links) -> list[tuple]:
        X = self._xpos
        if X is None:
            X = self._xpos = self.srow[self.cols.xpos].tolist()  # every body's, one row
        lb = self.eng._link_body
        return [tuple(X[lb[k]]) for k in links]

    def link_com_positions(self, links) -> np.ndarray:
        lb = self.eng._link_body
        return self.srow[self.cols.xipos[[lb[k] for k in links]]]

    def link_contact_points(self, links) -> list[list[tuple]]:
        pods = self._pod_of_link
        if any(int(k) not in pods for k in links):
            return self._materialize("link_contact_points", links)
        P = self._points
        if P is None:  # the four pods' slots, one list (they are in a row)
            a0 = self.cols.points_start
            P = self._points = self.srow[a0 : a0 + self.cols.points_len].tolist()
        out = []
        for k in links:
            a = pods[int(k)]
            found = int(P[a])
            out.append([tuple(P[j + 1 : j + _PT]) for j in range(a, a + found * _PT, _PT)])
        return out

    def contacts(self, other: int | None = None):
        """Only whether the robot touches a world body (the loop's test): one placeholder
        per contact; any other question reads the data."""
        touch = self.runner.touch
        if other is None or other not in touch:
            return self._materialize("contacts", other)
        return [None] * int(self.srow[touch[other]])

    def ray_test(self, starts, ends):
        return self._materialize("ray_test", starts, ends)

    def link_frames(self, links):
        return self._materialize("link_frames", links)

    def link_kinematics(self, links):
        return self._materialize("link_kinematics", links)

    def joint_states(self, indices) -> JointStates:
        return self._materialize("joint_states", indices)

    def joint_states_lists(self, indices) -> JointStates:
        return self._materialize("joint_states_lists", indices)

    def _materialize(self, name: str, *args):
        """The engine's own ``name`` (a read the record does not hold), after :meth:`_real`."""
        self._real()
        return getattr(self.eng, name)(*args)
