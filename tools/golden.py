"""Bit-identity check for refactors and speed work: run a fixed grid of trials through the
CLI, fingerprint every row (less its id and hash columns) and every series, and write or
compare a JSON of fingerprints.

    python tools/golden.py record  --out /tmp/golden --json tools/golden_ref.json
    python tools/golden.py compare --out /tmp/golden2 --json tools/golden_ref.json

``--quick`` runs a smaller grid (1h, 3.5h; seed 0-1) and compares its rolling and gait
trials only (its table, and so its transitions, come from that smaller grid).  Both
engines, rolling, both walking gaits and the transition (against a table built from the
same grid).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import subprocess
import sys
from pathlib import Path

import pandas as pd

# columns that name a trial or its config, not what it measured (and, in a transition
# study's rows, the ids of the trials each mode alone ran as: baseline_trial_id, ...)
IDENTITY = {"trial_id", "config_hash", "robot_hash", "model_hash", "package_version"}
# columns added since the reference was recorded (new measurements, not changed ones)
ADDED = {
    "friction_estimate",
    "friction_estimate_time_s",
    "stall_time_s",
    "stall_energy_j",
    "baseline_stall_energy_j",
    "decision_ground_friction",
}
IDENTITY |= ADDED
ID_SUFFIX = "_trial_id"


def _cli(*args: str) -> None:
    quiet = ["--quiet"] if args[0] == "sweep" else []
    cmd = [sys.executable, "-m", "cricket_batch.cli", *args, *quiet]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode not in (0, 1):
        sys.exit(f"{' '.join(cmd)}: rc {r.returncode}\n{r.stderr[-2000:]}")


def _fingerprint_row(row: pd.Series) -> str:
    items = sorted(
        (k, repr(v)) for k, v in row.items() if k not in IDENTITY and not k.endswith(ID_SUFFIX)
    )
    return hashlib.sha256(repr(items).encode()).hexdigest()[:16]


def _fingerprint_series(path: Path) -> str:
    df = pd.read_parquet(path).drop(columns=["trial_id"], errors="ignore")
    h = hashlib.sha256(repr(list(df.columns)).encode())
    for c in df.columns:
        h.update(pd.util.hash_pandas_object(df[c], index=False).values.tobytes())
    return h.hexdigest()[:16]


def _number(v) -> float | None:
    return None if pd.isna(v) else float(v)


def collect(out: Path, engine: str, heights: str, seeds: int, toml: str = "") -> dict[str, dict]:
    out.mkdir(parents=True, exist_ok=True)
    cfg = out / f"{engine}.toml"
    cfg.write_text(f'extends = "cricket:default"\n{toml}[sim]\nengine = "{engine}"\n')
    sweep = out / f"{engine}_sweep"
    gaits = "rolling,whole_body,rear_body"
    c = ("--config", str(cfg))
    _cli(
        "sweep",
        "--heights",
        heights,
        "--gaits",
        gaits,
        "--seeds",
        str(seeds),
        *c,
        "--out",
        str(sweep),
    )
    _cli("build-table", "--sweep", str(sweep), *c, "--out", str(out / f"{engine}_table.parquet"))
    trans = out / f"{engine}_transition"
    _cli(
        "run-transition",
        "--table",
        str(out / f"{engine}_table.parquet"),
        "--heights",
        heights,
        "--seeds",
        str(seeds),
        *c,
        "--out",
        str(trans),
    )
    found: dict[str, dict] = {}
    for folder in (sweep, trans):
        table = pd.read_parquet(folder / "trials.parquet")
        for _, row in table.iterrows():
            key = f"{engine}|{row['gait']}|{row['step_height_h']:g}h|s{row['seed']}"
            if key in found:
                continue
            series = folder / "series" / f"{row['trial_id']}.parquet"
            found[key] = {
                "row": _fingerprint_row(row),
                "series": _fingerprint_series(series) if series.exists() else None,
                "energy_total_j": _number(row.get("energy_total_j")),
                "success": bool(row["success"]) if not pd.isna(row.get("success")) else None,
            }
    return found


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["record", "compare"])
    ap.add_argument("--out", type=Path, required=True)
    ap.add_argument("--json", type=Path, required=True)
    ap.add_argument("--engines", default="pybullet,mujoco")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="SECTION.KEY=VALUE",
        help="a config value for the trials (TOML), e.g. mujoco.physics_substeps=1: compare "
        "new code at an old default against a reference recorded before it changed",
    )
    a = ap.parse_args()
    toml = ""
    for item in a.set:
        key, _, value = item.partition("=")
        section, _, name = key.partition(".")
        toml += f"[{section}]\n{name} = {value}\n"
    heights, seeds = ("1h,3.5h", 2) if a.quick else ("1h,2h,3h,3.5h,4h", 3)
    found: dict[str, dict] = {}
    for engine in a.engines.split(","):
        found.update(collect(a.out, engine, heights, seeds, toml))
    if a.mode == "record":
        a.json.write_text(json.dumps(found, indent=1, sort_keys=True) + "\n")
        print(f"recorded {len(found)} trials into {a.json}")
        return
    ref = json.loads(a.json.read_text())
    bad = []
    if a.quick:  # its table comes from a smaller grid: the transitions cannot match
        found = {k: v for k, v in found.items() if "|transition|" not in k}
    for k, v in sorted(found.items()):
        r = ref.get(k)
        if r is None:
            bad.append(f"{k}: not in the reference")
        elif (r["row"], r["series"]) != (v["row"], v["series"]):
            what = [n for n in ("row", "series") if r[n] != v[n]]
            moved = f"energy {r['energy_total_j']} -> {v['energy_total_j']}"
            bad.append(f"{k}: {'+'.join(what)} differ ({moved})")
    print(f"{len(found) - len(bad)} of {len(found)} trials bit-identical")
    for b in bad:
        print("  " + b)
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
