"""Generate the robot's URDF from the D-H table and the config.

A dimension changes in one place: the config.
``python -m cricket_batch.model.urdfgen --config configs/default.toml``.

Link frames follow the D-H convention exactly: the URDF joint ``{leg}_j{i}`` rotates about
the z axis of the paper's frame i and its position equals theta_i; ``{leg}_j1``'s frame is
the D-H frame 1 (the shoulder).  ``{leg}_track_tip`` is fixed at the frame-5 origin.

Two track models share everything but the outer segment (see urdf/cricket/README.md):

* ``traction`` (default): the outer segment ``{leg}_l4`` is one rigid pod, a box between
  two end cylinders (a stadium of height h) - the belt is simulated by traction forces
  applied at its contacts (``cricket_batch.robot.TractionTracks``).
* ``rollers``: the pod carries ``n`` driven rollers ``{leg}_roller{k}`` (continuous
  joints, velocity-controlled) and no belt collision of its own.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path
from xml.sax.saxutils import quoteattr

import numpy as np

from .config import LEGS, Config, ConfigError, load_config
from .kinematics import home_angles, joint_limits, leg_base_transform

_COLORS = {
    "body": "0.25 0.30 0.35 1",
    "leg": "0.85 0.55 0.15 1",
    "track": "0.08 0.08 0.08 1",
    "roller": "0.3 0.3 0.3 1",
}


def _box_inertia(m: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    return (m * (y * y + z * z) / 12, m * (x * x + z * z) / 12, m * (x * x + y * y) / 12)


def _cyl_inertia_z(m: float, r: float, length: float) -> tuple[float, float, float]:
    ixx = m * (3 * r * r + length * length) / 12
    return (ixx, ixx, m * r * r / 2)


def _rpy(R: np.ndarray) -> tuple[float, float, float]:
    """URDF rpy (fixed-axis X-Y-Z) of a rotation matrix."""
    sy = -R[2, 0]
    pitch = math.asin(max(-1.0, min(1.0, sy)))
    if abs(math.cos(pitch)) > 1e-9:
        roll = math.atan2(R[2, 1], R[2, 2])
        yaw = math.atan2(R[1, 0], R[0, 0])
    else:  # gimbal lock
        roll = math.atan2(-R[1, 2], R[1, 1])
        yaw = 0.0
    return roll, pitch, yaw


def _f(*v: float) -> str:
    return " ".join(f"{x:.9g}" for x in v)


def _inertial(
    m: float, xyz: tuple[float, float, float], inertia: tuple, rotor_kg_m2: float = 0.0
) -> str:
    """``rotor_kg_m2`` adds a motor's reflected rotor inertia about the link's z axis (the
    joint axis of every leg link), as a thin disc (J about z, J/2 about x and y, which keeps
    the triangle inequality): PyBullet has no joint armature."""
    ixx, iyy, izz = inertia
    ixx, iyy, izz = ixx + rotor_kg_m2 / 2, iyy + rotor_kg_m2 / 2, izz + rotor_kg_m2
    return (
        f'    <inertial><origin xyz="{_f(*xyz)}" rpy="0 0 0"/><mass value="{m:.9g}"/>'
        f'<inertia ixx="{ixx:.9g}" ixy="0" ixz="0" iyy="{iyy:.9g}" iyz="0" izz="{izz:.9g}"/>'
        "</inertial>\n"
    )


def _shape(kind: str, geom: str, xyz, color: str | None = None) -> str:
    name = next((k for k, v in _COLORS.items() if v == color), "c")
    mat = f'<material name="{name}"><color rgba="{color}"/></material>' if color else ""
    origin = f'<origin xyz="{_f(*xyz)}" rpy="0 0 0"/>'
    return f"    <{kind}>{origin}<geometry>{geom}</geometry>{mat}</{kind}>\n"


def _box(x, y, z) -> str:
    return f'<box size="{_f(x, y, z)}"/>'


def _cyl(r, length) -> str:
    return f'<cylinder radius="{r:.9g}" length="{length:.9g}"/>'


def _leg_links(cfg: Config, leg: str, track_model: str) -> list[tuple[str, str]]:
    """(name, inner XML) of the four links of one leg."""
    rb = cfg.robot
    dh = rb.dh
    jr = cfg.motors.leg.reflected_inertia_kg_m2
    r_pod = rb.track_tip_radius_m
    w_pod = rb.track_width_m
    # link 1: shoulder housing (between frame 1 and frame 2 origins, a1 = b1 = 0)
    links = []
    m1 = rb.link1_mass_kg
    links.append(
        (
            f"{leg}_l1",
            _inertial(m1, (0, 0, 0), _cyl_inertia_z(m1, 0.03, 0.06), jr)
            + _shape("visual", _cyl(0.03, 0.06), (0, 0, 0), _COLORS["leg"]),
        )
    )
    for i, lm in ((1, rb.link2), (2, rb.link3)):
        b, a = dh[i].b_m, dh[i].a_m
        beam = _box(a, lm.thickness_m, lm.width_m)
        links.append(
            (
                f"{leg}_l{i + 1}",
                _inertial(
                    lm.mass_kg,
                    (a / 2, 0, b),
                    _box_inertia(lm.mass_kg, a, lm.thickness_m, lm.width_m),
                    jr,
                )
                + _shape("visual", beam, (a / 2, 0, b), _COLORS["leg"])
                + _shape("visual", _box(0.03, 0.03, abs(b) + 1e-3), (0, 0, b / 2), _COLORS["leg"])
                + _shape("collision", beam, (a / 2, 0, b)),
            )
        )
    b4, a4 = dh[3].b_m, dh[3].a_m
    ov = rb.track_overhang_m
    mt = rb.track_mass_kg
    pod_len = a4 + 2 * ov
    pod = _inertial(
        mt, (a4 / 2, 0, b4), _box_inertia(mt, pod_len + 2 * r_pod, 2 * r_pod, w_pod), jr
    )
    pod += _shape("visual", _box(pod_len, 2 * r_pod, w_pod), (a4 / 2, 0, b4), _COLORS["track"])
    for xe in (-ov, a4 + ov):
        pod += _shape("visual", _cyl(r_pod, w_pod), (xe, 0, b4), _COLORS["track"])
    if track_model == "traction":
        pod += _shape("collision", _box(pod_len, 2 * r_pod, w_pod), (a4 / 2, 0, b4))
        for xe in (-ov, a4 + ov):
            pod += _shape("collision", _cyl(r_pod, w_pod), (xe, 0, b4))
    links.append((f"{leg}_l4", pod))

    return links


def _leg(cfg: Config, leg: str, track_model: str, n_rollers: int) -> list[str]:
    """The links and joints of one leg: links 1-4, joints j1-j4, the track tip, and the
    rollers of the ``rollers`` track model."""
    rb = cfg.robot
    dh = rb.dh
    out: list[str] = []
    T = leg_base_transform(rb, leg)
    lo, hi = joint_limits(rb, leg)
    q0 = home_angles(rb, leg)
    links = _leg_links(cfg, leg, track_model)
    b4, a4 = dh[3].b_m, dh[3].a_m
    ov = rb.track_overhang_m
    mt = rb.track_mass_kg
    r_pod = rb.track_tip_radius_m
    w_pod = rb.track_width_m
    for name, body in links:
        out.append(f'  <link name="{name}">\n{body}  </link>\n')
    # joints j1..j4
    parents = ["body", f"{leg}_l1", f"{leg}_l2", f"{leg}_l3"]
    for i in range(4):
        if i == 0:
            xyz, rpy = tuple(T[:3, 3]), _rpy(T[:3, :3])
        else:
            prev = dh[i - 1]
            xyz, rpy = (prev.a_m, 0.0, prev.b_m), (prev.alpha_rad, 0.0, 0.0)
        mot = cfg.motors.leg
        out.append(
            f'  <joint name="{leg}_j{i + 1}" type="revolute">'
            f'<parent link="{parents[i]}"/><child link="{leg}_l{i + 1}"/>'
            f'<origin xyz="{_f(*xyz)}" rpy="{_f(*rpy)}"/><axis xyz="0 0 1"/>'
            f'<limit lower="{lo[i]:.9g}" upper="{hi[i]:.9g}" '
            f'effort="{mot.torque_limit_nm:.9g}" velocity="{mot.speed_limit_rad_s:.9g}"/>'
            f"<!-- home {q0[i]:.6f} rad --></joint>\n"
        )
    # track tip: fixed at the D-H frame 5 origin
    out.append(
        f'  <link name="{leg}_track_tip">'
        + _inertial(1e-4, (0, 0, 0), (1e-8, 1e-8, 1e-8)).strip()
        + "</link>\n"
    )
    out.append(
        f'  <joint name="{leg}_track_tip_joint" type="fixed"><parent link="{leg}_l4"/>'
        f'<child link="{leg}_track_tip"/><origin xyz="{_f(a4, 0, b4)}" rpy="0 0 0"/></joint>\n'
    )
    if track_model == "rollers":
        mr = 0.05 * mt / n_rollers
        xs = np.linspace(-ov, a4 + ov, n_rollers)
        for k, xk in enumerate(xs):
            out.append(
                f'  <link name="{leg}_roller{k}">'
                + _inertial(mr, (0, 0, 0), _cyl_inertia_z(mr, r_pod, w_pod)).strip()
                + _shape("collision", _cyl(r_pod, w_pod), (0, 0, 0)).strip()
                + "</link>\n"
            )
            out.append(
                f'  <joint name="{leg}_roller{k}_joint" type="continuous">'
                f'<parent link="{leg}_l4"/><child link="{leg}_roller{k}"/>'
                f'<origin xyz="{_f(xk, 0, b4)}" rpy="0 0 0"/><axis xyz="0 0 1"/></joint>\n'
            )
    return out


def build_urdf(cfg: Config, track_model: str = "traction", n_rollers: int = 6) -> str:
    """The URDF text for ``cfg``'s robot with the given track model."""
    rb = cfg.robot
    out = ['<?xml version="1.0"?>\n', f"<robot name={quoteattr('cricket')}>\n"]
    out.append('  <link name="body">\n')
    out.append(
        _inertial(
            rb.body_mass_kg,
            (0, 0, 0),
            _box_inertia(rb.body_mass_kg, rb.body_length_m, rb.body_width_m, rb.body_height_m),
        )
    )
    geom = _box(rb.body_length_m, rb.body_width_m, rb.body_height_m)
    out.append(_shape("visual", geom, (0, 0, 0), _COLORS["body"]))
    out.append(_shape("collision", geom, (0, 0, 0)))
    out.append("  </link>\n")

    for leg in LEGS:
        out += _leg(cfg, leg, track_model, n_rollers)
    out.append("</robot>\n")
    return "".join(out)


def write_urdf(
    cfg: Config, path: str | Path, track_model: str = "traction", n_rollers: int = 6
) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(build_urdf(cfg, track_model, n_rollers))
    return path


def _own_urdf(config: str | None) -> bool:
    """Does the config file itself set ``robot.urdf`` (not only a file it extends)?"""
    import tomllib

    if config is None:
        return False
    try:
        data = tomllib.loads(Path(config).read_text())
    except (OSError, ValueError):
        return False
    robot = data.get("robot")
    return isinstance(robot, dict) and "urdf" in robot


def _target(a, cfg: Config) -> Path:
    """Where the URDF goes: --out, or the config's own robot.urdf; never a URDF the config
    only inherits (the packaged robot's, tracked or in site-packages), never anything that
    is not a regular file of URDF text."""
    if a.out:
        out = Path(a.out)
    elif not _own_urdf(a.config):
        where = f"{a.config} sets" if a.config else "without --config, the default config sets"
        raise ConfigError(
            f"{where} no robot.urdf of its own, so the URDF would replace the packaged "
            f'{cfg.urdf_path}: add [robot] urdf = "my_robot.urdf" to the config or pass --out'
        )
    else:
        out = cfg.urdf_path
    if out.is_symlink() or (out.exists() and not out.is_file()):
        raise ConfigError(f"--out {out} is not a regular file (a link, a folder, a pipe)")
    if out.exists():
        with open(out, encoding="utf-8", errors="replace") as fh:
            head = fh.read(200).lstrip()
        if not head.startswith("<?xml") or "<robot" not in head:
            raise ConfigError(f"{out} exists and is not a URDF: remove it or pass another --out")
    return out


def main(argv: list[str] | None = None) -> None:
    """Write the URDF of ``--config`` (bad input: one line on stderr, exit status 2)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--config", default=None)
    ap.add_argument("--out", default=None, help="default: the config's own robot.urdf")
    ap.add_argument("--track-model", default="traction", choices=["traction", "rollers"])
    ap.add_argument("--rollers", type=int, default=6)
    a = ap.parse_args(argv)
    try:
        cfg = load_config(a.config)
        out = _target(a, cfg)
    except (ConfigError, OSError) as exc:
        ap.exit(2, f"error: {exc}\n")
    write_urdf(cfg, out, a.track_model, a.rollers)
    print(out)


if __name__ == "__main__":
    main()
