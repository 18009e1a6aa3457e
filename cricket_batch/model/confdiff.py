"""What differs between two configs, in words: for the one-line error when results of one
config are used with another (``build-table``, ``lookup``, ``run-transition``).

Only the settings a config's hash covers count (:meth:`Config.model_hash`): not the sweep
grid, the URDF's path, the threshold table's path or the MuJoCo speed knobs; the
``[mujoco]`` section only when one of the two runs on MuJoCo.
"""

from __future__ import annotations

from .identity import _NO_DEFAULT, SPEED_ONLY, _default

NOT_HASHED = ("sweep", "robot.urdf", "transition.table") + tuple(
    f"{section}.{key}" for section, keys in SPEED_ONLY.items() for key in keys
)
SHOWN = 3  # differing keys named in the message (then "and N more")


def _flat(d: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flat(v, f"{key}."))
        else:
            out[key] = v
    return out


def _engine(dump: dict) -> str:
    return str(dump.get("sim", {}).get("engine", "pybullet"))


def _declared(cfg, key: str):
    """``key``'s declared default (what a dump from before the key existed means by it)."""
    section, _, name = key.partition(".")
    try:
        value = _default(cfg, section, name)
    except (AttributeError, KeyError):
        return None
    return None if value is _NO_DEFAULT else value


def config_diff(theirs: dict, ours: dict, cfg=None) -> list[tuple[str, object, object]]:
    """The hashed settings that differ: ``(dotted key, their value, our value)``, sorted; a
    key one dump lacks counts at its declared default in ``cfg``'s schema."""
    a, b = _flat(theirs), _flat(ours)
    mujoco = "mujoco" in (_engine(theirs), _engine(ours))
    out = []
    for key in sorted(set(a) | set(b)):
        if key.startswith(NOT_HASHED) or (not mujoco and key.startswith("mujoco.")):
            continue
        before = _declared(cfg, key) if cfg is not None and (key not in a or key not in b) else None
        va, vb = a.get(key, before), b.get(key, before)
        if va != vb:
            out.append((key, va, vb))
    return out


def mismatch(what: str, theirs: dict | None, cfg, verb: str = "was run") -> str:
    """Why results of the config ``theirs`` (a ``model_dump``; None: not recorded) do not
    go with ``cfg``, in words: the engine first (with the option that fixes it), else the
    first differing settings, else the URDF file's contents."""
    if theirs is None:
        return (
            f"{what} does not record its config: another robot, motor, gait or sim setting "
            "than this config's (its config hash differs)"
        )
    ours = cfg.model_dump(mode="json")
    e_theirs, e_ours = _engine(theirs), _engine(ours)
    if e_theirs != e_ours:
        return f"{what} was run on {e_theirs}, this config is {e_ours}; pass --engine {e_theirs}"
    diff = config_diff(theirs, ours, cfg)
    if not diff:
        return f"{what} {verb} with another URDF file (its contents differ from {cfg.robot.urdf})"
    parts = [f"{k} = {va!r} there, {vb!r} here" for k, va, vb in diff[:SHOWN]]
    more = f" and {len(diff) - SHOWN} more" if len(diff) > SHOWN else ""
    return f"{what} {verb} with another config: " + "; ".join(parts) + more
