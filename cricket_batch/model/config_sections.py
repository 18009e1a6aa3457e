"""The sections of the configuration: one frozen, validated model per ``[table]`` of a
config file (robot, motors, track, world, sim, engines, trial, seeds, gait, sweep,
transition).  :mod:`.config` puts them together into :class:`~.config.Config` and loads
them from TOML; import them from there.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator

LEGS = ("fl", "fr", "rl", "rr")


class ConfigError(ValueError):
    """A configuration file is missing, malformed or invalid."""


class _Frozen(BaseModel):
    # NaN and infinity are never a valid setting: refused for every float
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class DHLink(_Frozen):
    """One row of a standard D-H table (metres, radians)."""

    b_m: float
    a_m: float
    alpha_rad: float


class LinkMass(_Frozen):
    mass_kg: float = Field(gt=0)
    width_m: float = Field(gt=0)
    thickness_m: float = Field(gt=0)


class RobotConfig(_Frozen):
    """Geometry and mass of the robot (used by the URDF generator and the kinematics)."""

    urdf: str = "urdf/cricket/cricket.urdf"
    dh: tuple[DHLink, DHLink, DHLink, DHLink]
    body_length_m: float = Field(gt=0)
    body_width_m: float = Field(gt=0)
    body_height_m: float = Field(gt=0)
    body_mass_kg: float = Field(gt=0)
    shoulder_x_m: float = Field(gt=0, description="|x| of the shoulders from the body centre")
    shoulder_y_m: float = Field(gt=0, description="|y| of the shoulders from the body centre")
    shoulder_z_m: float = Field(description="z of the shoulders from the body centre")
    link1_mass_kg: float = Field(gt=0)
    link2: LinkMass
    link3: LinkMass
    track_mass_kg: float = Field(gt=0, description="outer segment with track and drive")
    track_height_m: float = Field(gt=0, description="h: height of the track pod")
    track_width_m: float = Field(gt=0)
    track_overhang_m: float = Field(
        ge=0, description="how far the belt reaches past the D-H segment at each end"
    )
    # home configuration, D-H angles of the front-left leg (rad); others mirror it
    home_front_rad: tuple[float, float, float, float]
    home_rear_rad: tuple[float, float, float, float]
    joint_range_rad: tuple[float, float, float, float] = Field(
        description="half range of each joint about its home (central) position"
    )
    link_friction: float = Field(
        gt=0,
        default=0.5,
        description="engine friction coefficient of the body and the leg links (not pods)",
    )

    @model_validator(mode="after")
    def _ranges_positive(self):
        for i, r in enumerate(self.joint_range_rad):
            if not 0 < r <= math.pi:
                raise ValueError(f"joint_range_rad[{i}] = {r} must be in (0, pi]")
        return self

    @property
    def track_tip_radius_m(self) -> float:
        return self.track_height_m / 2.0

    @property
    def leg_length_m(self) -> float:
        """The leg stretched out: the sum of its D-H link lengths (no step above it is in
        the robot's reach; a bare height number above it is taken for a slip)."""
        return float(sum(abs(link.a_m) for link in self.dh))


class MotorConfig(_Frozen):
    """DC motor + gearbox.  ``kt_nm_per_a`` is the motor's own torque constant; the energy
    meter uses the joint-side constant ``kt * gear_ratio`` (current = joint torque /
    (kt * gear_ratio)), i.e. an ideal, lossless gearbox."""

    kt_nm_per_a: float = Field(gt=0)
    ra_ohm: float = Field(gt=0)
    gear_ratio: float = Field(gt=0)
    torque_limit_nm: float = Field(gt=0, description="joint-side torque limit")
    speed_limit_rad_s: float = Field(gt=0, description="joint-side speed limit")
    rotor_inertia_kg_m2: float = Field(ge=0, default=0.0, description="motor side")

    @property
    def reflected_inertia_kg_m2(self) -> float:
        """Rotor inertia seen at the joint: J_rotor * G^2."""
        return self.rotor_inertia_kg_m2 * self.gear_ratio**2

    @property
    def kt_joint_nm_per_a(self) -> float:
        return self.kt_nm_per_a * self.gear_ratio


class TrackDriveConfig(MotorConfig):
    """A track's drive.  ``drive = "speed_source"``: the belt runs at the commanded speed
    whatever the load, up to ``torque_limit_nm``.  ``drive = "dc_motor"``: a speed-
    controlled DC motor on a ``supply_voltage_v`` supply: the belt runs at the commanded
    speed while the motor can give the traction that takes, and otherwise falls onto the
    motor's torque-speed line ``tau = Kt (V - Kt w) / Ra`` (joint side), so a loaded belt
    slows down and draws more current (see ``TractionTracks``)."""

    sprocket_radius_m: float = Field(gt=0)
    drive: Literal["speed_source", "dc_motor"] = "speed_source"
    supply_voltage_v: float | None = Field(default=None, gt=0)

    @model_validator(mode="after")
    def _dc_needs_voltage(self):
        if self.drive == "dc_motor" and self.supply_voltage_v is None:
            raise ValueError("drive = 'dc_motor' needs supply_voltage_v")
        return self


class MotorsConfig(_Frozen):
    leg: MotorConfig
    track: TrackDriveConfig
    kp_nm_per_rad: float = Field(gt=0, description="leg servo stiffness (PD, torque mode)")
    kd_nm_s_per_rad: float = Field(ge=0, description="leg servo damping (PD, torque mode)")


class TrackConfig(_Frozen):
    """The track model: a rigid pod per leg plus traction forces applied at its contacts."""

    model: Literal["traction"] = "traction"
    speed_m_s: float = Field(gt=0, description="belt speed commanded in rolling")
    friction: float = Field(gt=0, description="belt-ground friction coefficient mu")
    slip_velocity_m_s: float = Field(
        gt=0, description="slip at which traction saturates at mu*N (linear below)"
    )
    lateral_friction: float = Field(gt=0, description="engine friction across the belt")
    along_friction_scale: float = Field(
        gt=0, le=1, description="anisotropic scale of engine friction along the belt"
    )
    shear_modulus_m: float = Field(
        0.0,
        ge=0,
        description="shear deformation modulus K of the belt-ground interface "
        "(Janosi-Hanamoto); 0 = off: traction at a contact is mu N sat(slip / slip_velocity)",
    )
    min_patch_length_m: float = Field(
        0.01, gt=0, description="contact patch length of a point or line contact (belt indentation)"
    )


class WorldConfig(_Frozen):
    ground_friction: float = Field(gt=0)
    step_friction: float | None = Field(
        default=None, gt=0, description="the step's faces and top (default: the ground's)"
    )
    step_distance_m: float = Field(
        gt=0, description="gap from the robot's foremost point to the step face at start"
    )
    step_depth_m: float = Field(gt=0)
    step_width_m: float = Field(gt=0)
    max_step_height_m: float = Field(gt=0, description="larger heights are refused as absurd")
    steps: int = Field(
        1,
        ge=1,
        le=50,
        description="steps of the course (model/course.py): 1, one step; more, a uniform "
        "flight of risers of the trial's step height",
    )
    tread_m: float | None = Field(
        None,
        gt=0,
        description="tread depth of each step of a flight but the top one (whose depth is "
        "step_depth_m); unset: step_depth_m",
    )


class MujocoConfig(_Frozen):
    """MuJoCo-only choices (unpublished; see urdf/cricket/README.md).  Contacts are MuJoCo's
    soft constraints: ``solref = (contact_timeconst_s, contact_dampratio)``, ``solimp`` its
    defaults; friction cones elliptic.  The belts are ``geom/surfacevel`` on the pod geoms."""

    contact_timeconst_s: float = Field(
        0.02, gt=0, description="solref time constant of every contact (MuJoCo's default)"
    )
    contact_dampratio: float = Field(1.0, gt=0, description="solref damping ratio")
    impratio: float = Field(
        10.0,
        ge=1,
        description="frictional-to-normal impedance ratio (10: braked belts creep <0.3 mm/s)",
    )
    belt_response_s: float = Field(
        0.02,
        gt=0,
        description="time constant with which an overloaded belt's speed moves onto the "
        "drive's limit (torque limit or DC-motor line) and back to the command",
    )
    block_samples: int = Field(
        300,
        ge=0,
        le=10_000,  # a block's arrays grow with it (10,000 samples: about 0.1 GiB)
        description="samples per block: a controller that commands nothing between samples "
        "(rolling, the settle) runs this many samples of engine steps in one call, exactly "
        "as step by step (0: always step by step)",
    )
    belt_contact_slots: int = Field(
        8, ge=1, le=256, description="contacts per pod a block records (more: step by step)"
    )
    physics_substeps: int = Field(
        1,
        ge=1,
        le=16,
        description="MuJoCo steps of sim.dt_s / n per control step sim.dt_s (the gaits, "
        "servo targets and belt commands once per control step; the servo law, the belts' "
        "relaxation and the meter at every physics step); 1: the physics at the control "
        'period (urdf/cricket/README.md, "Time step")',
    )
    torsional_friction: float = Field(0.005, ge=0, description="MuJoCo's default, m")
    rolling_friction: float = Field(0.0001, ge=0, description="MuJoCo's default, m")


class PybulletConfig(_Frozen):
    """PyBullet-only choices (see urdf/cricket/README.md, "Time step")."""

    traction_substeps: int = Field(
        2,
        ge=1,
        le=16,
        description="physics steps of sim.dt_s / n per trial step (the control period "
        "sim.dt_s: servo torques and belt commands held): the track traction, a stiff "
        "slip law applied from Python, is evaluated at every physics step (1: one physics "
        "step per control step, the traction explicit at dt_s)",
    )


class SimConfig(_Frozen):
    engine: Literal["pybullet", "mujoco"] = "pybullet"
    dt_s: float = Field(gt=0, le=0.02)
    solver_iterations: int = Field(ge=1, le=500)
    sample_rate_hz: float = Field(gt=0)
    settle_s: float = Field(ge=0, description="time at rest before the trial clock starts")


class TrialConfig(_Frozen):
    max_duration_s: float = Field(gt=0)
    success_margin_m: float = Field(ge=0, description="track tips past the step edge by this")
    stuck_window_s: float = Field(gt=0)
    stuck_progress_m: float = Field(gt=0)
    tip_angle_deg: float = Field(gt=0, lt=180, description="tilt that counts as tipped over")
    upright_tilt_deg: float = Field(gt=0, lt=90, description="max tilt of a finished robot")
    diverge_speed_m_s: float = Field(gt=0)


class SeedConfig(_Frozen):
    """Seed 0 is nominal; other seeds draw uniformly within these half ranges."""

    friction_frac: float = Field(ge=0, lt=1)
    payload_kg: float = Field(ge=0)
    start_distance_m: float = Field(ge=0)


class GaitConfig(_Frozen):
    """Walking-gait parameters (see ``gaits``); lengths are metres, times seconds, angles
    degrees.  Step-dependent targets are derived from the sensed step height and the
    model's dimensions (pod length a4, pod radius h/2) plus these margins."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)
    stability_margin_m: float = Field(
        ge=0, default=0.02, description="least planned CoM distance to the support edge"
    )
    lift_clearance_m: float = Field(
        ge=0, default=0.04, description="a lifted pod's lowest point above the step top"
    )
    press_m: float = Field(
        ge=0, default=0.01, description="a pod is set down this far into the surface"
    )
    stride_m: float = Field(
        gt=0,
        default=0.08,
        description="the whole-body gait: a front pod's tip lands this far past the face",
    )
    contact_memory_s: float = Field(
        ge=0, default=0.2, description="a pod that lost contact this recently still supports"
    )
    contact_memory_move_m: float = Field(
        gt=0, default=0.01, description="... unless its ends moved more than this meanwhile"
    )
    surface_tol_m: float = Field(
        gt=0, default=0.01, description="a contact this close to the step top counts as on it"
    )
    near_m: float = Field(
        gt=0, default=0.005, description="a pod this close to the face or the top is at it"
    )
    face_ray_back_m: float = Field(
        ge=0, default=0.6, description="the face-sensing ray starts this far behind the body"
    )
    face_ray_range_m: float = Field(gt=0, default=3.0, description="... and is this long")
    reach_delay_s: float = Field(
        ge=0, default=0.02, description="a standing pod out of contact this long reaches down"
    )
    reach_speed_m_s: float = Field(
        gt=0, default=0.1, description="how fast a standing pod reaches down to the surface"
    )
    sway_m: float = Field(ge=0, default=0.08, description="largest body shift over the pods")
    max_yaw_step_rad: float = Field(
        gt=0, default=0.3, description="largest theta1 change of a leg in one keyframe"
    )
    body_raise_m: float = Field(
        ge=0, default=0.05, description="a sway may also raise the body this much (reach)"
    )
    sway_target_margin_m: float = Field(
        ge=0, default=0.06, description="a sway seeks this margin for the coming leg lift"
    )
    move_time_s: float = Field(gt=0, default=0.6, description="duration of a keyframe move")
    joint_accel_rad_s2: float = Field(
        ge=0, default=0.0, description="a keyframe move's peak joint acceleration (0: off)"
    )
    joint_speed_frac: float = Field(
        gt=0, le=1, default=0.5, description="a keyframe move's peak joint speed / speed limit"
    )
    settle_time_s: float = Field(ge=0, default=0.1, description="hold after a keyframe")
    settle_max_s: float = Field(
        ge=0, default=1.0, description="wait at most this for all pods to touch before a lift"
    )
    backup_clearance_m: float = Field(
        ge=0, default=0.03, description="rear pods' front ends this far behind the face"
    )
    backup_speed_m_s: float = Field(gt=0, default=0.1, description="belt speed backing up")
    track_speed_m_s: float = Field(gt=0, default=0.2, description="belt speed rolling")
    rear_on_step_m: float = Field(
        gt=0, default=0.06, description="a rear pod lands with its front end this far past the face"
    )
    land_pitch_deg: float = Field(
        gt=-90,
        lt=90,
        default=20.0,
        description="a landing pod's leading end is this much higher (world)",
    )
    rear_creep_m: float = Field(
        ge=0,
        default=0.05,
        description="before the second rear lift, if it needs it, all tracks drive this far",
    )
    front_retract_m: float = Field(
        ge=0, default=0.05, description="front pods roll back this far if a rear lift needs it"
    )
    rear_push_m: float = Field(
        ge=0,
        default=0.2,
        description="a rear lift short of margin: the body moves up to this far forward over "
        "the rear pods, the front pods rolling along with it",
    )
    rear_push_raise_m: float = Field(
        ge=0, default=0.1, description="... raised first by up to this (the rear legs' room)"
    )
    retract_below_extra_m: float = Field(
        ge=0, default=0.01, description="retract if the best sway's margin is below margin + this"
    )
    front_retract_pitch_deg: float = Field(
        gt=-90, lt=90, default=30.0, description="front pods' world pitch at most, rolled back"
    )
    raise_pitch_max_deg: float = Field(
        gt=0,
        lt=90,
        default=70.0,
        description="a front pod's steep raise (tall steps) turns it up to this pitch",
    )
    level_pitch_deg: float = Field(
        ge=0,
        lt=90,
        default=10.0,
        description="before a rear lift short of margin, a body pitched nose-up more than "
        "this is tilted down to it about its rear shoulders (the standing pods kept)",
    )
    front_shoulder_over_step_m: float = Field(
        ge=0,
        default=0.12,
        description="the whole-body gait: before a front lift the body tilts nose-up about "
        "its rear shoulders until the front shoulders are this far above the step top",
    )
    approach_gap_m: float = Field(
        ge=0,
        default=0.03,
        description="the whole-body gait: front pods stop this short of the face",
    )
    phase_timeout_s: float = Field(
        gt=0, default=12.0, description="a rolling phase fails stuck after this"
    )


class SweepConfig(_Frozen):
    heights: list[str] = ["1h", "2h", "3h"]
    gaits: list[str] = ["rolling"]
    seeds: int = Field(ge=1, le=100_000, default=1)


class TransitionConfig(_Frozen):
    persistence_s: float = Field(ge=0, default=0.0, description="excess must last this long")
    sensor_range_m: float = Field(gt=0, default=1.5, description="range sensor reach ahead")
    sense_distance_m: float = Field(
        gt=0, default=0.15, description="negotiation starts when the step face is this near"
    )
    sensor_rays: int = Field(
        ge=4, le=4096, default=64, description="rays in the range sensor's fan"
    )
    sensor_ahead_m: float = Field(
        ge=0, default=0.01, description="sensor mount ahead of the body's front face"
    )
    sense_period_s: float = Field(gt=0, default=0.02, description="range sensor update period")
    front_up_frac: float = Field(
        gt=0,
        le=1,
        default=0.8,
        description="front counts as up when its pods' ankles are this share of the height up",
    )
    prepare_clearance_m: float = Field(
        ge=0,
        default=0.05,
        description="before the whole-body gait from a stalled front, back up this far "
        "past the point where no pod touches the step any more",
    )
    stall_window_s: float = Field(
        gt=0,
        default=0.5,
        description="rolling that makes no progress (trial.stuck_progress_m) for this long "
        "is stalled (a signal the stall criterion reads)",
    )
    estimate_samples: int = Field(
        ge=1,
        le=100000,
        default=20,
        description="friction samples (rear pods x sample times) the floor's estimate is "
        "the median of",
    )
    table: str | None = Field(default=None, description="threshold table (set by the CLI)")
    criterion: str = Field(
        default="energy",
        min_length=1,
        description="the decision criterion (control/criteria.py; `cricket run-transition "
        "--help` lists them): energy is the paper's rule",
    )
