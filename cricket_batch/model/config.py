"""Typed, frozen, validated configuration loaded from TOML.

Every number the simulation depends on lives here (with its unit in its name) and in
``configs/*.toml``; nothing physical is a constant buried in code.  An unknown key or a
wrong type is a :class:`ConfigError` that names the key and the file.
"""

from __future__ import annotations

import tomllib
from pathlib import Path

from pydantic import ValidationError, model_validator

from .config_sections import (  # noqa: F401  (the sections stay importable from here)
    LEGS,
    ConfigError,
    DHLink,
    GaitConfig,
    LinkMass,
    MotorConfig,
    MotorsConfig,
    MujocoConfig,
    PybulletConfig,
    RobotConfig,
    SeedConfig,
    SimConfig,
    SweepConfig,
    TrackConfig,
    TrackDriveConfig,
    TransitionConfig,
    TrialConfig,
    WorldConfig,
    _Frozen,
)


class Config(_Frozen):
    robot: RobotConfig
    motors: MotorsConfig
    track: TrackConfig
    world: WorldConfig
    sim: SimConfig
    mujoco: MujocoConfig = MujocoConfig()
    pybullet: PybulletConfig = PybulletConfig()
    trial: TrialConfig
    seeds: SeedConfig
    gait: GaitConfig = GaitConfig()
    sweep: SweepConfig = SweepConfig()
    transition: TransitionConfig = TransitionConfig()
    # one gait's own [gait] values ([gaits.NAME] KEY = VALUE): see :meth:`for_gait`
    gaits: dict[str, dict[str, bool | int | float | str]] = {}

    @model_validator(mode="after")
    def _gait_sections(self):
        base = self.gait.model_dump()
        for name, over in self.gaits.items():
            unknown = sorted(set(over) - set(GaitConfig.model_fields))
            if unknown:
                raise ValueError(f"unknown config key 'gaits.{name}.{unknown[0]}'")
            try:
                GaitConfig.model_validate({**base, **over})
            except ValidationError as exc:
                err = exc.errors()[0]
                loc = ".".join(str(p) for p in err["loc"])
                raise ValueError(f"invalid value for 'gaits.{name}.{loc}': {err['msg']}") from None
        return self

    def for_gait(self, name: str) -> Config:
        """The config as gait ``name`` reads it: ``[gait]`` with that gait's own values
        (``[gaits.NAME]``) over it; the config itself when it has none."""
        over = self.gaits.get(name)
        if not over:
            return self
        gait = GaitConfig.model_validate({**self.gait.model_dump(), **over})
        return self.model_copy(update={"gait": gait})

    @model_validator(mode="after")
    def _shear_needs_speed_source(self):
        if self.track.shear_modulus_m > 0 and self.motors.track.drive == "dc_motor":
            raise ValueError(
                "track.shear_modulus_m > 0 needs motors.track.drive = 'speed_source' "
                "(the DC-motor solve assumes the plain traction law)"
            )
        return self

    @model_validator(mode="after")
    def _sample_within_trial(self):
        period_s = 1.0 / self.sim.sample_rate_hz
        if period_s > self.trial.max_duration_s:
            raise ValueError(
                f"sim.sample_rate_hz = {self.sim.sample_rate_hz:g} gives one sample every "
                f"{period_s:.3g} s, more than trial.max_duration_s = "
                f"{self.trial.max_duration_s:g} s (the time limit is judged at samples)"
            )
        return self

    @property
    def h_m(self) -> float:
        return self.robot.track_height_m

    @property
    def urdf_path(self) -> Path:
        return Path(self.robot.urdf)

    def model_hash(self) -> str:
        """Hash of what acts on a trial: the physics config and the bytes of the files it
        reads (the URDF and its meshes), not of paths, the sweep grid or a threshold table
        (the rule: :mod:`.identity`)."""
        from . import identity

        return identity.digest(self)

    def robot_hash(self) -> str:
        """:meth:`model_hash` without the terrain (``[world]``): what a threshold table is
        a property of (the robot, its motors, its gaits, the sim), wherever measured."""
        from . import identity

        return identity.digest(self, with_terrain=False)

    def terrain(self) -> dict:
        """The terrain a result was measured on (the ``[world]`` section)."""
        return self.world.model_dump(mode="json")

    def hash(self) -> str:
        """:meth:`model_hash`, plus the threshold table's bytes when one is set.  The last
        config's hash is kept with the object (a config is frozen) and the versions of the
        files it read (size and modification time): a sweep's trials hash it once."""
        files = (self.urdf_path, self.transition.table)
        key = tuple(_file_version(f) for f in files)
        memo = _HASH_MEMO.get("last")
        if memo is not None and memo[0] is self and memo[1] == key:
            return memo[2]
        out = self._hash()
        _HASH_MEMO["last"] = (self, key, out)
        return out

    def _hash(self) -> str:
        from . import identity

        return identity.with_file(self.model_hash(), self.transition.table)


_HASH_MEMO: dict[str, tuple] = {}  # "last": (config, its files' versions, hash)


def _file_version(path) -> tuple | None:
    if path is None:
        return None
    try:
        st = Path(path).stat()
    except OSError:
        return ()
    return (str(path), st.st_mtime_ns, st.st_size)


def _format_loc(loc: tuple) -> str:
    return ".".join(str(p) for p in loc)


def _deep_merge(base: dict, over: dict) -> dict:
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _deep_merge(out[k], v)
        else:
            out[k] = v
    return out


PACKAGED_PREFIX = "cricket:"  # extends = "cricket:default": a config shipped in configs/


def _is_file(path: Path) -> bool:
    try:
        return path.is_file()
    except OSError:  # a name too long, a loop of links...: not a file we can read
        return False


def _extends_path(path: Path, parent: str) -> Path:
    """Where ``extends = parent`` in ``path`` points: ``cricket:NAME`` is the packaged
    ``configs/NAME.toml``; anything else is a path, relative to the folder of ``path``."""
    if parent.startswith(PACKAGED_PREFIX):
        name = parent[len(PACKAGED_PREFIX) :]
        folder = default_config_path().parent
        known = sorted(p.stem for p in folder.glob("*.toml"))
        if name not in known:
            raise ConfigError(
                f"{path}: extends = {parent!r}: no packaged config '{name}' "
                f"(choose {', '.join(PACKAGED_PREFIX + k for k in known)})"
            )
        return (folder / f"{name}.toml").resolve()
    try:
        ppath = (path.parent / parent).resolve()
    except (OSError, RuntimeError) as exc:  # a loop of symbolic links
        raise ConfigError(f"{path}: extends = {parent!r}: {exc}") from None
    if not _is_file(ppath):
        raise ConfigError(
            f"{path}: extends = {parent!r} names {ppath}, which is not a config file (a "
            f"relative 'extends' is read from the folder of {path.name}; "
            f'extends = "{PACKAGED_PREFIX}default" is the packaged default config)'
        )
    return ppath


def _read_toml(path: Path, seen: tuple[Path, ...] = ()) -> dict:
    if not _is_file(path):
        try:
            is_dir = path.is_dir()
        except OSError:
            is_dir = False
        what = "is a folder, not a config file" if is_dir else "not found"
        raise ConfigError(f"config file {what}: {path}")
    try:
        data = tomllib.loads(path.read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ConfigError(f"malformed config {path}: {exc}") from None
    except RecursionError:
        raise ConfigError(f"malformed config {path}: nested too deep") from None
    except OSError as exc:
        raise ConfigError(f"cannot read config {path}: {exc.strerror or exc}") from None
    urdf = data.get("robot", {}).get("urdf") if isinstance(data.get("robot"), dict) else None
    if isinstance(urdf, str) and not Path(urdf).is_absolute():
        # relative to the file's folder, or to the project root above a configs/ folder
        cands = [path.parent / urdf, path.parent.parent / urdf]
        hit = next((c for c in cands if c.exists()), cands[0])
        data["robot"]["urdf"] = str(hit.resolve())
    parent = data.pop("extends", None)
    if parent is not None:
        if not isinstance(parent, str) or not parent.strip():
            raise ConfigError(
                f"{path}: 'extends' must be a file name or {PACKAGED_PREFIX}NAME, got {parent!r}"
            )
        ppath = _extends_path(path, parent)
        try:
            here = path.resolve()
        except (OSError, RuntimeError) as exc:
            raise ConfigError(f"{path}: {exc}") from None
        if ppath in seen or ppath == here:
            raise ConfigError(f"{path}: circular 'extends'")
        data = _deep_merge(_read_toml(ppath, seen + (here,)), data)
    return data


def default_config_path() -> Path:
    return Path(__file__).resolve().parents[2] / "configs" / "default.toml"


def load_config(path: str | Path | None = None) -> Config:
    """Load and validate a config file (``extends = "default.toml"`` inherits another).

    A relative ``robot.urdf`` resolves against the folder of the file that sets it, or the
    project root above it (the parent of a ``configs/`` folder).  The hash covers the
    URDF's bytes, not its path.
    """
    path = Path(path) if path is not None else default_config_path()
    try:
        data = _read_toml(path)
        return Config.model_validate(data)
    except RecursionError:
        raise ConfigError(f"malformed config {path}: nested too deep") from None
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = _format_loc(err["loc"])
        if not loc:  # a rule across keys
            raise ConfigError(f"{path}: {err['msg'].removeprefix('Value error, ')}") from None
        if err["type"] == "extra_forbidden":
            raise ConfigError(f"{path}: unknown config key '{loc}'") from None
        if err["type"] == "missing":
            raise ConfigError(f"{path}: missing config key '{loc}'") from None
        raise ConfigError(f"{path}: invalid value for '{loc}': {err['msg']}") from None


# the heights of the grid: parsed and labelled in .heights (kept importable from here)
from .heights import (  # noqa: E402, F401
    MAX_RANGE_HEIGHTS,
    MIN_STEP_HEIGHT_M,
    height_label,
    parse_height,
    parse_heights,
)


def parse_height_for(cfg: Config, text: str) -> float:
    """:func:`parse_height` with ``cfg``'s h, height limit and leg length."""
    return parse_height(text, cfg.h_m, cfg.world.max_step_height_m, cfg.robot.leg_length_m)


def parse_heights_for(cfg: Config, text: str) -> list[float]:
    """:func:`parse_heights` with ``cfg``'s h, height limit and leg length."""
    return parse_heights(text, cfg.h_m, cfg.world.max_step_height_m, cfg.robot.leg_length_m)
