"""The ``[robot]`` numbers that the URDF defines, checked against the URDF.

The simulated body comes from the URDF file; the kinematics, the gaits, the height unit
``h`` and the row's ``robot_mass_kg`` come from ``[robot]``.  The two must agree, or a
row would record one robot while another ran (``--set robot.body_mass_kg=1e-6``).  Checked
when a trial starts and before a study runs: the masses of the body and of each leg link,
the body's box, the link beams' boxes, the pod's height ``h`` (twice its end cylinders'
radius) and width, the D-H offsets of joints 2-4 and each shoulder's position.  A URDF that
lacks a link or joint of these names is not checked there (it names its own robot).
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from functools import lru_cache
from pathlib import Path

from .config import LEGS, Config, ConfigError
from .kinematics import leg_base_position

REL_TOL = 1e-6  # the URDF writes 9-10 significant digits
ABS_TOL = 1e-9


def _floats(text: str | None) -> tuple[float, ...]:
    return tuple(float(v) for v in (text or "").split())


@lru_cache(maxsize=8)
def _parse(path: str, mtime_ns: int, size: int) -> dict[str, tuple[float, ...]]:
    """The numbers of the URDF at ``path`` that ``[robot]`` also holds, by name."""
    root = ET.parse(path).getroot()
    out: dict[str, tuple[float, ...]] = {}
    for link in root.iter("link"):
        name = link.get("name", "")
        mass = link.find("inertial/mass")
        if mass is not None:
            out[f"{name}.mass"] = _floats(mass.get("value"))
        box = link.find("collision/geometry/box")
        if box is None:
            box = link.find("visual/geometry/box")
        if box is not None:
            out[f"{name}.box"] = _floats(box.get("size"))
        cyl = link.find("visual/geometry/cylinder")
        if cyl is not None:
            out[f"{name}.cylinder"] = (float(cyl.get("radius")), float(cyl.get("length")))
    for joint in root.iter("joint"):
        origin = joint.find("origin")
        if origin is not None:
            out[f"{joint.get('name', '')}.xyz"] = _floats(origin.get("xyz", "0 0 0"))
    return out


def _expected(cfg: Config) -> dict[str, tuple[str, tuple[float, ...]]]:
    """URDF entry -> (the config keys it must match, the values they give)."""
    r = cfg.robot
    exp = {
        "body.mass": ("robot.body_mass_kg", (r.body_mass_kg,)),
        "body.box": (
            "robot.body_length_m/width_m/height_m",
            (r.body_length_m, r.body_width_m, r.body_height_m),
        ),
    }
    for leg in LEGS:
        exp[f"{leg}_l1.mass"] = ("robot.link1_mass_kg", (r.link1_mass_kg,))
        for i, lm in ((2, r.link2), (3, r.link3)):
            exp[f"{leg}_l{i}.mass"] = (f"robot.link{i}.mass_kg", (lm.mass_kg,))
            exp[f"{leg}_l{i}.box"] = (
                f"robot.link{i} / robot.dh[{i - 1}].a_m",
                (r.dh[i - 1].a_m, lm.thickness_m, lm.width_m),
            )
        exp[f"{leg}_l4.mass"] = ("robot.track_mass_kg", (r.track_mass_kg,))
        exp[f"{leg}_l4.cylinder"] = (
            "robot.track_height_m/track_width_m",
            (r.track_height_m / 2.0, r.track_width_m),
        )
        for i in (2, 3, 4):
            d = r.dh[i - 2]
            exp[f"{leg}_j{i}.xyz"] = (f"robot.dh[{i - 2}]", (d.a_m, 0.0, d.b_m))
        exp[f"{leg}_j1.xyz"] = (
            "robot.shoulder_x_m/y_m/z_m",
            tuple(float(v) for v in leg_base_position(r, leg)),
        )
    return exp


def _describe(entry: str, values: tuple[float, ...]) -> str:
    """Values as the config speaks of them (a pod's cylinder: its height 2r and width)."""
    if entry.endswith(".cylinder"):
        return f"pod height {2 * values[0]:.6g} m, width {values[1]:.6g} m"
    return " ".join(f"{v:.6g}" for v in values)


def check_robot_urdf(cfg: Config) -> None:
    """Raise :class:`ConfigError` (one line: the key, the config's value, the URDF's) when
    a ``[robot]`` number differs from the URDF's.  A URDF that does not exist or does not
    parse is left to the engine that loads it."""
    path = Path(cfg.robot.urdf)
    try:
        st = path.stat()
        found = _parse(str(path), st.st_mtime_ns, st.st_size)
    except (OSError, ET.ParseError, ValueError, TypeError):
        return
    for entry, (keys, want) in _expected(cfg).items():
        have = found.get(entry)
        if have is None or len(have) != len(want):
            continue
        if not all(
            math.isclose(a, b, rel_tol=REL_TOL, abs_tol=ABS_TOL)
            for a, b in zip(have, want, strict=True)
        ):
            raise ConfigError(
                f"{keys}: the config gives {_describe(entry, want)}, the URDF {path} "
                f"({entry}) {_describe(entry, have)} "
                "(the URDF defines the simulated body: regenerate it with `make urdf` or "
                "`python -m cricket_batch.model.urdfgen --config FILE`, or set the config "
                "to the URDF's numbers)"
            )
