"""The build plan: ``BuildPlan`` → ``BrickTask`` → typed steps, each motion with its checks.

Frames: W world, B robot base, T TCP, P projector, S laser, O brick.
Units: metres, radians, seconds. Joint vectors ``q`` are ``(6,) float`` [rad] in the robot
controller's convention; poses are ``RigidTransform`` ``X_W*``.

Every motion step carries the exact geometric path that was collision-checked (joint-space
linear for :class:`JointMove`, the dense IK samples of a straight TCP line for
:class:`LinearMove`), its time parameterisation (:class:`Timing`) and its minimum clearance.
Exporters translate these steps one to one; nothing unchecked is exported.

This module is the one schema of the plan file (``drake_masonry.plan/2``, ``docs/plan_json.md``):
:meth:`BuildPlan.to_json` writes it, :meth:`BuildPlan.from_json` / :func:`load_plan` read it
back loss-free (JSON → plan → JSON is byte-identical). Arrays are rounded to 12 decimals
when written, so a plan read back writes the same numbers; poses are written as translation
and rotation matrix (exact round trip). The file records its provenance (SHA-256 of the
canonical wall and cell, the package version, the settings) and the SHA-256 of its own
canonical content (``digest``): a plan edited after validation is refused on reading.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.plan_steps import (  # noqa: F401  (the plan's step types, re-exported)
    CheckResult,
    Grip,
    JointMove,
    LinearMove,
    MotionStep,
    Project,
    Release,
    Relocate,
    Scan,
    Step,
    StepKind,
    Timing,
    WaitForOperator,
    canonical_json,
    dumps,
    finite_or_none,
    json_array_opt,
    number_or,
    pose_from_json,
    pose_to_json,
    to_array,
)
from drake_masonry.spec.errors import InputError

SCHEMA = "drake_masonry.plan/2"


def canonical_sha256(data: Any) -> str:
    """SHA-256 (hex) of plain data as canonical JSON (sorted keys, no spaces)."""
    return hashlib.sha256(canonical_json(data).encode()).hexdigest()


def content_sha256(model) -> str:
    """SHA-256 of a schema instance's canonical content (a wall or a cell): independent of
    comments, key order and number formatting in its YAML file."""
    return canonical_sha256(model.model_dump(mode="json"))


TIME_CATEGORIES = ("traversal", "scanning", "data_collection", "adhesive", "operator_wait")


@dataclass
class Failure:
    """Why a brick cannot be built: the failing step, the reason and the bodies involved.

    ``q`` (6,) [rad]: the configuration where it failed (the colliding sample of a motion,
    the rejected target pose, or where the robot stood); ``holding``: a brick was in the
    gripper; ``placed``: the brick itself was already released into the wall.
    """

    step: str  # label of the failing step
    reason: str
    bodies: tuple[str, ...] = ()
    q: np.ndarray | None = None
    holding: bool = False
    placed: bool = False

    def to_json(self) -> dict:
        return {"step": self.step, "reason": self.reason, "bodies": list(self.bodies),
                "q": json_array_opt(self.q), "holding": self.holding, "placed": self.placed}

    @classmethod
    def from_json(cls, d: dict) -> Failure:
        return cls(d["step"], d["reason"], tuple(d["bodies"]), to_array(d["q"]), bool(d["holding"]),
                   bool(d["placed"]))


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
    #: track position [m] the brick is built from (None: a cell without a track). A
    #: :class:`Relocate` first in ``steps`` brings the carriage there.
    station: float | None = None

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
                out["traversal"] += s.duration  # grip/release/projector switching, relocation
        return out

    @property
    def cycle_time(self) -> float:
        return float(sum(self.breakdown().values()))

    def to_json(self, trajectories: bool = False) -> dict:
        station = {} if self.station is None else {"station": self.station}
        return {
            "id": self.brick_id, "course": self.course, "order": self.order, **station,
            "status": "ok" if self.ok else "failed",
            "failure": self.failure.to_json() if self.failure else None,
            "X_WOtarget": pose_to_json(self.X_WOtarget),
            "X_WOpickup": pose_to_json(self.X_WOpickup),
            "branch": self.branch,
            "min_clearance": finite_or_none(self.min_clearance),
            "min_clearance_pair": list(self.min_clearance_pair()),
            "max_tcp_speed": self.max_tcp_speed,
            "manipulability_min": finite_or_none(self.manipulability_min),
            "joint_limit_margin_min": finite_or_none(self.joint_limit_margin_min),
            "cycle_time": self.cycle_time,
            "breakdown": self.breakdown(),
            "steps": [s.to_json(trajectories) for s in self.steps],
        }

    @classmethod
    def from_json(cls, d: dict) -> BrickTask:
        """Read one brick back (the derived keys — clearances, times — are recomputed)."""
        return cls(brick_id=d["id"], course=int(d["course"]), order=int(d["order"]),
                   steps=[Step.from_json(s) for s in d["steps"]],
                   failure=Failure.from_json(d["failure"]) if d["failure"] else None,
                   X_WOtarget=pose_from_json(d["X_WOtarget"]),
                   X_WOpickup=pose_from_json(d["X_WOpickup"]), branch=d["branch"],
                   manipulability_min=number_or(d["manipulability_min"]),
                   joint_limit_margin_min=number_or(d["joint_limit_margin_min"]),
                   station=None if d.get("station") is None else float(d["station"]))


@dataclass
class Provenance:
    """What a plan was made from: SHA-256 of the canonical wall and cell content
    (:func:`content_sha256`), the cell itself (canonical data, so the plan can be exported
    on its own), the package version and the brick tolerance model used (None: the
    design's nominal dimensions)."""

    wall_sha256: str
    cell_sha256: str
    package_version: str
    cell: dict
    tolerance: dict | None = None

    @classmethod
    def of(cls, wall, cell, tolerance=None) -> Provenance:
        from drake_masonry import __version__

        return cls(content_sha256(wall), content_sha256(cell), __version__,
                   cell.model_dump(mode="json"),
                   None if tolerance is None else tolerance.model_dump(mode="json"))

    def to_json(self) -> dict:
        return {"wall_sha256": self.wall_sha256, "cell_sha256": self.cell_sha256,
                "package_version": self.package_version, "tolerance": self.tolerance,
                "cell": self.cell}

    @classmethod
    def from_json(cls, d: dict) -> Provenance:
        return cls(d["wall_sha256"], d["cell_sha256"], d["package_version"], d["cell"],
                   d["tolerance"])


@dataclass
class BuildPlan:
    """The whole build of a wall in a cell, brick by brick in build order.

    ``trajectories``: whether the plan carries every motion's checked path and timed
    samples (a plan read from a file written without them has only the summaries).
    """

    wall: str
    cell: str
    robot: str
    tasks: list[BrickTask] = field(default_factory=list)
    settings: dict = field(default_factory=dict)
    q_home: np.ndarray | None = None
    provenance: Provenance | None = None
    trajectories: bool = True
    #: what a build's station hook returned for each task, by its index in :attr:`tasks`
    #: (:func:`~drake_masonry.planner.build.build`); not part of the plan or its JSON
    station_results: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def ok(self) -> bool:
        return all(t.ok for t in self.tasks)

    def failed(self) -> list[BrickTask]:
        return [t for t in self.tasks if not t.ok]

    def task(self, brick_id: str) -> BrickTask:
        for t in self.tasks:
            if t.brick_id == brick_id:
                return t
        raise InputError(f"plan of '{self.wall}': no brick '{brick_id}'")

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

    def to_json_dict(self, trajectories: bool = False, bricks: str | None = None) -> dict:
        """The plan as plain data (``docs/plan_json.md``), ``digest`` last; ``bricks``: a
        marker string in place of the bricks' list (for :meth:`_to_json_parallel`, which
        computes the digest itself)."""
        doc = {
            "schema": SCHEMA,
            "wall": self.wall, "cell": self.cell, "robot": self.robot,
            "ok": self.ok,
            "failed_bricks": [t.brick_id for t in self.failed()],
            "trajectories": bool(trajectories and self.trajectories),
            "provenance": self.provenance.to_json() if self.provenance else None,
            "settings": self.settings,
            "q_home": json_array_opt(self.q_home),
            "total_time": self.total_time,
            "breakdown": self.breakdown(),
            "max_tcp_speed": self.max_tcp_speed,
            "bricks": bricks if bricks is not None else [t.to_json(trajectories)
                                                          for t in self.tasks],
        }
        doc["digest"] = canonical_sha256(doc)
        return doc

    def to_json(self, trajectories: bool = False, jobs: int = 1,
                texts: dict | None = None) -> str:
        """The plan as JSON text; ``trajectories`` adds every motion's checked path
        ``path_q`` and timed samples ``t, q, qd`` (what ``export PLAN.json`` needs). With
        ``jobs`` > 1 (and forked processes on this platform) the bricks are written in that
        many worker processes and joined into the same bytes (:meth:`_to_json_parallel`);
        ``texts``: task index → that brick's :func:`brick_texts` made already (with the same
        ``trajectories``), used as they are."""
        from drake_masonry.parallel import can_fork

        if not texts and (jobs <= 1 or len(self.tasks) < 2 * jobs or not can_fork()):
            return dumps(self.to_json_dict(trajectories))
        return self._to_json_parallel(trajectories, jobs if can_fork() else 1, texts or {})

    def _to_json_parallel(self, trajectories: bool, jobs: int, texts: dict) -> str:
        """:meth:`to_json` with every brick's text — indented as :func:`dumps` writes it in
        the list, and canonical for the digest — taken from ``texts`` or made in ``jobs``
        forked processes: JSON is compositional (an array's text is its elements' texts
        joined), so the document is the one of :meth:`to_json_dict` with the bricks' texts
        put in place of a marker value, and the digest the SHA-256 of the canonical text
        joined the same way."""
        from drake_masonry.parallel import pool_map

        todo = [i for i in range(len(self.tasks)) if i not in texts]
        if todo and jobs > 1 and len(todo) >= 2 * jobs:
            bounds = np.linspace(0, len(todo), 4 * jobs + 1).astype(int)
            parts = [todo[a:b] for a, b in zip(bounds[:-1], bounds[1:], strict=True) if b > a]
            made = pool_map(partial(_brick_texts, self, trajectories), parts, workers=jobs,
                            chunksize=1)
        else:
            parts, made = [todo], [_brick_texts(self, trajectories, todo)]
        texts = dict(texts)
        for part, (pretty, canon) in zip(parts, made, strict=True):
            texts.update(zip(part, zip(pretty, canon, strict=True), strict=True))
        marker = f"bricks-{hashlib.sha256(repr(len(self.tasks)).encode()).hexdigest()}"
        doc = self.to_json_dict(trajectories, bricks=marker)
        body = {k: v for k, v in doc.items() if k != "digest"}
        order = range(len(self.tasks))
        text = canonical_json(body).replace(
            f'"bricks":"{marker}"', '"bricks":[' + ",".join(texts[i][1] for i in order) + "]", 1)
        doc["digest"] = hashlib.sha256(text.encode()).hexdigest()
        listed = "[\n" + ",\n".join("  " + texts[i][0] for i in order) + "\n ]"
        return dumps(doc).replace(f'"bricks": "{marker}"', f'"bricks": {listed}', 1)

    @classmethod
    def from_json(cls, text: str, source: str = "plan") -> BuildPlan:
        """Read a plan written by :meth:`to_json`; raises :class:`InputError` (one line naming
        ``source``) for malformed JSON, another schema, an edited file (digest mismatch) or a
        missing key."""
        try:
            doc = json.loads(text)
        except json.JSONDecodeError as e:
            raise InputError(f"{source}: malformed JSON at line {e.lineno}: {e.msg}") from None
        if not isinstance(doc, dict) or doc.get("schema") != SCHEMA:
            found = doc.get("schema") if isinstance(doc, dict) else type(doc).__name__
            raise InputError(f"{source}: not a {SCHEMA} plan (schema {found!r})")
        body = {k: v for k, v in doc.items() if k != "digest"}
        if doc.get("digest") != canonical_sha256(body):
            raise InputError(f"{source}: digest mismatch: the plan was edited after validation")
        try:
            return cls.from_dict(doc)
        except (KeyError, TypeError, ValueError, IndexError) as e:
            what = f"missing key {e}" if isinstance(e, KeyError) else str(e)
            raise InputError(f"{source}: {what}") from None

    @classmethod
    def from_dict(cls, doc: dict) -> BuildPlan:
        tasks = []
        for b in doc["bricks"]:
            try:
                tasks.append(BrickTask.from_json(b))
            except KeyError as e:
                raise ValueError(f"brick '{b.get('id')}': missing key {e}") from None
        prov = doc["provenance"]
        return cls(wall=doc["wall"], cell=doc["cell"], robot=doc["robot"], tasks=tasks,
                   settings=doc["settings"], q_home=to_array(doc["q_home"]),
                   provenance=Provenance.from_json(prov) if prov else None,
                   trajectories=bool(doc["trajectories"]))


def load_plan(path: str | Path) -> BuildPlan:
    """Read a plan file (``validate --json``); :class:`InputError` naming the file otherwise."""
    from drake_masonry.spec.io import read_text

    return BuildPlan.from_json(read_text(path), str(path))


def brick_texts(tasks: list[BrickTask], trajectories: bool) -> tuple[list[str], list[str]]:
    """``(indented texts, canonical texts)`` of ``tasks`` as bricks of a plan's JSON
    (:meth:`BuildPlan.to_json` joins them; ``trajectories`` as there)."""
    docs = [t.to_json(trajectories) for t in tasks]
    return [dumps(d, 2) for d in docs], [canonical_json(d) for d in docs]


def _brick_texts(plan: BuildPlan, trajectories: bool, indices: list[int]
                 ) -> tuple[list[str], list[str]]:
    """:func:`brick_texts` of the tasks ``indices`` of ``plan`` (a worker process's part of
    :meth:`BuildPlan._to_json_parallel`)."""
    return brick_texts([plan.tasks[i] for i in indices], trajectories)
