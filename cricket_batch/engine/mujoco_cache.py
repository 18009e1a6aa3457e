"""What the MuJoCo engine keeps between trials in a process: the URDF's joint order and
the project's numbering read from it, the robot's spec and compiled model per config and
URDF version, and spare ``MjData``."""

from __future__ import annotations

import functools
import operator
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco

from .base import BASE_LINK, JointInfo, JointKind
from .mujoco_block import add_robot_sensors
from .mujoco_model import robot_spec, set_robot_friction
from .mujoco_replay import add_replay_sensors


def file_key(path: Path) -> tuple[str, int, int]:
    st = path.stat()
    return _resolved(str(path)), st.st_mtime_ns, st.st_size


@functools.lru_cache(maxsize=64)
def _resolved(path: str) -> str:
    return str(Path(path).resolve())


@functools.lru_cache(maxsize=8)
def urdf_joints(path: str, _mtime_ns: int, _size: int) -> tuple[tuple, str]:
    """The URDF's joints in the project's order, (name, child link, type, lower, upper,
    effort, velocity), and its root link (the link no joint has as its child); read once
    per file version and process.  The order: the tree walked depth first from the root,
    each link's joints in file order (a URDF written parent before child, as ``urdfgen``
    writes it, is in that order already)."""
    root = ET.parse(path).getroot()
    below: dict[str, list] = {}
    children = set()
    for el in root.iter("joint"):
        below.setdefault(el.find("parent").get("link"), []).append(el)
        children.add(el.find("child").get("link"))
    base = next(el.get("name") for el in root.iter("link") if el.get("name") not in children)
    return tuple(_joint_row(el) for el in _preorder(base, below)), base


def _preorder(link: str, below: dict[str, list]) -> list:
    """The joints under ``link``, depth first, each link's joints in file order."""
    out = []
    stack = list(reversed(below.get(link, [])))
    while stack:
        el = stack.pop()
        out.append(el)
        stack.extend(reversed(below.get(el.find("child").get("link"), [])))
    return out


def _joint_row(el) -> tuple:
    lim = el.find("limit")
    lo, hi = (
        (float(lim.get("lower", 0)), float(lim.get("upper", -1)))
        if lim is not None
        else (0.0, -1.0)
    )
    eff = float(lim.get("effort", 0)) if lim is not None else 0.0
    vel = float(lim.get("velocity", 0)) if lim is not None else 0.0
    return (el.get("name"), el.find("child").get("link"), el.get("type"), lo, hi, eff, vel)


# a URDF joint's type -> its kind (continuous: a revolute joint without limits)
_JOINT_KIND = {
    "revolute": JointKind.REVOLUTE,
    "continuous": JointKind.REVOLUTE,
    "prismatic": JointKind.PRISMATIC,
    "fixed": JointKind.FIXED,
}


def project_numbering(m: mujoco.MjModel, urdf: Path) -> tuple[dict, ...]:
    """The project's joint and link numbering (``engine.base.Engine``), read from the
    URDF's joint order, and where each link is in the model ``m``: (joints, links,
    link -> body id, link -> qpos address, link -> dof address)."""
    joints_in_order, root_link = urdf_joints(*file_key(urdf))
    joints, links = {}, {}
    link_body = {BASE_LINK: m.body("body").id}
    link_qadr: dict[int, int] = {}
    link_dof: dict[int, int] = {}
    for j, (name, child, jtype, lo, hi, eff, vel) in enumerate(joints_in_order):
        kind = _JOINT_KIND.get(jtype, JointKind.OTHER)
        joints[name] = JointInfo(j, name, kind, lo, hi, eff, vel, child, j)
        links[child] = j
        link_body[j] = m.body(child).id
        if kind is not JointKind.FIXED:
            jid = m.joint(name).id
            link_qadr[j] = int(m.jnt_qposadr[jid])
            link_dof[j] = int(m.jnt_dofadr[jid])
    links[root_link] = BASE_LINK
    return joints, links, link_body, link_qadr, link_dof


class SpecEntry:
    """A cached robot spec, its compiled model and that model's joint and link numbering
    (found by the first engine that compiles a copy)."""

    def __init__(self, spec: mujoco.MjSpec):
        self.spec = spec
        self.index: tuple[dict, ...] | None = None
        # the compiled robot at a base position: trials start from copies of it (a copy
        # is half a compile) and change the copy (masses, friction, pose)
        self.model: mujoco.MjModel | None = None
        self.model_pos: tuple | None = None
        self.slots = False  # its world slots can be claimed (``mujoco_world.with_world_slots``)


class SpecCache:
    """The robot's spec with the block's sensors (``robot_spec``) and the robot's own
    friction coefficients (``set_robot_friction``), built once per config and URDF version
    in a process (a sweep's trials share it); each trial starts from a copy (the config's
    hash is kept with the config object: ``Config.hash``)."""

    def __init__(self, size: int = 4):
        self.size = size
        self.specs: dict[tuple, SpecEntry] = {}  # (URDF file, config hash, slots) -> entry

    def copy(self, cfg, urdf: Path) -> tuple[mujoco.MjSpec, SpecEntry]:
        fkey = file_key(urdf)
        # the sensor slots are left out of the config's hash (speed only), not of the spec
        key = (*fkey, cfg.hash(), cfg.mujoco.belt_contact_slots)
        entry = self.specs.get(key)
        if entry is None:
            spec = robot_spec(cfg, str(urdf))
            add_robot_sensors(spec, cfg.mujoco.belt_contact_slots)
            add_replay_sensors(spec, cfg.mujoco.belt_contact_slots)
            set_robot_friction(spec.compile(), cfg, spec=spec)
            if len(self.specs) >= self.size:
                self.specs.pop(next(iter(self.specs)))
            entry = self.specs[key] = SpecEntry(spec)
        return entry.spec.copy(), entry


class DataPool:
    """Spare ``MjData`` for models of the same sizes: a trial's data goes back here when
    its engine closes (or recompiles), and the next model of those sizes takes it, reset.
    MuJoCo's Python wrapper takes about 0.45 ms to make an ``MjData`` and ``mj_resetData``
    5 us; a reset one is a fresh one (``mj_makeData`` is allocation and ``mj_resetData``;
    the C API takes model and data apart, so any model of the same sizes may use it).
    Same rows and series, bit for bit (``tests/test_mujoco.py``)."""

    def __init__(self, keep: int = 2):
        # a trial closes one data per model size (the robot's, then robot and world's);
        # two per size leave room for two engines open at once in one process
        self.keep = keep
        self.free: dict[tuple, list[mujoco.MjData]] = {}
        self._sizes = None  # reads the model's int attributes n...: nq, nbuffer, ...

    def key(self, m: mujoco.MjModel) -> tuple:
        if self._sizes is None:
            names = [a for a in dir(m) if a[:1] == "n" and type(getattr(m, a)) is int]
            self._sizes = operator.attrgetter(*names)
        return self._sizes(m)

    def take(self, m: mujoco.MjModel) -> mujoco.MjData:
        spare = self.free.get(self.key(m))
        if not spare:
            return mujoco.MjData(m)
        d = spare.pop()
        mujoco.mj_resetData(m, d)
        return d

    def give(self, m: mujoco.MjModel, d: mujoco.MjData) -> None:
        spare = self.free.setdefault(self.key(m), [])
        if len(spare) < self.keep and all(x is not d for x in spare):
            spare.append(d)
