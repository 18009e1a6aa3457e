"""One trial: a world, the robot, a controller, the energy meter, and the judge.

A trial composes three separate parts (robot model, world, controller) and runs the
simulation loop, metering every step and sampling the series at ``sim.sample_rate_hz``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from ..control.base import Controller
from ..control.context import TrialContext
from ..control.registry import GAITS, TRANSITION, make_controller, walking_gaits
from ..engine import SimError, make_sim
from ..engine.world import build_world
from ..model.config import LEGS, Config
from ..model.course import Course
from ..model.kinematics import leg_base_transform, leg_frames
from ..robot.energy import EnergyMeter, cost_of_transport
from ..robot.robot import Robot, actuator_groups, actuator_names, make_tracks
from .judge import Judge, Rules, Verdict
from .row import SCHEMA_VERSION, TrialRow, check_summary, file_meta, identify, identity, trial_id
from .walk_blocks import WalkBlocks

__all__ = ["GAITS", "SCHEMA_VERSION", "TrialContext", "run_trial", "setup", "trial_id"]


class NonFiniteMeasurement(SimError):
    """A trial measured an energy that is not a finite number (inf, NaN): its result is
    no result, and the trial becomes an error row naming the measurement."""


def check_finite(measured: dict) -> None:
    """Raise :class:`NonFiniteMeasurement` naming the first energy of ``measured`` that is
    not finite."""
    energies = {k: v for k, v in measured.items() if k.startswith("energy_")}
    energies.update(measured.get("energies") or {})
    for k, v in energies.items():
        if not math.isfinite(float(v)):
            raise NonFiniteMeasurement(
                f"{k} is {float(v)} (a setting outside what the model holds, e.g. a motor "
                "constant near 0)"
            )


@dataclass(frozen=True)
class Perturbation:
    friction: float
    payload_kg: float
    start_offset_m: float
    step_friction: float = math.nan  # NaN: the ground's

    @property
    def step_friction_or_ground(self) -> float:
        return self.friction if math.isnan(self.step_friction) else self.step_friction


def perturbation(cfg: Config, seed: int) -> Perturbation:
    """Seed 0 is nominal; other seeds draw within the configured ranges.  The friction
    factor a seed draws scales the ground and the step alike."""
    sf = cfg.world.step_friction
    if seed == 0:
        return Perturbation(cfg.world.ground_friction, 0.0, 0.0, math.nan if sf is None else sf)
    rng = np.random.default_rng(seed)
    s = cfg.seeds
    k = 1 + rng.uniform(-s.friction_frac, s.friction_frac)
    return Perturbation(
        float(cfg.world.ground_friction * k),
        float(rng.uniform(0.0, s.payload_kg)),
        float(rng.uniform(-s.start_distance_m, s.start_distance_m)),
        math.nan if sf is None else float(sf * k),
    )


@dataclass
class TrialResult:
    row: dict
    series: pd.DataFrame
    meta: dict


def setup(cfg: Config, step_height_m: float, seed: int, gui: bool = False):
    """Build sim, world and robot at rest in the home pose in front of the step."""
    pert = perturbation(cfg, seed)
    sim = make_sim(cfg, gui=gui)
    sim.load_model(cfg, (0.0, 0.0, 1.0))
    robot = Robot(sim, cfg)
    robot.reset_pose(robot.home_q)
    robot.add_payload(pert.payload_kg)
    # rest the robot on the ground: lowest pod point at z = 0
    tips = robot.tip_positions()
    pos, _ = sim.body_pose()
    r = cfg.robot.track_tip_radius_m
    # lowest belt point: from the ankle (frame 4) and tip (frame 5) heights
    lowest = np.inf
    for k, leg in enumerate(("fl", "fr", "rl", "rr")):
        fr = leg_frames(cfg.robot, robot.home_q[4 * k : 4 * k + 4])
        T = leg_base_transform(cfg.robot, leg)
        for F in (fr[3], fr[4]):
            lowest = min(lowest, (T @ F)[2, 3] - r)
    z0 = -lowest + 1e-3
    front_x = float(tips[:2, 0].max() - pos[0] + r)
    sim.reset_base((0.0, 0.0, z0))
    step_x = front_x + cfg.world.step_distance_m + pert.start_offset_m
    course = Course.of(cfg, step_height_m, step_x, pert.step_friction_or_ground)
    world = build_world(sim, course, pert.friction)
    robot.hold(robot.home_q)
    return sim, robot, world, pert


def run_trial(
    cfg: Config,
    gait: str,
    step_height_m: float,
    seed: int,
    gui: bool = False,
    controller: Controller | None = None,
    observer=None,
    overrides: tuple = (),
) -> TrialResult:
    """Run one trial and return its result row, its series and its metadata.

    ``observer(ctx)``, when given, is called at every sample (e.g. to render frames).
    ``overrides`` (``((key, value), ...)``, a point of ``--set`` axes) are applied to
    ``cfg`` for this trial; the row's id and config hash are those of the effective
    config (:func:`row.identify`), and it has one column per key.  The ``[robot]``
    numbers are checked against the URDF first (:class:`ConfigError` on a mismatch)."""
    from ..model.urdfcheck import check_robot_urdf

    base_hash = cfg.hash()  # the files' metadata: the config a sweep folder is of
    who = identify(cfg, gait, step_height_m, seed, overrides)
    cfg, tid, overrides = who.cfg, who.trial_id, tuple(overrides)
    check_robot_urdf(cfg)
    ident = identity(cfg.h_m, who.config_hash, tid, gait, step_height_m, seed)
    sim, robot, world, pert = setup(cfg, step_height_m, seed, gui)
    try:
        ctx, ctrl, run = _run(
            cfg, gait, step_height_m, sim, robot, world, controller, observer, seed
        )
        measured = _measurements(ctx, ctrl, run, pert)  # the controller may read the sim
    finally:
        sim.close()
    series = _series_frame(run.samples, actuator_names(), tid, seed)
    measured["stall_energy_j"] = stall_energy_j(
        series, run.verdict, cfg.trial.stuck_window_s - cfg.transition.stall_window_s
    )
    check_finite(measured)
    row = TrialRow(
        **ident,
        success=run.verdict.success,
        failure_reason=run.verdict.failure,
        duration_s=float(run.steps * cfg.sim.dt_s),
        **measured,
        axes=dict(overrides),
    )
    return TrialResult(row.as_dict(), series, file_meta(base_hash, cfg.sim.engine))


def stall_energy_j(series: pd.DataFrame, verdict, before_end_s: float) -> float:
    """What a failed trial had spent when it stalled: stuck, the energy ``before_end_s``
    before the judge's verdict (the stuck window less the stall window: when a robot
    that stops at no progress over the stall window could first know); any other
    failure, at the end; NaN on success."""
    if verdict.success or not len(series):
        return math.nan
    e = series["energy_total_j"].to_numpy(float)
    if verdict.failure != "stuck":
        return float(e[-1])
    t = series["t_s"].to_numpy(float)
    k = int(np.searchsorted(t, t[-1] - max(before_end_s, 0.0) + 1e-9, side="right")) - 1
    return float(e[max(k, 0)])


def _controller(cfg: Config, gait: str, step_height_m: float) -> Controller:
    if gait != TRANSITION:
        return make_controller(gait, cfg, step_height_m)
    from ..control.supervisor import TransitionSupervisor
    from .table import Thresholds, read_table, terrain_note

    if cfg.transition.table is None:
        raise ValueError("a transition trial needs transition.table")
    table, meta = read_table(Path(cfg.transition.table))
    terrain_note(meta, cfg)  # refuses a table of another robot
    th = Thresholds(table)
    modes = ("rolling", *(g.name for g in walking_gaits()))

    def success(h, terrain=None):
        return {m: th.success_rate(m, h, terrain) for m in modes}

    return TransitionSupervisor(cfg, th.at, th.whole, success, th.stall_terrain)


class _Samples:
    """The trial's samples in the order they come: one at a time (step by step: tuples)
    or a block's at once (arrays); :meth:`columns` joins them for the series."""

    def __init__(self):
        self.rows: list[tuple] = []  # (t, phase, x, y, z, roll, pitch, yaw) not in a chunk yet
        self.energy: list[np.ndarray] = []  # those samples' energies per actuator
        self.chunks: list[tuple] = []  # (t (k,), phases, pose (k, 6), energy (k, J))
        self.extras: list[dict] = []  # one per sample, in order

    def __len__(self) -> int:
        return len(self.extras)

    def add(self, row: tuple, energy: np.ndarray, extra: dict) -> None:
        self.rows.append(row)
        self.energy.append(energy)
        self.extras.append(extra)

    def add_block(self, t, phases: list, pose: np.ndarray, energy, extras: list) -> None:
        self._flush()
        self.chunks.append((t, phases, pose, energy))
        self.extras.extend(extras)

    def _flush(self) -> None:
        if self.rows:
            t, phase, *pose = zip(*self.rows, strict=True)
            self.chunks.append((np.array(t), list(phase), np.array(pose).T, self.energy))
            self.rows, self.energy = [], []

    def columns(self, n_energy: int) -> tuple:
        """(t (n,), phases, pose (n, 6), energy (n, J)) of every sample so far."""
        self._flush()
        if not self.chunks:
            return np.zeros(0), [], np.zeros((0, 6)), np.zeros((0, n_energy))
        ts, phases, poses, energies = zip(*self.chunks, strict=True)
        E = np.concatenate([np.asarray(e, dtype=float).reshape(-1, n_energy) for e in energies])
        return (
            np.concatenate(ts).astype(float),
            [p for ph in phases for p in ph],
            np.concatenate(poses).astype(float),
            E,
        )


@dataclass
class _Run:
    """What the loop of a trial leaves: its verdict, its samples, the judge's trace."""

    verdict: Verdict
    steps: int
    samples: _Samples
    xs: list[float]
    min_margin_m: float


def _run(cfg, gait, step_height_m, sim, robot, world, controller, observer=None, seed=0):
    names = actuator_names()
    mot = cfg.motors
    kt = [mot.leg.kt_joint_nm_per_a] * 16 + [mot.track.kt_joint_nm_per_a] * 4
    ra = [mot.leg.ra_ohm] * 16 + [mot.track.ra_ohm] * 4
    meter = EnergyMeter(names, kt, ra, actuator_groups(), dt_s=cfg.sim.dt_s)
    tracks = make_tracks(robot, world.surface_friction)
    ctx = TrialContext(cfg, sim, robot, world, meter, seed=int(seed))
    ctrl = controller if controller is not None else _controller(cfg, gait, step_height_m)
    loop = _Loop(cfg, ctx, ctrl, tracks, observer)
    # blocks of engine steps where nothing is commanded between samples (see _Loop)
    samples = cfg.mujoco.block_samples if sim.supports_blocks else 0
    # settle at rest, belts braked, legs holding home; not metered
    loop.settle(int(round(cfg.sim.settle_s / cfg.sim.dt_s)), samples)
    ctrl.start(ctx)
    if samples and observer is None and ctrl.commands_constant():
        loop.blocks(samples)
    else:
        loop.steps()
    return ctx, ctrl, loop.run


class _Loop:
    """The stepping loop of a trial: control, servo, traction, engine step and meter at
    every step; sample and judge at the sample rate.

    :meth:`steps` runs it step by step.  :meth:`blocks` (engines with ``run_block``, for a
    controller that commands nothing between samples) takes ``samples`` samples of steps
    in one engine call and then meters, samples and judges them in arrays: the same
    records, samples and verdict as step by step (tested), where the engine can step a
    block exactly; where it cannot, that block runs step by step."""

    def __init__(self, cfg, ctx, ctrl, tracks, observer):
        self.ctx, self.ctrl, self.observer = ctx, ctrl, observer
        self.sim, self.world, self.meter = ctx.sim, ctx.world, ctx.meter
        self.servo, self.drive = ctx.robot.servo_step, tracks.apply
        self.dt = cfg.sim.dt_s
        self.sample_every = max(1, int(round(1.0 / (cfg.sim.sample_rate_hz * self.dt))))
        self.judge = Judge(Rules.of(cfg, self.world.course))
        self.tip_links = ctx.robot.tip_links
        self.run = _Run(None, 0, _Samples(), self.judge.xs, math.inf)
        self.touched_step = False
        self.n = 0
        self.walk = WalkBlocks(self, cfg) if WalkBlocks.fits(cfg, ctx, observer) else None

    def settle(self, n_steps: int, samples: int) -> None:
        if not samples:
            self._settle_steps(n_steps)
            return
        k = samples * self.sample_every
        done = 0
        while done < n_steps:
            m = min(k, n_steps - done)
            self.drive(self.ctx.belt_speed_m_s)  # the command (its report is not metered)
            if self.sim.run_block(m, m) is None:
                self._settle_steps(m)
            done += m

    def _settle_steps(self, n_steps: int) -> None:
        servo, drive, step, ctx = self.servo, self.drive, self.sim.step, self.ctx
        for _ in range(n_steps):
            servo()
            drive(ctx.belt_speed_m_s)
            step()

    def steps(self, limit: int | None = None) -> Verdict | None:
        """Step by step until the verdict, or until ``limit`` steps (a sample boundary).
        Without a limit, where the controller plans its commands ahead and the engine can
        take them in one block, that span runs as a walking block (:mod:`.walk_blocks`:
        the same loop replayed on the block's record, exactly as step by step)."""
        ctx, ctrl, sim = self.ctx, self.ctrl, self.sim
        servo, drive, step = self.servo, self.drive, sim.step
        dt, sample_every = self.dt, self.sample_every
        record, update, sample = self.meter.record, ctrl.update, self.sample
        walk = self.walk if limit is None else None
        n = self.n
        resume = False  # the step's update is done (a walking block stopped before it)
        while True:
            # ---- the per-step hot path: control, servo, traction, engine step, meter
            if not resume:
                ctx.t_s = n * dt
                ctx.sample_due = (n + 1) % sample_every == 0
                update(ctx)
            resume = False
            tau, qd = servo()
            tau_d, om_d = drive(ctx.belt_speed_m_s)
            if walk is not None and walk.cool <= n:
                out = walk.run(n, tau + tau_d, qd + om_d)
                if out is not None:
                    n, verdict, resume = out
                    if verdict is not None:
                        self.n = n
                        return verdict
                    continue
            step()
            record(tau + tau_d, qd + om_d)
            n += 1
            if n % sample_every:
                continue
            verdict = sample(n, tau + tau_d)
            if verdict is not None:
                self.n = n
                return verdict
            if limit is not None and n >= limit:
                self.n = n
                return None

    def sample(self, n: int, torques_nm: list) -> Verdict | None:
        """Sample and judge after step ``n`` (plain Python on the engine's tuples)."""
        ctx, sim, run, meter = self.ctx, self.sim, self.run, self.meter
        pos, orn = sim.body_pose_raw()
        if not self.touched_step and sim.contacts(self.world.step):
            self._touched()
        run.samples.add(
            (n * self.dt, ctx.phase, *pos, *sim.euler(orn)), meter.joint_j.copy(), dict(ctx.extra)
        )
        ctx.torques_nm = torques_nm
        if self.observer is not None:
            self.observer(ctx)
        margin = ctx.extra.get("stability_margin_m", math.inf)
        if margin < run.min_margin_m:
            run.min_margin_m = margin
        v, w = sim.body_velocity_raw()
        verdict = self.judge(n, pos, orn, v, w, self._tips, self.ctrl, ctx)
        if verdict is not None:
            run.verdict, run.steps = verdict, n
        return verdict

    def _tips(self):
        return self.sim.link_positions(self.tip_links)

    def _touched(self) -> None:
        self.touched_step = True
        if self.ctx.phase == "approach":
            self.ctx.phase = self.ctrl.phase_after_contact

    def blocks(self, samples: int) -> None:
        ctx, sim = self.ctx, self.sim
        size = samples
        while True:
            k = size * self.sample_every
            self.drive(ctx.belt_speed_m_s)  # the command (reported per step by the block)
            blk = sim.run_block(k, self.sample_every)
            if blk is None:
                if self.steps(limit=self.n + k) is not None:
                    return
            elif self._take(blk, size):
                return
            else:
                size = self._next_size(blk, samples)

    def _next_size(self, blk, samples: int) -> int:
        """Samples in the next block: all of them, unless a verdict may come sooner.  A
        trial that ends inside a block has stepped the rest of it for nothing, so the
        blocks shrink (down to one sample) where the judge could end the trial:

        * near the success line (every tip past ``on_top_x``): to the samples the body
          needs at its speed to get there;
        * before the stuck rule could fire: to the first sample at which it would, were
          the body to stop where it is now (its progress over the window, in the samples
          already judged);
        * at the time limit.

        Speed only: any size gives the same trial (tested)."""
        size = min(samples, self._size_to_line(blk, samples), self._size_to_stuck(samples))
        rules = self.judge.rules
        left = -(-(rules.max_steps - self.n) // self.sample_every)
        return int(max(1, min(size, left)))

    def _size_to_line(self, blk, samples: int) -> int:
        gap_m = self.judge.rules.on_top_x_m - float(blk.tip_pos_m[-1, :, 0].min())
        v = float(blk.body_vel_m_s[-1, 0])
        if v <= 0.0:
            return samples
        need = gap_m / (v * self.sample_every * self.dt)
        return int(min(samples, max(1, math.ceil(need))))

    def _size_to_stuck(self, samples: int) -> int:
        if not self.ctrl.expects_progress(self.ctx):
            return samples
        rules, xs = self.judge.rules, self.judge.xs
        k = rules.stuck_samples
        c = len(xs) - 1  # the last sample judged; the next block's j-th is c + j
        lo = max(0, c + 1 - k)  # partners of samples c + 1 .. c + k
        if lo > c:
            return samples
        past = np.asarray(xs[lo : c + 1])
        near = np.abs(xs[c] - past) < 1.5 * rules.stuck_progress_m
        hits = np.flatnonzero(near)
        if not hits.size:
            return min(samples, k)
        return int(min(samples, max(1, lo + int(hits[0]) + k - c)))

    def _take(self, blk, samples: int) -> bool:
        """Meter, sample and judge a block; True when the trial ended inside it."""
        se, n0, dt, ctx, run = self.sample_every, self.n, self.dt, self.ctx, self.run
        rows = np.arange(se - 1, samples * se, se)  # the block's pose rows are these steps
        ns = n0 + rows + 1
        mech, heat = self.meter.integrate_samples(blk.torque_nm, blk.speed_rad_s, se)
        phases = [ctx.phase] * samples
        if not self.touched_step:
            hit = np.flatnonzero(blk.touching[self.world.step])
            if hit.size:
                before = ctx.phase
                self._touched()
                phases[int(hit[0]) :] = [ctx.phase] * (samples - int(hit[0]))
                ctx.phase = before  # set again below if the trial gets that far
        quat, pos = blk.body_quat_xyzw, blk.body_pos_m
        found = self.judge.block(
            ns, pos, quat, blk.body_vel_m_s, blk.body_rate_rad_s, blk.tip_pos_m, self.ctrl, ctx
        )
        last = samples - 1 if found is None else found[0]
        k = last + 1
        pose = np.empty((k, 6))
        pose[:, :3] = pos[:k]
        pose[:, 3:] = self.sim.euler_rows(quat[:k])
        run.samples.add_block(
            ns[:k] * dt, phases[:k], pose, mech[:k] + heat[:k], [dict(ctx.extra)] * k
        )  # a block's samples share one copy of the extras (constant in a block; read only)
        margin = ctx.extra.get("stability_margin_m", math.inf)
        run.min_margin_m = min(run.min_margin_m, margin)
        ctx.phase = phases[last]
        self.meter.set_totals(mech[last], heat[last])
        if found is None:
            self.n = int(ns[-1])
            return False
        self.sim.end_block(int(rows[last]))
        self.n = int(ns[last])
        run.verdict, run.steps = found[1], self.n
        return True


def _measurements(ctx, ctrl, run: _Run, pert) -> dict:
    """The measured fields of the row (everything but the identity and the verdict)."""
    snap = ctx.meter.snapshot()
    energies = {f"energy_{leg}_j": snap[f"energy_{leg}_j"] for leg in LEGS}
    energies.update({f"energy_{nm}_j": snap[f"energy_{nm}_j"] for nm in actuator_names()})
    m = run.min_margin_m
    return {
        **{k: snap[k] for k in _ENERGY_FIELDS},
        "energy_gait_j": float(ctrl.gait_energy_j(ctx)),
        "stability_margin_min_m": float(m) if math.isfinite(m) else math.nan,
        "robot_mass_kg": float(ctx.robot.mass_kg),
        "ground_friction": float(pert.friction),
        "step_friction": float(pert.step_friction_or_ground),
        "payload_kg": float(pert.payload_kg),
        "start_offset_m": float(pert.start_offset_m),
        "final_x_m": float(run.xs[-1]) if run.xs else math.nan,
        "engine": ctx.cfg.sim.engine,
        **_transport(snap["energy_total_j"], float(ctx.robot.mass_kg), run.xs, ctx.world),
        "energies": energies,
        "course": ctx.world.course.columns(),
        "summary": check_summary(ctrl.summary(ctx)),
    }


def _transport(energy_j: float, mass_kg: float, xs, world) -> dict:
    """Cost of transport: per unit weight (robot with payload) and per metre covered along
    x (the body's net horizontal travel, start to end), and per metre of the course's rise."""
    d_m = abs(xs[-1] - xs[0]) if xs else math.nan
    return {
        "distance_m": float(d_m),
        "cot_total": cost_of_transport(energy_j, mass_kg, d_m),
        "cot_vertical": cost_of_transport(energy_j, mass_kg, float(world.course.rise_m)),
    }


_ENERGY_FIELDS = (
    "energy_total_j",
    "energy_mech_j",
    "energy_heat_j",
    "energy_front_j",
    "energy_rear_j",
    "energy_joints_j",
    "energy_tracks_j",
)


def _series_frame(samples: _Samples, names, tid, seed) -> pd.DataFrame:
    """The trial's series: one row per sample (columns in ``docs/COLUMNS.md``).  Built
    from whole columns in one frame (no per-column inserts)."""
    t, phase, P, E = samples.columns(len(names))
    n = len(t)
    pose = ["x_m", "y_m", "z_m", "roll_rad", "pitch_rad", "yaw_rad"]
    data = {
        "trial_id": pd.array([tid] * n, dtype="str"),
        "seed": np.full(n, seed, dtype=np.int64),
        "t_s": t,
        "phase": pd.array(phase, dtype="str"),
        **{c: P[:, i] for i, c in enumerate(pose)},
    }
    data.update({f"energy_{nm}_j": E[:, i] for i, nm in enumerate(names)})
    idx = {nm: i for i, nm in enumerate(names)}
    for g, members in actuator_groups().items():
        data[f"energy_{g}_j"] = E[:, [idx[m] for m in members]].sum(axis=1)
    data["energy_total_j"] = E.sum(axis=1)
    df = pd.DataFrame(data, copy=False)
    extras = samples.extras
    if extras and any(extras):
        df = pd.concat([df, pd.DataFrame(extras)], axis=1)
    return df
