"""Reach with static stability: the highest step at which a leg lift can be statically
stable, besides reachable.

The walking gaits are quasi-static: a leg lifts only when the centre of mass lies inside
the support polygon of the standing pods with at least ``gait.stability_margin_m``.  A lift
that is reachable but cannot be statically stable in any pose is not reachable by such a
gait.  This module asks, for one :class:`reach.Lift` (of a gait's registry entry) and a
step height H,
whether some pose meets the kinematic conditions below and also puts the centre of mass
of the config's mass model (:func:`stability.com_body_model`: the body, a payload at its
origin, the links) inside the support polygon (:func:`stability.support_margin`) with that
margin, at each phase of the lift: lift-off (the lifting pod still where it stood; the
moment it leaves the ground), over the edge, and landed.

The pose: the body's centre height z, pitch theta (nose-up), the face's x (the body's
centre at x = y = 0), and every leg's four joint angles within their ranges.  **The legs
may leave their sagittal plane** (theta1 != 0, within its range or ``theta1_max_rad``): a
pod's lateral place relative to the body, so the body's lateral shift over the standing
pods, follows from theta1, as in the gaits' sways.  With ``theta1_max_rad`` = 0 the legs
stay in their sagittal planes and the body cannot shift sideways over its pods (the
centre of mass stays on the body's centre line).  One body pose and one placement of
the standing pods serve all three phases (the body does not move while the pod is in
the air).

Conditions (those of :mod:`reach`'s first study, in joint space, plus the lift-off and
the links):

- a standing pod's trailing end (front pod: its ankle, D-H frame 4; rear pod: its tip,
  frame 5) rests on its surface (its cap centre h/2 above the ground, or above the top if
  the leg is in ``on_top``), the leading end not lower and not behind it, the pod at most
  40 deg from flat.  A pod flat on its surface (both cap centres at h/2) supports at both
  ends, a tilted pod at its trailing end only: the same points rule as the gaits.  The
  search tries each flat/tilted choice of the standing pods;
- a pod on the top lies wholly over it (both cap centres a cap radius or more past the
  face); a pod on the ground, the lifting one at lift-off included, stays a cap radius or
  more before the face;
- over the edge: the lifting pod's leading cap centre ``lift_clearance_m`` above its
  resting height on the top, a cap radius past the face, the leading end raised by 0 to
  ``land_pitch_deg``, the pod (a capsule of radius h/2) clear of the step; landed: flat
  on the top (raised at its leading end with the other end behind the face, it would cut
  the edge), its leading cap a cap radius or more past the face;
- the body box (its side outline) and every leg's links (shoulder-knee, knee-ankle, half
  their thickness round them) out of the step and above the ground.

Not modelled: the links of one leg against another's or the body, the pods' widths and
their contacts with each other, and how the robot moves from one lift's pose to the next
(whole-body's forward roll, for instance).  Each search is local (``scipy.optimize``
SLSQP, finite-difference Jacobians, from fixed starting poses: deterministic): from a
checked pose at h/2 it climbs, raising a cap on H.  A result counts only if its pose
passes the exact check (:meth:`Problem.check`), so a limit it reports is a pose that
exists; the true limit may be higher if every path misses it.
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


# ----------------------------------------------------------------------------- searches
def climb(prob: Problem, u0, margin_m: float | None, step_m: float, path=None) -> np.ndarray:
    """From a checked pose ``u0`` (height free), raise the height: solve for the highest
    H with H capped at the last height + ``step_m``, again while the cap binds; a solve
    that ends unchecked is retried twice with half the step.  The last checked pose
    (each checked pose on the way appended to ``path`` as a :class:`StablePose`)."""
    u, cap, tries = np.asarray(u0, float), float(u0[0]) + step_m, 2
    top = prob.bounds[0][1]
    while cap <= top + 1e-12:
        prob.bounds[0] = (0.0, cap)
        r = prob.solve(u, margin_m)
        if r is None:
            if tries == 0:
                break
            tries, step_m = tries - 1, 0.5 * step_m
        else:
            u = r
            if path is not None:
                path.append(prob.pose(u))
            if r[0] < cap - 1e-6:
                break  # the highest pose this path finds, below the cap
        cap = float(u[0]) + step_m
    prob.bounds[0] = (0.0, top)
    return u


def _first_pose(prob: Problem, margin_m: float | None, height_m: float):
    """A checked pose at a low height from the fixed starts (the first that checks)."""
    top = prob.bounds[0][1]
    prob.bounds[0] = (0.0, height_m)
    try:
        for u0 in prob.starts(height_m):
            u = prob.solve(u0, margin_m)
            if u is not None:
                return u
        return None
    finally:
        prob.bounds[0] = (0.0, top)


def highest_pose(
    cfg: Config,
    lift: Lift,
    margin_m: float | None,
    payload_kg: float = 0.0,
    starts_from=(),
    path: list | None = None,
    theta1_max_rad: float | None = None,
) -> StablePose | None:
    """The highest step (and its pose) the search finds for ``lift``: kinematics only
    (``margin_m`` None: the standing pods may tilt, the margins are not asked) or with
    every margin >= ``margin_m`` (each flat/tilted choice of the standing pods tried).
    Each path starts from a checked pose at h/2 (or from ``starts_from``) and
    :func:`climb` s in steps of ``CLIMB_STEP_H`` h (its checked poses appended to
    ``path``).  None if no start gives a checked pose."""
    stand = [x for x in LEGS if x != lift.leg]
    choices = [dict.fromkeys(stand, False)] if margin_m is None else flat_choices(stand)
    h = cfg.h_m
    best: StablePose | None = None
    for flat in choices:
        prob = Problem(cfg, lift, flat, None, payload_kg, theta1_max_rad)
        u0s = [prob.vector(p) for p in starts_from]
        first = _first_pose(prob, margin_m, 0.5 * h)
        if first is not None:
            u0s.append(first)
        for u0 in u0s:
            if not prob.check(u0, margin_m):
                continue
            u = climb(prob, u0, margin_m, CLIMB_STEP_H * h, path)
            if best is None or u[0] > best.height_m:
                best = prob.pose(u)
    return best


def best_margin_pose(
    cfg: Config,
    lift: Lift,
    height_m: float,
    payload_kg: float = 0.0,
    starts_from=(),
    theta1_max_rad: float | None = None,
) -> StablePose | None:
    """At step height ``height_m``: the pose with the largest least support margin (over
    the lift's three phases) that the search finds, or None if it finds no pose meeting
    the kinematic conditions.  It starts from each pose of ``starts_from`` (with that
    pose's flat/tilted choice), or if there are none from the fixed starts with each
    choice."""
    stand = [x for x in LEGS if x != lift.leg]
    if starts_from:
        tries = [(p.flat, [p]) for p in starts_from]
    else:
        tries = [(flat, []) for flat in flat_choices(stand)]
    best: StablePose | None = None
    for flat, poses in tries:
        prob = Problem(cfg, lift, flat, height_m, payload_kg, theta1_max_rad)
        u0s = [prob.vector(p) for p in poses] if poses else prob.starts(height_m)
        for u0 in u0s:
            # a start that checks at this height counts too (the solve may not finish)
            for u in (prob.solve(u0, maxiter=150), u0 if prob.check(u0) else None):
                if u is not None:
                    p = prob.pose(u)
                    if best is None or p.margin_m > best.margin_m:
                        best = p
    return best


@dataclass(frozen=True)
class LiftReach:
    """One lift's limits (m): kinematic and statically stable, and the poses found."""

    lift: Lift
    kinematic_m: float
    stable_m: float
    kinematic_pose: StablePose | None
    stable_pose: StablePose | None
    path: tuple = ()  # the checked poses of the stable search's climbs


def lift_reach(
    cfg: Config, lift: Lift, payload_kg: float = 0.0, theta1_max_rad: float | None = None
) -> LiftReach:
    """Both limits of ``lift``.  The kinematic search also starts from the stable pose,
    and a stable pose is a reachable one, so the stable limit never exceeds the
    kinematic one."""
    path: list = []
    m = cfg.gait.stability_margin_m
    stable = highest_pose(cfg, lift, m, payload_kg, (), path, theta1_max_rad)
    starts = () if stable is None else (stable,)
    kin = highest_pose(cfg, lift, None, payload_kg, starts, None, theta1_max_rad)
    if stable is not None and (kin is None or kin.height_m < stable.height_m):
        kin = stable
    return LiftReach(
        lift,
        0.0 if kin is None else kin.height_m,
        0.0 if stable is None else stable.height_m,
        kin,
        stable,
        tuple(path),
    )


@dataclass(frozen=True)
class GaitReach:
    """A gait's reach (m): the least over its lifts, kinematic and statically stable,
    and the lift that sets each."""

    gait: str
    kinematic_m: float
    stable_m: float
    kinematic_leg: str
    stable_leg: str
    lifts: dict  # lifting leg -> LiftReach


def reach_limits(
    cfg: Config,
    gaits: dict,
    payload_kg: float = 0.0,
    progress=None,
    theta1_max_rad: float | None = None,
) -> list[GaitReach]:
    """Each gait's reach (``gaits``: gait name -> its lifts, :class:`Lift` or ``(leg,
    on_top)`` pairs, as the gait registry holds them): :func:`lift_reach` for each of its
    lifts (a lift two gaits share is searched once); ``progress(done, total, lift)`` after
    each lift searched."""
    lifts = {g: tuple(x if isinstance(x, Lift) else Lift(*x) for x in v) for g, v in gaits.items()}
    todo: list[Lift] = []
    for gait in lifts:
        todo += [x for x in lifts[gait] if x not in todo]
    found: dict[Lift, LiftReach] = {}
    for i, lift in enumerate(todo):
        found[lift] = lift_reach(cfg, lift, payload_kg, theta1_max_rad)
        if progress is not None:
            progress(i + 1, len(todo), lift)
    out = []
    for gait in lifts:
        per = {x.leg: found[x] for x in lifts[gait]}
        k = min(per, key=lambda leg: per[leg].kinematic_m)
        s = min(per, key=lambda leg: per[leg].stable_m)
        out.append(GaitReach(gait, per[k].kinematic_m, per[s].stable_m, k, s, per))
    return out


def lift_pose_at(
    cfg: Config,
    lift: Lift,
    height_m: float,
    found: LiftReach | None = None,
    payload_kg: float = 0.0,
    theta1_max_rad: float | None = None,
):
    """:func:`best_margin_pose` at ``height_m``, starting (if ``found``, a
    :func:`lift_reach` result, is given) from the pose nearest in height of each
    flat/tilted choice on the stable search's climbs."""
    near: dict = {}
    for p in () if found is None else found.path:
        key = tuple(sorted(p.flat.items()))
        if key not in near or abs(p.height_m - height_m) < abs(near[key].height_m - height_m):
            near[key] = p
    starts = list(near.values())
    return best_margin_pose(cfg, lift, height_m, payload_kg, starts, theta1_max_rad)


def pod_ends_world(cfg: Config, p: StablePose) -> dict:
    """World (x, y, z) of each pod's (leading, trailing) end in a pose: the standing
    legs by name, the lifting leg as "<leg> <phase>"."""
    R, o = BodyPose(p.z_m, p.pitch_rad).rotation(), np.array([0.0, 0.0, p.z_m])
    out = {}
    items = list(p.q.items()) + [(f"{p.lift.leg} {k}", q) for k, q in p.q_lift.items()]
    for name, q in items:
        leg = name.split()[0]
        ank, tip, _, _ = LegGeometry(cfg.robot, leg).points(q)
        out[name] = tuple(o + R @ e for e in _lead_trail(leg, ank, tip))
    return out


def describe_pose(cfg: Config, p: StablePose | None) -> str:
    """One line: the margins, the body, each standing pod's trailing end and the lifting
    pod's leading end (x from the face: x-face; world y) and theta1."""
    if p is None:
        return "no pose found"
    ends = pod_ends_world(cfg, p)
    parts = [
        "margin "
        + "/".join(f"{1000 * p.margins[k]:.1f}" for k in PHASES)
        + " mm (lift-off/over/landed)",
        f"body centre {p.z_m:.3f} m up at x-face {-p.face_x_m:+.3f}, pitch "
        f"{math.degrees(p.pitch_rad):.1f} deg",
    ]
    for leg, q in p.q.items():
        lead, trail = ends[leg]
        parts.append(
            f"{leg} {'flat' if p.flat[leg] else 'tilted'} at x-face {trail[0] - p.face_x_m:+.3f}"
            f" y {trail[1]:+.3f} theta1 {math.degrees(q[0]):+.0f} deg"
        )
    for k in PHASES:
        lead, trail = ends[f"{p.lift.leg} {k}"]
        parts.append(
            f"{p.lift.leg} {k} lead at x-face {lead[0] - p.face_x_m:+.3f} y {lead[1]:+.3f}"
            f" theta1 {math.degrees(p.q_lift[k][0]):+.0f} deg"
        )
    return "; ".join(parts)


__all__ = [
    "PHASES",
    "GaitReach",
    "LegGeometry",
    "LiftReach",
    "Problem",
    "StablePose",
    "best_margin_pose",
    "describe_pose",
    "lift_pose_at",
    "pod_ends_world",
    "flat_choices",
    "highest_pose",
    "lift_reach",
    "pod_step_clearance",
    "reach_limits",
]
