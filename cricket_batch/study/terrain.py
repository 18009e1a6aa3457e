"""The terrains of a threshold table: which floor a trial row ran on, and which measured
floors a lookup on another floor rests on.

A terrain is the pair of effective friction coefficients ``(ground_friction,
step_friction)``; the step's is the ground's where the config leaves it unset.  The rule
across terrain (:func:`plan`) and why it is that rule: see :class:`study.thresholds.Thresholds`.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass

import pandas as pd

TERRAIN_KEYS = ("ground_friction", "step_friction")  # the table's terrain columns
SWEPT = tuple(f"world.{k}" for k in TERRAIN_KEYS)  # the --set keys that make a terrain
TOL = 1e-9  # two friction coefficients this close are the same terrain

Terrain = tuple[float, float]  # (ground_friction, step_friction), effective values


def effective(world: Mapping) -> Terrain:
    """The effective terrain of a ``[world]`` mapping (step friction unset: the ground's)."""
    g = float(world["ground_friction"])
    s = world.get("step_friction")
    return (g, g if s is None or s != s else float(s))


def as_dict(t: Terrain) -> dict[str, float]:
    return dict(zip(TERRAIN_KEYS, (float(t[0]), float(t[1])), strict=True))


def label(t: Terrain) -> str:
    """``ground_friction 0.5, step_friction 0.9``."""
    return ", ".join(f"{k} {v:.4g}" for k, v in as_dict(t).items())


def short(t: Terrain) -> str:
    """``0.5/0.9`` (ground/step)."""
    return f"{t[0]:.4g}/{t[1]:.4g}"


def nominal_world(meta: Mapping[str, str]) -> dict | None:
    """The ``[world]`` of the config a table was measured with (its metadata), or None."""
    try:
        world = json.loads(meta.get("terrain", ""))
    except ValueError:
        return None
    if not isinstance(world, dict) or not isinstance(world.get("ground_friction"), int | float):
        return None
    return world


def row_terrains(rows: pd.DataFrame, world: Mapping | None) -> pd.DataFrame:
    """Per trial row its effective terrain (columns :data:`TERRAIN_KEYS`): the swept
    ``world.*`` value where the row holds one, else the config's own (``world``; NaN when
    not known); an unset step friction follows the row's ground friction."""

    def col(key: str) -> pd.Series:
        if key in rows:
            return pd.to_numeric(rows[key], errors="coerce").astype(float)
        return pd.Series(math.nan, index=rows.index, dtype=float)

    return fill(pd.DataFrame({k: col(w) for k, w in zip(TERRAIN_KEYS, SWEPT, strict=True)}), world)


def fill(terrain: pd.DataFrame, world: Mapping | None) -> pd.DataFrame:
    """``terrain`` (columns :data:`TERRAIN_KEYS`) with its NaN filled from the config's
    ``[world]``: the ground's friction; the step's, or where the config leaves it unset
    the row's ground friction.  Unchanged when ``world`` is None."""
    if world is None:
        return terrain
    g = terrain[TERRAIN_KEYS[0]].fillna(float(world["ground_friction"]))
    s0 = world.get("step_friction")
    s = terrain[TERRAIN_KEYS[1]].fillna(g if s0 is None else float(s0))
    return pd.DataFrame({TERRAIN_KEYS[0]: g, TERRAIN_KEYS[1]: s}, index=terrain.index)


def same(a: float, b: float) -> bool:
    return abs(a - b) <= TOL or (a != a and b != b)


@dataclass(frozen=True)
class Plan:
    """Which measured terrains a lookup at ``query`` rests on: ``lo`` and ``hi`` along
    ``axis`` (the same terrain when the query is measured, clamped or the table has one),
    ``w`` the weight of ``hi``; ``near`` the nearer of the two (availability comes from
    it); ``notes`` what was not interpolated (a clamp, a nearest slice)."""

    query: Terrain
    lo: Terrain
    hi: Terrain
    w: float
    axis: str | None
    notes: tuple[str, ...] = ()

    @property
    def near(self) -> Terrain:
        return self.lo if self.w <= 0.5 else self.hi

    @property
    def far(self) -> Terrain:
        return self.hi if self.w <= 0.5 else self.lo

    def describe(self) -> str:
        """One line: the terrain used and the measured terrains it rests on."""
        head = f"terrain {label(self.query)}"
        if self.lo == self.hi:
            if self.lo == self.query or all(map(same, self.lo, self.query)):
                return f"{head} (measured)"
            return f"{head}: the measured terrain {short(self.lo)} (ground/step) used"
        return (
            f"{head}: linear in {self.axis} between the measured terrains {short(self.lo)} "
            f"and {short(self.hi)} (ground/step), weight {self.w:.3g} on {short(self.hi)}"
        )


def plan(measured: list[Terrain], query: Terrain) -> Plan:
    """The measured terrains a lookup at ``query`` rests on, by the rule of
    :class:`~cricket_batch.study.thresholds.Thresholds`: the measured terrain itself; else
    along the line step = ground when the query and at least two measured terrains lie on
    it (a ground-friction sweep with the step's unset); else along step_friction among the
    terrains of the query's ground friction (at least two); else along ground_friction
    among the terrains of the nearest step friction (ties: the lower).  Piecewise linear
    between the two bracketing terrains, clamped to the nearest at the ends."""
    g, s = query
    for t in measured:
        if same(t[0], g) and same(t[1], s):
            return Plan(query, t, t, 0.0, None)
    if len(measured) == 1:
        t = measured[0]
        note = f"the table holds one terrain ({short(t)}, ground/step): its thresholds used"
        return Plan(query, t, t, 0.0, None, (note,))
    diag = [t for t in measured if same(t[0], t[1])]
    if same(g, s) and len(diag) >= 2:
        return _along(diag, query, 0, "ground_friction (step = ground)", ())
    col = [t for t in measured if same(t[0], g)]
    if len({t[1] for t in col}) >= 2:
        return _along(col, query, 1, "step_friction", ())
    s_near = min(sorted({t[1] for t in measured}), key=lambda v: abs(v - s))
    row = [t for t in measured if same(t[1], s_near)]
    notes = ()
    if not same(s_near, s) and len(row) > 1:
        notes = (
            f"step_friction {s:.4g} is not measured with other ground frictions: the "
            f"nearest measured step friction {s_near:.4g} used",
        )
    return _along(row, query, 0, "ground_friction", notes)


def _along(family: list[Terrain], query: Terrain, i: int, axis: str, notes) -> Plan:
    """Piecewise linear along coordinate ``i`` of ``family``, clamped at its ends."""
    fam = sorted(family, key=lambda t: t[i])
    x = query[i]
    name = "ground_friction" if i == 0 else "step_friction"
    if len(fam) == 1:
        note = (
            f"terrain {short(query)} (ground/step) lies on no line of measured terrains: the "
            f"one of the nearest step friction, {short(fam[0])}, used (no extrapolation)"
        )
        return Plan(query, fam[0], fam[0], 0.0, None, (note,))
    if x <= fam[0][i] + TOL or x >= fam[-1][i] - TOL:
        end = fam[0] if x <= fam[0][i] + TOL else fam[-1]
        if not same(end[i], x):
            where = "below" if end is fam[0] else "above"
            notes = (
                *notes,
                f"{name} {x:.4g} is {where} the measured terrains ({fam[0][i]:.4g}-"
                f"{fam[-1][i]:.4g}): the thresholds at {short(end)} (ground/step) used, "
                "no extrapolation across terrain",
            )
        return Plan(query, end, end, 0.0, axis, tuple(notes))
    lo = max((t for t in fam if t[i] <= x + TOL), key=lambda t: t[i])
    hi = min((t for t in fam if t[i] >= x - TOL), key=lambda t: t[i])
    if lo == hi:
        return Plan(query, lo, hi, 0.0, axis, tuple(notes))
    return Plan(query, lo, hi, (x - lo[i]) / (hi[i] - lo[i]), axis, tuple(notes))
