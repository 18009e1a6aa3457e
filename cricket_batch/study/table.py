"""The height-indexed threshold lookup table (the paper's T_wb and T_rb, made dense).

One row per gait and step height, built from sweep results.  Each registered walking gait
gives one threshold (``control/registry.py``): ``T_wb(H)`` is the whole-body gait's energy
at H (the trial total), ``T_rb(H)`` the rear-body gait's energy in its gait phase
(``energy_gait_j``). :class:`Thresholds` interpolates between rows monotonically
(PCHIP) and refuses to extrapolate outside the grid.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from scipy.interpolate import PchipInterpolator

from .._version import __version__
from ..control.registry import WALKING, walking_gaits
from ..io import atomic_write_text, read_parquet_meta, write_parquet
from .layout import TRIALS
from .row import SchemaError, read_rows

TABLE_SCHEMA_VERSION = 1
TABLE_COLUMNS = [
    "gait",
    "step_height_m",
    "step_height_h",
    "n_trials",
    "n_success",
    "success_rate",
    "energy_mean_j",
    "energy_std_j",
    "energy_gait_mean_j",
    "energy_gait_std_j",
    "duration_mean_s",
    "usable",
]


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


MAX_ENERGY_J = 1e9  # a gigajoule for one step: a table holding more is damaged or crafted


class TableError(ValueError):
    """A table (or the sweeps it is built from) is invalid for the purpose."""


class OutOfRange(ValueError):
    """A lookup height lies outside the table's grid."""


def load_sweep_rows(dirs: list[Path]) -> tuple[pd.DataFrame, str]:
    """Concatenate the ``trials.parquet`` of sweep folders; they must share a config hash."""
    frames, hashes = [], set()
    for d in dirs:
        f = Path(d) / TRIALS
        if not f.is_file():
            raise TableError(f"no trials.parquet in sweep folder {d}")
        try:
            meta = read_parquet_meta(f)
            frames.append(read_rows(f))
        except SchemaError as exc:
            raise TableError(str(exc)) from None
        except Exception as exc:  # noqa: BLE001 - any unreadable file is bad input
            raise TableError(f"cannot read {f}: {exc}") from None
        hashes.add(meta.get("config_hash", ""))
    if len(hashes) != 1 or "" in hashes:
        raise TableError(f"sweeps come from different or unknown config hashes: {sorted(hashes)}")
    df = pd.concat(frames, ignore_index=True)
    df = df.drop_duplicates(subset="trial_id", keep="last")
    return df, hashes.pop()


def _values(rows: pd.DataFrame, col: str) -> list:
    return sorted({v for v in rows[col].tolist() if v is not None and v == v}, key=repr)


def rows_config(rows: pd.DataFrame, cfg):
    """The one effective config the trial rows ran (``cfg`` with the swept keys' values
    the rows hold), or :class:`TableError` (one line) when they ran several: a threshold
    is of one robot, one engine and one terrain.  Rows of several engines or robots are
    refused; rows of several terrains (``world.*``) too, naming the key and its values
    (build one table per terrain)."""
    from ..model.config import ConfigError
    from ..model.overrides import apply_overrides

    swept = [c for c in rows.columns if "." in c]
    many = {c: _values(rows, c) for c in swept if len(_values(rows, c)) > 1}
    engines = _values(rows, "engine") if "engine" in rows else []
    if len(engines) > 1 or "sim.engine" in many:
        found = ", ".join(map(str, many.get("sim.engine", engines)))
        raise TableError(
            f"the sweeps hold trials of several engines ({found}): a threshold table is of "
            "one engine; build one table per engine"
        )
    if many:
        key = next(iter(many))
        vals = ", ".join(map(repr, many[key]))
        what = "terrains" if all(k.startswith("world.") for k in many) else "configs"
        raise TableError(
            f"the sweeps hold trials of several {what} ({key}: {vals}): a threshold is of one "
            f"robot on one terrain; build one table per value of {key}"
        )
    point = [(c, _values(rows, c)[0]) for c in swept if _values(rows, c)]
    try:
        eff = apply_overrides(cfg, point)
    except ConfigError as exc:
        raise TableError(str(exc)) from None
    hashes = _values(rows, "config_hash") if "config_hash" in rows else []
    if len(hashes) > 1:
        raise TableError(
            f"the sweeps hold trials of {len(hashes)} configs (config hashes "
            f"{', '.join(hashes[:3])}): a threshold is of one config; build one table each"
        )
    if hashes and hashes[0] not in (eff.hash(), eff.model_hash()):
        raise TableError(
            f"the trials are of config {hashes[0]}, not of this config "
            f"({eff.model_hash()}{' with ' + str(dict(point)) if point else ''})"
        )
    return eff


def build_table(rows: pd.DataFrame, h_m: float) -> pd.DataFrame:
    """Aggregate trial rows into one row per gait and step height."""
    need = {"gait", "step_height_m", "success", "energy_total_j", "duration_s"}
    missing = need - set(rows.columns)
    if missing:
        raise TableError(f"trial rows lack columns {sorted(missing)}")
    out = []
    rows = rows.copy()
    rows["h_key"] = rows["step_height_m"].round(6)
    if "energy_gait_j" not in rows:
        rows["energy_gait_j"] = rows["energy_total_j"]
    for (gait, hk), g in rows.groupby(["gait", "h_key"], sort=True):
        ok = g[g["success"].astype(bool)]
        n, k = len(g), len(ok)

        def stat(col, fn, ok=ok):
            return float(fn(ok[col])) if len(ok) else math.nan

        out.append(
            {
                "gait": gait,
                "step_height_m": float(hk),
                "step_height_h": float(hk / h_m),
                "n_trials": n,
                "n_success": k,
                "success_rate": k / n,
                "energy_mean_j": stat("energy_total_j", np.mean),
                "energy_std_j": stat("energy_total_j", lambda s: np.std(s, ddof=0)),
                "energy_gait_mean_j": stat("energy_gait_j", np.mean),
                "energy_gait_std_j": stat("energy_gait_j", lambda s: np.std(s, ddof=0)),
                "duration_mean_s": stat("duration_s", np.mean),
                "usable": k > 0,
            }
        )
    table = pd.DataFrame(out, columns=TABLE_COLUMNS)
    return table.sort_values(["gait", "step_height_m"], ignore_index=True)


TABLE_KIND = "threshold_table"  # the cricket.kind metadata of a table file


def is_table_file(path: Path) -> bool:
    """Is ``path`` a file this package wrote as a threshold table (by its metadata)?"""
    try:
        return read_parquet_meta(path).get("kind") == TABLE_KIND
    except Exception:  # noqa: BLE001 - unreadable or not Parquet: not a table
        return False


def table_meta(config_hash: str, h_m: float, cfg=None) -> dict[str, str]:
    """The table's metadata; with ``cfg`` (the config it was measured with) also the
    robot hash and the terrain, so it can be used on another terrain of the same robot."""
    meta = {
        "schema_version": str(TABLE_SCHEMA_VERSION),
        "kind": TABLE_KIND,
        "config_hash": config_hash,
        "package_version": __version__,
        "track_height_m": repr(h_m),
    }
    if cfg is not None:
        meta["robot_hash"] = cfg.robot_hash()
        meta["terrain"] = json.dumps(cfg.terrain(), sort_keys=True)
        meta["engine"] = cfg.sim.engine
    return meta


def _terrain_diff(meta: dict[str, str], cfg) -> str:
    try:
        theirs = json.loads(meta.get("terrain", "{}"))
    except ValueError:
        theirs = {}
    ours = cfg.terrain()
    return ", ".join(
        f"world.{k} {theirs.get(k)} -> {ours.get(k)}"
        for k in sorted(set(theirs) | set(ours))
        if theirs.get(k) != ours.get(k)
    )


def hash_mismatch(meta: dict[str, str], cfg) -> str:
    """One line saying, in words, how the config a table was measured with differs from
    ``cfg``, from what its metadata holds (the table's bytes stay what they were, so that
    the transition trials that use it keep their ids): the engine (the config under
    another engine gives the table's hash), else the terrain (same robot hash), else the
    robot, its motors, gaits or sim as a whole."""
    from ..engine import ENGINES

    cfg = as_measured(cfg)
    for engine in ENGINES:
        if engine == cfg.sim.engine:
            continue
        other = cfg.model_copy(update={"sim": cfg.sim.model_copy(update={"engine": engine})})
        if other.model_hash() == meta.get("config_hash"):
            return (
                f"the table was measured on {engine}, this config is {cfg.sim.engine}; "
                f"pass --engine {engine}"
            )
    if meta.get("robot_hash") == cfg.robot_hash():
        return f"the table was measured on another terrain ({_terrain_diff(meta, cfg)})"
    return (
        "the table was measured with another robot, motor, gait or sim setting than this "
        f"config (table config {meta.get('config_hash')}, this one {cfg.model_hash()})"
    )


def as_measured(cfg):
    """``cfg`` as a table is measured with: the decision criterion does not act on the
    walking and rolling trials a table is built from."""
    default = type(cfg.transition).model_fields["criterion"].default
    if cfg.transition.criterion == default:
        return cfg
    return cfg.model_copy(
        update={"transition": cfg.transition.model_copy(update={"criterion": default})}
    )


def terrain_note(meta: dict[str, str], cfg) -> str | None:
    """Can a table of ``meta`` be used with ``cfg``?  ``None``: it was measured with this
    very config.  A one-line note when it was measured on another terrain of the same
    robot (which keys differ, from what to what).  :class:`TableError` when the robot,
    its motors, its gaits or the sim differ."""
    if meta.get("config_hash") in (cfg.model_hash(), as_measured(cfg).model_hash()):
        return None
    cfg = as_measured(cfg)
    if meta.get("robot_hash") != cfg.robot_hash():
        raise TableError(hash_mismatch(meta, cfg))
    return f"table measured on another terrain of this robot ({_terrain_diff(meta, cfg)})"


def write_table(path: Path, table: pd.DataFrame, config_hash: str, h_m: float, cfg=None) -> Path:
    path = Path(path)
    meta = table_meta(config_hash, h_m, cfg)
    check_table(table, meta)
    write_parquet(path, table, meta)
    atomic_write_text(path.with_suffix(".csv"), table.to_csv(index=False, float_format="%.6g"))
    return path


def _row_name(table: pd.DataFrame, i: int) -> str:
    g, h = table["gait"].iloc[i], table["step_height_m"].iloc[i]
    try:
        return f"row {i} ({g} at {float(h):.4f} m)"
    except (TypeError, ValueError):
        return f"row {i} ({g})"


def _numeric(table: pd.DataFrame, col: str) -> np.ndarray:
    """The column as floats; a value that is not a number (a string, None in an integer
    column) is a :class:`TableError` naming the row."""
    values = table[col].to_numpy(dtype=object)
    out = np.empty(len(values), dtype=float)
    for i, v in enumerate(values):
        if isinstance(v, bool | np.bool_) or not isinstance(v, int | float | np.number):
            if v is None or (isinstance(v, float) and math.isnan(v)):
                out[i] = math.nan
                continue
            raise TableError(f"table {_row_name(table, i)}: {col} is {v!r}, not a number")
        out[i] = float(v)
    return out


def check_table(table: pd.DataFrame, meta: dict[str, str], config_hash: str | None = None) -> None:
    """Validate a threshold table, whoever wrote it; raises :class:`TableError` with one
    line naming the problem (the row, the column and the value).

    Every row: a gait name, a finite positive step height (in m and, matching it, in h),
    ``1 <= n_trials``, ``0 <= n_success <= n_trials`` (whole numbers),
    ``success_rate = n_success / n_trials`` and ``usable = n_success > 0``.  A usable row
    also has finite, non-negative energies and spreads and a finite positive duration
    (a row where the gait never succeeded may hold NaN there)."""
    if meta.get("kind") != TABLE_KIND:
        raise TableError("not a threshold table (missing cricket.kind metadata)")
    if meta.get("schema_version") != str(TABLE_SCHEMA_VERSION):
        raise TableError(f"table schema version {meta.get('schema_version')} is not supported")
    if config_hash is not None and meta.get("config_hash") != config_hash:
        raise TableError(
            f"table is of config {meta.get('config_hash')}, not of this config ({config_hash})"
        )
    try:
        h_m = float(meta.get("track_height_m", "nan"))
    except ValueError:
        h_m = math.nan
    if not (math.isfinite(h_m) and h_m > 0):
        raise TableError(
            f"table metadata track_height_m is {meta.get('track_height_m')!r}, "
            "not a positive number"
        )
    missing = set(TABLE_COLUMNS) - set(table.columns)
    if missing:
        raise TableError(f"table lacks columns {sorted(missing)}")
    if len(table) == 0:
        raise TableError("table has no rows")
    table = table.reset_index(drop=True)
    _check_gaits(table)
    num = {c: _numeric(table, c) for c in TABLE_COLUMNS if c not in ("gait", "usable")}
    usable = table["usable"].to_numpy(dtype=object)
    for i, u in enumerate(usable):
        if not isinstance(u, bool | np.bool_):
            raise TableError(f"table {_row_name(table, i)}: usable is {u!r}, not true/false")

    def bad(i: int, col: str, rule: str) -> TableError:
        return TableError(f"table {_row_name(table, i)}: {col} is {num[col][i]:g}, {rule}")

    for i in range(len(table)):
        hm, hh = num["step_height_m"][i], num["step_height_h"][i]
        if not (math.isfinite(hm) and hm > 0):
            raise TableError(
                f"table row {i} ({table['gait'].iloc[i]}): step_height_m is {hm:g}, "
                "must be finite and > 0"
            )
        if not (math.isfinite(hh) and math.isclose(hh, hm / h_m, rel_tol=1e-6, abs_tol=1e-9)):
            raise bad(i, "step_height_h", f"not step_height_m / h = {hm / h_m:.6g}")
        n, k = num["n_trials"][i], num["n_success"][i]
        if not (math.isfinite(n) and n >= 1 and n == round(n)):
            raise bad(i, "n_trials", "must be a whole number >= 1")
        if not (math.isfinite(k) and 0 <= k <= n and k == round(k)):
            raise bad(i, "n_success", f"must be a whole number in 0..n_trials ({n:g})")
        rate = num["success_rate"][i]
        if not (math.isfinite(rate) and math.isclose(rate, k / n, rel_tol=1e-9, abs_tol=1e-12)):
            raise bad(i, "success_rate", f"not n_success / n_trials = {k / n:.6g}")
        if bool(usable[i]) != (k > 0):
            raise TableError(
                f"table {_row_name(table, i)}: usable is {bool(usable[i])} but n_success is "
                f"{k:g} (usable means n_success > 0)"
            )
        if not usable[i]:
            continue
        for col in ("energy_mean_j", "energy_gait_mean_j", "energy_std_j", "energy_gait_std_j"):
            if not (math.isfinite(num[col][i]) and 0 <= num[col][i] <= MAX_ENERGY_J):
                raise bad(i, col, f"must be finite and within 0-{MAX_ENERGY_J:g} J")
        _check_threshold(table["gait"].iloc[i], num, i, bad)
        if not (math.isfinite(num["duration_mean_s"][i]) and num["duration_mean_s"][i] > 0):
            raise bad(i, "duration_mean_s", "must be finite and > 0")
    key = pd.DataFrame({"gait": table["gait"], "step_height_m": num["step_height_m"]})
    if key.duplicated().any():
        raise TableError("table has duplicate gait/height rows")
    if not key.equals(key.sort_values(["gait", "step_height_m"], ignore_index=True)):
        raise TableError("table rows are not sorted by gait and height")


def _check_gaits(table: pd.DataFrame) -> None:
    """Every row's gait is a registered gait's name."""
    from ..control.registry import GAITS

    for i, g in enumerate(table["gait"].to_numpy(dtype=object)):
        if not isinstance(g, str) or not g.strip():
            raise TableError(f"table row {i}: gait is {g!r}, not a gait name")
        if g not in GAITS:
            raise TableError(f"table row {i}: unknown gait {g!r} (known: {', '.join(GAITS)})")


def _check_threshold(gait: str, num: dict, i: int, bad) -> None:
    """A usable row of a threshold's gait holds a threshold > 0 (0 J switches at once)."""
    for g, col in THRESHOLD_GAIT.values():
        if gait == g and not num[col][i] > 0:
            raise bad(i, col, "must be > 0 (a threshold of a gait that climbed)")


def read_table(path: Path, config_hash: str | None = None) -> tuple[pd.DataFrame, dict]:
    path = Path(path)
    try:
        is_file, is_dir = path.is_file(), path.is_dir()
    except OSError as exc:
        raise TableError(f"table file {path}: {exc.strerror or exc}") from None
    if is_dir:
        raise TableError(f"table {path} is a folder, not a table file")
    if not is_file:
        raise TableError(f"table file not found: {path}")
    try:
        meta = read_parquet_meta(path)
        table = pq.read_table(path).to_pandas()
    except Exception:  # noqa: BLE001
        raise TableError(f"{path} is not a Parquet table") from None
    check_table(table, meta, config_hash)
    return table, meta


def format_height(height_m: float, h_m: float | None) -> str:
    """``0.2100 m (3.5h)``: metres, and multiples of h when h is known."""
    if h_m is None or not (math.isfinite(h_m) and h_m > 0):
        return f"{height_m:.4f} m"
    return f"{height_m:.4f} m ({height_m / h_m:.4g}h)"


def _span(lo: float, hi: float, h_m: float | None) -> str:
    if h_m is None or not (math.isfinite(h_m) and h_m > 0):
        return f"{lo:.4f}-{hi:.4f} m"
    return f"{lo:.4f}-{hi:.4f} m, {lo / h_m:.4g}h-{hi / h_m:.4g}h"


def built_table_notes(table: pd.DataFrame) -> list[str]:
    """What a freshly built table cannot do, one line each (empty when it can give both
    thresholds somewhere): a walking gait with no rows, or with no successful row."""
    notes = []
    for name, (gait, _) in THRESHOLD_GAIT.items():
        rows = table[table["gait"] == gait]
        if rows.empty:
            notes.append(
                f"the table has no {gait} rows, so it gives no {name}: `lookup` and "
                f"`run-transition` will refuse it (sweep with --gaits "
                f"rolling,{','.join(WALKING)} and build the table again)"
            )
        elif not rows["usable"].astype(bool).any():
            notes.append(
                f"the {gait} gait never succeeded in these sweeps, so the table gives no "
                f"{name}: `lookup` and `run-transition` will refuse it"
            )
    return notes


@dataclass
class Thresholds:
    """Shape-preserving (PCHIP) interpolation of T_wb and T_rb, each over its own gait's
    usable rows.  ``h_m`` (the track height, when known) lets messages give heights in h
    too."""

    table: pd.DataFrame
    h_m: float | None = None

    def _rows(self, name: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        gait, col = THRESHOLD_GAIT[name]
        rows = self.table[self.table["gait"] == gait]
        return (
            rows["step_height_m"].to_numpy(float),
            rows[col].to_numpy(float),
            rows["usable"].to_numpy(bool),
        )

    def _curve(self, name: str):
        x, y, ok = self._rows(name)
        return x[ok], y[ok]

    def range_m(self, name: str) -> tuple[float, float] | None:
        x, _ = self._curve(name)
        return (float(x.min()), float(x.max())) if len(x) else None

    def value(self, name: str, height_m: float) -> float:
        """The threshold at a height.  Only between usable rows: a height at, or bracketed
        by, a row where the gait never succeeded has no threshold (:class:`OutOfRange`)."""
        gait = THRESHOLD_GAIT[name][0]
        xa, _, oka = self._rows(name)
        x, y = self._curve(name)
        if len(x) == 0:
            raise OutOfRange(f"{name}: the table has no usable {gait} rows")
        tol = 1e-9
        if not math.isfinite(height_m):
            raise OutOfRange(f"{name}: height {height_m} m is not a finite number")
        if height_m < x.min() - tol or height_m > x.max() + tol:
            raise OutOfRange(
                f"{name}: {format_height(height_m, self.h_m)} is outside the table "
                f"({_span(float(x.min()), float(x.max()), self.h_m)}); extend it with "
                f"`cricket sweep --gaits {gait} --heights ...` and `cricket build-table` "
                "(--sweep once for each sweep folder)"
            )
        lo, hi = self._bracket(name, height_m)
        if not (oka[xa == lo].all() and oka[xa == hi].all()):
            raise OutOfRange(
                f"{name}: the {gait} gait never succeeded next to "
                f"{format_height(height_m, self.h_m)} in the table"
            )
        if len(x) == 1:
            return float(y[0])
        return float(PchipInterpolator(x, y, extrapolate=False)(min(max(height_m, x[0]), x[-1])))

    def _bracket(self, name: str, height_m: float) -> tuple[float, float]:
        """The table heights at or either side of ``height_m`` (for this threshold)."""
        xa, _, _ = self._rows(name)
        tol = 1e-9
        return float(xa[xa <= height_m + tol].max()), float(xa[xa >= height_m - tol].min())

    def thin_support(self, name: str, height_m: float) -> list[tuple[float, int, int]]:
        """The rows a threshold at ``height_m`` rests on where not every seed succeeded:
        ``(step_height_m, n_success, n_trials)`` each (empty when all did).  Call after
        :meth:`value` succeeded."""
        gait = THRESHOLD_GAIT[name][0]
        rows = self.table[self.table["gait"] == gait]
        lo, hi = self._bracket(name, height_m)
        used = rows[rows["step_height_m"].between(lo - 1e-12, hi + 1e-12)]
        return [
            (float(r.step_height_m), int(r.n_success), int(r.n_trials))
            for r in used.itertuples()
            if int(r.n_success) < int(r.n_trials)
        ]

    def thin_note(self, name: str, height_m: float) -> str | None:
        """One line when a threshold rests on fewer than all seeds, else None."""
        thin = self.thin_support(name, height_m)
        if not thin:
            return None
        parts = ", ".join(f"{format_height(h, self.h_m)}: {k} of {n} seeds" for h, k, n in thin)
        return f"note: {name} rests on rows where not every seed succeeded ({parts})"

    def each(self, height_m: float) -> dict[str, float | str]:
        """Each threshold at a height, apart: its value, or (where the table cannot give
        it) the one-line reason as a string."""
        out: dict[str, float | str] = {}
        for name in THRESHOLD_GAIT:
            try:
                out[name] = self.value(name, height_m)
            except OutOfRange as exc:
                out[name] = str(exc)
        return out

    def at(self, height_m: float) -> dict[str, float]:
        """Both thresholds at a height; a threshold the table cannot give is NaN."""
        out = {}
        for name in THRESHOLD_GAIT:
            try:
                out[name] = self.value(name, height_m)
            except OutOfRange:
                out[name] = math.nan
        return out
