"""The gait parameters ``cricket tune`` searches, with their bounds, and their [0, 1]
normalisation for CMA-ES.

A parameter is a ``[gait]`` key of the config.  Its bounds are those of the config's
validation where they are finite (``joint_speed_frac`` in (0, 1], pitches in (-90, 90)
deg) and otherwise a search range tied to the robot: lengths in track heights h
(``robot.track_height_m``), belt speeds up to the track drive's speed limit
(``motors.track.speed_limit_rad_s`` x ``sprocket_radius_m``), times in seconds.  The
stability margin itself is not a parameter: it is the constraint a tuned gait must keep.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..control.registry import REGISTRY
from ..model.config import Config

# unit of a bound: "h" (track heights), "m", "s", "deg", "-", "rad/s2", "belt" (fraction of
# the belt's top speed), "margin+h" (the config's stability margin plus this many h)
_UNITS = ("h", "s", "deg", "-", "rad/s2", "belt", "margin+h")


@dataclass(frozen=True)
class ParamSpec:
    key: str  # a [gait] key
    lo: float
    hi: float
    unit: str  # of lo and hi (see _UNITS)

    def tunable(self, gait: str) -> bool:
        """A walking gait's parameter: shared by the walking gaits, or one of the gait's
        own (its registry entry's ``tune_own``)."""
        entry = REGISTRY.get(gait)
        if entry is None or not entry.walking:
            return False
        own = {k for g in REGISTRY.values() for k in g.tune_own}
        return self.key not in own or self.key in entry.tune_own

    def bounds(self, cfg: Config) -> tuple[float, float]:
        """(lo, hi) in the key's own unit (metres, seconds, degrees, ...)."""
        if self.unit == "h":
            k = cfg.h_m
            return self.lo * k, self.hi * k
        if self.unit == "belt":
            top = cfg.motors.track.speed_limit_rad_s * cfg.motors.track.sprocket_radius_m
            return self.lo * top, self.hi * top
        if self.unit == "margin+h":
            m = cfg.gait.stability_margin_m
            return m + self.lo * cfg.h_m, m + self.hi * cfg.h_m
        return self.lo, self.hi


PARAMS: dict[str, ParamSpec] = {
    p.key: p
    for p in (
        # how the motion is timed
        ParamSpec("move_time_s", 0.05, 1.0, "s"),
        ParamSpec("joint_accel_rad_s2", 2.0, 40.0, "rad/s2"),
        ParamSpec("joint_speed_frac", 0.1, 1.0, "-"),
        ParamSpec("settle_time_s", 0.0, 0.5, "s"),
        ParamSpec("settle_max_s", 0.1, 2.0, "s"),
        # belts
        ParamSpec("backup_speed_m_s", 0.1, 1.0, "belt"),
        ParamSpec("track_speed_m_s", 0.1, 1.0, "belt"),
        # sways and postures
        ParamSpec("sway_m", 0.0, 2.5, "h"),
        ParamSpec("body_raise_m", 0.0, 2.0, "h"),
        ParamSpec("sway_target_margin_m", 0.0, 1.5, "margin+h"),
        ParamSpec("level_pitch_deg", 0.0, 45.0, "deg"),
        # clearances and lifts
        ParamSpec("lift_clearance_m", 0.2, 1.5, "h"),
        ParamSpec("press_m", 0.0, 0.5, "h"),
        ParamSpec("backup_clearance_m", 0.1, 1.5, "h"),
        ParamSpec("rear_on_step_m", 0.25, 2.0, "h"),
        ParamSpec("land_pitch_deg", 0.0, 45.0, "deg"),
        ParamSpec("rear_creep_m", 0.0, 2.0, "h"),
        ParamSpec("front_retract_m", 0.0, 3.0, "h"),
        ParamSpec("front_retract_pitch_deg", 0.0, 60.0, "deg"),
        ParamSpec("rear_push_m", 0.0, 5.0, "h"),
        ParamSpec("rear_push_raise_m", 0.0, 3.0, "h"),
        ParamSpec("retract_below_extra_m", 0.0, 1.0, "h"),
        # front lifts (a gait's own: see its registry entry's tune_own)
        ParamSpec("stride_m", 0.5, 3.0, "h"),
        ParamSpec("approach_gap_m", 0.0, 2.0, "h"),
        ParamSpec("front_shoulder_over_step_m", 0.0, 4.0, "h"),
        ParamSpec("raise_pitch_max_deg", 30.0, 85.0, "deg"),
    )
}


class ParamError(ValueError):
    """A parameter list names a key the gait does not have (one line)."""


def parse_params(gait: str, text: str | None) -> tuple[str, ...]:
    """The parameter keys of ``--params`` (comma list; ``gait.`` prefix allowed), or the
    gait's default set (its registry entry's ``tune``).  A key that is not a tunable
    parameter of ``gait`` is refused."""
    if text is None or not text.strip():
        entry = REGISTRY.get(gait)
        if entry is None or not entry.tune:
            raise ParamError(f"--params: gait '{gait}' has no default parameter set: name them")
        return entry.tune
    keys: list[str] = []
    for part in text.split(","):
        key = part.strip().removeprefix("gait.")
        if not key:
            raise ParamError(f"--params: empty name in '{text}'")
        spec = PARAMS.get(key)
        if spec is None or not spec.tunable(gait):
            have = ", ".join(k for k, p in PARAMS.items() if p.tunable(gait))
            raise ParamError(f"--params: gait '{gait}' has no parameter '{key}' (it has {have})")
        if key in keys:
            raise ParamError(f"--params: '{key}' is given twice")
        keys.append(key)
    return tuple(keys)


@dataclass(frozen=True)
class Space:
    """The search space of gait ``gait``: ``keys`` with their bounds; ``x`` in [0, 1]^n
    maps linearly.  A point is that gait's own values (``[gaits.GAIT]``), so tuning one
    gait leaves the other as it was."""

    keys: tuple[str, ...]
    lo: tuple[float, ...]
    hi: tuple[float, ...]
    gait: str

    @classmethod
    def of(cls, cfg: Config, keys: tuple[str, ...], gait: str) -> Space:
        own = cfg.for_gait(gait)
        lo, hi = zip(*(PARAMS[k].bounds(own) for k in keys), strict=True)
        return cls(tuple(keys), tuple(lo), tuple(hi), gait)

    def values(self, x) -> tuple[float, ...]:
        """Parameter values of a point (clipped to the box), rounded to 6 significant
        digits so that a config file written from them reads back the same."""
        out = []
        for xi, lo, hi in zip(x, self.lo, self.hi, strict=True):
            u = min(1.0, max(0.0, float(xi)))
            out.append(_round6(lo + u * (hi - lo)))
        return tuple(out)

    def overrides(self, x) -> tuple[tuple[str, float], ...]:
        pre = f"gaits.{self.gait}."
        return tuple((pre + k, v) for k, v in zip(self.keys, self.values(x), strict=True))

    def start(self, cfg: Config) -> list[float]:
        """The config's own values (as the gait reads them), normalised (clipped into the
        box)."""
        own = cfg.for_gait(self.gait).gait
        out = []
        for k, lo, hi in zip(self.keys, self.lo, self.hi, strict=True):
            v = float(getattr(own, k))
            out.append(min(1.0, max(0.0, (v - lo) / (hi - lo))) if hi > lo else 0.5)
        return out

    def check(self, cfg: Config) -> None:
        """Every corner value must pass the config's validation (ParamError otherwise)."""
        from ..model.config import ConfigError
        from ..model.overrides import apply_overrides

        for x in ([0.0] * len(self.keys), [1.0] * len(self.keys)):
            try:
                apply_overrides(cfg, self.overrides(x))
            except ConfigError as exc:
                raise ParamError(f"--params: a bound is refused by the config: {exc}") from None


def _round6(v: float) -> float:
    if v == 0 or not math.isfinite(v):
        return v
    return float(f"{v:.6g}")
