"""The typed steps of a brick cycle and their JSON form (part of the plan schema).

Frames: W world, T TCP, P projector, O brick. Units: metres, radians, seconds, kilograms.
Joint vectors ``q`` are ``(6,) float`` [rad]; poses are ``RigidTransform`` ``X_W*``.

:mod:`drake_masonry.plan` is the schema of the plan file; this module holds its steps
(:class:`JointMove`, :class:`LinearMove`, :class:`Scan`, :class:`Project`,
:class:`WaitForOperator`, :class:`Grip`, :class:`Release`, and :class:`Relocate` — the
carriage of a track moving to another station), each motion's :class:`Timing`
and :class:`CheckResult`, and the encoding shared by every part of the file: arrays rounded
to 12 decimals (a plan read back writes the same numbers), poses as translation and rotation
matrix (exact round trip), objects one key per line with numeric arrays inline.
"""

from __future__ import annotations

import functools
import json
import math
import re
from dataclasses import dataclass, field
from typing import Any, ClassVar, Literal

import numpy as np
import orjson
from pydrake.math import RigidTransform, RotationMatrix

StepKind = Literal["JointMove", "LinearMove", "Scan", "Project", "WaitForOperator", "Grip",
                   "Release", "Relocate"]


def json_array(a) -> list:
    return np.asarray(a, float).round(12).tolist()


def json_array_opt(a) -> list | None:
    return None if a is None else json_array(a)


def to_array(v) -> np.ndarray | None:
    return None if v is None else np.asarray(v, float)


def pose_to_json(X: RigidTransform | None) -> dict | None:
    if X is None:
        return None
    M = X.GetAsMatrix34().round(12)  # one copy out of Drake: [R | p], rounded as json_array
    return {"xyz": M[:, 3].tolist(), "R": M[:, :3].tolist()}


def pose_from_json(d: dict | None) -> RigidTransform | None:
    if d is None:
        return None
    return RigidTransform(RotationMatrix(np.asarray(d["R"], float)), np.asarray(d["xyz"], float))


def finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def number_or(v, default: float = float("nan")) -> float:
    """A JSON number, or ``default`` for null (how non-finite values are written)."""
    return default if v is None else float(v)


#: Where orjson's text of a float can differ from Python's ``repr`` (which json writes): only
#: below 1e-4 in magnitude (orjson ``0.0000999`` / ``1.5e-7``, Python ``9.99e-05`` /
#: ``1.5e-07``); every other finite float has the same shortest round-trip text in both
#: (tests/test_plan_json_writer.py checks).
_TINY_HINT = re.compile(r"e-|\.0000")
_SEPARATORS = "[]{},: "


def _python_floats(text: str) -> str:
    """orjson's ``text`` (no escapes in its strings) with each number outside a string that
    holds a :data:`_TINY_HINT` in Python's ``repr`` (exact: orjson's text reads back to the same
    float)."""
    out, last, n = [], 0, len(text)
    quotes, counted = 0, 0
    for m in _TINY_HINT.finditer(text):
        a, b = m.start(), m.end()
        quotes += text.count('"', counted, a)
        counted = a
        if a < last or quotes % 2:
            continue  # within the number just rewritten, or inside a string
        while a > 0 and text[a - 1] not in _SEPARATORS:
            a -= 1
        while b < n and text[b] not in _SEPARATORS:
            b += 1
        out += [text[last:a], repr(float(text[a:b]))]
        last = b
    out.append(text[last:])
    return "".join(out)


def _orjson_numbers(o: Any) -> str | None:
    """orjson's text of ``o`` with json's ``, `` and float texts, or None where it could
    differ from ``json.dumps`` (see :func:`json_leaf`)."""
    try:
        b = orjson.dumps(o)
    except TypeError:  # orjson.JSONEncodeError is a TypeError
        return None
    if b'"' in b or b"null" in b or not b.isascii():
        return None
    text = b.decode().replace(",", ", ")
    return _python_floats(text) if "e-" in text or ".0000" in text else text


def canonical_json(data: Any) -> str:
    """``json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)``, byte for
    byte for every document that json writes, written by orjson where that is exact (a plan
    with trajectories: 0.54 -> 0.18 CPU s on nonstandard_28).

    json writes a document with an escape or a non-ASCII character, or one orjson cannot write
    (a key that is not a string, an integer beyond 64 bits). A NaN or infinity, which json
    refuses, becomes ``null`` here (a digest is never the only check: the plan writer refuses
    them).
    """
    try:
        b = orjson.dumps(data, option=orjson.OPT_SORT_KEYS)
    except TypeError:  # orjson.JSONEncodeError is a TypeError
        b = b"\\"
    if not b.isascii() or b"\\" in b:
        return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)
    text = b.decode()
    return _python_floats(text) if "e-" in text or ".0000" in text else text


def json_leaf(o: Any) -> str:
    """``json.dumps(o, allow_nan=False)``, byte for byte, written by orjson where that is
    exact (several times faster on long numeric arrays).

    A finite float, an int, a bool or None is written here as json writes it (``repr``,
    ``true``/``false``/``null``). orjson writes a string or an array of numbers and booleans;
    :mod:`json` writes the rest, and every text orjson's could differ in: a ``null`` (orjson
    writes NaN and infinity as null, json refuses them), a string inside an array, an escape
    or a non-ASCII character (json writes a ``\\u`` escape of four hex digits), an integer
    beyond 64 bits. orjson's compact ``,`` becomes json's ``, ``, and numbers below 1e-4 in
    magnitude are rewritten with Python's ``repr``.
    """
    kind = type(o)
    if kind is float and math.isfinite(o):
        return float.__repr__(o)  # what json writes for a float
    if kind is int:
        return int.__repr__(o)
    if o is None or kind is bool:
        return "null" if o is None else "true" if o else "false"
    if isinstance(o, str):
        return _string_text(o)
    text = _orjson_numbers(o)
    return json.dumps(o, allow_nan=False) if text is None else text


@functools.lru_cache(maxsize=1 << 16)
def _string_text(o: str) -> str:
    """``json.dumps(o)`` of a string (by orjson unless it holds an escape or a non-ASCII
    character), remembered: a plan repeats its keys and labels thousands of times."""
    b = orjson.dumps(o)
    return b.decode() if b.isascii() and b"\\" not in b else json.dumps(o)


def _rows(o: list, ind: int) -> str | None:
    """A 2-D numeric array one row per line, as :func:`dumps` writes it row by row (None
    unless every row is a flat array orjson writes exactly)."""
    text = _orjson_numbers(o)
    if text is None or "{" in text or text.count("[") != len(o) + 1:
        return None
    pad = " " * (ind + 1)
    return f"[\n{pad}" + text[1:-1].replace("], [", f"],\n{pad}[") + "\n" + " " * ind + "]"


def dumps(o: Any, ind: int = 0) -> str:
    """JSON text: objects one key per line, numeric arrays inline (a 2-D array one row per
    line); deterministic, so the same plan always gives the same bytes. Each key and each
    inline value is written as ``json.dumps`` would (:func:`json_leaf`)."""
    pad = " " * (ind + 1)
    if isinstance(o, dict) and o:
        items = [f"{pad}{json_leaf(k)}: {dumps(v, ind + 1)}" for k, v in o.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * ind + "}"
    if isinstance(o, list) and o and all(isinstance(v, (dict, list)) for v in o):
        rows = _rows(o, ind) if isinstance(o[0], list) else None
        if rows is not None:
            return rows
        return "[\n" + ",\n".join(pad + dumps(v, ind + 1) for v in o) + "\n" + " " * ind + "]"
    return json_leaf(o)


@dataclass
class Timing:
    """The time parameterisation of one motion.

    ``t`` ``(k,)`` [s], ``q`` ``(k, 6)`` [rad], ``qd`` ``(k, 6)`` [rad/s] sampled at ``dt``
    from the underlying trajectory (``trajectory`` keeps the evaluable object in memory).
    A plan read from a file written without trajectories has no samples (None).
    """

    method: str  # "ruckig" | "toppra" | "static"
    duration: float  # [s]
    t: np.ndarray | None
    q: np.ndarray | None
    qd: np.ndarray | None
    max_tcp_speed: float  # [m/s], verified by dense sampling
    max_joint_speed_ratio: float  # max |qd| / limit over the samples
    verify_dt: float  # [s] sampling period of the verification
    trajectory: Any = field(default=None, repr=False, compare=False)

    @property
    def has_samples(self) -> bool:
        return self.t is not None and self.q is not None and self.qd is not None

    def to_json(self, trajectories: bool = False) -> dict:
        d = {"method": self.method, "duration": self.duration,
             "max_tcp_speed": self.max_tcp_speed,
             "max_joint_speed_ratio": self.max_joint_speed_ratio, "verify_dt": self.verify_dt}
        if trajectories and self.has_samples:
            d.update({"t": json_array(self.t), "q": json_array(self.q), "qd": json_array(self.qd)})
        return d

    @classmethod
    def from_json(cls, d: dict) -> Timing:
        return cls(d["method"], float(d["duration"]), to_array(d.get("t")), to_array(d.get("q")),
                   to_array(d.get("qd")), float(d["max_tcp_speed"]),
                   float(d["max_joint_speed_ratio"]), float(d["verify_dt"]))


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
        return {"min_clearance": finite_or_none(self.min_clearance),
                "pair": list(self.pair), "n_samples": self.n_samples,
                "max_sample_displacement": self.max_sample_displacement,
                "required": self.required, "ok": self.ok,
                "allowed_contacts": [list(p) for p in self.allowed_contacts]}

    @classmethod
    def from_json(cls, d: dict) -> CheckResult:
        return cls(number_or(d["min_clearance"], float("inf")), tuple(d["pair"]),
                   int(d["n_samples"]), float(d["max_sample_displacement"]),
                   float(d["required"]), bool(d["ok"]),
                   tuple(tuple(p) for p in d["allowed_contacts"]))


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

    @staticmethod
    def from_json(d: dict) -> Step:
        """The typed step of a JSON object (dispatch on ``kind``)."""
        kinds = {c.kind: c for c in (JointMove, LinearMove, Scan, Project, WaitForOperator,
                                     Grip, Release, Relocate)}
        if d.get("kind") not in kinds:
            raise ValueError(f"step '{d.get('label')}': unknown kind {d.get('kind')!r}")
        return kinds[d["kind"]].read(d)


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
        d.update({"q_start": json_array(self.q_start), "q_end": json_array(self.q_end),
                  "X_WT_end": pose_to_json(self.X_WT_end), "holding": self.holding,
                  "zone": self.zone, "category": self.category,
                  "max_tcp_speed": self.timing.max_tcp_speed if self.timing else None,
                  "timing": self.timing.to_json(trajectories) if self.timing else None,
                  "check": self.check.to_json() if self.check else None})
        if trajectories and self.path_q is not None:
            d["path_q"] = json_array(self.path_q)
        return d

    @classmethod
    def fields_from_json(cls, d: dict) -> dict:
        return {"label": d["label"], "q_start": to_array(d["q_start"]),
                "q_end": to_array(d["q_end"]),
                "X_WT_end": pose_from_json(d["X_WT_end"]), "path_q": to_array(d.get("path_q")),
                "timing": Timing.from_json(d["timing"]) if d["timing"] else None,
                "check": CheckResult.from_json(d["check"]) if d["check"] else None,
                "holding": bool(d["holding"]), "zone": d["zone"], "category": d["category"]}

    @classmethod
    def read(cls, d: dict) -> MotionStep:
        return cls(**cls.fields_from_json(d))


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
        d.update({"X_WT_start": pose_to_json(self.X_WT_start), "tcp_speed": self.tcp_speed,
                  "laser_on": self.laser_on})
        return d

    @classmethod
    def read(cls, d: dict) -> LinearMove:
        return cls(**cls.fields_from_json(d), X_WT_start=pose_from_json(d["X_WT_start"]),
                   tcp_speed=float(d["tcp_speed"]), laser_on=bool(d["laser_on"]))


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

    @classmethod
    def read(cls, d: dict) -> Scan:
        return cls(label=d["label"], target=d["target"], course=int(d["course"]),
                   moves=[Step.from_json(m) for m in d["moves"]],
                   data_collection_time=float(d["data_collection_time"]))


@dataclass
class Project(Step):
    """Switch the projector on showing ``image`` (the brick's footprint)."""

    kind: ClassVar[str] = "Project"
    image: str = ""  # file name of the PNG in the exported folder
    X_WP: RigidTransform = None
    footprint_W: np.ndarray = None  # (4, 3) [m]
    footprint_uv: np.ndarray = None  # (4, 2) normalised image coordinates
    switch_time: float = 0.0  # [s]

    @property
    def duration(self) -> float:
        return self.switch_time

    def to_json(self, trajectories: bool = False) -> dict:
        d = super().to_json(trajectories)
        d.update({"image": self.image, "X_WP": pose_to_json(self.X_WP),
                  "footprint_W": json_array_opt(self.footprint_W),
                  "footprint_uv": json_array_opt(self.footprint_uv),
                  "switch_time": self.switch_time})
        return d

    @classmethod
    def read(cls, d: dict) -> Project:
        return cls(label=d["label"], image=d["image"], X_WP=pose_from_json(d["X_WP"]),
                   footprint_W=to_array(d["footprint_W"]), footprint_uv=to_array(d["footprint_uv"]),
                   switch_time=float(d["switch_time"]))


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

    @classmethod
    def read(cls, d: dict) -> WaitForOperator:
        return cls(label=d["label"], adhesive_time=float(d["adhesive_time"]),
                   confirmation_time=float(d["confirmation_time"]), message=d["message"])


@dataclass
class Grip(Step):
    """Close the gripper (``time`` [s]) and switch the payload to the brick (``mass`` [kg])."""

    kind: ClassVar[str] = "Grip"
    time: float = 0.0  # [s]
    mass: float = 0.0  # [kg] brick mass (payload switch)

    @property
    def duration(self) -> float:
        return self.time

    def to_json(self, trajectories: bool = False) -> dict:
        return {**super().to_json(trajectories), "time": self.time, "mass": self.mass}

    @classmethod
    def read(cls, d: dict) -> Grip:
        return cls(label=d["label"], time=float(d["time"]), mass=float(d["mass"]))


@dataclass
class Release(Step):
    """Open the gripper (``time`` [s]); the payload is the tool alone again."""

    kind: ClassVar[str] = "Release"
    time: float = 0.0  # [s]

    @property
    def duration(self) -> float:
        return self.time

    def to_json(self, trajectories: bool = False) -> dict:
        return {**super().to_json(trajectories), "time": self.time}

    @classmethod
    def read(cls, d: dict) -> Release:
        return cls(label=d["label"], time=float(d["time"]))


@dataclass
class Relocate(Step):
    """The track's carriage moves the robot from station ``s_from`` to ``s_to`` [m] while the
    arm holds ``q`` (6,) [rad]; ``time`` [s] from the cell's ``track``; ``check``: the
    clearance along the travel (:mod:`drake_masonry.planner.relocation`)."""

    kind: ClassVar[str] = "Relocate"
    s_from: float = 0.0  # [m]
    s_to: float = 0.0  # [m]
    q: np.ndarray = None  # (6,) [rad] arm held during the travel
    time: float = 0.0  # [s]
    check: CheckResult | None = None

    @property
    def duration(self) -> float:
        return self.time

    def to_json(self, trajectories: bool = False) -> dict:
        return {**super().to_json(trajectories), "s_from": self.s_from, "s_to": self.s_to,
                "q": json_array(self.q), "time": self.time,
                "check": self.check.to_json() if self.check else None}

    @classmethod
    def read(cls, d: dict) -> Relocate:
        return cls(label=d["label"], s_from=float(d["s_from"]), s_to=float(d["s_to"]),
                   q=to_array(d["q"]), time=float(d["time"]),
                   check=CheckResult.from_json(d["check"]) if d["check"] else None)
