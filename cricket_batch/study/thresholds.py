"""Looking thresholds up in a threshold table: by step height and by terrain.

The table (:mod:`study.table`) holds one row per gait, step height and terrain;
:class:`Thresholds` interpolates in height within each measured terrain, then across
terrain (the rule and why: its docstring and docs/GUIDE.md, "A table over terrain").
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
from scipy.interpolate import PchipInterpolator

from ..control.criteria import FAILS_BELOW
from ..control.registry import walking_gaits
from . import terrain as T

NOMINAL_ATTR = "cricket_world"  # DataFrame.attrs key: the [world] of the table's config


class _ThresholdGaits(Mapping):
    """Threshold name -> (its walking gait, the table column it is), read from the gait
    registry at each use (``T_wb``: the whole-body gait's ``energy_mean_j``, ...)."""

    def _map(self) -> dict[str, tuple[str, str]]:
        return {g.threshold: (g.name, g.threshold_source) for g in walking_gaits()}

    def __getitem__(self, name: str) -> tuple[str, str]:
        return self._map()[name]

    def __iter__(self):
        return iter(self._map())

    def __len__(self) -> int:
        return len(self._map())


THRESHOLD_GAIT: Mapping[str, tuple[str, str]] = _ThresholdGaits()


class OutOfRange(ValueError):
    """A lookup height lies outside the table's grid."""


def format_height(height_m: float, h_m: float | None) -> str:
    """``0.2100 m (3.5h)``: metres, and multiples of h when h is known."""
    if h_m is None or not (math.isfinite(h_m) and h_m > 0):
        return f"{height_m:.4f} m"
    return f"{height_m:.4f} m ({height_m / h_m:.4g}h)"


def _span(lo: float, hi: float, h_m: float | None) -> str:
    if h_m is None or not (math.isfinite(h_m) and h_m > 0):
        return f"{lo:.4f}-{hi:.4f} m"
    return f"{lo:.4f}-{hi:.4f} m, {lo / h_m:.4g}h-{hi / h_m:.4g}h"


@dataclass
class Thresholds:
    """Thresholds by step height and terrain.

    In height: shape-preserving (PCHIP) interpolation of each threshold over its own
    gait's usable rows of one measured terrain, no extrapolation (as for a table of one
    terrain).  Across terrain (``terrain``: a mapping such as ``{"ground_friction": 0.6}``;
    a key left out is the nominal terrain's, the step's following the ground's where the
    table's config leaves it unset; None: the nominal terrain, the one of the config in the
    table's metadata):

    - at a measured terrain: its PCHIP value, exactly;
    - otherwise piecewise linear between the two measured terrains that bracket the query
      along one friction: along the line step = ground when the query lies on it and the
      table holds two terrains there (a sweep of ``world.ground_friction`` with the step's
      unset), else along ``step_friction`` among the terrains of the query's ground
      friction, else along ``ground_friction`` among the terrains of the nearest measured
      step friction (ties: the lower);
    - beyond the measured terrains: clamped to the nearest (no extrapolation; said in
      :meth:`notes`);
    - availability (whether a gait has a threshold) comes from the nearer bracket (midway:
      the lower friction's, the cautious side); where it gives one and the other does
      not, its value is used.

    Why: a table holds few terrains (two to four frictions), too few for a curve through
    them; the energies vary smoothly and monotonically with friction, and linear
    interpolation between two points is shape-preserving (never overshoots either).
    Clamping avoids extrapolating into frictions where a gait may fail.

    ``h_m`` (the track height, when known) lets messages give heights in h too;
    ``nominal`` is the ``[world]`` of the table's config (default: what :func:`read_table`
    put in ``table.attrs``)."""

    table: pd.DataFrame
    h_m: float | None = None
    nominal: Mapping | None = None
    _by: dict = field(init=False, repr=False)

    def __post_init__(self):
        if self.nominal is None:
            self.nominal = self.table.attrs.get(NOMINAL_ATTR)
        tab = self.table.reset_index(drop=True)
        cols = {k: tab[k] if k in tab else math.nan for k in T.TERRAIN_KEYS}
        terr = T.fill(pd.DataFrame(cols, index=tab.index).astype(float), self.nominal)
        keys = list(zip(terr[T.TERRAIN_KEYS[0]], terr[T.TERRAIN_KEYS[1]], strict=True))
        self._by = {}
        for t in sorted(set(keys), key=lambda t: (t[0], t[1])):
            mask = [T.same(k[0], t[0]) and T.same(k[1], t[1]) for k in keys]
            if not any(T.same(a, t[0]) and T.same(b, t[1]) for a, b in self._by):
                self._by[t] = tab[mask]

    # ------------------------------------------------------------------ terrain
    def terrains(self) -> list[dict[str, float]]:
        """The measured terrains, ``{"ground_friction": .., "step_friction": ..}`` each."""
        return [T.as_dict(t) for t in self._by]

    def query(self, terrain: Mapping | None = None) -> T.Terrain:
        """The effective terrain a lookup at ``terrain`` asks for."""
        world = dict(self.nominal) if self.nominal is not None else None
        if world is None:
            if terrain is None and len(self._by) == 1:
                return next(iter(self._by))
            if terrain is None or "ground_friction" not in terrain:
                raise ValueError(
                    "the table's metadata names no terrain: give the lookup's ground_friction"
                )
            world = {"ground_friction": terrain["ground_friction"], "step_friction": None}
        for k, v in (terrain or {}).items():
            if k not in T.TERRAIN_KEYS:
                raise ValueError(f"{k!r} is not a terrain key ({', '.join(T.TERRAIN_KEYS)})")
            world[k] = float(v)
        return T.effective(world)

    def plan(self, terrain: Mapping | None = None) -> T.Plan:
        """The measured terrains a lookup at ``terrain`` rests on, and their weights."""
        return T.plan(list(self._by), self.query(terrain))

    def notes(self, terrain: Mapping | None = None) -> list[str]:
        """What a lookup at ``terrain`` did not interpolate (a clamp, a nearest slice)."""
        return list(self.plan(terrain).notes)

    # ------------------------------------------------------------------ one terrain
    def _rows(self, gait: str, col: str, t: T.Terrain):
        rows = self._by[t]
        rows = rows[rows["gait"] == gait]
        return (
            rows["step_height_m"].to_numpy(float),
            rows[col].to_numpy(float),
            rows["usable"].to_numpy(bool),
        )

    def _where(self, t: T.Terrain) -> str:
        return f" at terrain {T.short(t)} (ground/step)" if len(self._by) > 1 else ""

    def _at_terrain(self, name: str, gait: str, col: str, height_m: float, t) -> float:
        """Today's lookup within one measured terrain ``t`` (see :meth:`value`)."""
        xa, ya, oka = self._rows(gait, col, t)
        x, y = xa[oka], ya[oka]
        where = self._where(t)
        if len(x) == 0:
            raise OutOfRange(f"{name}: the table has no usable {gait} rows{where}")
        tol = 1e-9
        if not math.isfinite(height_m):
            raise OutOfRange(f"{name}: height {height_m} m is not a finite number")
        if height_m < x.min() - tol or height_m > x.max() + tol:
            raise OutOfRange(
                f"{name}: {format_height(height_m, self.h_m)} is outside the table{where} "
                f"({_span(float(x.min()), float(x.max()), self.h_m)}); extend it with "
                f"`cricket sweep --gaits {gait} --heights ...` and `cricket build-table` "
                "(--sweep once for each sweep folder)"
            )
        lo, hi = _bracket(xa, height_m)
        if not (oka[xa == lo].all() and oka[xa == hi].all()):
            raise OutOfRange(
                f"{name}: the {gait} gait never succeeded next to "
                f"{format_height(height_m, self.h_m)} in the table{where}"
            )
        if len(x) == 1:
            return float(y[0])
        return float(PchipInterpolator(x, y, extrapolate=False)(min(max(height_m, x[0]), x[-1])))

    def _across(self, name: str, gait: str, col: str, height_m: float, terrain) -> float:
        p = self.plan(terrain)
        near = self._at_terrain(name, gait, col, height_m, p.near)  # availability
        if p.lo == p.hi:
            return near
        try:
            far = self._at_terrain(name, gait, col, height_m, p.far)
        except OutOfRange:
            return near
        lo, hi = (near, far) if p.near == p.lo else (far, near)
        return (1.0 - p.w) * lo + p.w * hi

    # ------------------------------------------------------------------ lookups
    def range_m(self, name: str, terrain: Mapping | None = None) -> tuple[float, float] | None:
        """The heights a threshold is usable over, at the nearest measured terrain."""
        gait, col = THRESHOLD_GAIT[name]
        x, _, ok = self._rows(gait, col, self.plan(terrain).near)
        return (float(x[ok].min()), float(x[ok].max())) if ok.any() else None

    def value(self, name: str, height_m: float, terrain: Mapping | None = None) -> float:
        """The threshold at a height and terrain.  Only between usable rows: a height at,
        or bracketed by, a row where the gait never succeeded (in the nearer measured
        terrain) has no threshold (:class:`OutOfRange`)."""
        gait, col = THRESHOLD_GAIT[name]
        return self._across(name, gait, col, height_m, terrain)

    def each(self, height_m: float, terrain: Mapping | None = None) -> dict[str, float | str]:
        """Each threshold at a height, apart: its value, or (where the table cannot give
        it) the one-line reason as a string."""
        out: dict[str, float | str] = {}
        for name in THRESHOLD_GAIT:
            try:
                out[name] = self.value(name, height_m, terrain)
            except OutOfRange as exc:
                out[name] = str(exc)
        return out

    def at(self, height_m: float, terrain: Mapping | None = None) -> dict[str, float]:
        """Every threshold at a height and terrain; one the table cannot give is NaN."""
        return {
            k: v if isinstance(v, float) else math.nan
            for k, v in self.each(height_m, terrain).items()
        }

    def whole(self, height_m: float, terrain: Mapping | None = None) -> dict[str, float]:
        """Per walking gait the mean energy of its whole trial (``energy_mean_j``) at a
        height and terrain, interpolated as :meth:`at`; NaN where unavailable."""
        out = {}
        for g in walking_gaits():
            try:
                out[g.name] = self._across(g.name, g.name, "energy_mean_j", height_m, terrain)
            except OutOfRange:
                out[g.name] = math.nan
        return out

    def success_rate(self, gait: str, height_m: float, terrain: Mapping | None = None) -> float:
        """The share of ``gait``'s table trials that climbed at a height and terrain
        (rolling's too: a criterion's prediction): linear in height between the table's
        heights of one measured terrain (clamped at its ends), across terrain as
        :meth:`at`; NaN where the table has no row of the gait."""
        p = self.plan(terrain)

        def one(t) -> float:
            rows = self._by[t]
            rows = rows[rows["gait"] == gait].sort_values("step_height_m")
            if not len(rows):
                return math.nan
            x, y = rows["step_height_m"].to_numpy(float), rows["success_rate"].to_numpy(float)
            return float(np.interp(height_m, x, y))

        near = one(p.near)
        if p.lo == p.hi:
            return near
        far = one(p.far)
        if math.isnan(far):
            return near
        lo, hi = (near, far) if p.near == p.lo else (far, near)
        return (1.0 - p.w) * lo + p.w * hi

    def stall_terrain(self, height_m: float, terrain: Mapping | None = None) -> dict | None:
        """The terrain that explains a stall at ``height_m`` on the estimated ``terrain``:
        ``terrain`` itself where the table says rolling fails there (success below one
        half, or no rolling rows); else the measured floor (step friction = ground
        friction) of highest friction below the estimate's where rolling fails at this
        height: rolling stalled where the table said it climbs, so the surface it climbs
        on is worse than the floor the robot measured (a wet step, say), and the nearest
        measured surface where rolling stalls stands in for it.  ``terrain`` where no
        measured floor explains the stall."""
        ok = self.success_rate("rolling", height_m, terrain)
        if not ok >= FAILS_BELOW:  # NaN too: the table predicts nothing
            return None if terrain is None else dict(terrain)
        g = self.query(terrain)[0]
        floors = sorted(
            (t for t in self._by if T.same(t[0], t[1]) and t[0] < g - T.TOL),
            key=lambda t: -t[0],
        )
        for t in floors:
            if self.success_rate("rolling", height_m, T.as_dict(t)) < FAILS_BELOW:
                return T.as_dict(t)
        return None if terrain is None else dict(terrain)

    # ------------------------------------------------------------------ support
    def thin_support(
        self, name: str, height_m: float, terrain: Mapping | None = None
    ) -> list[tuple[float, int, int]]:
        """The rows a threshold at ``height_m`` rests on where not every seed succeeded:
        ``(step_height_m, n_success, n_trials)`` each (empty when all did).  Call after
        :meth:`value` succeeded."""
        return [r for _, r in self._thin(name, height_m, terrain)]

    def _thin(self, name: str, height_m: float, terrain):
        gait, col = THRESHOLD_GAIT[name]
        p = self.plan(terrain)
        out = []
        for t in dict.fromkeys((p.near, p.far)):
            xa, _, _ = self._rows(gait, col, t)
            if not len(xa) or height_m < xa.min() - 1e-9 or height_m > xa.max() + 1e-9:
                continue
            lo, hi = _bracket(xa, height_m)
            rows = self._by[t]
            rows = rows[rows["gait"] == gait]
            used = rows[rows["step_height_m"].between(lo - 1e-12, hi + 1e-12)]
            out += [
                (t, (float(r.step_height_m), int(r.n_success), int(r.n_trials)))
                for r in used.itertuples()
                if int(r.n_success) < int(r.n_trials)
            ]
        return out

    def thin_note(self, name: str, height_m: float, terrain: Mapping | None = None) -> str | None:
        """One line when a threshold rests on fewer than all seeds, else None."""
        thin = self._thin(name, height_m, terrain)
        if not thin:
            return None
        parts = ", ".join(
            f"{format_height(h, self.h_m)}{self._where(t)}: {k} of {n} seeds"
            for t, (h, k, n) in thin
        )
        return f"note: {name} rests on rows where not every seed succeeded ({parts})"


def _bracket(xa: np.ndarray, height_m: float) -> tuple[float, float]:
    """The table heights at or either side of ``height_m``."""
    tol = 1e-9
    return float(xa[xa <= height_m + tol].max()), float(xa[xa >= height_m - tol].min())
