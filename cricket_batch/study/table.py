"""The height-indexed threshold lookup table (the paper's T_wb and T_rb, made dense).

One row per gait and step height, built from sweep results. ``T_wb(H)`` is the whole-body
gait's energy at H (the trial total), ``T_rb(H)`` the rear-body gait's energy in its gait
phase (``energy_gait_j``). :class:`Thresholds` interpolates between rows monotonically
(PCHIP) and refuses to extrapolate outside the grid.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
from scipy.interpolate import PchipInterpolator

from .. import __version__
from ..io import atomic_write_text, read_parquet_meta, write_parquet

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
THRESHOLD_GAIT = {
    "T_wb": ("whole_body", "energy_mean_j"),
    "T_rb": ("rear_body", "energy_gait_mean_j"),
}


class TableError(ValueError):
    """A table (or the sweeps it is built from) is invalid for the purpose."""


class OutOfRange(ValueError):
    """A lookup height lies outside the table's grid."""


def load_sweep_rows(dirs: list[Path]) -> tuple[pd.DataFrame, str]:
    """Concatenate the ``trials.parquet`` of sweep folders; they must share a config hash."""
    frames, hashes = [], set()
    for d in dirs:
        f = Path(d) / "trials.parquet"
        if not f.is_file():
            raise TableError(f"no trials.parquet in sweep folder {d}")
        try:
            meta = read_parquet_meta(f)
            frames.append(pd.read_parquet(f))
        except Exception as exc:  # noqa: BLE001 - any unreadable file is bad input
            raise TableError(f"cannot read {f}: {exc}") from None
        hashes.add(meta.get("config_hash", ""))
    if len(hashes) != 1 or "" in hashes:
        raise TableError(f"sweeps come from different or unknown config hashes: {sorted(hashes)}")
    df = pd.concat(frames, ignore_index=True)
    df = df.drop_duplicates(subset="trial_id", keep="last")
    return df, hashes.pop()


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


def table_meta(config_hash: str, h_m: float) -> dict[str, str]:
    return {
        "schema_version": str(TABLE_SCHEMA_VERSION),
        "kind": TABLE_KIND,
        "config_hash": config_hash,
        "package_version": __version__,
        "track_height_m": repr(h_m),
    }


def write_table(path: Path, table: pd.DataFrame, config_hash: str, h_m: float) -> Path:
    path = Path(path)
    meta = table_meta(config_hash, h_m)
    check_table(table, meta)
    write_parquet(path, table, meta)
    atomic_write_text(path.with_suffix(".csv"), table.to_csv(index=False, float_format="%.6g"))
    return path


def check_table(table: pd.DataFrame, meta: dict[str, str], config_hash: str | None = None) -> None:
    """Validate a threshold table; raises :class:`TableError` naming the problem."""
    if meta.get("kind") != TABLE_KIND:
        raise TableError("not a threshold table (missing cricket.kind metadata)")
    if meta.get("schema_version") != str(TABLE_SCHEMA_VERSION):
        raise TableError(f"table schema version {meta.get('schema_version')} is not supported")
    if config_hash is not None and meta.get("config_hash") != config_hash:
        raise TableError(
            f"table is of config {meta.get('config_hash')}, not of this config ({config_hash})"
        )
    missing = set(TABLE_COLUMNS) - set(table.columns)
    if missing:
        raise TableError(f"table lacks columns {sorted(missing)}")
    key = table[["gait", "step_height_m"]]
    if key.duplicated().any():
        raise TableError("table has duplicate gait/height rows")
    if not key.equals(key.sort_values(["gait", "step_height_m"], ignore_index=True)):
        raise TableError("table rows are not sorted by gait and height")
    usable = table[table["usable"].astype(bool)]
    num = ["step_height_m", "energy_mean_j", "energy_gait_mean_j", "duration_mean_s"]
    if usable[num].isna().any().any() or table["step_height_m"].isna().any():
        raise TableError("table has NaN in usable rows")


def read_table(path: Path, config_hash: str | None = None) -> tuple[pd.DataFrame, dict]:
    path = Path(path)
    if not path.is_file():
        raise TableError(f"table file not found: {path}")
    try:
        meta = read_parquet_meta(path)
        table = pq.read_table(path).to_pandas()
    except Exception:  # noqa: BLE001
        raise TableError(f"{path} is not a Parquet table") from None
    check_table(table, meta, config_hash)
    return table, meta


@dataclass
class Thresholds:
    """Monotone (PCHIP) interpolation of T_wb and T_rb over the usable rows."""

    table: pd.DataFrame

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
        if height_m < x.min() - tol or height_m > x.max() + tol:
            raise OutOfRange(
                f"{name}: height {height_m:.4f} m is outside the table "
                f"({x.min():.4f}-{x.max():.4f} m)"
            )
        lo = xa[xa <= height_m + tol].max()
        hi = xa[xa >= height_m - tol].min()
        if not (oka[xa == lo].all() and oka[xa == hi].all()):
            raise OutOfRange(
                f"{name}: the {gait} gait never succeeded next to {height_m:.4f} m in the table"
            )
        if len(x) == 1:
            return float(y[0])
        return float(PchipInterpolator(x, y, extrapolate=False)(min(max(height_m, x[0]), x[-1])))

    def at(self, height_m: float) -> dict[str, float]:
        """Both thresholds at a height; a threshold the table cannot give is NaN."""
        out = {}
        for name in THRESHOLD_GAIT:
            try:
                out[name] = self.value(name, height_m)
            except OutOfRange:
                out[name] = math.nan
        return out
