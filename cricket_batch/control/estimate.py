"""An online estimate of the floor's friction from what a real Cricket senses.

While rolling stalls at a step, the rear pods' belts keep turning while the robot stands:
the belts slip, so the traction each rear pod gets is saturated at ``mu_eff N`` (its
friction times its normal load).  The robot measures both sides of that ratio itself:

* the traction ``D`` from the belt drive's current (its torque over the sprocket radius);
* the pod's ground reaction ``F`` from the leg's own joint torques (the servo currents),
  by the statics of the leg's three pitch joints (:func:`pitch_chain_force`): the joint
  positions and axes come from the encoders and the IMU through the kinematics, the legs'
  own weights from the model.

A sample counts only where it means friction: the body has stood for ``settle_s`` (no
progress, low speed: past the stall's transient), the belt runs (slip), the pod carries
load, and the leg's horizontal force agrees with the belt's traction (then the floor is
the pod's only contact: a pod that also touches the step face feels the face's push, and
the two disagree).  The estimate is the median of
the first ``estimate_samples`` samples, over the belt's own friction (the traction law
of both engines is belt friction x surface friction): the floor's friction coefficient.

No part of this reads the configured friction, the contacts or the world.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

GRAVITY = np.array([0.0, 0.0, -9.81])


def pitch_chain_force(
    axes: Sequence[np.ndarray],
    origins: Sequence[np.ndarray],
    torques_nm: Sequence[float],
    gravity_moments_nm: Sequence[float],
) -> np.ndarray:
    """The external force on the end of a chain of parallel revolute joints, from their
    torques (statics, the chain at rest).

    Joint ``j`` (unit axis ``a_j``, a point ``o_j`` on it) holds the chain beyond it:
    ``a_j . ((p - o_j) x F) = -tau_j - g_j`` with ``g_j`` the moment of the chain's own
    weight about the axis (``gravity_moments_nm``).  With parallel axes this is linear in
    ``a . (p x F)`` and the two components of ``F`` across the axis: three joints give
    them exactly, without knowing where on the last link ``p`` the force acts.  The
    component along the axis is not observable (returned as 0)."""
    a0 = np.asarray(axes[0], float)
    a0 = a0 / np.linalg.norm(a0)
    up = np.array([0.0, 0.0, 1.0]) - a0 * a0[2]
    if np.linalg.norm(up) < 1e-6:  # an axis along gravity: take any direction across it
        up = np.cross(a0, [1.0, 0.0, 0.0])
    e2 = up / np.linalg.norm(up)
    e1 = np.cross(e2, a0)
    rows, rhs = [], []
    for a, o, tau, g in zip(axes, origins, torques_nm, gravity_moments_nm, strict=True):
        a = np.asarray(a, float)
        s = 1.0 if float(a @ a0) >= 0 else -1.0
        ao = np.cross(s * a0, np.asarray(o, float))
        # s a0 . (p x F) - (s a0 x o) . F = -tau - g
        rows.append([s, -(ao @ e1), -(ao @ e2)])
        rhs.append(-float(tau) - float(g))
    sol = np.linalg.solve(np.array(rows), np.array(rhs))
    return sol[1] * e1 + sol[2] * e2


def gravity_moments(
    axes: Sequence[np.ndarray],
    origins: Sequence[np.ndarray],
    coms: Sequence[np.ndarray],
    masses_kg: Sequence[float],
) -> list[float]:
    """Moment of the weight of links ``j..`` about joint ``j``'s axis, for each joint
    (link ``j`` is the one joint ``j`` moves)."""
    out = []
    for j, (a, o) in enumerate(zip(axes, origins, strict=True)):
        a = np.asarray(a, float)
        m = 0.0
        for c, mk in zip(coms[j:], masses_kg[j:], strict=True):
            m += float(a @ np.cross(np.asarray(c, float) - o, mk * GRAVITY))
        out.append(m)
    return out


class FrictionEstimator:
    """Collects friction samples of the rear pods while rolling stalls; see the module
    docstring.  Pure: fed numbers, it never touches the simulation."""

    def __init__(
        self,
        belt_friction: float,
        samples: int = 10,
        min_load_n: float = 5.0,
        agree_frac: float = 0.15,
        max_speed_m_s: float = 0.02,
        min_slip_m_s: float = 0.05,
        settle_s: float = 0.1,
    ):
        self.belt_friction = float(belt_friction)
        self.samples = int(samples)
        self.min_load_n = float(min_load_n)
        self.agree_frac = float(agree_frac)
        self.max_speed_m_s = float(max_speed_m_s)
        self.min_slip_m_s = float(min_slip_m_s)
        self.settle_s = float(settle_s)
        self._still_since: float | None = None  # the body has stood since (a stall)
        self.values: list[float] = []
        self.estimate: float | None = None  # the floor's friction, once made
        self.t_s = math.nan  # when it was made

    def observe(
        self,
        t_s: float,
        body_speed_m_s: float,
        belt_speed_m_s: float,
        pods: Sequence[tuple[float, float, float]],
    ) -> float | None:
        """One sample: the body's forward speed, the belt command, and per rear pod
        ``(drive force N, load N, the leg's forward force N)``.  Returns the estimate
        once made (and from then on)."""
        if self.estimate is not None:
            return self.estimate
        still = abs(body_speed_m_s) <= self.max_speed_m_s
        slipping = abs(belt_speed_m_s) - abs(body_speed_m_s) >= self.min_slip_m_s
        if not (still and slipping):
            self._still_since = None
            return None
        if self._still_since is None:
            self._still_since = float(t_s)
        if t_s - self._still_since < self.settle_s - 1e-9:  # the stall's transient
            return None
        for drive, load, fwd in pods:
            if load < self.min_load_n:
                continue
            if abs(abs(fwd) - abs(drive)) > self.agree_frac * load:
                continue
            self.values.append(abs(drive) / load / self.belt_friction)
        if len(self.values) >= self.samples:
            self.estimate = float(np.median(self.values[: self.samples]))
            self.t_s = float(t_s)
        return self.estimate
