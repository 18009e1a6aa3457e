"""Fifth-order (quintic) polynomial trajectories between two keyframes.

A quintic ``q(s) = c0 + c1 s + ... + c5 s^5`` on ``s in [0, T]`` has six coefficients, fixed
by the six boundary conditions of the paper: position, velocity and acceleration at both
ends.  Everything is vectorised over joints (any array shape broadcast together).
"""

from __future__ import annotations

import numpy as np


def quintic_coefficients(q0, v0, a0, q1, v1, a1, duration_s: float) -> np.ndarray:
    """Coefficients ``c[0..5]`` (shape ``(6, *joints)``) of the quintic meeting
    ``q(0)=q0, q'(0)=v0, q''(0)=a0, q(T)=q1, q'(T)=v1, q''(T)=a1``."""
    T = float(duration_s)
    if not T > 0:
        raise ValueError(f"quintic duration must be positive, got {duration_s}")
    q0, v0, a0, q1, v1, a1 = np.broadcast_arrays(
        *(np.asarray(x, dtype=float) for x in (q0, v0, a0, q1, v1, a1))
    )
    T2, T3, T4, T5 = T * T, T**3, T**4, T**5
    c0 = q0
    c1 = v0
    c2 = a0 / 2.0
    dq = q1 - q0
    c3 = (20 * dq - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T2) / (2 * T3)
    c4 = (-30 * dq + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T2) / (2 * T4)
    c5 = (12 * dq - 6 * (v1 + v0) * T + (a1 - a0) * T2) / (2 * T5)
    return np.stack([c0, c1, c2, c3, c4, c5])


class Quintic:
    """A quintic segment from keyframe 0 to keyframe 1 over ``duration_s``.

    ``eval(t)`` returns ``(q, qd, qdd)`` at time ``t`` from the segment start; before 0 it
    holds keyframe 0 (with its velocity and acceleration), after ``T`` keyframe 1."""

    def __init__(self, q0, q1, duration_s: float, v0=0.0, v1=0.0, a0=0.0, a1=0.0):
        self.duration_s = float(duration_s)
        self.c = quintic_coefficients(q0, v0, a0, q1, v1, a1, duration_s)

    def eval(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = min(max(float(t_s), 0.0), self.duration_s)
        c = self.c
        q = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
        qd = c[1] + t * (2 * c[2] + t * (3 * c[3] + t * (4 * c[4] + t * 5 * c[5])))
        qdd = 2 * c[2] + t * (6 * c[3] + t * (12 * c[4] + t * 20 * c[5]))
        return q, qd, qdd

    def eval_rows(self, ts_s) -> tuple[np.ndarray, np.ndarray]:
        """``(q, qd)`` of :meth:`eval` at each time of ``ts_s``, one row per time, in one
        pass of array arithmetic: the same operations on each element as :meth:`eval`
        (the same numbers, bit for bit: tested)."""
        T = self.duration_s
        t = np.array([min(max(float(x), 0.0), T) for x in ts_s], dtype=float)[:, None]
        c = self.c.reshape(6, -1)
        q = c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))))
        qd = c[1] + t * (2 * c[2] + t * (3 * c[3] + t * (4 * c[4] + t * 5 * c[5])))
        return q, qd

    def peak_speed(self, n: int = 101) -> np.ndarray:
        """Largest |q'| over the segment, per joint (sampled)."""
        ts = np.linspace(0.0, self.duration_s, n)
        return np.max(np.abs(np.stack([self.eval(t)[1] for t in ts])), axis=0)


__all__ = ["Quintic", "quintic_coefficients"]
