"""The MuJoCo engine's world geoms (ground, step) and the model's slots for them: a
trial's model is compiled with the world's geoms switched off, and adding the ground and
the step sets their fields as a compile would (no second compile)."""

from __future__ import annotations

import mujoco
import numpy as np

from .mujoco_block import add_touch_sensor
from .mujoco_model import WORLD_CONAFFINITY, WORLD_CONTYPE, WORLD_GROUP

# the world geoms a trial adds, in order (``build_world``: the ground, then the step):
# the model a trial starts from has them already, switched off (no contacts, a geom group
# nothing looks at), so that adding them sets their fields instead of compiling again
WORLD_SLOTS = (("ground", mujoco.mjtGeom.mjGEOM_PLANE), ("box2", mujoco.mjtGeom.mjGEOM_BOX))
_SPARE_GROUP = 5  # the unclaimed slots' geom group (rays and pictures see WORLD_GROUP)
_PLANE, _BOX = int(mujoco.mjtGeom.mjGEOM_PLANE), int(mujoco.mjtGeom.mjGEOM_BOX)


def world_geom(spec: mujoco.MjSpec, cfg, name: str, **kw) -> None:
    """A world geom and its touch sensor, as every world geom is added to a spec."""
    mj = cfg.mujoco
    spec.worldbody.add_geom(
        name=name,
        contype=WORLD_CONTYPE,
        conaffinity=WORLD_CONAFFINITY,
        group=WORLD_GROUP,
        solref=[mj.contact_timeconst_s, mj.contact_dampratio],
        **kw,
    )
    add_touch_sensor(spec, name)


def with_world_slots(spec: mujoco.MjSpec, cfg) -> tuple[mujoco.MjModel, bool]:
    """The robot compiled with the world's slots (``WORLD_SLOTS``: the ground's plane and
    a unit box), and whether their fields can be set later as a compile sets them (the
    world body's bounding volumes: a root over the plane's leaf, then the box's)."""
    s = spec.copy()
    for name, kind in WORLD_SLOTS:
        size = [0.0, 0.0, 1.0] if kind == mujoco.mjtGeom.mjGEOM_PLANE else [1.0, 1.0, 1.0]
        world_geom(s, cfg, name, type=kind, size=size, friction=[1.0, 0.005, 0.0001])
    m = s.compile()
    g0, g1 = (m.geom(nm).id for nm, _ in WORLD_SLOTS)
    a, n = int(m.body_bvhadr[0]), int(m.body_bvhnum[0])
    ok = (
        n == 3
        and m.bvh_child[a].tolist() == [1, 2]
        and m.bvh_nodeid[a : a + 3].tolist() == [-1, g0, g1]
        and (m.geom_quat[[g0, g1]] == [1.0, 0.0, 0.0, 0.0]).all()
        and not m.body_pos[0].any()
        and not m.body_ipos[0].any()
    )
    return m, bool(ok)


def spare_slots(m: mujoco.MjModel) -> list[tuple[str, int, int]]:
    """A fresh copy's slots, switched off until claimed: (name, geom type, geom id)."""
    out = []
    for name, kind in WORLD_SLOTS:
        gid = m.geom(name).id
        m.geom_contype[gid] = m.geom_conaffinity[gid] = 0
        m.geom_group[gid] = _SPARE_GROUP
        out.append((name, int(kind), gid))
    return out


def fits(slot: tuple[str, int, int], name: str, kw: dict) -> bool:
    """Can this slot be the geom ``kw``: the same name and type, and (a box) in front of
    the plane along x, where the bounding-volume tree keeps its order."""
    if slot[:2] != (name, int(kw["type"])):
        return False
    if slot[1] == _PLANE:
        return list(kw.get("size", ())) == [0, 0, 1] and "pos" not in kw
    return float(kw["pos"][0]) >= 0.0 and len(kw.get("size", ())) == 3


def claim_slot(m: mujoco.MjModel, gid: int, kw: dict) -> None:
    """Give a world slot the fields a compile of the geom ``kw`` gives: size, place,
    friction, contact bits and group, bounding sphere and box, and the world body's
    bounding volumes (the compiler's arithmetic, in the same order; tested against a
    compile, array by array)."""
    if int(kw["type"]) == _BOX:
        size = np.asarray(kw["size"], dtype=float)
        m.geom_size[gid] = size
        m.geom_pos[gid] = np.asarray(kw["pos"], dtype=float)
        m.geom_rbound[gid] = np.sqrt(size[0] * size[0] + size[1] * size[1] + size[2] * size[2])
        m.geom_aabb[gid] = (0.0, 0.0, 0.0, *size)
    m.geom_friction[gid] = kw["friction"]
    m.geom_contype[gid], m.geom_conaffinity[gid] = WORLD_CONTYPE, WORLD_CONAFFINITY
    m.geom_group[gid] = WORLD_GROUP
    _world_bvh(m)


def _world_bvh(m: mujoco.MjModel) -> None:
    """The world body's bounding volumes (root, plane, box) from its geoms, as the
    compiler makes them: each leaf's corners placed (identity rotations), the root their
    hull; stored as centre and half sizes."""
    a = int(m.body_bvhadr[0])
    leaves = []
    for node in (a + 1, a + 2):
        g = int(m.bvh_nodeid[node])
        c, h, p = m.geom_aabb[g, :3], m.geom_aabb[g, 3:], m.geom_pos[g]
        lo, hi = (c - h) + p, (c + h) + p
        leaves.append((lo, hi))
        _store_box(m.bvh_aabb[node], lo.copy(), hi.copy())
    lo = np.minimum(leaves[0][0], leaves[1][0])
    hi = np.maximum(leaves[0][1], leaves[1][1])
    _store_box(m.bvh_aabb[a], lo, hi)


def _store_box(out: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> None:
    """A node's box as the compiler stores it: flat sides widened by mjEPS, then centre
    and half sizes."""
    flat = np.abs(lo - hi) < _MJ_EPS
    lo[flat] -= _MJ_EPS
    hi[flat] += _MJ_EPS
    out[:3] = (hi + lo) / 2
    out[3:] = (hi - lo) / 2


_MJ_EPS = 1e-14  # MuJoCo's mjEPS
