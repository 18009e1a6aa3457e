"""The result row of a trial: every column of ``trials.parquet`` with its unit and meaning.

:class:`TrialRow` is the one place a row is built (by the trial, and by the executors for a
trial that errored or crashed); ``docs/COLUMNS.md`` is generated from this module
(``make columns``) and a test keeps it current.

Adding a column:
- a measurement of every trial: a field of :class:`TrialRow` (``col(unit, meaning)``),
  set where the trial builds its row (``study/trial.py``);
- a controller's own column (its ``summary()``): one line in :data:`SUMMARY_COLUMNS`;
- a column of the transition runs' table: one line in :data:`TRANSITION_COLUMNS`.
Then ``make columns``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import re
from dataclasses import dataclass, field

SCHEMA_VERSION = 1

# ---------------------------------------------------------------- failure markers
CRASHED = "crashed"  # the trial killed its worker process
ERROR_PREFIX = "error: "  # the trial raised: "error: <ExcType>: <message>"


def error_reason(exc: BaseException) -> str:
    """The failure reason of a trial that raised ``exc``."""
    msg = re.sub(r"\s+", " ", str(exc)).strip()
    if len(msg) > 300:
        msg = msg[:297] + "..."
    name = type(exc).__name__
    return f"{ERROR_PREFIX}{name}: {msg}" if msg else f"{ERROR_PREFIX}{name}"


def is_error(reason) -> bool:
    """The trial raised (a bug or a bad input, not a physical failure)."""
    return isinstance(reason, str) and reason.startswith(ERROR_PREFIX)


def is_broken(reason) -> bool:
    """Errored or crashed (as opposed to a physical failure such as ``stuck``)."""
    return reason == CRASHED or is_error(reason)


# ---------------------------------------------------------------- the row
def col(unit: str, meaning: str, default=dataclasses.MISSING, label: str | None = None):
    """A column: its unit ('-' for none) and meaning, kept as field metadata (``label``:
    how COLUMNS.md names a field that spreads into several columns)."""
    return field(default=default, metadata={"unit": unit, "meaning": meaning, "label": label})


def trial_id(config_hash: str, gait: str, step_height_m: float, seed: int) -> str:
    """The id key of a trial of effective config hash ``config_hash`` (use
    :func:`identify`, which computes that hash).  A gait with a revision
    (``control.registry.revision``) adds it to the key."""
    from ..control.registry import revision

    key = f"{config_hash}|{gait}|{step_height_m:.6f}|{seed}"
    rev = revision(gait)
    if rev is not None:
        key += f"|rev{rev}"
    return hashlib.sha1(key.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Identity:
    """Who a trial is: its effective config (``--set`` overrides applied), that config's
    hash (:meth:`Config.hash`: the physics config, the bytes of every file it reads, the
    threshold table's bytes) and its id."""

    cfg: object  # the effective Config
    config_hash: str
    trial_id: str


def identify(cfg, gait: str, step_height_m: float, seed: int, overrides=()) -> Identity:
    """The one function that names a trial: from its effective config (``cfg`` with the
    ``overrides`` applied, validated), the files that config reads and the revision of
    the code that acts (the gait's).  A value equal to the config's own is no change:
    the same trial as one run without it."""
    from ..model.overrides import apply_overrides

    eff = apply_overrides(cfg, tuple(overrides))
    chash = eff.hash()
    return Identity(eff, chash, trial_id(chash, gait, step_height_m, seed))


_MEASURED = None  # a measurement a trial that errored or crashed does not have


@dataclass(kw_only=True)
class TrialRow:
    """One row of ``trials.parquet``.  A measurement left ``None`` is absent from the row
    (NaN in the assembled table): the row of a trial that errored or crashed."""

    trial_id: str = col(
        "-",
        "the trial's id: sha1 of its effective config hash (--set applied), gait, height, "
        "seed (walking and transition trials: the gaits' revision)",
    )
    gait: str = col("-", "a registered gait (control/registry.py) or transition")
    step_height_m: float = col("m", "height of the step (of each riser, a course of several)")
    step_height_h: float = col("h", "height of the step in track heights h (robot.track_height_m)")
    step_label: str = col("-", "the height as the grid writes it: 2h, 2.25h, or metres")
    seed: int = col("-", "0: nominal; others draw friction, payload and start offset ([seeds])")
    success: bool = col(
        "-", "all four track tips on the step's top (a course's: the last), the body upright"
    )
    failure_reason: str | None = col(
        "-",
        "None on success; the judge's diverged, tipped, stuck or timeout; a controller's "
        f"own (e.g. unreachable, no_step); `{CRASHED}` (the worker died) or "
        f"`{ERROR_PREFIX}<type>: <message>` (the trial raised)",
    )
    duration_s: float | None = col("s", "simulated time from the end of settling", _MEASURED)
    energy_total_j: float | None = col(
        "J",
        "energy of all 20 actuators: positive mechanical work + copper heat, paper eqs. 3-4",
        _MEASURED,
    )
    energy_mech_j: float | None = col("J", "the positive mechanical work part", _MEASURED)
    energy_heat_j: float | None = col("J", "the copper heat (I^2 Ra) part", _MEASURED)
    energy_front_j: float | None = col("J", "front legs (fl, fr): joints + tracks", _MEASURED)
    energy_rear_j: float | None = col("J", "rear legs (rl, rr): joints + tracks", _MEASURED)
    energy_joints_j: float | None = col("J", "the 16 leg joints", _MEASURED)
    energy_tracks_j: float | None = col("J", "the 4 track drives", _MEASURED)
    energy_gait_j: float | None = col(
        "J", "the gait's own energy: see the table per gait below", _MEASURED
    )
    stall_energy_j: float | None = col(
        "J",
        "a trial that failed: the energy spent when it stalled (stuck: when it had made no "
        "progress for transition.stall_window_s, the earliest a robot can tell; any other "
        "failure: at the end); NaN on success.  Rolling alone's is what stopping costs (the "
        "oracle's stop mode)",
        _MEASURED,
    )
    stability_margin_min_m: float | None = col(
        "m", "smallest static stability margin the controller recorded (NaN: none)", _MEASURED
    )
    robot_mass_kg: float | None = col(
        "kg", "the simulated robot's mass, payload included", _MEASURED
    )
    ground_friction: float | None = col(
        "-", "ground friction coefficient (seed-perturbed)", _MEASURED
    )
    step_friction: float | None = col("-", "the step's friction coefficient", _MEASURED)
    payload_kg: float | None = col("kg", "payload added to the body (seed-drawn)", _MEASURED)
    start_offset_m: float | None = col("m", "start distance offset (seed-drawn)", _MEASURED)
    final_x_m: float | None = col("m", "body x at the end of the trial", _MEASURED)
    engine: str | None = col("-", "the physics engine (sim.engine): pybullet or mujoco", _MEASURED)
    config_hash: str = col(
        "-",
        "hash of the trial's effective config (--set applied) and the files it reads "
        "(URDF, meshes, threshold table): Config.hash",
    )
    distance_m: float | None = col(
        "m", "the body's net horizontal travel along x, start to end of the trial", _MEASURED
    )
    cot_total: float | None = col(
        "-", "cost of transport: energy_total_j / (robot_mass_kg g distance_m)", _MEASURED
    )
    cot_vertical: float | None = col(
        "-",
        "energy_total_j / (robot_mass_kg g rise): per metre climbed (rise: the course's, "
        "step_height_m for one step)",
        _MEASURED,
    )
    course: dict = col(
        "-, m",
        "a course of several steps only (world.steps > 1): its number of steps and its total "
        "rise (step_height_m is then each riser's height); absent for one step",
        None,
        "`course_steps`, `course_rise_m`",
    )
    energies: dict[str, float] = col(
        "J",
        "per leg (`<leg>` = fl, fr, rl, rr: its 4 joints + its track) and per actuator "
        "(`<actuator>` = `<leg>_j1` .. `<leg>_j4`, `<leg>_track`)",
        None,
        "`energy_<leg>_j`, `energy_<actuator>_j`",
    )
    summary: dict = col("-", "the controller's own columns: see below", None, "(summary)")
    axes: dict = col(
        "-", "one column per --set key: its value in this trial", None, "`<--set key>`"
    )

    def as_dict(self) -> dict:
        """The row as written: the fields in order, the dict fields spread, absent
        measurements left out."""
        out = {}
        for f in _FIELDS:
            v = getattr(self, f.name)
            if f.name in _SPREAD:
                out.update(v or {})
            elif v is not None or f.default is dataclasses.MISSING:
                out[f.name] = v
        return out


_FIELDS = dataclasses.fields(TrialRow)
_SPREAD = ("energies", "course", "summary", "axes")


def failed_row(ident: dict, reason: str, axes: tuple = ()) -> dict:
    """The row of a trial that produced no result: its identity, ``success = False`` and
    the reason; every measurement is absent."""
    return TrialRow(**ident, success=False, failure_reason=reason, axes=dict(axes)).as_dict()


def identity(
    h_m: float, config_hash: str, trial: str, gait: str, step_height_m: float, seed: int
) -> dict:
    """The identity columns of a trial (``h_m`` the track height of the config)."""
    from ..model.config import height_label

    return {
        "trial_id": trial,
        "gait": gait,
        "step_height_m": float(step_height_m),
        "step_height_h": float(step_height_m / h_m),
        "step_label": height_label(step_height_m, h_m),
        "seed": int(seed),
        "config_hash": config_hash,
    }


def file_meta(config_hash: str, engine="pybullet") -> dict:
    """The metadata of every Parquet file the studies write: ``config_hash`` the config
    the file's study ran (a sweep folder's; each row holds its trial's effective one),
    ``engine`` the engine (or engines, a list) its trials ran on, with their versions."""
    from .._version import __version__
    from ..engine import engine_version

    engines = [engine] if isinstance(engine, str) else list(engine)
    return {
        "schema_version": str(SCHEMA_VERSION),
        "config_hash": config_hash,
        "package_version": __version__,
        "engine": ", ".join(engine_version(e) for e in engines),
    }


class SchemaError(ValueError):
    """A results file of another row schema version than this package reads."""


def check_schema(meta: dict, where) -> None:
    """Refuse (:class:`SchemaError`, one line) a file whose ``schema_version`` metadata
    is not :data:`SCHEMA_VERSION` (a file without one predates it: refused too)."""
    found = meta.get("schema_version")
    if found != str(SCHEMA_VERSION):
        raise SchemaError(
            f"{where} is of row schema version {found}, this version of cricket-batch "
            f"reads version {SCHEMA_VERSION} (run the study again with this version)"
        )


def read_rows(path):
    """The rows of a results file (``trials.parquet`` or a row file) as a DataFrame, its
    schema version checked (:class:`SchemaError`)."""
    import pandas as pd

    from ..io import read_parquet_meta

    check_schema(read_parquet_meta(path), path)
    return pd.read_parquet(path)


# ---------------------------------------------------------------- controllers' columns
# name: (unit, gaits, meaning)
SUMMARY_COLUMNS: dict[str, tuple[str, str, str]] = {
    "planned_margin_min_m": ("m", "walking", "smallest stability margin of a planned keyframe"),
    "keyframes": ("-", "walking", "keyframes executed"),
    "sensed_step_x_m": ("m", "walking", "x of the step face as the gait sensed it"),
    "failure_detail": ("-", "walking", "what the gait was doing when it failed (text)"),
    "tip_error_air_max_m": ("m", "walking", "largest tip error after a keyframe, pod in the air"),
    "tip_error_contact_max_m": (
        "m",
        "walking",
        "largest tip error after a keyframe, pod touching",
    ),
    "perceived_height_m": ("m", "transition", "step height the range sensor estimated"),
    "switched": ("-", "transition", "the criterion switched to a walking gait"),
    "switch_gait": ("-", "transition", "the walking gait switched to (None: rolled through)"),
    "switch_reason": (
        "-",
        "transition",
        "the threshold passed (E_Rr>T_rb, E_Rw>T_wb, ...), or `no walking alternative` "
        "(no threshold at this height)",
    ),
    "negotiation_start_energy_j": (
        "J",
        "transition",
        "energy_total_j when the step negotiation started (the step sensed near)",
    ),
    "switch_energy_j": (
        "J",
        "transition",
        "energy from the start of the negotiation to the switch (rolling's share)",
    ),
    "preparation_energy_j": (
        "J",
        "transition",
        "energy of the preparation before the gait (backing up from a stalled front)",
    ),
    "preparation_time_s": ("s", "transition", "duration of that preparation"),
    "switch_time_s": ("s", "transition", "trial time of the switch"),
    "threshold_j": ("J", "transition", "the threshold that fired"),
    "friction_estimate": (
        "-",
        "transition",
        "the floor's friction the robot estimated while rolling stalled (belt-drive "
        "currents over the rear legs' loads from their joint torques; NaN: none made); the "
        "true value is ground_friction",
    ),
    "friction_estimate_time_s": ("s", "transition", "trial time the estimate was made"),
    "decision_ground_friction": (
        "-",
        "transition",
        "the floor friction of the table outlook a terrain-aware criterion decided on: the "
        "estimate; after a stall where the table says rolling climbs, the measured floor "
        "below it where rolling stalls (NaN: the table's own terrain)",
    ),
    "stall_time_s": (
        "s",
        "transition",
        "trial time rolling was first seen stalled (no progress for transition.stall_window_s)",
    ),
    "E_Rw_final_j": ("J", "transition", "whole robot's rolling energy since the negotiation"),
    "E_Rr_final_j": ("J", "transition", "rear legs' rolling energy since the negotiation"),
}


def summary_columns() -> dict[str, tuple[str, str, str]]:
    """:data:`SUMMARY_COLUMNS` with the transition's threshold column of every registered
    walking gait (``T_wb_j``, ``T_rb_j``, ...) after ``threshold_j``."""
    from ..control.registry import walking_gaits

    out: dict[str, tuple[str, str, str]] = {}
    for name, spec in SUMMARY_COLUMNS.items():
        out[name] = spec
        if name == "threshold_j":
            for g in walking_gaits():
                out[g.threshold_column] = (
                    "J",
                    "transition",
                    f"{g.threshold} ({g.label}) looked up at the perceived height",
                )
    return out


# the columns a transition run adds to its trials.parquet (study/transitions.py)
TRANSITION_COLUMNS: dict[str, tuple[str, str]] = {
    "baseline_success": (
        "-",
        "rolling alone at the same condition (height, seed, --set values) succeeded",
    ),
    "baseline_energy_j": ("J", "its energy_total_j"),
    "baseline_duration_s": ("s", "its duration_s"),
    "baseline_failure_reason": ("-", "its failure_reason"),
    "baseline_trial_id": ("-", "its trial_id"),
    "<gait>_success, <gait>_energy_j, <gait>_duration_s, <gait>_failure_reason, <gait>_trial_id": (
        "-, J, s, -, -",
        "the same of each walking gait alone at the condition (`--oracle`)",
    ),
    "energy_saving_frac": (
        "-",
        "(baseline_energy_j - energy_total_j) / baseline_energy_j (NaN where the baseline failed)",
    ),
    "oracle_gait": ("-", "the cheapest mode that climbed alone (None: none did)"),
    "oracle_energy_j": ("J", "its energy"),
    "energy_ratio_to_oracle": ("-", "energy_total_j / oracle_energy_j (NaN: no climb)"),
    "decision": (
        "-",
        "right, switched needlessly, switched too late, should have switched, none works "
        "(study/decision.py)",
    ),
    "competitive_bound_j": ("J", "2 x oracle_energy_j + preparation_energy_j"),
    "within_bound": ("-", "energy_total_j <= competitive_bound_j (None: not judged)"),
}


def check_summary(summary: dict) -> dict:
    unknown = [k for k in summary if k not in summary_columns()]
    if unknown:
        raise ValueError(
            f"undeclared result columns {unknown}: declare them in "
            "cricket_batch/study/row.py SUMMARY_COLUMNS (then `make columns`)"
        )
    return summary


# ---------------------------------------------------------------- docs/COLUMNS.md
def columns_markdown() -> str:
    """The text of ``docs/COLUMNS.md``."""
    from ..control.registry import REGISTRY, TRANSITION

    def cell(s: str) -> str:
        return s.replace("|", "\\|")

    lines = [
        "# Result columns",
        "",
        "Generated from `cricket_batch/study/row.py` by `make columns`; do not edit by hand",
        "(a test checks that this file is current).  Units: SI; `h` = track heights",
        "(`robot.track_height_m`); `-` = none.",
        "",
        "## trials.parquet (a trial, a sweep)",
        "",
        "| column | unit | meaning |",
        "|---|---|---|",
    ]
    for f in _FIELDS:
        name = f.metadata["label"] or f"`{f.name}`"
        lines.append(f"| {name} | {f.metadata['unit']} | {cell(f.metadata['meaning'])} |")
    lines += ["", "### energy_gait_j per gait", "", "| gait | energy_gait_j |", "|---|---|"]
    for g in REGISTRY.values():
        lines.append(f"| `{g.name}` | {cell(g.energy_gait)} |")
    lines.append(f"| `{TRANSITION}` | the whole trial's energy (= energy_total_j) |")
    lines += [
        "",
        "### the controllers' own columns (summary)",
        "",
        "| column | unit | gaits | meaning |",
        "|---|---|---|---|",
    ]
    for name, (unit, gaits, meaning) in summary_columns().items():
        lines.append(f"| `{name}` | {unit} | {gaits} | {cell(meaning)} |")
    lines += [
        "",
        "## transition trials.parquet (`cricket run-transition`, results/transition)",
        "",
        "The rows of the `transition` trials (every column above, with the transition's",
        "summary columns), and beside each its rolling-only baseline:",
        "",
        "| column | unit | meaning |",
        "|---|---|---|",
    ]
    for name, (unit, meaning) in TRANSITION_COLUMNS.items():
        lines.append(f"| `{name}` | {unit} | {cell(meaning)} |")
    lines.append("")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    """``python -m cricket_batch.study.row --out docs/COLUMNS.md``."""
    import argparse
    from pathlib import Path

    ap = argparse.ArgumentParser(prog="python -m cricket_batch.study.row")
    ap.add_argument("--out", type=Path, default=Path("docs/COLUMNS.md"))
    args = ap.parse_args(argv)
    args.out.write_text(columns_markdown())
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
