"""The energy meter of the paper (eqs. 3-4).

For every actuated joint i (leg joints and track drives alike)::

    E_i = integral max(tau_i * omega_i, 0) dt  +  integral (tau_i / Kt_i)^2 Ra_i dt

Negative mechanical power is not recovered.  ``tau`` and ``omega`` are joint-side (after
the gearbox); ``Kt_i`` is the joint-side torque constant ``Kt_motor * gear_ratio`` of an
ideal gearbox, so the armature current is ``tau / (Kt_motor * G)``.  The integral is a
left Riemann sum with the simulation step: one :meth:`EnergyMeter.add` per step.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np


class EnergyMeter:
    """Accumulates per-joint mechanical and heat energy, vectorised over joints."""

    def __init__(
        self,
        names: Sequence[str],
        kt_nm_per_a: Sequence[float],
        ra_ohm: Sequence[float],
        groups: Mapping[str, Sequence[str]] | None = None,
    ):
        self.names = list(names)
        n = len(self.names)
        kt = np.asarray(kt_nm_per_a, dtype=float)
        ra = np.asarray(ra_ohm, dtype=float)
        if kt.shape != (n,) or ra.shape != (n,):
            raise ValueError("kt and ra need one value per joint")
        if np.any(kt <= 0) or np.any(ra < 0):
            raise ValueError("kt must be positive and ra non-negative")
        self._heat_coeff = ra / (kt * kt)
        idx = {nm: i for i, nm in enumerate(self.names)}
        self.groups = {
            g: np.array([idx[m] for m in members], dtype=int)
            for g, members in (groups or {}).items()
        }
        self.mech_j = np.zeros(n)
        self.heat_j = np.zeros(n)

    def reset(self) -> None:
        self.mech_j[:] = 0.0
        self.heat_j[:] = 0.0

    def add(self, torque_nm: np.ndarray, omega_rad_s: np.ndarray, dt_s: float) -> None:
        """Integrate one step of joint torques and velocities."""
        power = torque_nm * omega_rad_s
        np.maximum(power, 0.0, out=power)
        power *= dt_s
        self.mech_j += power
        heat = torque_nm * torque_nm
        heat *= self._heat_coeff
        heat *= dt_s
        self.heat_j += heat

    @property
    def joint_j(self) -> np.ndarray:
        return self.mech_j + self.heat_j

    @property
    def total_j(self) -> float:
        return float(self.mech_j.sum() + self.heat_j.sum())

    def group_j(self, group: str) -> float:
        ix = self.groups[group]
        return float(self.mech_j[ix].sum() + self.heat_j[ix].sum())

    def snapshot(self) -> dict[str, float]:
        """Cumulative energies: per joint, per group, mechanical, heat and total (J)."""
        per = self.joint_j
        out = {f"energy_{nm}_j": float(v) for nm, v in zip(self.names, per, strict=True)}
        for g, ix in self.groups.items():
            out[f"energy_{g}_j"] = float(per[ix].sum())
        out["energy_mech_j"] = float(self.mech_j.sum())
        out["energy_heat_j"] = float(self.heat_j.sum())
        out["energy_total_j"] = float(per.sum())
        return out


def integrate(
    torque_nm: np.ndarray, omega_rad_s: np.ndarray, dt_s: float, kt: float, ra: float
) -> tuple[float, float]:
    """Reference integral for one joint's sampled trace: (mechanical, heat) in J."""
    tau = np.asarray(torque_nm, dtype=float)
    w = np.asarray(omega_rad_s, dtype=float)
    mech = float(np.sum(np.maximum(tau * w, 0.0)) * dt_s)
    heat = float(np.sum((tau / kt) ** 2 * ra) * dt_s)
    return mech, heat
