"""Sensing for the walking gaits: the pods' ends and contacts, the support polygon and
the step face, read through the engine seam (:mod:`cricket_batch.engine.base`:
``sim.contacts()`` as :class:`~cricket_batch.engine.base.Contact`, ``sim.ray_test``,
``sim.link_positions``).  Everything the gaits know about the step comes from here: the
step height is given, the face is found by a ray (:meth:`PodSense.sense_face`)."""

from __future__ import annotations

import math

import numpy as np

from ..model.config import LEGS, Config
from ..model.stability import pod_support_rows, support_margin
from .gait_plan import FRONT, FWD, IDX, REAR, heading


class PodSense:
    """What the gait reads of the robot and the step, cached per simulation step; the
    contact memory of :meth:`support_points`; ``face_x``, the sensed step face (x, m)."""

    def __init__(self, cfg: Config, step_height_m: float):
        self.H = float(step_height_m)
        self.g = cfg.gait
        self.r = cfg.robot.track_tip_radius_m
        self.face_x: float | None = None
        self._contact_mem: dict = {}
        self._step_cache: dict = {}  # name -> (engine step, value): read once per step

    # ------------------------------------------------------------------ raw state
    def pose(self, ctx):
        """Body position and rotation matrix, read once per simulation step (read-only:
        shared by every caller within the step)."""
        hit = self._step_cache.get("pose")
        if hit is not None and hit[0] == ctx.sim.steps:
            return hit[1]
        pos, orn = ctx.sim.body_pose()
        R = ctx.sim.rotation(orn)
        pos.flags.writeable = False
        R.flags.writeable = False
        self._step_cache["pose"] = (ctx.sim.steps, (pos, R))
        return pos, R

    def ends(self, ctx) -> tuple[np.ndarray, np.ndarray]:
        """World centres of each pod's ankle (frame 4) and tip (frame 5) caps (4x3 each).
        Read once per simulation step (the state does not change within one)."""
        hit = self._step_cache.get("ends")
        if hit is not None and hit[0] == ctx.sim.steps:
            return hit[1]
        both = np.array(self.raw_ends(ctx))
        both.flags.writeable = False  # shared by every caller within the step
        out = (both[:4], both[4:])
        self._step_cache["ends"] = (ctx.sim.steps, out)
        return out

    def raw_ends(self, ctx) -> list[tuple]:
        """:meth:`ends` as the engine gives them: the four ankles' then the four tips'
        (x, y, z) floats, read once per step (what the contact memory keeps)."""
        hit = self._step_cache.get("raw_ends")
        if hit is not None and hit[0] == ctx.sim.steps:
            return hit[1]
        rob = ctx.robot
        raw = ctx.sim.link_positions(rob.pod_links + rob.tip_links)
        self._step_cache["raw_ends"] = (ctx.sim.steps, raw)
        return raw

    def end_pairs(self, ctx) -> np.ndarray:
        """Each pod's (ankle, tip) cap centres (4x2x3, read-only): :meth:`ends` paired."""
        hit = self._step_cache.get("pairs")
        if hit is not None and hit[0] == ctx.sim.steps:
            return hit[1]
        ank, tip = self.ends(ctx)
        pairs = np.stack([ank, tip], axis=1)
        pairs.flags.writeable = False
        self._step_cache["pairs"] = (ctx.sim.steps, pairs)
        return pairs

    def pod_contacts(self, ctx) -> dict[str, list[np.ndarray]]:
        """Contact points (world) of each pod with the world, read once per step."""
        hit = self._step_cache.get("contacts")
        if hit is not None and hit[0] == ctx.sim.steps:
            return hit[1]
        pts = ctx.sim.link_contact_points(ctx.robot.pod_links)
        out: dict[str, list[np.ndarray]] = dict(zip(LEGS, pts, strict=True))
        self._step_cache["contacts"] = (ctx.sim.steps, out)
        return out

    def stance(self, ctx) -> list[str]:
        """Legs whose pods touch now."""
        cps = self.pod_contacts(ctx)
        return [x for x in LEGS if cps[x]]

    # ------------------------------------------------------------------ support
    def remember_contacts(self, ctx) -> None:
        """Refresh the contact memory of :meth:`support_points` for every pod (what a
        :meth:`support_points` call over all legs does, without the polygon)."""
        cps = self.pod_contacts(ctx)
        if not any(cps.values()):
            return
        ends = self.raw_ends(ctx)  # this step's ends: pod k's stacked when read
        t, mem = ctx.t_s, self._contact_mem
        for leg in LEGS:
            if cps[leg]:
                mem[leg] = (t, cps[leg], ends)

    def support_points(self, ctx, legs) -> np.ndarray:
        """Ground points of the pods of ``legs`` in contact.  A pod that lost contact
        less than ``gait.contact_memory_s`` ago without moving (its ends by less than
        ``gait.contact_memory_move_m``) still counts with its last contacts: a pod resting
        on an edge chatters in and out of contact."""
        pts = self.support_list(ctx, legs)
        return np.array(pts) if pts else np.zeros((0, 2))

    def support_list(self, ctx, legs) -> list[tuple[float, float]]:
        """:meth:`support_points` as a list of (x, y) floats (the per-sample path)."""
        raw = self.raw_ends(ctx)
        cps = self.pod_contacts(ctx)
        mem_all, t = self._contact_mem, ctx.t_s
        pts: list = []
        for leg in legs:
            k = IDX[leg]
            c = cps[leg]
            if c:
                mem_all[leg] = (t, c, raw)
            else:
                mem = mem_all.get(leg)
                if mem is None or t - mem[0] > self.g.contact_memory_s:
                    continue
                ends = np.array([raw[k], raw[4 + k]])
                moved = np.max(np.linalg.norm(_mem_ends(mem[2], k) - ends, axis=1))
                if not moved < self.g.contact_memory_move_m:
                    continue
                c = mem[1]
            pts.extend(pod_support_rows((raw[k], raw[4 + k]), c, self.r))
        return pts

    def support_moved(self, ctx, legs, moved) -> np.ndarray:
        """Support points of ``legs`` with those of the legs in ``moved`` (leg -> world
        xy offset) displaced: the support after a planned move of those pods."""
        pts = []
        for x in legs:
            p = self.support_points(ctx, [x])
            if len(p):
                pts.append(p + np.asarray(moved.get(x, (0.0, 0.0))))
        return np.concatenate(pts) if pts else np.zeros((0, 2))

    def margin(self, ctx, com, legs) -> float:
        """Margin of the (world) CoM ``com`` over the support of ``legs``."""
        return support_margin(com[:2], self.support_points(ctx, legs))

    def touching(self, ctx) -> list[str]:
        """Legs whose pods touch now, or touched less than ``gait.contact_memory_s`` ago (the
        contact memory of :meth:`support_points`)."""
        self.support_points(ctx, LEGS)  # refreshes the memory
        cps = self.pod_contacts(ctx)
        return [x for x in LEGS if cps[x] or self._remembered(ctx, x)]

    def _remembered(self, ctx, leg) -> bool:
        mem = self._contact_mem.get(leg)
        return mem is not None and ctx.t_s - mem[0] <= self.g.contact_memory_s

    # ------------------------------------------------------------------ pods and the step
    def elevation_world(self, ctx, leg) -> float:
        """World pitch of a pod: elevation of its tip end over its ankle end (rad)."""
        ank, tip = self.ends(ctx)
        _, R = self.pose(ctx)
        d = tip[IDX[leg]] - ank[IDX[leg]]
        return math.atan2(d[2], FWD[leg] * float(d @ heading(R)))

    def side_offset(self, ctx, leg) -> float:
        """Sideways offset (to the body's left) of a pod's tip from its ankle."""
        _, R = self.pose(ctx)
        h = heading(R)
        ank, tip = self.ends(ctx)
        k = IDX[leg]
        return float((tip[k] - ank[k]) @ np.array([-h[1], h[0], 0.0]))

    def sense_face(self, ctx) -> float | None:
        """x of the step face, from a forward ray along the body's centre line at half the
        step height; None if nothing is hit within the range."""
        pos, _ = self.pose(ctx)
        z = 0.5 * self.H
        x0 = pos[0] - self.g.face_ray_back_m
        for _ in range(4):
            ((hit, frac, p),) = ctx.sim.ray_test(
                [[x0, pos[1], z]], [[x0 + self.g.face_ray_range_m, pos[1], z]]
            )
            if hit < 0:
                return None
            if hit != ctx.sim.robot:
                return float(p[0])
            x0 = float(p[0]) + 0.01
        return None

    def front_up(self, ctx, hanging_ok: bool = False) -> bool:
        """Both front pods on the step top: their contacts all above the top, and the
        pods past the face.  ``hanging_ok``: a front pod without contact also counts if
        its lowest point is over the top (the other three pods carry the body and leave
        it just off the surface: a touch-down sets it down)."""
        ank, tip = self.ends(ctx)
        cps = self.pod_contacts(ctx)
        for leg in FRONT:
            k = IDX[leg]
            if not cps[leg]:
                low = min(float(ank[k, 2]), float(tip[k, 2])) - self.r
                if not hanging_ok or low < self.H - self.g.surface_tol_m:
                    return False
            elif min(float(c[2]) for c in cps[leg]) < self.H - self.g.surface_tol_m:
                return False
            if self.face_x is not None and ank[k, 0] < self.face_x + 0.5 * self.r:
                return False
        return True

    def front_x(self, ctx) -> float:
        """Foremost x of the front pods (their tip caps)."""
        _, tip = self.ends(ctx)
        return float(tip[:2, 0].max() + self.r)

    def front_touching(self, ctx) -> bool:
        """A front pod touches near the face."""
        cps = self.pod_contacts(ctx)
        return any(float(c[0]) > self.face_x - self.g.near_m for leg in FRONT for c in cps[leg])

    def rear_front_x(self, ctx) -> float:
        """Foremost x of the rear pods (their ankle caps)."""
        ank, _ = self.ends(ctx)
        return float(max(ank[IDX[leg], 0] for leg in REAR) + self.r)

    def rear_touching_step(self, ctx) -> bool:
        cps = self.pod_contacts(ctx)
        for leg in REAR:
            for c in cps[leg]:
                if c[2] > self.g.surface_tol_m:
                    return True
        return self.face_x is not None and self.rear_front_x(ctx) >= self.face_x - self.g.near_m

    def on_step(self, ctx, leg: str) -> bool:
        """A pod stands on the step: it touches the top or the edge (contacts at step
        height), none of them on the ground below."""
        c = self.pod_contacts(ctx)[leg]
        return bool(c) and min(float(p[2]) for p in c) > self.H - self.g.surface_tol_m


def _mem_ends(ends, k: int) -> np.ndarray:
    """A remembered pod's ends (2x3): stored as such, or as the step's eight ends (the
    engine's (x, y, z) floats: the ankles, then the tips)."""
    if isinstance(ends, np.ndarray):
        return ends
    return np.array([ends[k], ends[4 + k]])
