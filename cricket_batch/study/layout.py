"""Names of the files and folders the studies write (one place for each)."""

from __future__ import annotations

# a sweep folder (also a transition run's)
TRIALS = "trials.parquet"  # one row per trial
SERIES = "series"  # series/<trial_id>.parquet: the sampled time series of a trial
ROWS = "rows"  # rows/<trial_id>.json: finished rows, written as trials finish (resume)
MANIFEST = "manifest.json"  # the grid, the counts, the run history
DAMAGED = "damaged"  # damaged/: row, series or manifest files that did not read back

# a single trial's folder (`cricket trial`)
SERIES_FILE = "series.parquet"

# a results folder (`cricket reproduce`)
PAPER = "paper"  # the sweep of the config's grid
DENSE = "dense"  # the dense height sweep for the table
TERRAIN = "terrain"  # the sweep of the table's other terrains (a table over terrain)
TRANSITION = "transition"  # the transition trials beside their rolling baselines
THRESHOLD_TABLE = "table.parquet"  # the height-indexed threshold table
MUJOCO = "mujoco"  # the MuJoCo cross-check of a PyBullet study (study/crossengine.py):
CROSS_SWEEP = "sweep"  # mujoco/sweep/, mujoco/table.parquet, mujoco/transition/
RESULTS_MD = "RESULTS.md"
FIGURES = "figures"
