"""MuJoCo engine queries in the project's own types (contacts, rays, link kinematics,
rendering, the project's quaternion and Euler conventions): the bulk of
``MujocoEngine``'s read side."""

from __future__ import annotations

import math

import mujoco
import numpy as np

from .base import BASE_LINK, Contact, LinkState, RayHit, SimError, display_available


def xyzw(q_wxyz) -> tuple:
    return (float(q_wxyz[1]), float(q_wxyz[2]), float(q_wxyz[3]), float(q_wxyz[0]))


def link_kinematics(eng, links):
    """The links' kinematics: MuJoCo's arrays read once for all the links, as floats."""
    m, d = eng.m, eng.d
    bodies = [eng._link_body[k] for k in links]
    vel = np.zeros(6)
    q = np.zeros(4)
    ximat = d.ximat
    vels, quats = [], []
    for b in bodies:
        mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)
        vels.append(vel.tolist())
        mujoco.mju_mat2Quat(q, ximat[b])
        quats.append(q.tolist())
    xipos, xpos, xquat = d.xipos[bodies].tolist(), d.xpos[bodies].tolist(), d.xquat[bodies]
    ipos, iquat = m.body_ipos[bodies].tolist(), m.body_iquat[bodies]
    iq = iquat[:, [1, 2, 3, 0]].tolist()
    fq = xquat[:, [1, 2, 3, 0]].tolist()
    return [
        LinkState(
            tuple(xipos[i]),
            (qq[1], qq[2], qq[3], qq[0]),
            tuple(ipos[i]),
            tuple(iq[i]),
            tuple(xpos[i]),
            tuple(fq[i]),
            tuple(v[3:6]),
            tuple(v[0:3]),
        )
        for i, (v, qq) in enumerate(zip(vels, quats, strict=True))
    ]


def link_com_positions(eng, links) -> np.ndarray:
    """World centres of mass of the links (n x 3): :func:`link_kinematics`'s
    ``com_position_m``, without the rest."""
    lb = eng._link_body
    return eng.d.xipos[[lb[k] for k in links]]


def contacts(eng, other: int | None = None) -> list[Contact]:
    """The robot's contacts with the world (MuJoCo filters robot-robot pairs out): the
    contact arrays read once, then plain Python on their lists."""
    d = eng.d
    n = d.ncon
    if n == 0:
        return []
    con = d.contact
    geom = con.geom.tolist()
    gl = eng._geom_link
    gb = eng._geom_body
    out = []
    pos = frame = force = None
    for i, (g1, g2) in enumerate(geom):
        if g1 in gb:  # world geom first: the normal points from it to the robot
            body, link, sign = gb[g1], gl[g2], 1.0
        elif g2 in gb:
            body, link, sign = gb[g2], gl[g1], -1.0
        else:
            continue
        if other is not None and body != other:
            continue
        if pos is None:  # the arrays, once, only when some contact is the robot's
            pos = con.pos.tolist()
            frame = con.frame[:, :3].tolist()
            force = d.efc_force[con.efc_address].tolist()
        nx, ny, nz = frame[i]
        out.append(
            Contact(
                body,
                int(link),
                BASE_LINK,
                tuple(pos[i]),
                (nx * sign, ny * sign, nz * sign),
                force[i],
            )  # fmt: skip
        )
    return out


def apply_force(eng, link: int, force_n, position_m) -> None:
    """A world-frame force at a world point of one of the robot's links (lasts one step:
    ``xfrc_applied`` is cleared after it)."""
    b = eng._link_body[link]
    f = np.asarray(force_n, dtype=float)
    r = np.asarray(position_m, dtype=float) - eng.d.xipos[b]
    eng.d.xfrc_applied[b, :3] += f
    eng.d.xfrc_applied[b, 3:] += np.cross(r, f)
    eng._pending_force = True


def apply_forces(eng, items) -> None:
    """:func:`apply_force` for each ``(link, force_n, position_m)`` of ``items``."""
    for link, force_n, position_m in items:
        apply_force(eng, link, force_n, position_m)


def link_contact_points(eng, links) -> list[list[tuple]]:
    """Per link of ``links``: the points ((x, y, z) floats) of its contacts with the world,
    in the order of :func:`contacts` (the same numbers as its ``position_m``), in plain
    Python on the contact list (a step has a handful)."""
    out: list[list[tuple]] = [[] for _ in links]
    d = eng.d
    if d.ncon == 0:
        return out
    con = d.contact
    gb = eng._geom_body
    gl = _geom_links(eng)
    slot = {int(k): i for i, k in enumerate(links)}
    pos = None
    for i, (g1, g2) in enumerate(con.geom.tolist()):
        if g1 in gb:
            j = slot.get(gl[g2])
        elif g2 in gb:
            j = slot.get(gl[g1])
        else:
            continue
        if j is None:
            continue
        if pos is None:
            pos = con.pos.tolist()
        out[j].append(tuple(pos[i]))
    return out


def _geom_links(eng) -> list[int]:
    """``eng._geom_link`` as a list (kept while it is the same array)."""
    hit = getattr(eng, "_geom_links_cache", None)
    if hit is not None and hit[0] is eng._geom_link:
        return hit[1]
    gl = eng._geom_link.tolist()
    eng._geom_links_cache = (eng._geom_link, gl)
    return gl


def ray_test(eng, starts, ends):
    """(hit body id or -1, hit fraction, hit point) per ray; the rays see the world
    only (the robot never blocks them).  Rays from one point (the range sensor's fan)
    are cast in one ``mj_multiRay``."""
    starts = np.asarray(starts, dtype=float).reshape(-1, 3)
    ends = np.asarray(ends, dtype=float).reshape(-1, 3)
    n = len(ends)
    group = eng._world_group
    vec = ends - starts
    gid = np.full(n, -1, dtype=np.int32)
    dist = np.full(n, -1.0)
    if n > 1 and np.all(starts == starts[0]):
        mujoco.mj_multiRay(
            eng.m,
            eng.d,
            starts[0],
            vec.ravel(),
            group,
            1,
            -1,
            gid,
            dist,
            None,
            n,
            mujoco.mjMAXVAL,
        )
    else:
        one = np.zeros(1, dtype=np.int32)
        for i in range(n):
            dist[i] = mujoco.mj_ray(eng.m, eng.d, starts[i], vec[i], group, 1, -1, one)
            gid[i] = one[0]
    out = []
    gb = eng._geom_body
    for i in range(n):
        g, x = int(gid[i]), float(dist[i])
        if 0.0 <= x <= 1.0 and g in gb:  # within the segment (units of |vec|)
            out.append(RayHit(gb[g], x, starts[i] + vec[i] * x))
        else:
            out.append(RayHit(-1, 1.0, ends[i].copy()))
    return out


def render_rgb(eng, eye, target, up=(0, 0, 1), width=480, height=320, fov_deg=40.0):
    if mujoco.GLContext.__module__ == "mujoco.glfw" and not display_available():
        # a window backend without a display: refused before glfw tries (a second try in
        # the same process can crash it); the backend is chosen when mujoco is imported
        raise SimError(
            "MuJoCo cannot render here: no display for its window backend "
            "(set MUJOCO_GL=egl before the run)"
        )
    try:
        renderer = mujoco.Renderer(eng.m, height, width)
    except Exception as exc:  # no OpenGL context on a headless machine
        raise SimError(f"MuJoCo cannot render here: {exc}") from None
    cam = mujoco.MjvCamera()
    e, t = np.asarray(eye, float), np.asarray(target, float)
    dv = e - t
    cam.lookat[:] = t
    cam.distance = float(np.linalg.norm(dv))
    cam.azimuth = math.degrees(math.atan2(dv[1], dv[0])) + 180.0
    cam.elevation = -math.degrees(math.asin(dv[2] / cam.distance))
    # drawing only, restored after: the view's vertical angle, a headlight (the model has
    # no light), every geom group (the robot's geoms are in group 3, hidden by default)
    vis = eng.m.vis
    kept = (vis.global_.fovy, vis.headlight.active, *map(np.copy, (vis.headlight.ambient,
            vis.headlight.diffuse)))  # fmt: skip
    vis.global_.fovy, vis.headlight.active = float(fov_deg), 1
    vis.headlight.ambient[:], vis.headlight.diffuse[:] = 0.4, 0.6
    opt = mujoco.MjvOption()
    opt.geomgroup[:] = 1
    try:
        renderer.update_scene(eng.d, cam, opt)
        img = renderer.render()
    finally:
        vis.global_.fovy, vis.headlight.active = kept[0], kept[1]
        vis.headlight.ambient[:], vis.headlight.diffuse[:] = kept[2], kept[3]
        renderer.close()
    return img


def _euler(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    return (
        math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y)),
        math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x)))),
        math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)),
    )


def euler(orientation_quat) -> np.ndarray:
    """Roll, pitch, yaw of a quaternion (x, y, z, w): the project's convention (PyBullet's
    ``getEulerFromQuaternion``)."""
    return np.array(_euler(*orientation_quat))


def euler_rows(quats_xyzw: np.ndarray) -> np.ndarray:
    """:func:`euler` of each row (a block's samples), (n, 3), computed by the very
    function the single step uses (libm through :mod:`math`).  numpy's own ``arctan2`` and
    ``arcsin`` take other code paths on some CPUs (AVX-512: the last bit differs for a few
    per cent of inputs), so a block and its steps would disagree there."""
    q = np.asarray(quats_xyzw, dtype=float)
    out = np.array([_euler(*row) for row in q.tolist()], dtype=float)
    return out.reshape(q.shape[0], 3)


def rotation(orientation_quat) -> np.ndarray:
    x, y, z, w = orientation_quat
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


def quaternion(euler_rad) -> tuple:
    r, p, y = (0.5 * float(v) for v in euler_rad)
    cr, sr, cp, sp, cy, sy = (
        math.cos(r),
        math.sin(r),
        math.cos(p),
        math.sin(p),
        math.cos(y),
        math.sin(y),
    )
    return (
        sr * cp * cy - cr * sp * sy,
        cr * sp * cy + sr * cp * sy,
        cr * cp * sy - sr * sp * cy,
        cr * cp * cy + sr * sp * sy,
    )
