"""Quintic keyframe trajectories: the six boundary conditions hold exactly."""

from __future__ import annotations

import numpy as np
import pytest

from cricket_batch.control.trajectory import Quintic, quintic_coefficients


@pytest.mark.parametrize("T", [0.3, 1.0, 2.7])
def test_boundary_conditions_exact(T):
    rng = np.random.default_rng(3)
    q0, v0, a0, q1, v1, a1 = rng.uniform(-2, 2, size=(6, 16))
    tr = Quintic(q0, q1, T, v0=v0, v1=v1, a0=a0, a1=a1)
    for t, (q, v, a) in ((0.0, (q0, v0, a0)), (T, (q1, v1, a1))):
        qt, vt, at = tr.eval(t)
        assert np.max(np.abs(qt - q)) < 1e-12
        assert np.max(np.abs(vt - v)) < 1e-12
        assert np.max(np.abs(at - a)) < 1e-12 * max(1.0, 1 / T**2)


def test_rest_to_rest_is_symmetric_and_monotone():
    tr = Quintic(np.zeros(3), np.array([1.0, -2.0, 0.5]), 2.0)
    q_mid, v_mid, a_mid = tr.eval(1.0)
    assert np.allclose(q_mid, [0.5, -1.0, 0.25], atol=1e-12)
    assert np.allclose(a_mid, 0.0, atol=1e-12)
    qs = np.stack([tr.eval(t)[0] for t in np.linspace(0, 2, 50)])
    assert np.all(np.diff(qs[:, 0]) >= -1e-15)
    # the peak speed of a rest-to-rest quintic is 15/8 dq/T
    assert np.allclose(tr.peak_speed(201), 15 / 8 * np.abs([1.0, -2.0, 0.5]) / 2.0, rtol=1e-3)


def test_derivatives_match_finite_differences():
    tr = Quintic([0.1, 0.2], [1.0, -0.4], 1.3, v0=[0.5, 0.0], a1=[0.0, 2.0])
    eps = 1e-6
    for t in (0.2, 0.7, 1.1):
        q_p, v_p, _ = tr.eval(t + eps)
        q_m, v_m, _ = tr.eval(t - eps)
        _, v, a = tr.eval(t)
        assert np.allclose((q_p - q_m) / (2 * eps), v, atol=1e-6)
        assert np.allclose((v_p - v_m) / (2 * eps), a, atol=1e-5)


def test_holds_outside_the_segment_and_rejects_bad_duration():
    tr = Quintic([0.0], [1.0], 1.0)
    assert tr.eval(-1.0)[0][0] == 0.0
    assert tr.eval(5.0)[0][0] == pytest.approx(1.0, abs=1e-12)
    with pytest.raises(ValueError):
        quintic_coefficients(0, 0, 0, 1, 0, 0, 0.0)
