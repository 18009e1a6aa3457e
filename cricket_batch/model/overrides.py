"""Config axes: ``--set KEY=V1,V2,...`` on the grid commands.

A key is a dotted config path (``world.ground_friction``); each value is parsed like a TOML
value (``0.5``, ``true``, ``"dc_motor"``; a bare word is a string) and validated through
the same pydantic model as a config file, so a bad key or value is refused before anything
runs.  An axis crosses with the grid's heights, gaits and seeds; each trial carries its
point as ``overrides`` (a tuple of ``(key, value)``), and its row has one column per swept
key, named after the key.
"""

from __future__ import annotations

import itertools
import math
import tomllib
from collections.abc import Iterable, Sequence

from pydantic import ValidationError

from .config import Config, ConfigError, GaitConfig

Override = tuple[tuple[str, object], ...]
Axes = tuple[tuple[str, tuple[object, ...]], ...]

# set by the commands themselves, not a property of a trial
REFUSED_PREFIXES = ("sweep.", "transition.table")
MAX_AXIS_VALUES = 1000


def _parse_value(text: str) -> object:
    text = text.strip()
    if not text:
        raise ValueError("empty value")
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except RecursionError:
        raise ValueError("nested too deep") from None
    except tomllib.TOMLDecodeError:
        return text  # a bare word: a string (e.g. dc_motor)


_SCALARS = (bool, int, float, str, type(None))


def _leaf_annotation(key: str):
    """The type annotation of a config key's field (None when not a plain field)."""
    from pydantic import BaseModel

    parts = key.split(".")
    if _gait_section_key(key):
        field = GaitConfig.model_fields.get(parts[2])
        return None if field is None else field.annotation
    model: type = Config
    ann = None
    for part in parts:
        if not (isinstance(model, type) and issubclass(model, BaseModel)):
            return None
        field = model.model_fields.get(part)
        if field is None:
            return None
        ann = model = field.annotation
    return ann


def _scalar_annotation(ann) -> bool:
    """Is ``ann`` a scalar (float, int, bool, str, a Literal, or an optional one)?"""
    import types
    import typing

    origin = typing.get_origin(ann)
    if origin is typing.Literal:
        return True
    if origin in (typing.Union, types.UnionType):
        return all(_scalar_annotation(a) for a in typing.get_args(ann))
    return ann in _SCALARS


def check_strict(key: str, raw: object, text: str, where: str) -> None:
    """Refuse a value of the wrong type for a scalar key, without conversion: ``true``
    for a number, ``"0.5"`` (text) for a number, ``1.5`` for a whole number (pydantic's
    lax mode would take them as 1.0, 0.5, ...)."""
    from pydantic import TypeAdapter

    ann = _leaf_annotation(key)
    if ann is None or not _scalar_annotation(ann):
        return
    adapter = TypeAdapter(ann)
    try:
        adapter.validate_python(raw, strict=True)
    except ValidationError:
        try:
            adapter.validate_python(raw)
        except ValidationError:
            return  # a wrong value, not only a wrong type: the config model names it
        what = {bool: "true/false", str: "text", int: "a whole number", float: "a number"}
        got = what.get(type(raw), type(raw).__name__)
        import typing

        kinds = [a for a in (typing.get_args(ann) or (ann,)) if a is not type(None)]
        want = " or ".join(dict.fromkeys(what.get(a, "a choice") for a in kinds))
        raise ConfigError(
            f"{where}: '{text.strip()}' is {got}, and '{key}' takes {want} "
            '(values are not converted: write 0.5, not "0.5" nor true)'
        ) from None


def get_key(cfg: Config, key: str) -> object:
    if _gait_section_key(key):  # the value the gait reads
        _, name, leaf = key.split(".")
        return getattr(cfg.for_gait(name).gait, leaf)
    obj: object = cfg
    for part in key.split("."):
        obj = getattr(obj, part)
    return obj


def _set_nested(data: dict, key: str, value: object) -> None:
    parts = key.split(".")
    node = data
    for p in parts[:-1]:
        node = node.setdefault(p, {}) if _gait_section_key(key) else node[p]
    node[parts[-1]] = value


def _gait_section_key(key: str) -> bool:
    """``gaits.NAME.KEY``: one gait's own value of a ``[gait]`` key (a section that need
    not exist yet; the gait's name is checked by the gait registry)."""
    parts = key.split(".")
    return len(parts) == 3 and parts[0] == "gaits" and all(parts)


def _check_key(cfg: Config, key: str, where: str) -> None:
    if not key or any(not p for p in key.split(".")):
        raise ConfigError(f"{where}: '{key}' is not a config key (use e.g. world.ground_friction)")
    if key.startswith(REFUSED_PREFIXES) or key in ("sweep", "transition.table"):
        raise ConfigError(f"{where}: '{key}' cannot be swept (the command sets it)")
    if _gait_section_key(key):
        if key.split(".")[2] not in GaitConfig.model_fields:
            raise ConfigError(f"{where}: unknown config key '{key}' (not a [gait] key)")
        return
    data = cfg.model_dump(mode="python")
    node: object = data
    for p in key.split("."):
        if not isinstance(node, dict) or p not in node:
            raise ConfigError(f"{where}: unknown config key '{key}'")
        node = node[p]
    if isinstance(node, dict):
        raise ConfigError(f"{where}: '{key}' is a config section, not a value")


def apply_overrides(cfg: Config, overrides: Iterable[tuple[str, object]]) -> Config:
    """``cfg`` with the overrides set, validated like a config file (:class:`ConfigError`
    naming the key otherwise)."""
    overrides = tuple(overrides)
    if not overrides:
        return cfg
    data = cfg.model_dump(mode="python")
    for key, value in overrides:
        _check_key(cfg, key, "--set")
        _set_nested(data, key, value)
    try:
        return Config.model_validate(data)
    except ValidationError as exc:
        err = exc.errors()[0]
        loc = ".".join(str(p) for p in err["loc"])
        if not loc:  # a rule across keys
            raise ConfigError(f"--set: {err['msg'].removeprefix('Value error, ')}") from None
        raise ConfigError(f"--set: invalid value for '{loc}': {err['msg']}") from None


def parse_set(cfg: Config, items: Sequence[str] | None) -> Axes:
    """Parse repeated ``KEY=V1,V2`` options into axes, each value validated (and made
    canonical, e.g. ``0.50`` -> ``0.5``) through the config model.  Duplicated values are
    dropped (first kept); a key given twice is refused."""
    axes: list[tuple[str, tuple[object, ...]]] = []
    seen: set[str] = set()
    for item in items or ():
        where = f"--set {item}"
        if "=" not in item:
            raise ConfigError(f"{where}: expected KEY=V1,V2,... (e.g. world.ground_friction=0.5)")
        key, _, text = item.partition("=")
        key = key.strip()
        _check_key(cfg, key, where)
        if key in seen:
            raise ConfigError(f"{where}: '{key}' is set twice (give all its values in one --set)")
        seen.add(key)
        values: list[object] = []
        for part in text.split(","):
            try:
                raw = _parse_value(part)
            except ValueError as exc:
                raise ConfigError(f"{where}: {exc} in '{text}'") from None
            if isinstance(raw, float) and not math.isfinite(raw):
                raise ConfigError(f"{where}: '{part.strip()}' is not a finite number")
            check_strict(key, raw, part, where)
            try:
                v = get_key(apply_overrides(cfg, [(key, raw)]), key)
            except ConfigError as exc:
                raise ConfigError(f"{where}: {str(exc).removeprefix('--set: ')}") from None
            if v not in values:
                values.append(v)
        if len(values) > MAX_AXIS_VALUES:
            raise ConfigError(f"{where}: {len(values)} values (limit {MAX_AXIS_VALUES})")
        axes.append((key, tuple(values)))
    return tuple(axes)


def points(axes: Axes) -> list[Override]:
    """Every point of the axes' cross product (``[()]`` for no axes)."""
    if not axes:
        return [()]
    keys = [k for k, _ in axes]
    return [
        tuple(zip(keys, combo, strict=True)) for combo in itertools.product(*(v for _, v in axes))
    ]


def effective(cfg: Config, overrides: Override) -> Override:
    """The overrides that change ``cfg`` (a value equal to the config's own is no change,
    so such a trial is the same trial - same id - as one run without it)."""
    return tuple((k, v) for k, v in overrides if get_key(cfg, k) != v)


def id_suffix(overrides: Override) -> str:
    """The part of a trial's id key that the overrides add ('' for none)."""
    return "".join(f"|{k}={v!r}" for k, v in overrides)


def describe(axes: Axes) -> dict[str, list]:
    return {k: list(v) for k, v in axes}


def check_combinations(cfg: Config, axes: Axes) -> None:
    """Validate every point of the cross product (a combination can break a cross-key
    rule of the config even when each value is fine alone), the ``[robot]`` numbers of
    each against its URDF (:func:`urdfcheck.check_robot_urdf`)."""
    from .urdfcheck import check_robot_urdf

    for p in points(axes):
        check_robot_urdf(apply_overrides(cfg, p))
