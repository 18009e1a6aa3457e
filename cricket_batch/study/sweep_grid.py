"""A sweep's grid: step heights x gaits x seeds x the ``--set`` axes, from the command
line or the config's ``[sweep]`` section, checked before anything runs."""

from __future__ import annotations

from dataclasses import dataclass

from ..control.registry import GAITS, choices
from ..model.config import Config, height_label, parse_heights_for
from .executors import TrialSpec
from .row import trial_id

MAX_SEEDS = 100_000  # seeds 0 .. N-1 of one sweep
MAX_TRIALS = 100_000  # trials of one grid


class SweepInputError(ValueError):
    """Bad input to a sweep (grid, jobs, output folder): nothing has been written."""


@dataclass(frozen=True)
class Grid:
    heights_m: tuple[float, ...]
    gaits: tuple[str, ...]
    seeds: int
    axes: tuple = ()  # ((config key, (values...)), ...) from --set: crossed with the rest

    @property
    def size(self) -> int:
        n = 1
        for _, values in self.axes:
            n *= len(values)
        return len(self.heights_m) * len(self.gaits) * self.seeds * n

    def specs(self, config_hash: str, cfg: Config | None = None) -> list[TrialSpec]:
        """One spec per trial, named by :func:`row.identify` (its effective config: a
        value equal to the config's own gives the same trial id as no value).  Without
        axes, ``config_hash`` (the config's) names them; with axes ``cfg`` is needed."""
        from ..model.overrides import points

        pts = points(self.axes)
        if self.axes and cfg is None:
            raise ValueError("a grid with axes needs the config to name its trials")
        hashes = {p: effective_hash(cfg, p) if p else config_hash for p in pts}
        return [
            TrialSpec(trial_id(hashes[p], g, h, s), g, h, s, p)
            for g in self.gaits
            for p in pts
            for h in self.heights_m
            for s in range(self.seeds)
        ]

    def engines(self, cfg: Config) -> list[str]:
        """The engines the grid's trials run on (sorted)."""
        from ..model.overrides import apply_overrides, points

        return sorted({apply_overrides(cfg, p).sim.engine for p in points(self.axes)})

    def describe(self, h_m: float) -> dict:
        from ..model.overrides import describe

        return {
            "heights_m": list(self.heights_m),
            "height_labels": [height_label(h, h_m) for h in self.heights_m],
            "gaits": list(self.gaits),
            "seeds": self.seeds,
            "axes": describe(self.axes),
            "n_trials": self.size,
        }


def effective_hash(cfg: Config, point) -> str:
    """The config hash of ``cfg`` with a point of the axes applied."""
    from ..model.overrides import apply_overrides

    return apply_overrides(cfg, point).hash()


def _split(text: str) -> list[str]:
    return [p.strip() for p in text.split(",")]


def make_grid(
    cfg: Config,
    heights: str | None = None,
    gaits: str | None = None,
    seeds: int | None = None,
    check_available: bool = True,
    sets: list[str] | None = None,
) -> Grid:
    """The grid from the command line (``heights="1h,2h"`` or ``"0.5h:3.5h:0.25h"``,
    ``gaits="rolling,<a walking gait>"``, ``seeds=N`` for seeds 0..N-1), each falling back to
    the config's ``[sweep]`` section.  Duplicates are dropped (first one kept).

    With ``check_available``, a gait that is not implemented yet is bad input too.
    Raises :class:`SweepInputError` naming the problem."""
    sw = cfg.sweep
    if heights is not None:
        h_items, h_from = [heights], "--heights"
    else:
        h_items, h_from = list(sw.heights), "config [sweep] heights"
    hs: list[float] = []
    for item in h_items:
        try:
            hs.extend(parse_heights_for(cfg, str(item)))
        except ValueError as exc:
            raise SweepInputError(f"{h_from}: {exc}") from None
    hs = list(dict.fromkeys(hs))
    if not hs:
        raise SweepInputError(f"{h_from}: no step heights")

    if gaits is not None:
        g_items, g_from = _split(gaits), "--gaits"
    else:
        g_items, g_from = [g.strip() for g in sw.gaits], "config [sweep] gaits"
    gs = list(dict.fromkeys(g_items))
    if not gs or any(not g for g in gs):
        raise SweepInputError(f"{g_from}: empty gait name in '{','.join(g_items)}'")
    for g in gs:
        if g not in GAITS:
            raise SweepInputError(f"{g_from}: unknown gait '{g}' (choose {choices()})")
    if check_available:
        from ..control.base import GaitUnavailable
        from ..control.registry import make_controller

        for g in gs:
            try:
                make_controller(g, cfg, cfg.h_m)
            except GaitUnavailable as exc:
                raise SweepInputError(f"{g_from}: {exc}") from None

    n = sw.seeds if seeds is None else seeds
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise SweepInputError(f"seeds must be >= 1, got {n}")
    if n > MAX_SEEDS:
        raise SweepInputError(f"seeds must be at most {MAX_SEEDS}, got {n}")
    rest = f"{len(hs)} heights x {len(gs)} gaits x {n} seeds"
    axes = parse_axes(cfg, sets, len(hs) * len(gs) * int(n), rest)
    if check_available:  # a walking gait on a --set point's course of several steps
        from ..control.registry import REGISTRY
        from ..model.course import flight_refusal

        for g in (g for g in gs if REGISTRY[g].walking):
            if (why := flight_refusal(f"{g} gait", cfg, axes)) is not None:
                raise SweepInputError(f"--set: {why}")
    return Grid(tuple(hs), tuple(gs), int(n), axes)


def parse_axes(cfg: Config, sets: list[str] | None, times: int = 1, what: str = "") -> tuple:
    """The ``--set KEY=V1,V2`` axes, every combination validated through the config
    model (:class:`SweepInputError` naming the key otherwise).  The size of the cross
    product, times ``times`` (the rest of the grid, ``what``), is checked against
    :data:`MAX_TRIALS` first, before any combination is made."""
    from ..control.registry import check_gait_sections
    from ..model.config import ConfigError
    from ..model.overrides import check_combinations, parse_set

    try:
        axes = parse_set(cfg, sets)
        check_gait_sections(cfg, [k for k, _ in axes])
    except ConfigError as exc:
        raise SweepInputError(str(exc)) from None
    size = times
    for _, values in axes:
        size *= len(values)
    if size > MAX_TRIALS:
        extra = " x ".join([*([what] if what else []), *(f"{len(v)} {k}" for k, v in axes)])
        raise SweepInputError(
            f"the grid has {size} trials ({extra}; limit {MAX_TRIALS}): split it into "
            "several sweeps"
        )
    try:
        check_combinations(cfg, axes)
    except ConfigError as exc:
        raise SweepInputError(str(exc)) from None
    from ..control.criteria import criterion_entry
    from ..model.overrides import apply_overrides, points

    for p in points(axes):  # a name the criterion registry does not know
        try:
            criterion_entry(apply_overrides(cfg, p).transition.criterion)
        except ValueError as exc:
            raise SweepInputError(f"--set: {exc}" if p else str(exc)) from None
    return axes
