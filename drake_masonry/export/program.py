"""The controller-neutral program: the plan's checked steps as a flat list of instructions.

Frames: W world, B robot base (the controller's base frame), F flange (tool0), T TCP.
Units: metres, radians, seconds, kilograms inside; every backend converts once, at the text.

One :class:`BrickProgram` per :class:`~drake_masonry.plan.BrickTask`, built one to one from
its typed steps (:func:`brick_program`):

=====================  ===================================================================
plan step              instructions
=====================  ===================================================================
``JointMove``          :class:`MoveJoint` (joint target ``q``; ``X_BT`` = FK for the record)
``LinearMove``         :class:`MoveLinear` (TCP target ``X_BT`` = ``fk(q_end) · X_FT``);
                       ``laser_on`` → :class:`SetOutput` laser 1 before, 0 after
``Scan``               its ``moves`` in order, as above
``Grip``               :class:`SetOutput` grip 1, :class:`WaitInput` grip confirmed (with
                       timeout; :class:`Dwell` of the grip time when the cell has no such
                       input), :class:`SetPayload` holding the brick
``Release``            :class:`SetOutput` grip 0, :class:`WaitInput` released (or
                       :class:`Dwell`), :class:`SetPayload` tool only
``Project``            :class:`SetOutput` projector 1, :class:`ShowImage` (file name)
``WaitForOperator``    :class:`WaitOperator` ("return to the safety zone, then confirm"),
                       :class:`WaitInput` safety zone clear (if the cell has that input), then
                       :class:`SetOutput` projector 0 if it was on
``Relocate``           :class:`MoveTrack` (the track to station ``s``, the arm held at ``q``)
=====================  ===================================================================

On a cell with a track every program knows its ``station`` [m] (the track position its
motions were checked at) and ``station_start`` (where the carriage stands when it starts:
before its relocation, if it has one); the gate refuses a brick whose station differs from
the previous brick's without a checked relocation between them.

Payload: :mod:`drake_masonry.export.payload` (tool and held brick: mass, centre of mass,
inertia).

Every brick program starts with a check that the robot stands at the first motion's
``q_start`` (the configuration the checked path starts from); the controller refuses to move
otherwise.

Cartesian targets are computed from the checked joint values by forward kinematics,
``X_BT = X_BF(q_end) · X_FT``, never from the planner's ``X_WT_end`` (which only has to agree
with them, see :func:`check_exportable`), so joint and Cartesian targets are one configuration.

Speeds (see ``docs/export.md``): with ``s ∈ [0, 1]`` the parameter of the joint-linear path
``q(s) = q_start + s Δq`` and ``G = max_s ‖dp_BT/ds‖`` [m] (dense Jacobian samples,
:func:`drake_masonry.planner.timing.joint_move.joint_line_gain`), the TCP speed is
``‖v_BT‖ = ‖dp_BT/ds‖ ṡ ≤ G ṡ``. A controller that keeps the leading joint (largest
``|Δq_i|``) at or below ``v_lead`` has ``ṡ ≤ v_lead / |Δq_lead|``,
so ``v_lead = 0.99 · |Δq_lead| · min(v_lim / G, ṡ_validated_max)`` keeps the TCP at or below
``v_lim = min(timing.max_tcp_speed, tcp_speed_max)`` and the path parameter no faster than in
the validated timing. Controllers that take a move time instead (RAPID ``\\T``) get
``T = max(T_validated, 2 G / v_lim)``: a rest-to-rest profile (trapezoid, triangle, double S)
peaks at most at twice its mean, ``ṡ ≤ 2/T``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal, Union

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.export import names
from drake_masonry.export.gate import (  # noqa: F401  (the gate, re-exported)
    ExportRefused,
    check_exportable,
    task_problems,
)
from drake_masonry.export.payload import Load, brick_load
from drake_masonry.kinematics.tcp import CellTcp
from drake_masonry.plan import (
    BrickTask,
    BuildPlan,
    Grip,
    JointMove,
    LinearMove,
    MotionStep,
    Project,
    Release,
    Relocate,
    Scan,
    WaitForOperator,
)
from drake_masonry.planner.timing.joint_move import joint_line_gain
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.poses import pose_json_wxyz

#: Safety factor applied to every derived joint speed (samples of G are discrete).
SPEED_FACTOR = 0.99
#: The cell field (``cell.io.<field>``) of each output role.
OUTPUT_FIELD = {"grip": "grip_signal", "projector": "projector_signal",
                "laser": "laser_log_signal"}
#: The robot must stand this close to the checked start before a brick cycle [rad].
START_TOL = math.radians(0.2)


# --------------------------------------------------------------------------- instructions
@dataclass(frozen=True)
class MoveJoint:
    """Joint-interpolated move to ``q`` [rad] (MoveAbsJ / movej); exact stop at the end."""

    label: str
    q: np.ndarray  # (6,) [rad]
    X_BT: RigidTransform  # FK of q, for the record
    zone: str  # "fine" (blends are never emitted, see docs/export.md)
    duration: float  # [s] validated
    tcp_speed_verified: float  # [m/s] max TCP speed of the validated timing
    tcp_speed_limit: float  # [m/s] v_lim = min(verified, cap)
    path_gain: float  # G = max ‖dp_BT/ds‖ [m]
    lead_joint: int  # index of the leading joint (largest |Δq|)
    lead_speed: float  # v_lead [rad/s]
    lead_accel: float  # a_lead [rad/s²]
    tcp_speed_bound: float  # G · v_lead / |Δq_lead| [m/s] (≤ tcp_speed_limit)
    move_time: float  # [s] T = max(T_validated, 2 G / v_lim) for time-based controllers
    min_clearance: float | None  # [m]
    op: str = "joint_move"


@dataclass(frozen=True)
class MoveLinear:
    """Straight TCP move to ``X_BT`` (MoveL / movel); ``q`` is the checked end configuration."""

    label: str
    q: np.ndarray  # (6,) [rad]
    X_BT: RigidTransform
    zone: str
    duration: float  # [s] validated
    tcp_speed: float  # [m/s] commanded (≤ cap)
    tcp_accel: float  # [m/s²] max TCP acceleration of the validated timing
    tcp_speed_verified: float  # [m/s]
    min_clearance: float | None  # [m]
    op: str = "linear_move"


@dataclass(frozen=True)
class SetOutput:
    """Digital output ``signal`` (``role`` ∈ grip, projector, laser) to ``value``.

    ``index``: the UR digital I/O number of the signal (None when the cell gives none).
    """

    role: Literal["grip", "projector", "laser"]
    signal: str
    index: int | None
    value: bool
    op: str = "set_output"


@dataclass(frozen=True)
class WaitInput:
    """Wait until digital input ``signal`` reads ``value``.

    ``timeout`` [s]: None waits indefinitely; otherwise the program stops with ``message``
    (≤ 80 characters) when the input has not arrived in time. ``field`` names the cell field.
    """

    field: str
    signal: str
    index: int | None
    value: bool
    timeout: float | None
    message: str
    op: str = "wait_input"


@dataclass(frozen=True)
class Dwell:
    seconds: float  # [s]
    op: str = "dwell"


@dataclass(frozen=True)
class SetPayload:
    """Payload switch: ``holding`` the brick ``brick`` (in the TCP frame T) or the tool alone."""

    holding: bool
    brick: Load | None
    op: str = "set_payload"


@dataclass(frozen=True)
class ShowImage:
    file: str  # sanitised PNG file name in the exported folder
    op: str = "show_image"


@dataclass(frozen=True)
class WaitOperator:
    """Operator confirmation: a rising edge on ``input_signal`` (UR number ``input_index``)
    or a pendant dialog; ``message`` (≤ 80 characters) is shown to the worker either way."""

    mode: Literal["input", "dialog"]
    input_signal: str
    input_index: int | None
    message: str  # sanitised for a string literal
    op: str = "wait_operator"


@dataclass(frozen=True)
class MoveTrack:
    """The track's carriage to station ``s`` [m] with the arm held at ``q`` (6,) [rad]."""

    label: str
    s: float  # [m] target track position
    q: np.ndarray  # (6,) [rad]
    duration: float  # [s] the cell's relocation time (with settling)
    min_clearance: float | None  # [m] along the checked travel
    op: str = "track_move"


Instruction = Union[MoveJoint, MoveLinear, SetOutput, WaitInput, Dwell, SetPayload, ShowImage,
                    WaitOperator, MoveTrack]


@dataclass
class BrickProgram:
    """One brick cycle: ``ident`` is the sanitised procedure name."""

    brick_id: str
    ident: str
    index: int
    course: int
    order: int
    q_start: np.ndarray  # (6,) [rad] the first checked motion's start
    instructions: list[Instruction] = field(default_factory=list)
    station: float | None = None  # [m] track position of its motions (None: no track)
    station_start: float | None = None  # [m] track position when it starts
    images: dict[str, object] = field(default_factory=dict)  # file → Project step


# --------------------------------------------------------------------------- kinematics
def _max_rate(values: np.ndarray, t: np.ndarray) -> float:
    if values.shape[0] < 3 or t.shape[0] != values.shape[0]:
        return float("nan")
    d = np.gradient(values, t)
    return float(np.max(np.abs(d))) if np.all(np.isfinite(d)) else float("nan")


# --------------------------------------------------------------------------- speeds
def _joint_move(m: JointMove, kin: CellTcp, cell: Workcell) -> MoveJoint:
    cap = cell.motion.tcp_speed_max
    q0 = np.asarray(m.q_start, float)
    q1 = np.asarray(m.q_end, float)
    dq = q1 - q0
    lead = int(np.argmax(np.abs(dq)))
    span = float(abs(dq[lead]))  # |Δq_lead| [rad]
    v_lim = min(float(m.timing.max_tcp_speed), cap)  # [m/s]
    joint_v, joint_a, _ = cell.robot.rate_limits(kin.arm)
    vmax = float(joint_v[lead])
    amax = float(joint_a[lead])
    qd = np.asarray(m.timing.qd, float)
    t = np.asarray(m.timing.t, float)
    G = joint_line_gain(q0, q1, kin) if span > 0.0 else 0.0
    if span > 0.0:
        sdot_val = float(np.max(np.abs(qd[:, lead]))) / span if qd.size else float("inf")
        sdot_cap = v_lim / G if G > 0.0 else float("inf")
        sdot = min(sdot_val, sdot_cap)
        if not math.isfinite(sdot) or sdot <= 0.0:
            sdot = vmax / span
        v_lead = min(SPEED_FACTOR * sdot * span, vmax)
        a_val = _max_rate(qd[:, lead], t) if qd.size else float("nan")
        a_lead = min(a_val, amax) if math.isfinite(a_val) and a_val > 0.0 else amax
        bound = G * v_lead / span
    else:  # a zero-length move: the controller does not move; any valid speed
        v_lead, a_lead, bound = min(0.1, vmax), amax, 0.0
    T_time = float(m.timing.duration)
    if v_lim > 0.0 and G > 0.0:
        T_time = max(T_time, 2.0 * G / v_lim)
    return MoveJoint(label=m.label, q=q1, X_BT=kin.X_BT(q1), zone="fine",
                     duration=float(m.timing.duration),
                     tcp_speed_verified=float(m.timing.max_tcp_speed), tcp_speed_limit=v_lim,
                     path_gain=G, lead_joint=lead, lead_speed=v_lead, lead_accel=a_lead,
                     tcp_speed_bound=bound, move_time=T_time,
                     min_clearance=_clearance(m))


def _linear_move(m: LinearMove, kin: CellTcp, cell: Workcell) -> MoveLinear:
    cap = cell.motion.tcp_speed_max
    q = np.asarray(m.timing.q, float)
    qd = np.asarray(m.timing.qd, float)
    t = np.asarray(m.timing.t, float)
    a = float("nan")
    if q.ndim == 2 and q.shape[0] >= 3 and qd.shape == q.shape:
        speed = np.array([np.linalg.norm(kin.tcp_velocity(qk, qdk)) for qk, qdk in zip(q, qd)])
        a = _max_rate(speed, t)
    if not math.isfinite(a) or a <= 0.0:
        a = 0.5  # [m/s²] no usable samples: a gentle default (speed is what the cap limits)
    return MoveLinear(label=m.label, q=np.asarray(m.q_end, float), X_BT=kin.X_BT(m.q_end),
                      zone="fine", duration=float(m.timing.duration),
                      tcp_speed=min(float(m.tcp_speed), cap), tcp_accel=a,
                      tcp_speed_verified=float(m.timing.max_tcp_speed),
                      min_clearance=_clearance(m))


def _clearance(m: MotionStep | Relocate) -> float | None:
    if m.check is None or not math.isfinite(m.check.min_clearance):
        return None
    return float(m.check.min_clearance)


# --------------------------------------------------------------------------- building
def brick_ident(task: BrickTask, index: int) -> str:
    """The procedure name of a brick cycle: ``brick_<index:03d>_<sanitised id>``."""
    return names.identifier(task.brick_id, prefix=f"brick_{index:03d}_")


def safety_message(brick_id: str) -> str:
    """The worker's instruction (≤ 80 characters): adhesive, back to the safety zone, confirm."""
    return names.string_literal_text(
        f"{names.comment_text(brick_id, 16)}: apply adhesive, return to the safety zone, "
        "then confirm")


def _wait_input(io, field: str, value: bool, timeout: float | None, message: str) -> WaitInput:
    sig = getattr(io, field)
    return WaitInput(f"io.{field}", sig.name, sig.index, value, timeout,
                     names.string_literal_text(message))


class _Builder:
    """Appends the instructions of one brick's steps (see :func:`brick_program`)."""

    def __init__(self, prog: BrickProgram, task: BrickTask, cell: Workcell, used: set[str],
                 motions: bool = True):
        self.prog, self.task, self.cell, self.used = prog, task, cell, used
        self.motions = motions
        self.io = cell.io
        self.kin = CellTcp.of(cell)
        self.out = prog.instructions
        self.projector_on = False

    def output(self, role: str, value: bool) -> SetOutput:
        sig = getattr(self.io, OUTPUT_FIELD[role])
        return SetOutput(role, sig.name, sig.index, value)

    def motion(self, m: MotionStep) -> None:
        if not self.motions:
            return
        if isinstance(m, LinearMove):
            if m.laser_on:
                self.out.append(self.output("laser", True))
            self.out.append(_linear_move(m, self.kin, self.cell))
            if m.laser_on:
                self.out.append(self.output("laser", False))
        else:
            self.out.append(_joint_move(m, self.kin, self.cell))

    def gripper(self, close: bool, seconds: float, mass: float = 0.0) -> None:
        field = "grip_confirmed_input" if close else "released_input"
        self.out.append(self.output("grip", close))
        if getattr(self.io, field) is None:
            self.out.append(Dwell(float(seconds)))
        else:
            what = "closed on the brick" if close else "opened"
            self.out.append(_wait_input(self.io, field, True, self.io.gripper_timeout,
                                        f"gripper not {what}: program stopped"))
        load = brick_load(self.task, self.cell, mass) if close else None
        self.out.append(SetPayload(close, load))

    def project(self, s: Project) -> None:
        prog = self.prog
        default = names.file_name(f"footprint_{prog.ident}", "footprint.png")
        fname = names.file_name(s.image, default)
        if fname in self.used:
            fname = names.file_name(f"{fname[:-4]}_{prog.index:03d}", default)
        self.used.add(fname)
        prog.images[fname] = s
        self.out += [self.output("projector", True), ShowImage(fname)]
        self.projector_on = True

    def wait_operator(self) -> None:
        self.out.append(WaitOperator(self.io.confirmation, self.io.confirm_input.name,
                                     self.io.confirm_input.index,
                                     safety_message(self.task.brick_id)))
        if self.io.safety_zone_clear_input is not None:
            self.out.append(_wait_input(self.io, "safety_zone_clear_input", True, None,
                                        "waiting for the safety zone to be clear"))
        if self.projector_on:
            self.out.append(self.output("projector", False))
            self.projector_on = False

    def step(self, s) -> None:
        if isinstance(s, Scan):
            for m in s.moves:
                self.motion(m)
        elif isinstance(s, MotionStep):
            self.motion(s)
        elif isinstance(s, Grip):
            self.gripper(True, s.time, float(s.mass))
        elif isinstance(s, Release):
            self.gripper(False, s.time)
        elif isinstance(s, Project):
            self.project(s)
        elif isinstance(s, WaitForOperator):
            self.wait_operator()
        elif isinstance(s, Relocate) and self.motions:
            self.out.append(MoveTrack(s.label, float(s.s_to), np.asarray(s.q, float),
                                      float(s.time), _clearance(s)))


def brick_program(task: BrickTask, cell: Workcell, index: int,
                  used_images: set[str] | None = None, motions: bool = True) -> BrickProgram:
    """The instructions of one (validated) brick task; see the module docstring.

    ``motions=False`` leaves the motions (and their speed derivation, the costly part) out:
    the images and their names are the same, for :func:`~drake_masonry.export.render_brick_images`.
    """
    motions = task.motions()
    first = next((s.s_from for s in task.steps if isinstance(s, Relocate)), task.station)
    prog = BrickProgram(brick_id=task.brick_id, ident=brick_ident(task, index), index=index,
                        course=task.course, order=task.order,
                        q_start=np.asarray(motions[0].q_start, float), station=task.station,
                        station_start=first)
    builder = _Builder(prog, task, cell, used_images if used_images is not None else set(),
                       motions)
    for s in task.steps:
        builder.step(s)
    return prog


def build_programs(plan: BuildPlan, cell: Workcell) -> list[BrickProgram]:
    """Validate (:func:`check_exportable`) and translate every brick of ``plan``."""
    check_exportable(plan, cell)
    used: set[str] = set()
    return [brick_program(t, cell, i, used) for i, t in enumerate(plan.tasks)]


def instruction_to_json(ins: Instruction) -> dict:
    """Plain-data form of an instruction (SI units, ``X_BT`` as xyz + quaternion w,x,y,z)."""
    d: dict = {"op": ins.op}
    for k, v in ins.__dict__.items():
        if k == "op":
            continue
        if isinstance(v, RigidTransform):
            d[k] = pose_json_wxyz(v)
        elif isinstance(v, Load):
            d[k] = {"mass": v.mass, "p_XCm": [float(x) for x in v.p_XCm],
                    "R_XA": v.R_XA.matrix().tolist(), "moments": [float(x) for x in v.moments]}
        elif isinstance(v, np.ndarray):
            d[k] = [float(x) for x in v]
        elif isinstance(v, float) and not math.isfinite(v):
            d[k] = None
        else:
            d[k] = v
    return d
