"""The stability-and-reach problem of one lift at one step height: the pose vector, its
bounds, the conditions (equalities and inequalities) and their exact check, and one local
solve (SLSQP).  What the conditions are, and the search that climbs with them:
:mod:`.reach_stable`.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

from .config import LEGS, Config, RobotConfig
from .kinematics import home_angles, is_front, joint_limits, leg_base_position, leg_base_rotation
from .reach import BodyPose, Lift, step_distance
from .stability import convex_hull, support_margin

STAND_PITCH_MAX_RAD = math.radians(40.0)
_EQ_TOL = 1e-6  # m: an equality counts as met this close
_INEQ_TOL = 1e-7  # m (or rad): an inequality counts as met this far short


# ----------------------------------------------------------------------------- legs
class LegGeometry:
    """Fast forward kinematics of one leg (the D-H chain of :mod:`kinematics`, closed
    form): body-frame ankle, tip and the mass-weighted sum of the link centres of mass
    (placed as :func:`stability.leg_link_coms` places them)."""

    def __init__(self, robot: RobotConfig, leg: str):
        (_, self.a2, _), (_, self.a3, _), (_, self.a4, _) = (
            (d.b_m, d.a_m, d.alpha_rad) for d in robot.dh[1:]
        )
        b2, b3, b4 = (d.b_m for d in robot.dh[1:])
        self.d_ank, self.d_tip = b2 + b3, b2 + b3 + b4
        self.b2 = b2
        self.R = leg_base_rotation(leg)
        self.p0 = leg_base_position(robot, leg)
        self.m1, self.m2, self.m3 = robot.link1_mass_kg, robot.link2.mass_kg, robot.link3.mass_kg
        self.m4 = robot.track_mass_kg
        self.mass_kg = self.m1 + self.m2 + self.m3 + self.m4

    def points(self, q) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(ankle, tip, sum of m_k c_k, knee: D-H frame 3) in the body frame."""
        t1, t2, t3, t4 = (float(v) for v in q)
        c1, s1 = math.cos(t1), math.sin(t1)
        c2, s2 = math.cos(t2), math.sin(t2)
        c23, s23 = math.cos(t2 + t3), math.sin(t2 + t3)
        c234, s234 = math.cos(t2 + t3 + t4), math.sin(t2 + t3 + t4)
        a2, a3, a4 = self.a2, self.a3, self.a4

        def f0(rho, zeta, delta):  # a point of the leg plane in frame 0
            return np.array([delta * s1 + c1 * rho, -delta * c1 + s1 * rho, zeta])

        rk, zk = a2 * c2 + a3 * c23, a2 * s2 + a3 * s23
        ank = f0(rk, zk, self.d_ank)
        tip = f0(rk + a4 * c234, zk + a4 * s234, self.d_tip)
        mc = (
            self.m2 * f0(0.5 * a2 * c2, 0.5 * a2 * s2, self.b2)
            + self.m3 * f0(a2 * c2 + 0.5 * a3 * c23, a2 * s2 + 0.5 * a3 * s23, self.d_ank)
            + self.m4 * f0(rk + 0.5 * a4 * c234, zk + 0.5 * a4 * s234, self.d_tip)
        )
        knee = f0(a2 * c2, a2 * s2, self.b2)
        R = self.R
        return (
            R @ ank + self.p0,
            R @ tip + self.p0,
            R @ mc + (self.m2 + self.m3 + self.m4) * self.p0 + self.m1 * self.p0,
            R @ knee + self.p0,
        )


def _lead_trail(leg: str, ank, tip):
    """(leading end, trailing end): a front pod leads with its tip, a rear pod with its
    ankle."""
    return (tip, ank) if is_front(leg) else (ank, tip)


def pod_step_clearance(a_xz, b_xz, face_x_m: float, height_m: float) -> float:
    """Distance (m) of the segment a-b from the step (x >= face, z <= height), negative
    if it enters the step: the least of its ends' :func:`reach.step_distance` and its
    distance from the step's edge, or minus that if it cuts through the step (as
    :func:`reach.segment_clear` judges it).  Plain floats: the search calls it often."""
    ax, az, bx, bz = float(a_xz[0]), float(a_xz[1]), float(b_xz[0]), float(b_xz[1])
    f, H = float(face_x_m), float(height_m)
    ex, ez = bx - ax, bz - az
    L2 = ex * ex + ez * ez
    t = 0.0 if L2 == 0 else min(1.0, max(0.0, ((f - ax) * ex + (H - az) * ez) / L2))
    dc = math.hypot(f - ax - t * ex, H - az - t * ez)
    d = min(step_distance((ax, az), f, H), step_distance((bx, bz), f, H), dc)
    if d >= 0:
        (lx, lz), (hx, hz) = ((ax, az), (bx, bz)) if ax <= bx else ((bx, bz), (ax, az))
        if lx < f <= hx and not (lz > H and hz > H):
            if lz + (hz - lz) * (f - lx) / (hx - lx) <= H:
                return -dc  # cuts through the step below its edge
    return d


# ----------------------------------------------------------------------------- problem
@dataclass(frozen=True)
class StablePose:
    """A pose the search found for one lift at one step height (the body's centre at
    x = y = 0): the standing legs' joint angles, the lifting leg's at each phase (lift-off,
    over the edge, landed), which standing pods lie flat, the support margin at each
    phase."""

    lift: Lift
    height_m: float
    z_m: float
    pitch_rad: float
    face_x_m: float
    q: dict
    q_lift: dict
    flat: dict
    margins: dict

    @property
    def margin_m(self) -> float:
        return min(self.margins.values())


class Problem:
    """One lift at one step height (``height_m``; None: the height is a variable to
    maximise) with the standing pods' flat/tilted choice ``flat``.

    Variables u: [H (if free), z, theta, face x, then 4 joint angles per standing leg (in
    :data:`LEGS` order), then the lifting leg's at each of :data:`PHASES`].  ``eq(u)`` = 0
    and ``ineq(u)`` >= 0 are the kinematic conditions; ``margins(u)`` the support margin
    at each phase (the CoM with the lifting leg there, over the standing pods)."""

    def __init__(
        self,
        cfg: Config,
        lift: Lift,
        flat: dict,
        height_m=None,
        payload_kg=0.0,
        theta1_max_rad: float | None = None,
    ):
        rb, g = cfg.robot, cfg.gait
        self.cfg, self.lift, self.flat = cfg, lift, dict(flat)
        self.height_m = height_m
        self.stand = [x for x in LEGS if x != lift.leg]
        self.geo = {x: LegGeometry(rb, x) for x in LEGS}
        self.r = rb.track_tip_radius_m
        self.a4 = rb.dh[3].a_m
        self.clear = g.lift_clearance_m
        self.lam_max = math.radians(g.land_pitch_deg)
        self.hx, self.hz = 0.5 * rb.body_length_m, 0.5 * rb.body_height_m
        self.link_r = 0.5 * max(rb.link2.thickness_m, rb.link3.thickness_m)
        self.mass = rb.body_mass_kg + payload_kg + sum(self.geo[x].mass_kg for x in LEGS)
        self.n0 = 1 if height_m is None else 0
        lo = [0.0] * self.n0 + [0.05, math.radians(-30.0), -1.5]
        hi = [1.5] * self.n0 + [1.5, math.radians(60.0), 1.5]
        for x in self.stand + [lift.leg] * 3:
            a, b = joint_limits(rb, x)
            if theta1_max_rad is not None:  # the shoulder yaw held within +-theta1_max
                a[0], b[0] = max(a[0], -theta1_max_rad), min(b[0], theta1_max_rad)
            lo += list(a)
            hi += list(b)
        self.bounds = list(zip(lo, hi, strict=True))
        self.roles = [(x, "stand") for x in self.stand] + [(lift.leg, k) for k in PHASES]
        self._cache: dict = {}
        self._blocks: dict = {}

    # -------------------------------------------------------------- unpacking
    def split(self, u):
        u = np.asarray(u, float)
        H = float(u[0]) if self.n0 else float(self.height_m)
        z, th, face = (float(v) for v in u[self.n0 : self.n0 + 3])
        k = self.n0 + 3
        q = {x: u[k + 4 * i : k + 4 * i + 4] for i, x in enumerate(self.stand)}
        q_off, q_over, q_land = u[k + 12 : k + 16], u[k + 16 : k + 20], u[k + 20 : k + 24]
        return H, z, th, face, q, q_off, q_over, q_land

    def _eval(self, u):
        """(eq, ineq, edge distances, (CoMs, support points)) at ``u``; cached, and so is
        each leg's part (a finite-difference step in one leg's angles redoes that leg)."""
        u = np.asarray(u, float)
        key = u.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        if len(self._cache) > 4096:
            self._cache.clear()
            self._blocks.clear()
        H, z, th, face = self.split(u)[:4]
        head = u[: self.n0 + 3].tobytes()
        R, o = BodyPose(z, th).rotation(), np.array([0.0, 0.0, z])
        eq, ineq, pts, mcs = [], [], [], []
        k = self.n0 + 3
        for j, role in enumerate(self.roles):
            qj = u[k + 4 * j : k + 4 * j + 4]
            bkey = (j, head, qj.tobytes())
            blk = self._blocks.get(bkey)
            if blk is None:
                blk = self._block(role, qj, R, o, face, H)
                self._blocks[bkey] = blk
            eq += blk[0]
            ineq += blk[1]
            pts += blk[2]
            mcs.append(blk[3])
        # body box: its side outline out of the step, above the ground
        corners = [o + R @ np.array([sx * self.hx, 0.0, sz * self.hz]) for sx, sz in _BOX]
        xz = [c[[0, 2]] for c in corners]
        ineq += [c[1] for c in xz]
        ineq += [pod_step_clearance(p, s, face, H) for p, s in zip(xz[:-1], xz[1:], strict=True)]
        ns = len(self.stand)
        mc_stand = sum(mcs[:ns])
        pts = np.array(pts)
        hull = convex_hull(pts)
        coms, lines = [], []
        for mc in mcs[ns:]:
            com = o + R @ ((mc_stand + mc) / self.mass)
            coms.append(com[:2])
            lines.append(_edge_distances(com[:2], hull))
        out = (np.array(eq), np.array(ineq), np.concatenate(lines), (coms, pts))
        self._cache[key] = out
        return out

    def _block(self, role, q4, R, o, face, H):
        """One leg's part: (eq, ineq, support points, sum of m c) for ``role`` (a standing
        leg, or the lifting leg at one of :data:`PHASES`)."""
        leg, phase = role
        r = self.r
        ank, tip, mc, knee = self.geo[leg].points(q4)
        eq, ineq, pts = [], [], []
        # the links (shoulder-knee, knee-ankle; half their thickness round the segment)
        # out of the step and above the ground
        lk = [(o + R @ p)[[0, 2]] for p in (self.geo[leg].p0, knee, ank)]
        ineq += [lk[1][1] - self.link_r, lk[2][1] - self.link_r]
        ineq += [
            pod_step_clearance(a, b, face, H) - self.link_r
            for a, b in zip(lk[:-1], lk[1:], strict=True)
        ]
        lead, trail = (o + R @ p for p in _lead_trail(leg, ank, tip))
        ineq.append(lead[0] - trail[0])
        if phase == "stand":
            surf = (H if leg in self.lift.on_top else 0.0) + r
            eq.append(trail[2] - surf)
            if self.flat[leg]:
                eq.append(lead[2] - surf)
                pts += [lead[:2], trail[:2]]
            else:
                ineq += _tilt(lead, trail, STAND_PITCH_MAX_RAD)
                pts.append(trail[:2])
            if leg in self.lift.on_top:
                ineq += [lead[0] - (face + r), trail[0] - (face + r)]
            else:
                ineq += [face - r - lead[0], face - r - trail[0]]
        elif phase == "off":  # standing on the ground before the face, as it lifts off
            eq.append(trail[2] - r)
            ineq += _tilt(lead, trail, STAND_PITCH_MAX_RAD)
            ineq += [face - r - lead[0], face - r - trail[0]]
        elif phase == "over":
            eq += [lead[0] - (face + r), lead[2] - (H + r + self.clear)]
            ineq += _tilt(lead, trail, self.lam_max)
            ineq.append(pod_step_clearance(lead[[0, 2]], trail[[0, 2]], face, H) - r)
        else:  # landed: flat on the top (raised at its leading end, it would cut the edge)
            eq += [lead[2] - (H + r), trail[2] - (H + r)]
            ineq.append(lead[0] - (face + r))
        return eq, ineq, pts, mc

    def eq(self, u) -> np.ndarray:
        return self._eval(u)[0]

    def ineq(self, u) -> np.ndarray:
        return self._eval(u)[1]

    def margins(self, u) -> np.ndarray:
        """The support margin (:func:`stability.support_margin`) at each of
        :data:`PHASES`."""
        coms, pts = self._eval(u)[3]
        return np.array([support_margin(c, pts) for c in coms])

    def check(self, u, margin_m: float | None = None) -> bool:
        """The exact check of a pose: every condition met (and both margins >= ``margin_m``
        if given), every variable within its bounds."""
        u = np.asarray(u, float)
        if any(
            not lo - 1e-12 <= v <= hi + 1e-12 for v, (lo, hi) in zip(u, self.bounds, strict=True)
        ):
            return False
        eq, ineq = self._eval(u)[:2]
        if np.any(np.abs(eq) > _EQ_TOL) or np.any(ineq < -_INEQ_TOL):
            return False
        return margin_m is None or bool(np.all(self.margins(u) >= margin_m - _INEQ_TOL))

    # -------------------------------------------------------------- results
    def pose(self, u) -> StablePose:
        H, z, th, face, q, q_off, q_over, q_land = self.split(u)
        m = self.margins(u)
        return StablePose(
            lift=self.lift,
            height_m=H,
            z_m=z,
            pitch_rad=th,
            face_x_m=face,
            q={x: tuple(float(v) for v in q[x]) for x in self.stand},
            q_lift={
                k: tuple(float(v) for v in qq)
                for k, qq in zip(PHASES, (q_off, q_over, q_land), strict=True)
            },
            flat=dict(self.flat),
            margins={k: float(v) for k, v in zip(PHASES, m, strict=True)},
        )

    def vector(self, p: StablePose) -> np.ndarray:
        """The variables of a pose (found by this or another problem of the same lift)."""
        head = [p.height_m] * self.n0 + [p.z_m, p.pitch_rad, p.face_x_m]
        legs = [p.q[x] for x in self.stand] + [p.q_lift[k] for k in PHASES]
        return np.concatenate([head] + [np.asarray(v, float) for v in legs])

    def starts(self, height0_m: float) -> list[np.ndarray]:
        """Fixed starting poses: every leg at home, the body level or pitched 20 deg
        nose-up at its home height (shoulders 0.27 m up) or 0.1 m higher, the face 0.2 m
        ahead of the lifting shoulder."""
        rb = self.cfg.robot
        sx = leg_base_position(rb, self.lift.leg)[0]
        legs = np.concatenate(
            [home_angles(rb, x) for x in self.stand] + [home_angles(rb, self.lift.leg)] * 3
        )
        out = []
        for z, deg in itertools.product((0.27, 0.37), (0.0, 20.0)):
            head = [height0_m] * self.n0 + [z, math.radians(deg), sx + 0.20]
            out.append(np.concatenate([head, legs]))
        return out

    # -------------------------------------------------------------- solving
    def _jac(self, u) -> np.ndarray:
        """Forward-difference Jacobian of [eq, ineq, margins] (one pass, cached)."""
        u = np.asarray(u, float)
        key = ("jac", u.tobytes())
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        f0 = np.concatenate(self._eval(u)[:3])
        J = np.empty((len(f0), len(u)))
        for i in range(len(u)):
            step = _FD_STEP if u[i] + _FD_STEP <= self.bounds[i][1] else -_FD_STEP
            v = u.copy()
            v[i] += step
            J[:, i] = (np.concatenate(self._eval(v)[:3]) - f0) / step
        self._cache[key] = J
        return J

    def solve(self, u0, margin_m: float | None = None, maxiter: int = 50):
        """One local solve from ``u0``.  Height free: the highest H (both margins... every
        margin >= ``margin_m`` if given).  Height fixed: the largest least margin.  Returns
        the variables if the result passes :meth:`check` (at ``margin_m``), else None."""
        n = len(self.bounds)
        ne, ni = len(self.eq(u0)), len(self.ineq(u0))
        nm = len(PHASES)
        k = ne + ni  # the rows of the edge distances in the Jacobian
        lo, hi = np.array([b[0] for b in self.bounds]), np.array([b[1] for b in self.bounds])
        if self.n0:  # maximise H

            def ineq(u):
                e, i, d, _ = self._eval(u)
                return i if margin_m is None else np.concatenate([i, d - margin_m])

            def ineq_jac(u):
                J = self._jac(u)
                return J[ne : ne + ni] if margin_m is None else np.vstack([J[ne : ne + ni], J[k:]])

            grad = np.zeros(n)
            grad[0] = -1.0
            res = minimize(
                lambda u: -u[0],
                np.clip(u0, lo, hi),
                jac=lambda u: grad,
                method="SLSQP",
                bounds=self.bounds,
                constraints=[
                    {"type": "eq", "fun": self.eq, "jac": lambda u: self._jac(u)[:ne]},
                    {"type": "ineq", "fun": ineq, "jac": ineq_jac},
                ],
                options={"maxiter": maxiter, "ftol": 1e-8},
            )
            u = np.clip(res.x, lo, hi)
        else:  # maximise t, the least margin
            grad = np.zeros(n + 1)
            grad[-1] = -1.0
            one = np.ones((nm * _N_EDGES, 1))

            def ineq(v):
                e, i, d, _ = self._eval(v[:n])
                return np.concatenate([i, d - v[n]])

            def ineq_jac(v):
                J = self._jac(v[:n])
                return np.block([[J[ne : ne + ni], np.zeros((ni, 1))], [J[k:], -one]])

            u0 = np.clip(u0, lo, hi)
            v0 = np.r_[u0, float(np.min(self.margins(u0)))]
            res = minimize(
                lambda v: -v[-1],
                v0,
                jac=lambda v: grad,
                method="SLSQP",
                bounds=self.bounds + [(-1.0, 1.0)],
                constraints=[
                    {
                        "type": "eq",
                        "fun": lambda v: self.eq(v[:n]),
                        "jac": lambda v: np.hstack([self._jac(v[:n])[:ne], np.zeros((ne, 1))]),
                    },
                    {"type": "ineq", "fun": ineq, "jac": ineq_jac},
                ],
                options={"maxiter": maxiter, "ftol": 1e-8},
            )
            u = np.clip(res.x[:n], lo, hi)
        return u if self.check(u, margin_m) else None


PHASES = ("off", "over", "land")
_FD_STEP = 1e-7
CLIMB_STEP_H = 2.0  # a climb raises the height cap this much (in h) a solve
_BOX = ((-1, -1), (1, -1), (1, 1))


_N_EDGES = 6  # a support polygon of three pods has at most six edges


def _tilt(lead, trail, max_rad: float) -> list:
    """A pod's leading end not lower than its trailing end, by at most ``max_rad``."""
    rise = lead[2] - trail[2]
    return [rise, math.sin(max_rad) * float(np.linalg.norm(lead - trail)) - rise]


def _edge_distances(p, hull) -> np.ndarray:
    """Signed distances (inside positive) of ``p`` from the lines of a counter-clockwise
    convex polygon's edges, padded to :data:`_N_EDGES` with their largest.  Inside, the
    least is :func:`stability.support_margin`; outside, some is negative: the smooth form
    of "margin >= m" that the solver is given (the check uses the margin itself)."""
    n = len(hull)
    if n < 3:
        return np.full(_N_EDGES, -1.0)
    e = np.roll(hull, -1, axis=0) - hull
    d = (e[:, 0] * (p[1] - hull[:, 1]) - e[:, 1] * (p[0] - hull[:, 0])) / np.hypot(e[:, 0], e[:, 1])
    return np.concatenate([d, np.full(_N_EDGES - n, d.max())])


def flat_choices(stand) -> list[dict]:
    """Every flat/tilted choice of the standing pods, all flat first."""
    return [
        dict(zip(stand, bits, strict=True))
        for bits in itertools.product((True, False), repeat=len(stand))
    ]
