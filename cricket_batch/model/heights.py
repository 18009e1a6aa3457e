"""Step heights as a grid writes them: ``2h``, ``2.5h`` (multiples of the track height
h), metres (``0.12``, ``0.12m``), lists and ranges; and their labels."""

from __future__ import annotations

import math
import re

MIN_STEP_HEIGHT_M = 1e-3  # below a millimetre a "step" is a typo, not a study
MAX_RANGE_HEIGHTS = 1000  # heights one range may give


_HEIGHT_RE = re.compile(  # 2h, 2H, 0.12, 0.12m, 0.12M
    r"^\s*([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)\s*(h|m)?\s*$", re.IGNORECASE
)


def parse_height(
    text: str, h_m: float, max_m: float | None = None, bare_max_m: float | None = None
) -> float:
    """Parse a step height: ``2h``, ``2.5h`` (multiples of the track height) or metres
    (``0.12``, ``0.12m``).  Returns metres; raises ValueError naming the problem.

    A bare number (no unit) is metres, but above ``bare_max_m`` (the robot's leg length,
    :func:`parse_height_for`) it is refused as a likely slip for ``h``."""
    if not isinstance(text, str):
        text = str(text)
    m = _HEIGHT_RE.match(text)
    if not m:
        raise ValueError(f"unparsable step height '{text}' (use e.g. 2h, 2.5h, 0.12 or 0.12m)")
    value = float(m.group(1))
    unit = (m.group(2) or "").lower() or None
    metres = value * h_m if unit == "h" else value
    if unit is None and bare_max_m is not None and value > bare_max_m:
        raise ValueError(
            f"step height '{text.strip()}' has no unit, and {value:g} m is above the "
            f"robot's reach (its leg is {bare_max_m:.3g} m long): write {value:g}h for "
            f"{value:g} x h ({value * h_m:.3g} m), or {value:g}m if you mean metres"
        )
    if not math.isfinite(metres) or metres <= 0:
        raise ValueError(f"step height must be positive, got '{text}'")
    if metres < MIN_STEP_HEIGHT_M:
        raise ValueError(
            f"step height '{text}' = {metres:.3g} m is below {MIN_STEP_HEIGHT_M * 1000:g} mm"
        )
    if max_m is not None and metres > max_m:
        raise ValueError(
            f"step height '{text}' = {metres:.3f} m ({metres / h_m:.4g}h) is absurd "
            f"(limit {max_m} m, {max_m / h_m:.4g}h: world.max_step_height_m)"
        )
    return metres


def parse_heights(
    text: str, h_m: float, max_m: float | None = None, bare_max_m: float | None = None
) -> list[float]:
    """A comma list (``1h,2h,3h``) or a range ``start:stop:step`` (inclusive of stop)."""
    text = text.strip()
    if not text:
        raise ValueError("empty list of step heights")
    out: list[float] = []
    for part in text.split(","):
        part = part.strip()
        if ":" in part:
            pieces = part.split(":")
            if len(pieces) != 3:
                raise ValueError(f"height range '{part}' must be start:stop:step")
            start, stop = (parse_height(p, h_m, None, bare_max_m) for p in pieces[:2])
            try:
                step = parse_height(pieces[2], h_m, None, bare_max_m)
            except ValueError:
                raise ValueError(
                    f"height range '{part}': the step '{pieces[2].strip()}' must be a "
                    f"height of at least {MIN_STEP_HEIGHT_M * 1000:g} mm (e.g. 0.25h)"
                ) from None
            if stop < start:
                raise ValueError(f"height range '{part}' has stop below start")
            n = int(math.floor((stop - start) / step + 1e-9)) + 1
            if n > MAX_RANGE_HEIGHTS:
                raise ValueError(
                    f"height range '{part}' gives {n} heights (limit {MAX_RANGE_HEIGHTS})"
                )
            vals = [start + i * step for i in range(n)]
            for v in vals:
                if max_m is not None and v > max_m:
                    raise ValueError(
                        f"step height {v:.3f} m ({v / h_m:.4g}h) in '{part}' is absurd "
                        f"(limit {max_m} m, {max_m / h_m:.4g}h)"
                    )
            out.extend(vals)
        else:
            out.append(parse_height(part, h_m, max_m, bare_max_m))
    return [round(v, 9) for v in out]


def height_label(height_m: float, h_m: float) -> str:
    """``2h``-style label when the height is a tidy multiple of h, else metres."""
    k = height_m / h_m
    if abs(k * 4 - round(k * 4)) < 1e-6:
        return f"{round(k * 4) / 4:g}h"
    return f"{height_m:.4g}m"
