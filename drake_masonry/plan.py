"""The build plan: ``BuildPlan`` → ``BrickTask`` → typed steps, each motion with its checks.

Frames: W world, B robot base, T TCP, P projector, S laser, O brick.
Units: metres, radians, seconds. Joint vectors ``q`` are ``(6,) float`` [rad] in the robot
controller's convention; poses are ``RigidTransform`` ``X_W*``.

Every motion step carries the exact geometric path that was collision-checked (joint-space
linear for :class:`JointMove`, the dense IK samples of a straight TCP line for
:class:`LinearMove`), its time parameterisation (:class:`Timing`) and its minimum clearance.
Exporters translate these steps one to one; nothing unchecked is exported.

JSON schema (``BuildPlan.to_json``): see ``docs/plan_json.md``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
from pydrake.math import RigidTransform

StepKind = Literal["JointMove", "LinearMove", "Scan", "Project", "WaitForOperator", "Grip",
                   "Release"]


def _X_to_json(X: RigidTransform) -> dict:
    q = X.rotation().ToQuaternion()
    return {"xyz": [float(v) for v in X.translation()],
            "quat_wxyz": [float(q.w()), float(q.x()), float(q.y()), float(q.z())]}


def _arr(a) -> list:
    return np.asarray(a, float).round(12).tolist()


@dataclass
class Timing:
    """The time parameterisation of one motion.

    ``t`` ``(k,)`` [s], ``q`` ``(k, 6)`` [rad], ``qd`` ``(k, 6)`` [rad/s] sampled at ``dt``
    from the underlying trajectory (``trajectory`` keeps the evaluable object in memory).
    """

    method: str  # "ruckig" | "toppra" | "static"
    duration: float  # [s]
    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    max_tcp_speed: float  # [m/s], verified by dense sampling
    max_joint_speed_ratio: float  # max |qd| / limit over the samples
    verify_dt: float  # [s] sampling period of the verification
    trajectory: Any = field(default=None, repr=False, compare=False)

    def summary_json(self) -> dict:
        return {"method": self.method, "duration": self.duration,
                "max_tcp_speed": self.max_tcp_speed,
                "max_joint_speed_ratio": self.max_joint_speed_ratio,
                "verify_dt": self.verify_dt}

    def to_json(self) -> dict:
        return {"method": self.method, "duration": self.duration,
                "max_tcp_speed": self.max_tcp_speed,
                "max_joint_speed_ratio": self.max_joint_speed_ratio,
                "verify_dt": self.verify_dt, "t": _arr(self.t), "q": _arr(self.q),
                "qd": _arr(self.qd)}


@dataclass
class CheckResult:
    """Collision/clearance outcome of a motion (or a static pose)."""

    min_clearance: float  # [m] smallest signed distance found (inf if nothing within range)
    pair: tuple[str, str]  # bodies of the closest pair
    n_samples: int
    max_sample_displacement: float  # [m] bound on TCP/link-point travel between samples
    required: float  # [m] the clearance this motion had to keep
    ok: bool
    allowed_contacts: tuple[tuple[str, str], ...] = ()

    def to_json(self) -> dict:
        mc = self.min_clearance
        return {"min_clearance": None if not np.isfinite(mc) else mc,
                "pair": list(self.pair), "n_samples": self.n_samples,
                "max_sample_displacement": self.max_sample_displacement,
                "required": self.required, "ok": self.ok,
                "allowed_contacts": [list(p) for p in self.allowed_contacts]}


@dataclass
class Step:
    """Base of every step. ``label`` names the step within a brick task (e.g. "pregrasp")."""

    label: str
    kind: ClassVar[str] = "Step"

    @property
    def duration(self) -> float:
        return 0.0

    def to_json(self, trajectories: bool = False) -> dict:
        return {"kind": self.kind, "label": self.label, "duration": self.duration}


@dataclass
class MotionStep(Step):
    """A robot motion from ``q_start`` to ``q_end`` along a checked path."""

    q_start: np.ndarray = None
    q_end: np.ndarray = None
    X_WT_end: RigidTransform = None
    path_q: np.ndarray = None  # (k, 6) the checked path samples [rad]
    timing: Timing | None = None
    check: CheckResult | None = None
    holding: bool = False  # a brick is in the gripper during this motion
    zone: Literal["fine", "transit"] = "fine"  # exact stop at the end, or blend allowed
    category: str = "traversal"  # time category: "traversal" or "scanning"

    @property
    def duration(self) -> float:
        return self.timing.duration if self.timing else 0.0

    def to_json(self, trajectories: bool = False) -> dict:
        d = super().to_json(trajectories)
        d.update({"q_start": _arr(self.q_start), "q_end": _arr(self.q_end),
                  "X_WT_end": _X_to_json(self.X_WT_end), "holding": self.holding,
                  "zone": self.zone, "category": self.category,
                  "path_q": _arr(self.path_q),
                  "max_tcp_speed": self.timing.max_tcp_speed if self.timing else None,
                  "timing": (self.timing.to_json() if trajectories else
                             self.timing.summary_json()) if self.timing else None,
                  "check": self.check.to_json() if self.check else None})
        return d


@dataclass
class JointMove(MotionStep):
    """Joint-space linear motion (controller MoveAbsJ / movej)."""

    kind: ClassVar[str] = "JointMove"


@dataclass
class LinearMove(MotionStep):
    """Straight TCP line from the start pose to ``X_WT_end`` (controller MoveL / movel)."""

    kind: ClassVar[str] = "LinearMove"
    X_WT_start: RigidTransform = None
    tcp_speed: float = 0.0  # [m/s] commanded TCP speed on the controller (<= the cap)
    laser_on: bool = False

    def to_json(self, trajectories: bool = False) -> dict:
        d = super().to_json(trajectories)
        d.update({"X_WT_start": _X_to_json(self.X_WT_start), "tcp_speed": self.tcp_speed,
                  "laser_on": self.laser_on})
        return d


@dataclass
class Scan(Step):
    """A laser scan: straight passes with the laser logging, plus the moves between them.

    ``target``: "brick" (on the pickup platform) or "course" (top of a finished course).
    ``moves``: the motions in order (passes are :class:`LinearMove` with ``laser_on``).
    """

    kind: ClassVar[str] = "Scan"
    target: Literal["brick", "course"] = "brick"
    course: int = -1
    moves: list[MotionStep] = field(default_factory=list)
    data_collection_time: float = 0.0  # [s] processing after the last pass

    @property
    def duration(self) -> float:
        return sum(m.duration for m in self.moves) + self.data_collection_time

    def to_json(self, trajectories: bool = False) -> dict:
        d = super().to_json(trajectories)
        d.update({"target": self.target, "course": self.course,
                  "data_collection_time": self.data_collection_time,
                  "moves": [m.to_json(trajectories) for m in self.moves]})
        return d


@dataclass
class Project(Step):
    """Switch the projector on showing ``image`` (the brick's footprint)."""

    kind: ClassVar[str] = "Project"
    image: str = ""  # file name of the PNG in the exported folder
    X_WP: RigidTransform = None
    footprint_W: np.ndarray = None  # (4, 3) [m]
    footprint_uv: np.ndarray = None  # (4, 2) normalised image coordinates
    switch_time: float = 0.0

    @property
    def duration(self) -> float:
        return self.switch_time

    def to_json(self, trajectories: bool = False) -> dict:
        d = super().to_json(trajectories)
        d.update({"image": self.image, "X_WP": _X_to_json(self.X_WP),
                  "footprint_W": _arr(self.footprint_W), "footprint_uv": _arr(self.footprint_uv)})
        return d


@dataclass
class WaitForOperator(Step):
    """The worker applies adhesive, confirms and returns to the safety zone."""

    kind: ClassVar[str] = "WaitForOperator"
    adhesive_time: float = 0.0  # [s]
    confirmation_time: float = 0.0  # [s]
    message: str = ""

    @property
    def duration(self) -> float:
        return self.adhesive_time + self.confirmation_time

    def to_json(self, trajectories: bool = False) -> dict:
        d = super().to_json(trajectories)
        d.update({"adhesive_time": self.adhesive_time,
                  "confirmation_time": self.confirmation_time, "message": self.message})
        return d


@dataclass
class Grip(Step):
    kind: ClassVar[str] = "Grip"
    time: float = 0.0
    mass: float = 0.0  # [kg] brick mass (payload switch)

    @property
    def duration(self) -> float:
        return self.time


@dataclass
class Release(Step):
    kind: ClassVar[str] = "Release"
    time: float = 0.0

    @property
    def duration(self) -> float:
        return self.time


TIME_CATEGORIES = ("traversal", "scanning", "data_collection", "adhesive", "operator_wait")


@dataclass
class Failure:
    step: str  # label of the failing step
    reason: str
    bodies: tuple[str, ...] = ()

    def to_json(self) -> dict:
        return {"step": self.step, "reason": self.reason, "bodies": list(self.bodies)}


@dataclass
class BrickTask:
    """One brick's cycle: scan, grasp, project, wait, place (and maybe the course scan)."""

    brick_id: str
    course: int
    order: int
    steps: list[Step] = field(default_factory=list)
    failure: Failure | None = None
    X_WOtarget: RigidTransform | None = None
    X_WOpickup: RigidTransform | None = None
    branch: str = ""
    #: (IK branch, grasp flipped) the cycle was planned with (None if it failed): the
    #: ``prefer`` of the next brick's ``Planner.plan_brick``.
    combo: tuple[str, bool] | None = None
    manipulability_min: float = float("nan")
    joint_limit_margin_min: float = float("nan")  # [rad]

    @property
    def ok(self) -> bool:
        return self.failure is None

    def motions(self) -> list[MotionStep]:
        out = []
        for s in self.steps:
            if isinstance(s, MotionStep):
                out.append(s)
            elif isinstance(s, Scan):
                out.extend(s.moves)
        return out

    @property
    def min_clearance(self) -> float:
        vals = [m.check.min_clearance for m in self.motions() if m.check]
        return min(vals) if vals else float("nan")

    def min_clearance_pair(self) -> tuple[str, str]:
        ms = [m for m in self.motions() if m.check]
        if not ms:
            return ("", "")
        return min(ms, key=lambda m: m.check.min_clearance).check.pair

    @property
    def max_tcp_speed(self) -> float:
        vals = [m.timing.max_tcp_speed for m in self.motions() if m.timing]
        return max(vals) if vals else 0.0

    def breakdown(self) -> dict[str, float]:
        """Cycle time [s] per category of :data:`TIME_CATEGORIES`."""
        out = dict.fromkeys(TIME_CATEGORIES, 0.0)
        for s in self.steps:
            if isinstance(s, Scan):
                for m in s.moves:
                    out[m.category] += m.duration
                out["data_collection"] += s.data_collection_time
            elif isinstance(s, MotionStep):
                out[s.category] += s.duration
            elif isinstance(s, WaitForOperator):
                out["adhesive"] += s.adhesive_time
                out["operator_wait"] += s.confirmation_time
            else:
                out["traversal"] += s.duration  # grip/release/projector switching
        return out

    @property
    def cycle_time(self) -> float:
        return float(sum(self.breakdown().values()))

    def to_json(self, trajectories: bool = False) -> dict:
        mc = self.min_clearance
        return {
            "id": self.brick_id, "course": self.course, "order": self.order,
            "status": "ok" if self.ok else "failed",
            "failure": self.failure.to_json() if self.failure else None,
            "X_WOtarget": _X_to_json(self.X_WOtarget) if self.X_WOtarget else None,
            "X_WOpickup": _X_to_json(self.X_WOpickup) if self.X_WOpickup else None,
            "branch": self.branch,
            "min_clearance": mc if np.isfinite(mc) else None,
            "min_clearance_pair": list(self.min_clearance_pair()),
            "max_tcp_speed": self.max_tcp_speed,
            "manipulability_min": self.manipulability_min
            if np.isfinite(self.manipulability_min) else None,
            "joint_limit_margin_min": self.joint_limit_margin_min
            if np.isfinite(self.joint_limit_margin_min) else None,
            "cycle_time": self.cycle_time,
            "breakdown": self.breakdown(),
            "steps": [s.to_json(trajectories) for s in self.steps],
        }


@dataclass
class BuildPlan:
    """The whole build of a wall in a cell, brick by brick in build order."""

    wall: str
    cell: str
    robot: str
    tasks: list[BrickTask] = field(default_factory=list)
    settings: dict = field(default_factory=dict)
    q_home: np.ndarray | None = None

    @property
    def ok(self) -> bool:
        return all(t.ok for t in self.tasks)

    def failed(self) -> list[BrickTask]:
        return [t for t in self.tasks if not t.ok]

    @property
    def total_time(self) -> float:
        return float(sum(t.cycle_time for t in self.tasks))

    def breakdown(self) -> dict[str, float]:
        out = dict.fromkeys(TIME_CATEGORIES, 0.0)
        for t in self.tasks:
            for k, v in t.breakdown().items():
                out[k] += v
        return out

    @property
    def max_tcp_speed(self) -> float:
        return max((t.max_tcp_speed for t in self.tasks), default=0.0)

    def to_json_dict(self, trajectories: bool = False) -> dict:
        return {
            "schema": "drake_masonry.plan/1",
            "wall": self.wall, "cell": self.cell, "robot": self.robot,
            "ok": self.ok,
            "failed_bricks": [t.brick_id for t in self.failed()],
            "settings": self.settings,
            "q_home": _arr(self.q_home) if self.q_home is not None else None,
            "total_time": self.total_time,
            "breakdown": self.breakdown(),
            "max_tcp_speed": self.max_tcp_speed,
            "bricks": [t.to_json(trajectories) for t in self.tasks],
        }

    def to_json(self, trajectories: bool = False) -> str:
        """The plan as JSON text (``docs/plan_json.md``); ``trajectories`` adds the timed
        samples ``t, q, qd`` of every motion (large)."""
        return json.dumps(self.to_json_dict(trajectories), indent=1, sort_keys=False,
                          allow_nan=False)
