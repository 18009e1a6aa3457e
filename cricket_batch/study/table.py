"""The threshold lookup table (the paper's T_wb and T_rb, made dense in height and terrain).

One row per gait, step height and terrain, built from sweep results.  Each registered
walking gait gives one threshold (``control/registry.py``): ``T_wb(H)`` is the whole-body
gait's energy at H (the trial total), ``T_rb(H)`` the rear-body gait's energy in its gait
phase (``energy_gait_j``).  A terrain is the pair of effective friction coefficients
(``ground_friction``, ``step_friction``) its rows ran on.  :class:`Thresholds`
(:mod:`study.thresholds`) interpolates between rows monotonically (PCHIP) in height,
linearly across terrain, and refuses to extrapolate.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq

from .._version import __version__
from ..control.registry import WALKING
from ..io import atomic_write_text, read_parquet_meta, write_parquet
from . import terrain as T
from .layout import TRIALS
from .row import SchemaError, read_rows
from .thresholds import (  # noqa: F401 - the lookup's names, where they always were
    NOMINAL_ATTR,
    THRESHOLD_GAIT,
    OutOfRange,
    Thresholds,
    _span,
    format_height,
)

TABLE_SCHEMA_VERSION = 2  # 2: the terrain columns; 1 (one terrain, in the metadata) still reads
TABLE_COLUMNS = [
    "gait",
    "step_height_m",
    "step_height_h",
    "ground_friction",
    "step_friction",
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
TABLE_COLUMNS_V1 = [c for c in TABLE_COLUMNS if c not in T.TERRAIN_KEYS]
TABLE_KEY = ["gait", *T.TERRAIN_KEYS, "step_height_m"]  # a row's identity, the sort order


MAX_ENERGY_J = 1e9  # a gigajoule for one step: a table holding more is damaged or crafted


class TableError(ValueError):
    """A table (or the sweeps it is built from) is invalid for the purpose."""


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
    """The config of the table the trial rows make, or :class:`TableError` (one line) when
    they ran several robots, engines or configs: a threshold is of one robot and one
    engine.  Of the swept keys only the terrain keys (``world.ground_friction``,
    ``world.step_friction``) may hold several values; each terrain's rows must be of
    ``cfg`` with that terrain's values.  Rows of one terrain give ``cfg`` with the swept
    keys' values (that terrain's config); rows of several give ``cfg`` with the other
    swept keys' values, on ``cfg``'s own terrain (the table's nominal terrain)."""
    swept = [c for c in rows.columns if "." in c]
    many = {c: _values(rows, c) for c in swept if len(_values(rows, c)) > 1}
    engines = _values(rows, "engine") if "engine" in rows else []
    if len(engines) > 1 or "sim.engine" in many:
        found = ", ".join(map(str, many.get("sim.engine", engines)))
        raise TableError(
            f"the sweeps hold trials of several engines ({found}): a threshold table is of "
            "one engine; build one table per engine"
        )
    other = {k: v for k, v in many.items() if k not in T.SWEPT}
    if other:
        key = next(iter(other))
        vals = ", ".join(map(repr, other[key]))
        what = "terrains" if all(k.startswith("world.") for k in other) else "configs"
        raise TableError(
            f"the sweeps hold trials of several {what} ({key}: {vals}): a threshold is of one "
            f"robot and one config apart from {' and '.join(T.SWEPT)}; build one table per "
            f"value of {key}"
        )
    terr = [c for c in T.SWEPT if c in rows and len(_terrain_values(rows, c)) > 1]
    if not terr:
        point = [(c, _values(rows, c)[0]) for c in swept if _values(rows, c)]
        return _check_hashes(rows, _apply(cfg, point), point)
    point = [(c, _values(rows, c)[0]) for c in swept if _values(rows, c) and c not in T.SWEPT]
    fixed = [
        (c, _values(rows, c)[0])
        for c in T.SWEPT
        if c not in terr and c in rows and _values(rows, c)
    ]
    keyed = rows[terr].astype(object).where(rows[terr].notna(), None)
    keys = [tuple(r) for r in keyed.itertuples(index=False, name=None)]
    for vals in dict.fromkeys(keys):
        here = [(c, v) for c, v in zip(terr, vals, strict=True) if v is not None]
        group = rows[[k == vals for k in keys]]
        _check_hashes(group, _apply(cfg, point + fixed + here), point + fixed + here)
    return _apply(cfg, point)


def _terrain_values(rows: pd.DataFrame, col: str) -> list:
    """A terrain column's values, "the config's own" (None, NaN) being one of them."""
    vals = _values(rows, col)
    return vals + [None] if rows[col].isna().any() else vals


def _apply(cfg, point):
    from ..model.config import ConfigError
    from ..model.overrides import apply_overrides

    try:
        return apply_overrides(cfg, point)
    except ConfigError as exc:
        raise TableError(str(exc)) from None


def _check_hashes(rows: pd.DataFrame, eff, point):
    """``eff`` when the rows' config hashes are its own, else :class:`TableError`."""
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


def build_table(rows: pd.DataFrame, h_m: float, cfg=None) -> pd.DataFrame:
    """Aggregate trial rows into one row per gait, step height and terrain.  A row's
    terrain is its swept ``world.ground_friction`` / ``world.step_friction`` where it has
    them, else ``cfg``'s (:func:`terrain.row_terrains`; NaN without ``cfg``, which
    :func:`write_table` fills from its config)."""
    need = {"gait", "step_height_m", "success", "energy_total_j", "duration_s"}
    missing = need - set(rows.columns)
    if missing:
        raise TableError(f"trial rows lack columns {sorted(missing)}")
    out = []
    rows = rows.copy()
    rows["h_key"] = rows["step_height_m"].round(6)
    terr = T.row_terrains(rows, None if cfg is None else cfg.terrain())
    for k in T.TERRAIN_KEYS:
        rows[f"_{k}"] = terr[k].round(9)
    if "energy_gait_j" not in rows:
        rows["energy_gait_j"] = rows["energy_total_j"]
    keys = ["gait", *(f"_{k}" for k in T.TERRAIN_KEYS), "h_key"]
    for (gait, gf, sf, hk), g in rows.groupby(keys, sort=True, dropna=False):
        ok = g[g["success"].astype(bool)]
        n, k = len(g), len(ok)

        def stat(col, fn, ok=ok):
            return float(fn(ok[col])) if len(ok) else math.nan

        out.append(
            {
                "gait": gait,
                "step_height_m": float(hk),
                "step_height_h": float(hk / h_m),
                "ground_friction": float(gf),
                "step_friction": float(sf),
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
    return table.sort_values(TABLE_KEY, ignore_index=True)


def table_terrains(table: pd.DataFrame) -> list[dict[str, float]]:
    """The table's terrains, in order (one ``{ground_friction, step_friction}`` each)."""
    if any(k not in table for k in T.TERRAIN_KEYS):
        return []
    pairs = table[list(T.TERRAIN_KEYS)].astype(float).drop_duplicates()
    return [T.as_dict(t) for t in sorted(pairs.itertuples(index=False, name=None))]


def with_terrain(table: pd.DataFrame, meta: dict[str, str]) -> pd.DataFrame:
    """A table of schema 1 (no terrain columns) with them, as one terrain: the one of its
    metadata (NaN when the metadata names none).  Other tables unchanged."""
    if all(k in table for k in T.TERRAIN_KEYS):
        return table
    world = T.nominal_world(meta)
    g, s = T.effective(world) if world is not None else (math.nan, math.nan)
    table = table.copy()
    at = table.columns.get_loc("step_height_h") + 1 if "step_height_h" in table else 0
    for i, (k, v) in enumerate(zip(T.TERRAIN_KEYS, (g, s), strict=True)):
        if k not in table:
            table.insert(min(at + i, len(table.columns)), k, float(v))
    return table


TABLE_KIND = "threshold_table"  # the cricket.kind metadata of a table file


def is_table_file(path: Path) -> bool:
    """Is ``path`` a file this package wrote as a threshold table (by its metadata)?"""
    try:
        return read_parquet_meta(path).get("kind") == TABLE_KIND
    except Exception:  # noqa: BLE001 - unreadable or not Parquet: not a table
        return False


def table_meta(config_hash: str, h_m: float, cfg=None, table=None) -> dict[str, str]:
    """The table's metadata; with ``cfg`` (the config it was measured with) also the
    robot hash and the terrain (its nominal one), so it can be used on another terrain of
    the same robot; with ``table`` the terrains its rows were measured on."""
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
    if table is not None and table_terrains(table):
        meta["terrains"] = json.dumps(table_terrains(table))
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


def terrain_note(meta: dict[str, str], cfg) -> str | None:
    """Can a table of ``meta`` be used with ``cfg``?  ``None``: it was measured with this
    very config.  A one-line note when it was measured on another terrain of the same
    robot (which keys differ, from what to what; and whether the table holds rows of
    ``cfg``'s terrain too).  :class:`TableError` when the robot, its motors, its gaits or
    the sim differ."""
    if meta.get("config_hash") == cfg.model_hash():
        return None
    if meta.get("robot_hash") != cfg.robot_hash():
        raise TableError(hash_mismatch(meta, cfg))
    note = f"table measured on another terrain of this robot ({_terrain_diff(meta, cfg)})"
    try:
        held = [(t["ground_friction"], t["step_friction"]) for t in json.loads(meta["terrains"])]
    except (KeyError, TypeError, ValueError):
        held = []
    ours = T.effective(cfg.terrain())
    if len(held) > 1 and any(T.same(a, ours[0]) and T.same(b, ours[1]) for a, b in held):
        note += f"; it holds {T.short(ours)} (ground/step) among its {len(held)} terrains"
    return note


def write_table(path: Path, table: pd.DataFrame, config_hash: str, h_m: float, cfg=None) -> Path:
    """Check and write the table (Parquet with metadata, a CSV beside).  Terrain values
    the table does not know (NaN: built without a config) are ``cfg``'s."""
    path = Path(path)
    if cfg is not None and all(k in table for k in T.TERRAIN_KEYS):
        table = table.copy()
        filled = T.fill(table[list(T.TERRAIN_KEYS)].astype(float), cfg.terrain())
        table[list(T.TERRAIN_KEYS)] = filled
        table = table.sort_values(TABLE_KEY, ignore_index=True)
    meta = table_meta(config_hash, h_m, cfg, table)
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
    version = meta.get("schema_version")
    if version not in ("1", str(TABLE_SCHEMA_VERSION)):
        raise TableError(f"table schema version {version} is not supported")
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
    missing = set(TABLE_COLUMNS if version != "1" else TABLE_COLUMNS_V1) - set(table.columns)
    if missing:
        raise TableError(f"table lacks columns {sorted(missing)}")
    table = with_terrain(table, meta)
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
    _check_terrain(table, num)
    key = pd.DataFrame({c: table["gait"] if c == "gait" else num[c] for c in TABLE_KEY})
    if key.duplicated().any():
        raise TableError("table has duplicate gait/terrain/height rows")
    if not key.equals(key.sort_values(TABLE_KEY, ignore_index=True)):
        raise TableError("table rows are not sorted by gait, terrain and height")


def _check_terrain(table: pd.DataFrame, num: dict) -> None:
    """Each terrain column holds finite friction coefficients > 0, or is NaN throughout
    (a table of one terrain the metadata does not name)."""
    for col in T.TERRAIN_KEYS:
        v = num[col]
        if np.isnan(v).all():
            continue
        for i in range(len(v)):
            if not (math.isfinite(v[i]) and v[i] > 0):
                raise TableError(
                    f"table {_row_name(table, i)}: {col} is {v[i]:g}, must be a friction "
                    "coefficient > 0 (finite)"
                )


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
    """The checked table and its metadata.  A table of schema 1 gains the terrain columns
    (its one terrain, from the metadata); ``table.attrs`` holds the ``[world]`` of its
    config (the nominal terrain :class:`Thresholds` looks up at by default)."""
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
    table = with_terrain(table, meta)
    table.attrs[NOMINAL_ATTR] = T.nominal_world(meta)
    return table, meta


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
