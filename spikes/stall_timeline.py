"""Spike: the stall criterion's timeline in one transition trial: what the friction
estimator saw at each sample (speed, belt, per rear pod drive/load/forward), and when.
Run: python spikes/stall_timeline.py GROUND STEP HEIGHT_H SEED [EVERY]"""
import sys
from cricket_batch.model.config import load_config
from cricket_batch.model.overrides import apply_overrides
from cricket_batch.study import trial as T
from cricket_batch.study.transitions import with_table
from cricket_batch.control import estimate as E
import cricket_batch.study.table as TB
TB.terrain_note = lambda meta, cfg: None  # the spike runs a config the table was not measured with

g, s, hh, seed = float(sys.argv[1]), float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4])
every = int(sys.argv[5]) if len(sys.argv) > 5 else 1
cfg = load_config('configs/paper.toml')
cfg = with_table(cfg, 'results/table.parquet')
cfg = apply_overrides(cfg, [('world.ground_friction', g), ('world.step_friction', s), ('transition.criterion', 'stall')])
log = []
orig = E.FrictionEstimator.observe
def observe(self, t_s, speed, belt, pods):
    n0 = len(self.values)
    out = orig(self, t_s, speed, belt, pods)
    log.append((t_s, speed, belt, [tuple(round(v, 1) for v in p) for p in pods], len(self.values) - n0, len(self.values), out))
    return out
E.FrictionEstimator.observe = observe
res = T.run_trial(cfg, 'transition', hh * cfg.h_m, seed)
r = res.row
for k in ('success', 'switch_gait', 'switch_reason', 'switch_time_s', 'stall_time_s', 'friction_estimate', 'friction_estimate_time_s', 'energy_total_j', 'step_friction_estimate'):
    print(k, r.get(k))
for i, row in enumerate(log):
    if i % every == 0 or row[4]:
        print(f"{row[0]:.3f} v={row[1]:+.3f} belt={row[2]:.3f} pods={row[3]} +{row[4]} n={row[5]} est={row[6]}")
