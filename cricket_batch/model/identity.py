"""What a result is a result of: the config hash, by one written-down rule.

The rule (docs/GUIDE.md, "Identity"):

1. Hashed: every config key that acts on a trial, with its value, and the bytes of every
   file the trial reads (the URDF and the meshes it names).  Not hashed: the sweep grid
   (``[sweep]``), paths (``robot.urdf``, ``transition.table``: their files' bytes are
   hashed instead), settings that change only how fast a trial runs (:data:`SPEED_ONLY`),
   and the section of an engine that does not run (``[mujoco]`` on PyBullet).
2. The keys of hash version 1 (:data:`HASH_V1_KEYS`, frozen, never edited) are hashed at
   any value.  A key added since is hashed only when its value differs from its declared
   default: so a new key needs no edit here, and its default must be the behaviour from
   before it existed (then every earlier result keeps its hash and its trial ids).
3. Where the code changes what the same config gives on an engine (its physics, not a
   gait: gaits carry their own revision in the trial id), that engine's revision
   (:data:`ENGINE_REVISIONS`) is raised; a revision above 1 is hashed, so no earlier result
   of that engine is taken for a new one.

A config's effective value is what counts: ``--set`` overrides are applied first (see
:func:`cricket_batch.study.row.identify`), so two trials of one config hash ran the same
physics.  This module reads the config through its attributes only (it imports nothing
of the package), so :mod:`.config` can call it.
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

# settings that change how fast a trial runs, never what it gives (blocks are exact:
# tests/test_mujoco_blocks.py): not in the hashes, so trial ids and tables do not move
SPEED_ONLY: dict[str, set[str]] = {"mujoco": {"block_samples", "belt_contact_slots"}}

# never hashed as values: the grid, and paths whose files' bytes are hashed instead
NOT_HASHED: dict = {"sweep": True, "robot": {"urdf"}, "transition": {"table"}}

# a config section that only one engine reads: hashed only when that engine runs
ENGINE_SECTIONS = {"mujoco": "mujoco", "pybullet": "pybullet"}

# rule 3: the physics revision of each engine's code.  PyBullet 2: the track traction at
# every physics step of dt_s / pybullet.traction_substeps (urdf/cricket/README.md, "Time
# step"); the same config gave other energies before.
ENGINE_REVISIONS = {"pybullet": 2, "mujoco": 1}

# The keys of hash version 1, frozen (rule 2).  Do not edit: a new key needs no entry.
HASH_V1_KEYS = frozenset(
    """
    robot.dh robot.body_length_m robot.body_width_m robot.body_height_m robot.body_mass_kg
    robot.shoulder_x_m robot.shoulder_y_m robot.shoulder_z_m robot.link1_mass_kg
    robot.link2 robot.link3 robot.track_mass_kg robot.track_height_m robot.track_width_m
    robot.track_overhang_m robot.home_front_rad robot.home_rear_rad robot.joint_range_rad
    motors.leg motors.track motors.kp_nm_per_rad motors.kd_nm_s_per_rad
    track.model track.speed_m_s track.friction track.slip_velocity_m_s
    track.lateral_friction track.along_friction_scale track.shear_modulus_m
    track.min_patch_length_m
    world.ground_friction world.step_distance_m world.step_depth_m world.step_width_m
    world.max_step_height_m
    sim.dt_s sim.solver_iterations sim.sample_rate_hz sim.settle_s
    mujoco.contact_timeconst_s mujoco.contact_dampratio mujoco.impratio
    mujoco.belt_response_s mujoco.torsional_friction mujoco.rolling_friction
    trial.max_duration_s trial.success_margin_m trial.stuck_window_s trial.stuck_progress_m
    trial.tip_angle_deg trial.upright_tilt_deg trial.diverge_speed_m_s
    seeds.friction_frac seeds.payload_kg seeds.start_distance_m
    gait.stability_margin_m gait.lift_clearance_m gait.press_m gait.stride_m
    gait.contact_memory_s gait.contact_memory_move_m gait.surface_tol_m gait.near_m
    gait.face_ray_back_m gait.face_ray_range_m gait.reach_delay_s gait.reach_speed_m_s
    gait.sway_m gait.max_yaw_step_rad gait.body_raise_m gait.sway_target_margin_m
    gait.move_time_s gait.joint_accel_rad_s2 gait.joint_speed_frac gait.settle_time_s
    gait.settle_max_s gait.backup_clearance_m gait.backup_speed_m_s gait.track_speed_m_s
    gait.rear_on_step_m gait.land_pitch_deg gait.rear_creep_m gait.front_retract_m
    gait.rear_push_m gait.rear_push_raise_m gait.retract_below_extra_m
    gait.front_retract_pitch_deg gait.raise_pitch_max_deg gait.level_pitch_deg
    gait.front_shoulder_over_step_m gait.approach_gap_m gait.phase_timeout_s
    transition.persistence_s transition.sensor_range_m transition.sense_distance_m
    transition.sensor_rays transition.sensor_ahead_m transition.sense_period_s
    transition.front_up_frac
    """.split()
)

_MESH = re.compile(r"<mesh\b[^>]*\bfilename\s*=\s*[\"']([^\"']+)[\"']")


def _default(cfg, section: str, key: str):
    """The declared default of ``section.key`` as JSON data (a sentinel when none)."""
    model = type(getattr(cfg, section))
    field = model.model_fields[key]
    if field.is_required():
        return _NO_DEFAULT
    value = field.get_default(call_default_factory=True)
    dump = getattr(value, "model_dump", None)
    return dump(mode="json") if dump else json.loads(json.dumps(value, default=list))


_NO_DEFAULT = object()


def hash_payload(cfg, with_terrain: bool = True) -> dict:
    """The config data that is hashed (rule above); ``with_terrain=False`` leaves out
    ``[world]`` (what a threshold table is a property of)."""
    exclude: dict = {**NOT_HASHED, **SPEED_ONLY}
    for section, engine in ENGINE_SECTIONS.items():
        if cfg.sim.engine != engine:
            exclude[section] = True
    if not with_terrain:
        exclude["world"] = True
    payload = cfg.model_dump(mode="json", exclude=exclude)
    payload.pop("gaits", None)
    gaits = _gait_sections(cfg)
    for section, values in payload.items():
        for key in list(values):
            if f"{section}.{key}" in HASH_V1_KEYS:
                continue
            if values[key] == _default(cfg, section, key):
                del values[key]
    if gaits:
        payload["gaits"] = gaits
    rev = ENGINE_REVISIONS.get(cfg.sim.engine, 1)
    if rev > 1:
        payload["engine_revision"] = rev
    return payload


def _gait_sections(cfg) -> dict:
    """The per-gait sections (``[gaits.NAME]``) that change something, as the gait reads
    them (validated: ``1`` is ``1.0``): a value equal to ``[gait]``'s is the same physics,
    and an empty section is none (so a config without per-gait values keeps the hash it
    had before they existed)."""
    base = cfg.gait.model_dump(mode="json")
    out = {}
    for name in sorted(cfg.gaits):
        own = cfg.for_gait(name).gait.model_dump(mode="json")
        kept = {k: own[k] for k in sorted(cfg.gaits[name]) if own[k] != base[k]}
        if kept:
            out[name] = kept
    return out


def files_read(cfg) -> list[Path]:
    """Every file a trial of ``cfg`` reads for its robot: the URDF, then the meshes it
    names (in the order named; ``package://`` and ``file://`` prefixes dropped, relative
    paths from the URDF's folder)."""
    urdf = Path(cfg.robot.urdf)
    out = [urdf]
    try:
        text = urdf.read_text(errors="replace")
    except OSError:
        return out
    for name in _MESH.findall(text):
        name = re.sub(r"^(package|file)://", "", name)
        p = Path(name)
        out.append(p if p.is_absolute() else urdf.parent / p)
    return out


def digest(cfg, with_terrain: bool = True) -> str:
    """The 16-hex-digit hash of :func:`hash_payload` and of the bytes of
    :func:`files_read` (a file that cannot be read adds nothing: the trial fails on it)."""
    blob = json.dumps(hash_payload(cfg, with_terrain), sort_keys=True).encode()
    h = hashlib.sha256(blob)
    for path in files_read(cfg):
        try:
            h.update(path.read_bytes())
        except OSError:
            pass
    return h.hexdigest()[:16]


def with_file(base_hash: str, path) -> str:
    """``base_hash`` extended by the bytes of ``path`` (``None``: ``base_hash`` itself)."""
    if path is None:
        return base_hash
    h = hashlib.sha256(base_hash.encode())
    try:
        h.update(Path(path).read_bytes())
    except OSError:
        pass
    return h.hexdigest()[:16]
