"""The workcell: what exists in the cell (robot, tool, platforms, safety zone, limits).

Frames: W world, B robot base (the controller's base frame), F robot flange (tool0),
T tool centre point (TCP), P projector optical frame, S laser sensor, O brick (top-face centre).
Units: metres [m], radians [rad] and seconds [s] in the code; the YAML stores lengths in
metres, angles in degrees (``*_deg`` fields and ``rpy_deg``), durations in seconds.

"What exists" is kept apart from "where everything is now" (the :class:`AsBuiltWall` state in
:mod:`drake_masonry.state`), as compas_fab separates the robot cell from the cell state.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np
from pydantic import Field, model_serializer, model_validator
from pydrake.math import RigidTransform
from shapely.geometry import Polygon

from drake_masonry.spec.durations import Duration
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import load_yaml_model, save_yaml_model
from drake_masonry.spec.pickup import LongPickupSpec
from drake_masonry.spec.poses import PoseSpec, Schema, Vector3
from drake_masonry.spec.sensors import (  # noqa: F401  (re-exported: the cell's schema)
    MIN_SAMPLE_SPACING,
    TCP_SPEED_CAP,
    LaserSpec,
    ProjectorSpec,
)
from drake_masonry.spec.track import TrackSpec

#: ``robot.model``: a shipped arm (kinematics, limits and a URDF in ``models/``), or ``opw`` for
#: an OPW arm given by the cell's ``robot.opw`` block.
RobotModel = Literal["ur3e", "ur5e", "ur10e", "ur16e", "ur20", "ur30", "irb4600", "kr120_r2700",
                     "opw"]

SAFETY_ZONE_MIN_SIZE = (0.8, 0.8, 2.0)
"""Smallest human safety zone a cell may declare [m] (x, y, z): a standing worker's space."""
SAFETY_ZONE_MAX_GAP = 0.5
"""Largest horizontal gap between the safety zone and the construction platform [m]: the
worker stands at the wall to apply adhesive, so the keep-out must be where the worker is."""


class BoxSpec(Schema):
    """A box: centre pose ``X_WC`` and full ``size`` [m] (x, y, z)."""

    X_WC: PoseSpec = Field(description="pose of the box centre in W")
    size: Vector3 = Field(description="full extents [m]")

    @model_validator(mode="after")
    def _positive(self) -> BoxSpec:
        if any(s <= 0 for s in self.size):
            raise ValueError(f"box size must be > 0, got {self.size}")
        return self

    @property
    def top_z(self) -> float:
        """Height of the top face [m] (boxes are expected axis-aligned in z)."""
        return float(self.X_WC.xyz[2] + 0.5 * self.size[2])

    def contains_xy(self, p_W: np.ndarray, margin: float = 0.0):
        """Whether ``p_W`` (3,) [m] is over the top face, ``margin`` inside its edges (a bool;
        for points ``(n, 3)``, a bool array ``(n,)``)."""
        P_C = self.X_WC.to_rigid_transform().inverse() @ np.atleast_2d(np.asarray(p_W, float)).T
        inside = np.all(np.abs(P_C[:2].T) <= np.asarray(self.size[:2]) / 2 - margin, axis=1)
        return bool(inside[0]) if np.ndim(p_W) == 1 else inside


def _six_numbers(name: str, v, positive: bool = False) -> None:
    if v is not None and (len(v) != 6 or (positive and any(not (x > 0) for x in v))):
        raise ValueError(f"{name} needs 6 {'positive ' if positive else ''}numbers, got {v}")


class OPWArmSpec(Schema):
    """An OPW arm (axes 2 ∥ 3 ⟂ 1, spherical wrist) by its parameters (``robot.opw``).

    Parameters as in Brandstötter et al. 2014 / ``opw_kinematics``: in the model's zero pose the
    arm points straight up; model angle ``θ_i = sign_corrections_i · q_i − offsets_i``.
    """

    name: str = Field("opw_arm", description="name of the arm (model instance in the scene)")
    a1: float = Field(description="axis-1 to axis-2 offset along x [m]")
    a2: float = Field(description="axis-3 to forearm-axis offset [m]")
    b: float = Field(0.0, description="lateral offset along y [m]")
    c1: float = Field(gt=0, description="base to axis-2 height [m]")
    c2: float = Field(gt=0, description="axis 2 to axis 3 (lower arm) [m]")
    c3: float = Field(gt=0, description="axis 3 to the wrist centre [m]")
    c4: float = Field(ge=0, description="wrist centre to the flange [m]")
    offsets_deg: list[float] = Field(default_factory=lambda: [0.0] * 6,
                                     description="joint offsets [deg] (6)")
    sign_corrections: list[Literal[1, -1]] = Field(default_factory=lambda: [1] * 6,
                                                   description="joint directions ±1 (6)")
    lower_deg: list[float] = Field(description="lower joint limits [deg] (6)")
    upper_deg: list[float] = Field(description="upper joint limits [deg] (6)")
    velocity_deg: list[float] = Field(description="joint speed limits [deg/s] (6)")
    mass: float = Field(gt=0, description="arm mass [kg] (spread over the generated URDF)")

    @model_validator(mode="after")
    def _sixes(self) -> OPWArmSpec:
        for name in ("offsets_deg", "sign_corrections", "lower_deg", "upper_deg"):
            _six_numbers(name, getattr(self, name))
        _six_numbers("velocity_deg", self.velocity_deg, positive=True)
        if any(lo >= hi for lo, hi in zip(self.lower_deg, self.upper_deg)):
            raise ValueError(f"lower_deg must be below upper_deg per joint, got "
                             f"{self.lower_deg} / {self.upper_deg}")
        return self


class RobotSpec(Schema):
    """The arm and where its base stands."""

    model: RobotModel = "ur10e"
    opw: OPWArmSpec | None = Field(None, description="the arm's parameters when model is 'opw'")
    X_WB: PoseSpec = Field(description="base frame (controller Base) in W")
    pedestal_height: float = Field(0.0, ge=0, description="box under the base [m], 0 = none")
    pedestal_size_xy: Vector3 = Field(default_factory=lambda: [0.3, 0.3, 0.0],
                                      description="pedestal footprint [m] (z unused)")
    home_deg: list[float] = Field(description="home joint angles [deg], controller convention")
    velocity_scale: float = Field(1.0, gt=0, le=1, description="fraction of joint velocity limits")
    acceleration_scale: float = Field(1.0, gt=0, le=1, description="fraction of accel. limits")
    velocity_limits_deg: list[float] | None = Field(
        None, description="joint velocity limits [deg/s] (6), default: the arm model's")
    acceleration_limits_deg: list[float] | None = Field(
        None, description="joint acceleration limits [deg/s²] (6), default: the arm model's")
    jerk_limits_deg: list[float] | None = Field(
        None, description="joint jerk limits [deg/s³] (6), default: the arm model's")

    @model_validator(mode="after")
    def _six(self) -> RobotSpec:
        if len(self.home_deg) != 6:
            raise ValueError(f"home_deg needs 6 joint angles, got {len(self.home_deg)}")
        for name in ("velocity_limits_deg", "acceleration_limits_deg", "jerk_limits_deg"):
            _six_numbers(name, getattr(self, name), positive=True)
        if (self.model == "opw") != (self.opw is not None):
            raise ValueError("field 'opw' (the arm's parameters) is required with model 'opw' "
                             f"and not allowed with model '{self.model}'")
        return self

    def rate_limits(self, arm) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint (velocity [rad/s], acceleration [rad/s²], jerk [rad/s³]) limits used for
        planning and export: the cell's overrides or the arm model's, times the scales."""
        def pick(override, default):
            return default if override is None else np.deg2rad(np.asarray(override, float))

        v = pick(self.velocity_limits_deg, arm.velocity_limits) * self.velocity_scale
        a = pick(self.acceleration_limits_deg, arm.acceleration_limits) * self.acceleration_scale
        j = pick(self.jerk_limits_deg, arm.jerk_limits) * self.acceleration_scale
        return v, a, j

    @property
    def X_WBase(self) -> RigidTransform:
        return self.X_WB.to_rigid_transform()

    @property
    def q_home(self) -> np.ndarray:
        return np.deg2rad(np.asarray(self.home_deg, float))


class GripperSpec(Schema):
    """Parallel gripper whose fingers clamp the brick's long faces (normal to O's y axis).

    The housing is a box between the flange and the fingers; fingers hang below the housing
    towards the TCP. Positions are given in the TCP frame T (+z of T points out of the tool,
    into the brick at grasp).
    """

    housing_size: Vector3 = Field(default_factory=lambda: [0.12, 0.16, 0.08],
                                  description="housing box [m] in T axes")
    X_TH: PoseSpec = Field(description="housing box centre in T")
    finger_size: Vector3 = Field(
        default_factory=lambda: [0.06, 0.012, 0.07],
        description="one finger [m]: along brick length (T x), thickness (T y), length (T z)")
    finger_tip_z: float = Field(0.02, description="T-z of the finger tips (beyond the TCP) [m]")
    opening_clearance: float = Field(
        0.008, ge=0, description="clearance to the brick face of each open finger [m]")
    grip_width: float = Field(
        0.092, gt=0, description="brick width the open fingers are sized around [m]")
    mass: float = Field(2.5, gt=0, description="tool mass [kg] (gripper+projector+laser)")
    p_FCm: Vector3 = Field(default_factory=lambda: [0.0, 0.0, 0.08],
                           description="tool centre of mass in F [m]")

    def finger_centres_T(self) -> list[np.ndarray]:
        """Centres ``(3,)`` in T of the two open fingers."""
        fx, fy, fz = self.finger_size
        y = 0.5 * self.grip_width + self.opening_clearance + 0.5 * fy
        z = self.finger_tip_z - 0.5 * fz
        return [np.array([0.0, -y, z]), np.array([0.0, y, z])]


class ToolSpec(Schema):
    """The end effector: TCP on the flange, gripper, projector and laser."""

    X_FT: PoseSpec = Field(description="TCP in the flange frame")
    X_OT: PoseSpec = Field(description="TCP in the brick frame at grasp (fixed per tool)")
    gripper: GripperSpec
    projector: ProjectorSpec
    projector_body_size: Vector3 = Field(default_factory=lambda: [0.05, 0.04, 0.06],
                                         description="projector housing [m] (behind P)")
    laser: LaserSpec
    laser_body_size: Vector3 = Field(default_factory=lambda: [0.03, 0.05, 0.05],
                                     description="laser housing [m] (behind S)")


class ZoneSpec(BoxSpec):
    """The human safety zone: a keep-out box the robot (and held brick) must never enter.

    Required in every cell, axis-aligned about z, standing on the floor (bottom at z <= 0),
    at least :data:`SAFETY_ZONE_MIN_SIZE` [m]; a file cannot remove or shrink it below that.
    """

    name: str = "safety_zone"

    @model_validator(mode="after")
    def _person_sized(self) -> ZoneSpec:
        small = [f"{s} < {m}" for s, m in zip(self.size, SAFETY_ZONE_MIN_SIZE, strict=True)
                 if s < m]
        if small:
            raise ValueError(f"safety zone size {self.size} m is below the minimum "
                             f"{list(SAFETY_ZONE_MIN_SIZE)} m ({', '.join(small)})")
        roll, pitch, _ = self.X_WC.rpy_deg
        if abs(roll) > 1e-6 or abs(pitch) > 1e-6:
            raise ValueError("safety zone must be upright (roll = pitch = 0)")
        bottom = self.X_WC.xyz[2] - 0.5 * self.size[2]
        if bottom > 1e-9:
            raise ValueError(f"safety zone must reach the floor: its bottom is at {bottom} m")
        return self


class MotionSpec(Schema):
    """Motion rules for planning and checking (ranges: the ``Field`` bounds, SI units)."""

    tcp_speed_max: float = Field(0.25, gt=0, le=TCP_SPEED_CAP,
                                 description="TCP translational speed cap [m/s], <= 0.25")
    tcp_speed_target: float = Field(
        0.24, gt=0, le=TCP_SPEED_CAP,
        description="speed the planner aims for (below the cap, verified) [m/s]")
    clearance_margin: float = Field(0.005, ge=0, le=0.1, description="required clearance [m]")
    place_clearance: float = Field(
        0.0005, ge=0, le=0.01,
        description="required clearance in the place descent/release [m]")
    approach_distance: float = Field(0.05, gt=0, le=0.5,
                                     description="pre-grasp/pre-place offset [m]")
    transit_clearance: float = Field(
        0.10, gt=0, le=1.0, description="safe plane height above the highest obstacle [m]")
    max_sample_displacement: float = Field(
        0.002, ge=1e-4, le=0.01,
        description="max TCP/link-point travel between collision samples [m]")

    @model_validator(mode="after")
    def _target_below_cap(self) -> MotionSpec:
        if self.tcp_speed_target > self.tcp_speed_max:
            raise ValueError("tcp_speed_target must not exceed tcp_speed_max")
        return self


class ProcessSpec(Schema):
    """Durations of what the robot does not control [s]: the worker's as distributions
    (:class:`~drake_masonry.spec.durations.Duration`; the plan waits their mean) and each motion
    command's overhead beyond its trajectory (:mod:`drake_masonry.reports.cycle_model`)."""

    adhesive_application: Duration = Field(default_factory=lambda: Duration(mean=25.0),
                                           description="worker applies adhesive [s]")
    operator_confirmation: Duration = Field(default_factory=lambda: Duration(mean=3.0),
                                            description="confirm + return to zone [s]")
    command_overhead: float = Field(0.0, ge=0, le=10,
                                    description="per motion command beyond its trajectory [s]")
    grip_time: float = Field(0.5, ge=0, le=60, description="gripper close [s]")
    release_time: float = Field(0.5, ge=0, le=60, description="gripper open [s]")
    projector_switch_time: float = Field(0.2, ge=0, le=60, description="projector on/off [s]")


class SignalSpec(Schema):
    """A controller signal: its configured name and, for a UR, its digital I/O number.

    YAML: a mapping ``{name: do_gripper_close, index: 0}`` or a bare name (no index).
    """

    name: str = Field(description="signal name as configured on the controller (RAPID)")
    index: int | None = Field(
        None, ge=0, le=7,
        description="UR standard digital I/O number (0-7); required for URScript export")

    @model_validator(mode="before")
    @classmethod
    def _from_name(cls, value):
        return {"name": value} if isinstance(value, str) else value


class IOSpec(Schema):
    """Controller signals and the operator-confirmation style.

    Outputs: ``grip_signal`` (1 = close), ``projector_signal``, ``laser_log_signal``. Inputs:
    ``confirm_input`` (the worker's confirmation); optional ``grip_confirmed_input`` /
    ``released_input`` (gripper feedback, waited for up to ``gripper_timeout``, else the
    program stops with a message; without them a fixed grip/release time is waited) and
    ``safety_zone_clear_input`` (1 = nobody at the wall; waited for after every operator
    confirmation, before any motion resumes).
    """

    grip_signal: SignalSpec = Field(default_factory=lambda: SignalSpec(name="do_gripper_close"))
    projector_signal: SignalSpec = Field(
        default_factory=lambda: SignalSpec(name="do_projector_on"))
    laser_log_signal: SignalSpec = Field(default_factory=lambda: SignalSpec(name="do_laser_log"))
    confirm_input: SignalSpec = Field(
        default_factory=lambda: SignalSpec(name="di_operator_confirm"))
    grip_confirmed_input: SignalSpec | None = Field(
        None, description="gripper closed on a brick (input); None = wait process.grip_time")
    released_input: SignalSpec | None = Field(
        None, description="gripper open (input); None = wait process.release_time")
    safety_zone_clear_input: SignalSpec | None = Field(
        None, description="safety zone clear of people (input, from the zone's sensor)")
    gripper_timeout: float = Field(2.0, gt=0, description="longest wait for gripper feedback [s]")
    confirmation: Literal["input", "dialog"] = Field(
        "input", description="wait on a digital input, or a pendant dialog (TPReadFK/popup)")

    def signals(self) -> dict[str, SignalSpec]:
        """Every configured signal by its field name (optional inputs only when set)."""
        out = {}
        for name in ("grip_signal", "projector_signal", "laser_log_signal", "confirm_input",
                     "grip_confirmed_input", "released_input", "safety_zone_clear_input"):
            sig = getattr(self, name)
            if sig is not None:
                out[name] = sig
        return out


class PayloadSpec(Schema):
    """What the controller is told about the tool and the held brick.

    The tool's mass and centre of mass are ``tool.gripper.mass`` / ``p_FCm``; the brick's mass
    comes from the plan's Grip step, its centre of mass and box inertia from its size.
    """

    tool_inertia: Vector3 | None = Field(
        None, description="tool principal moments of inertia about its centre of mass, along "
        "the TCP axes [kg m²]; None = a solid box of the gripper housing with the tool mass")
    ur_payload_command: Literal["set_target_payload", "set_payload"] = Field(
        "set_target_payload", description="URScript payload call: set_target_payload (mass, "
        "centre of gravity, inertia; PolyScope >= 5.10) or set_payload (mass, centre of "
        "gravity; older controllers)")


class Workcell(Schema):
    """Everything that exists in the cell."""

    name: str = "cell"
    robot: RobotSpec
    tool: ToolSpec
    pickup_platform: BoxSpec
    pickup_X_WO: PoseSpec = Field(description="nominal brick pose on the pickup platform")
    pickup_long: LongPickupSpec | None = Field(
        None, description="pickup pose of long bricks (lintels); None = every brick at pickup_X_WO")
    construction_platform: BoxSpec
    safety_zone: ZoneSpec
    motion: MotionSpec = Field(default_factory=MotionSpec)
    process: ProcessSpec = Field(default_factory=ProcessSpec)
    io: IOSpec = Field(default_factory=IOSpec)
    payload: PayloadSpec = Field(default_factory=PayloadSpec)
    seed: int = Field(0, description="seed of every random draw made for this cell")
    track: TrackSpec | None = Field(
        None, description="linear track carrying the robot (7th axis); None = fixed base")

    @model_serializer(mode="wrap")
    def _without_absent_blocks(self, handler):
        """A cell without a track or a long-brick pickup is written (YAML, canonical content)
        as before these blocks existed: no ``track`` / ``pickup_long`` key."""
        data = handler(self)
        for key in ("track", "pickup_long"):
            if getattr(self, key) is None:
                data.pop(key, None)
        return data

    @model_validator(mode="after")
    def _pickup_on_platform(self) -> Workcell:
        poses = {"pickup_X_WO": self.pickup_X_WO}
        if self.pickup_long is not None:
            poses["pickup_long.X_WO"] = self.pickup_long.X_WO
        for name, pose in poses.items():
            if pose.xyz[2] <= self.pickup_platform.top_z:
                raise ValueError(
                    f"{name} z = {pose.xyz[2]} m must be above the pickup platform top "
                    f"{self.pickup_platform.top_z} m (it is the brick's top-face centre)")
            if not self.pickup_platform.contains_xy(pose.xyz):
                raise ValueError(f"{name} xy = {pose.xyz[:2]} m is off the pickup platform "
                                 "(the brick's centre must rest on it)")
        return self

    @model_validator(mode="after")
    def _zone_beside_the_wall(self) -> Workcell:
        gap = _footprint(self.safety_zone).distance(_footprint(self.construction_platform))
        if gap > SAFETY_ZONE_MAX_GAP:
            raise ValueError(f"safety_zone is {gap:.3f} m from the construction platform; the "
                             f"worker's keep-out must be within {SAFETY_ZONE_MAX_GAP} m of it")
        return self

    @classmethod
    def load(cls, path: str | Path) -> Workcell:
        return load_yaml_model(path, cls)

    def save(self, path: str | Path, notes: str = "") -> None:
        """Write the YAML; ``notes`` (lines) go into the header comment after the units."""
        save_yaml_model(self, path, header=(
            f"Workcell '{self.name}' (drake_masonry Workcell schema).\n"
            "Units: metres, seconds; angles in degrees (rpy_deg, *_deg)." + notes))

    def X_WB(self, s: float = 0.0) -> RigidTransform:
        """Robot base pose in W at track position ``s`` [m] (``robot.X_WB`` without a track)."""
        X_WB0 = self.robot.X_WBase
        return X_WB0 if self.track is None else self.track.X_WB(X_WB0, s)

    def carriage_offset(self, s: float = 0.0) -> np.ndarray:
        """Translation [m] (3,) of everything on the carriage at track position ``s``."""
        return np.zeros(3) if self.track is None else float(s) * self.track.axis_W

    def require_fixed_base(self, what: str) -> None:
        """Refuse (:class:`InputError` naming the cell) a cell with a ``track:`` for ``what``,
        a job that models the robot at one fixed base."""
        if self.track is not None:
            raise InputError(f"cell '{self.name}': {what} models a robot on a fixed base, and "
                             "this cell has a linear track (track:); it would put every brick "
                             "at track position 0. Use a cell without a track, or validate "
                             "the wall on this one")

    def pickup_pose(self, brick_height: float, s: float = 0.0, length: float = 0.0
                    ) -> RigidTransform:
        """Nominal X_WO of a brick of ``brick_height`` [m] resting on the pickup platform (at
        track position ``s`` [m]: the platform rides on the carriage): at ``pickup_X_WO``, or
        at ``pickup_long.X_WO`` if its ``length`` [m] is at least ``pickup_long.min_length``."""
        long = self.pickup_long is not None and length >= self.pickup_long.min_length
        X = (self.pickup_long.X_WO if long else self.pickup_X_WO).to_rigid_transform()
        p = X.translation() + self.carriage_offset(s)
        p[2] = self.pickup_platform.top_z + brick_height
        return RigidTransform(X.rotation(), p)

    def check_wall(self, wall, source: str = "wall") -> None:
        """The wall must stand on the construction platform (named error otherwise)."""
        platform = self.construction_platform
        if abs(platform.top_z - wall.platform_z) > 1e-6:
            raise InputError(
                f"{source}: field 'platform_z' = {wall.platform_z} m does not match the cell's "
                f"construction platform top {platform.top_z} m")
        P_W = np.vstack([b.footprint() for b in wall.bricks] or [np.zeros((0, 3))])
        off = np.flatnonzero(~platform.contains_xy(P_W))  # 4 corners per brick
        if len(off):  # the first corner off the platform, in the design's order
            b, p = wall.bricks[int(off[0]) // 4], P_W[off[0]]
            c, sz = platform.X_WC.xyz, platform.size
            raise InputError(
                f"{source}: brick '{b.id}': its corner at ({p[0]:.4f}, {p[1]:.4f}) m is "
                f"off the cell's construction platform (centre ({c[0]:.4f}, "
                f"{c[1]:.4f}) m, size {sz[0]:.4f} x {sz[1]:.4f} m, yaw "
                f"{platform.X_WC.rpy_deg[2]:g} deg)")


def _footprint(box: BoxSpec) -> Polygon:
    """The box's outline in the W x-y plane (a shapely polygon) [m]."""
    X_WC = box.X_WC.to_rigid_transform()
    hx, hy = 0.5 * box.size[0], 0.5 * box.size[1]
    corners = [X_WC @ np.array([sx * hx, sy * hy, 0.0])
               for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    return Polygon([(p[0], p[1]) for p in corners])


def default_cell_path(model: RobotModel = "ur10e") -> Path:
    from drake_masonry import PLANNING_DIR

    return PLANNING_DIR / "cells" / {"ur10e": "ur10e_cell.yaml",
                                     "irb4600": "irb4600_cell.yaml"}[model]


# ----------------------------------------------------------------------- shipped cells
def _tool(projector_standoff: float = 0.35) -> ToolSpec:
    """The shipped end effector (same tool on both arms)."""
    return ToolSpec(
        X_FT=PoseSpec(xyz=[0.0, 0.0, 0.22]),
        # T's +z points into the brick: TCP 25 mm below the top face, between the fingers.
        X_OT=PoseSpec(xyz=[0.0, 0.0, -0.025], rpy_deg=[180.0, 0.0, 0.0]),
        gripper=GripperSpec(
            housing_size=[0.12, 0.16, 0.12],
            X_TH=PoseSpec(xyz=[0.0, 0.0, -0.16]),
            finger_size=[0.06, 0.012, 0.12],
            finger_tip_z=0.02,
            opening_clearance=0.008,
            grip_width=0.092,
            mass=2.5,
            p_FCm=[0.0, 0.0, 0.08],
        ),
        projector=ProjectorSpec(
            width_px=1280, height_px=720, fov_x_deg=42.0, fov_y_deg=24.5,
            X_TP=PoseSpec(xyz=[0.0, -0.12, -0.12]), standoff=projector_standoff,
            image_margin=0.05),
        # 20 mm passes at 0.2 m/s: ~3x faster than the sensor defaults and still well inside
        # 0.2 mm / 0.1 deg (tests/benchmarks/bench_perception.py).
        laser=LaserSpec(X_TS=PoseSpec(xyz=[0.0, 0.11, -0.10]), pass_spacing=0.02,
                        scan_speed=0.2),
    )


def _platforms(platform_top: float = 0.4):
    construction = BoxSpec(X_WC=PoseSpec(xyz=[0.45, 0.05, platform_top / 2]),
                           size=[1.4, 0.5, platform_top])
    zone = ZoneSpec(X_WC=PoseSpec(xyz=[0.45, 1.2, 1.0]), size=[2.4, 1.5, 2.0])
    return construction, zone


PROCESS_SOURCES = """
process [s] (assumed until fitted from a log: drake-masonry cycle LOG --plan PLAN --fit):
- command_overhead: exact-stop settling + controller round trip per motion command; 0.10 s UR
  (500 Hz loop: 2 ms), 0.15 s ABB fine point; settling dominates.
- worker: shifted lognormal {mean, sigma, min}; means as planned before (25 s, 3 s), sigma 20 %
  and 33 % of them, min the fastest plausible (15 s to butter a bed, 1.5 s to confirm)."""
"""Where the shipped ``process`` values come from (the header of each shipped cell)."""


def _process(command_overhead: float) -> ProcessSpec:
    """The shipped process durations (see :data:`PROCESS_SOURCES`)."""
    return ProcessSpec(adhesive_application=Duration(mean=25.0, sigma=5.0, min=15.0),
                       operator_confirmation=Duration(mean=3.0, sigma=1.0, min=1.5),
                       command_overhead=command_overhead)


def shipped_ur10e_cell() -> Workcell:
    construction, zone = _platforms()
    return Workcell(
        name="ur10e_cell",
        robot=RobotSpec(model="ur10e", X_WB=PoseSpec(xyz=[0.45, -0.42, 0.6]),
                        pedestal_height=0.6, pedestal_size_xy=[0.25, 0.25, 0.0],
                        home_deg=[-90.0, -100.0, -100.0, -70.0, 90.0, 0.0]),
        tool=_tool(0.30),
        pickup_platform=BoxSpec(X_WC=PoseSpec(xyz=[-0.15, -0.55, 0.2]), size=[0.4, 0.4, 0.4]),
        pickup_X_WO=PoseSpec(xyz=[-0.15, -0.55, 0.457], rpy_deg=[0.0, 0.0, 90.0]),
        construction_platform=construction,
        safety_zone=zone,
        process=_process(0.10),
        io=_io(indexed=True),
    )


def _io(indexed: bool) -> IOSpec:
    """The shipped signals; ``indexed`` adds the UR digital I/O numbers (site wiring)."""
    names = (("grip_signal", "do_gripper_close", 0), ("projector_signal", "do_projector_on", 1),
             ("laser_log_signal", "do_laser_log", 2), ("confirm_input", "di_operator_confirm", 0),
             ("grip_confirmed_input", "di_gripper_closed", 1),
             ("released_input", "di_gripper_open", 2),
             ("safety_zone_clear_input", "di_safety_zone_clear", 3))
    return IOSpec(**{f: SignalSpec(name=n, index=i if indexed else None) for f, n, i in names})


def shipped_irb4600_cell() -> Workcell:
    construction, zone = _platforms()
    return Workcell(
        name="irb4600_cell",
        robot=RobotSpec(model="irb4600", X_WB=PoseSpec(xyz=[0.45, -1.3, 0.0],
                                                       rpy_deg=[0.0, 0.0, 90.0]),
                        home_deg=[0.0, 0.0, 0.0, 0.0, 60.0, 0.0]),
        tool=_tool(0.35),
        pickup_platform=BoxSpec(X_WC=PoseSpec(xyz=[-0.6, -1.0, 0.3]), size=[0.5, 0.5, 0.6]),
        pickup_X_WO=PoseSpec(xyz=[-0.6, -1.0, 0.657], rpy_deg=[0.0, 0.0, 0.0]),
        construction_platform=construction,
        safety_zone=zone,
        process=_process(0.15),
        io=_io(indexed=False),
    )


def shipped_irb4600_track_cell() -> Workcell:
    """The IRB 4600 cell on a 10.5 m floor track along +x of W, with a 10.8 m construction
    platform for facades (``planning/walls/facade_1000.yaml`` is 10.4 m long); the pickup
    platform rides on the carriage beside the robot, relocations happen at home."""
    base = shipped_irb4600_cell()
    construction = BoxSpec(X_WC=PoseSpec(xyz=[5.2, 0.05, 0.2]), size=[10.8, 0.5, 0.4])
    zone = ZoneSpec(X_WC=PoseSpec(xyz=[5.2, 1.5, 1.0]), size=[10.8, 1.5, 2.0])
    # home (where every relocation happens): the TCP behind the wall and above the safe
    # transit plane of the finished 1.6 m facade (1.75 m), so no motion from home rises first
    # a 0.5 m pedestal on the carriage: from the floor the top courses of a 1.6 m facade
    # 1.35 m away fold the wrist onto the gripper (link 4 within 5 mm of its housing)
    robot = base.robot.model_copy(update={
        "home_deg": [0.0, -40.0, 0.0, 0.0, 90.0, 0.0], "pedestal_height": 0.5,
        "pedestal_size_xy": [0.6, 0.6, 0.0],
        "X_WB": PoseSpec(xyz=[0.45, -1.3, 0.5], rpy_deg=[0.0, 0.0, 90.0])})
    # bricks longer than a full one lie across the platform: along the radius from the base,
    # a raster longer than 0.21 m reaches into the arm's inner workspace (IK or self-collision)
    across = PoseSpec(xyz=base.pickup_X_WO.xyz, rpy_deg=[0.0, 0.0, 90.0])
    return base.model_copy(update={
        "name": "irb4600_track_cell", "robot": robot, "construction_platform": construction,
        "safety_zone": zone, "pickup_long": LongPickupSpec(min_length=0.2, X_WO=across),
        "track": TrackSpec(axis=[1.0, 0.0, 0.0], travel=[-0.5, 10.0], max_speed=0.5,
                           max_acceleration=0.5, settle_time=1.0, station_step=0.1)})


def regenerate_cells(directory: str | Path) -> list[Path]:
    """Write the shipped cells into ``directory`` (``planning/cells``)."""
    out = []
    for cell in (shipped_ur10e_cell(), shipped_irb4600_cell(), shipped_irb4600_track_cell()):
        p = Path(directory) / f"{cell.name}.yaml"
        cell.save(p, PROCESS_SOURCES)
        out.append(p)
    return out
