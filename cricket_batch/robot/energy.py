"""The energy meter of the paper (eqs. 3-4).

For every actuated joint i (leg joints and track drives alike)::

    E_i = integral max(tau_i * omega_i, 0) dt  +  integral (tau_i / Kt_i)^2 Ra_i dt

Negative mechanical power is not recovered.  ``tau`` and ``omega`` are joint-side (after
the gearbox); ``Kt_i`` is the joint-side torque constant ``Kt_motor * gear_ratio`` of an
ideal gearbox, so the armature current is ``tau / (Kt_motor * G)``.  The integral is a
left Riemann sum with the simulation step: one :meth:`EnergyMeter.add` (or
:meth:`EnergyMeter.record`) per step.

``record`` is the trial loop's fast path: it only appends the step's torques and speeds to
a buffer, and the buffered steps are integrated (vectorised, same terms) the next time any
energy is read, so a trial that reads its energies at the sample rate pays numpy's
per-call cost once per sample, not once per step.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence

import numpy as np

# standard gravity (m/s^2): the value the engine simulates with (engine/bullet.py)
GRAVITY_M_S2 = 9.81


def cost_of_transport(energy_j: float, mass_kg: float, length_m: float) -> float:
    """Dimensionless cost of transport ``E / (m g L)``: energy per unit weight and length
    (``L`` a horizontal distance covered, or a height climbed).  NaN where ``L`` or ``m``
    is not positive, or ``E`` not finite."""
    if not (length_m > 0 and mass_kg > 0 and math.isfinite(energy_j)):
        return math.nan
    return float(energy_j) / (float(mass_kg) * GRAVITY_M_S2 * float(length_m))


class EnergyMeter:
    """Accumulates per-joint mechanical and heat energy, vectorised over joints."""

    def __init__(
        self,
        names: Sequence[str],
        kt_nm_per_a: Sequence[float],
        ra_ohm: Sequence[float],
        groups: Mapping[str, Sequence[str]] | None = None,
        dt_s: float | None = None,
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
        self._n = n
        self.dt_s = dt_s
        self._mech = np.zeros(n)
        self._heat = np.zeros(n)
        self._tau_buf: list[float] = []
        self._omega_buf: list[float] = []

    def reset(self) -> None:
        self._tau_buf.clear()
        self._omega_buf.clear()
        self._mech[:] = 0.0
        self._heat[:] = 0.0

    def add(self, torque_nm, omega_rad_s, dt_s: float) -> None:
        """Integrate one step of joint torques and velocities now."""
        self._flush()
        tau = np.asarray(torque_nm, dtype=float)
        power = tau * np.asarray(omega_rad_s, dtype=float)
        np.maximum(power, 0.0, out=power)
        power *= dt_s
        self._mech += power
        heat = tau * tau
        heat *= self._heat_coeff
        heat *= dt_s
        self._heat += heat

    def record(self, torque_nm: list[float], omega_rad_s: list[float]) -> None:
        """Buffer one step (of ``dt_s``, given at construction) of torques and speeds,
        one value per joint in the meter's order; integrated when energies are read."""
        if len(torque_nm) != self._n or len(omega_rad_s) != self._n:
            raise ValueError("record needs one torque and one speed per joint")
        self._tau_buf.extend(torque_nm)
        self._omega_buf.extend(omega_rad_s)

    def _flush(self) -> None:
        if not self._tau_buf:
            return
        if self.dt_s is None:
            raise ValueError("record() needs the meter's dt_s")
        tau = np.array(self._tau_buf).reshape(-1, self._n)
        power = tau * np.array(self._omega_buf).reshape(-1, self._n)
        self._tau_buf.clear()
        self._omega_buf.clear()
        np.maximum(power, 0.0, out=power)
        self._mech += power.sum(axis=0) * self.dt_s
        self._heat += (tau * tau).sum(axis=0) * (self._heat_coeff * self.dt_s)

    def integrate_samples(
        self, torque_nm: np.ndarray, omega_rad_s: np.ndarray, per_sample: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """The cumulative (mechanical, heat) energies per joint after each sample of a block
        of steps (rows: steps, ``per_sample`` of them a sample), as ``record`` step by step
        and a read at every sample would give them, term by term in the same order, for a
        block that starts at a sample (the meter read since its last record).  The meter is
        left as it was: :meth:`set_totals` keeps the sample where a trial ends."""
        self._flush()
        n = self._n
        tau = torque_nm.reshape(-1, per_sample, n)
        power = tau * omega_rad_s.reshape(-1, per_sample, n)
        np.maximum(power, 0.0, out=power)
        mech = np.cumsum(np.concatenate([self._mech[None], power.sum(axis=1) * self.dt_s]), 0)
        heat = (tau * tau).sum(axis=1) * (self._heat_coeff * self.dt_s)
        heat = np.cumsum(np.concatenate([self._heat[None], heat]), axis=0)
        return mech[1:], heat[1:]

    def set_totals(self, mech_j: np.ndarray, heat_j: np.ndarray) -> None:
        """Set the energies so far (J per joint), e.g. a row of :meth:`integrate_samples`."""
        self._flush()
        self._mech = np.array(mech_j, dtype=float)
        self._heat = np.array(heat_j, dtype=float)

    @property
    def mech_j(self) -> np.ndarray:
        """Mechanical energy per joint so far (J)."""
        self._flush()
        return self._mech

    @property
    def heat_j(self) -> np.ndarray:
        """Copper loss per joint so far (J)."""
        self._flush()
        return self._heat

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
