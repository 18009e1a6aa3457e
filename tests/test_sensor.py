"""The simulated range sensor reads the step height within 5 mm (issue 5)."""

import pytest

from cricket_batch.control.supervisor import StepSensor
from cricket_batch.model.config import load_config
from cricket_batch.study.trial import setup


@pytest.mark.parametrize("k", [1.0, 2.0, 3.0])
def test_sensed_height_within_5mm(k):
    cfg = load_config()
    sim, robot, world, _ = setup(cfg, k * cfg.h_m, 0)
    try:
        seen = StepSensor(cfg).sense(sim)
    finally:
        sim.close()
    assert seen is not None
    assert abs(seen[0] - k * cfg.h_m) < 0.005
