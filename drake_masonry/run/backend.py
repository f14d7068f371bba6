"""The one interface the online loop drives, and its simulated cell (``--backend sim``).

Frames: W world, T TCP, O brick (top-face centre), S laser. Units: m, rad, s.

A :class:`Backend` does what the loop cannot do by computation alone:

- :meth:`Backend.scan_brick` — scan the brick on the pickup platform and estimate its pose
  and size (``X_WOmeasured``, size);
- :meth:`Backend.execute` — send one brick's checked program (with its projector image) and
  run it: pick, project, wait for the worker, place, and the course-top pass if the brick ends
  a course; it reports the phases it went through with their durations;
- :meth:`Backend.scan_course` — the measured top of each brick of a finished course;
- :meth:`Backend.snapshot` / :meth:`Backend.restore` — its own record for the run state.

:class:`SimBackend` is the cell in simulation. Its *true world* is drawn from the tolerance
model (:func:`~drake_masonry.tolerance.world.sample_world`, seeded by ``--seed``): true brick
sizes, pickup scatter, adhesive beds, grasp slip and placement error. The laser is simulated
by ray casting the true geometry (:mod:`drake_masonry.sensing.scan_sim` through the
tolerance :class:`~drake_masonry.tolerance.study.Simulator` in ``raycast`` mode, then the
brick and course-top estimators). A placed brick lands where the commanded release and the
true slip and placement error put it, on its true adhesive bed; a place descent that touches a
true neighbour or drives the brick into the bed is a collision that stops the loop (the
tolerance study's :class:`~drake_masonry.tolerance.physics.Execution` decides, as in a trial). Robot
phases take the checked timings of the program plus the cell's ``process.command_overhead``
per motion command; the worker's times are drawn from the cell's
``process.adhesive_application`` and ``process.operator_confirmation`` distributions. Every
random draw comes from ``default_rng([seed, k, …])`` of brick ``k``, so a resumed run
repeats exactly.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.plan import (
    BrickTask,
    MotionStep,
    Project,
    Scan,
    WaitForOperator,
)
from drake_masonry.run.state import brick_from_json, brick_to_json
from drake_masonry.sensing.raster import brick_scan_raster
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.poses import yaw_of, yaw_transform
from drake_masonry.spec.tolerance import ToleranceConfig
from drake_masonry.spec.wall import BrickSpec, WallDesign
from drake_masonry.state import PlacedBrick
from drake_masonry.tolerance.contact import RestPlane
from drake_masonry.tolerance.geometry import BoxSet, Rect
from drake_masonry.tolerance.physics import Landing
from drake_masonry.tolerance.world import flat_pose, sample_world


@dataclass(frozen=True)
class Phase:
    """One state of the loop as it ran: ``state`` (scan, pick, project, wait, place,
    course_scan, ...), its cycle-log ``category`` and ``duration`` [s]."""

    state: str
    category: str
    duration: float
    detail: str = ""


@dataclass
class Measurement:
    """A scanned brick: ``X_WO`` (top-face centre) and ``size`` (3,) [m]; the scan's
    ``phases`` (the robot's scan pass and the estimation)."""

    X_WO: RigidTransform
    size: np.ndarray
    phases: list[Phase] = field(default_factory=list)


@dataclass
class Execution:
    """What running one brick's program did: its ``phases``, and a ``collision`` (reason)
    if the brick could not be placed as commanded."""

    phases: list[Phase]
    collision: str | None = None


class Backend(ABC):
    """The cell the loop drives (see the module docstring)."""

    name: str = ""

    @abstractmethod
    def scan_brick(self, k: int, brick: BrickSpec) -> Measurement:
        """Scan and estimate the ``k``-th brick (build order) on the pickup platform."""

    @abstractmethod
    def execute(self, k: int, brick: BrickSpec, task: BrickTask, program: str,
                images: dict[str, bytes], measured: Measurement) -> Execution:
        """Send and run the brick's checked ``program`` (the controller's text)."""

    @abstractmethod
    def scan_course(self, k: int, course_ids: list[str],
                    estimated: dict[str, PlacedBrick]) -> np.ndarray:
        """Measured top planes ``(len(course_ids), 3)`` of a finished course: per brick the top
        height [m] at its estimated centre and the slopes x, y (or ``(k,)`` heights: level)."""

    def snapshot(self) -> dict:
        """The backend's record for the run state (JSON-ready)."""
        return {}

    def restore(self, record: dict) -> None:  # noqa: B027 - a backend without a record
        """Take up a record written by :meth:`snapshot`."""

    def close(self) -> None:  # noqa: B027 - nothing to release by default
        """Release connections."""


def task_phases(task: BrickTask, skip_brick_scan: bool = True, overhead: float = 0.0,
                worker: tuple[float, float] | None = None) -> list[Phase]:
    """The phases of a checked brick cycle with their durations [s]: as planned, plus
    ``overhead`` [s] on every motion command (exact-stop settling and controller round trip),
    with the worker's ``(adhesive, confirmation)`` times [s] instead of the planned ones when
    ``worker`` is given.

    Motions before the projection are ``pick``, the projection ``project``, the worker
    ``wait`` (adhesive, then confirmation and return to the safety zone), motions after it
    ``place`` and the course-top scan ``course_scan``. The brick scan is left out with
    ``skip_brick_scan`` (the loop logs it as its own state).
    """
    out: list[Phase] = []
    state = "pick"
    for s in task.steps:
        if isinstance(s, Scan):
            if s.target == "brick" and skip_brick_scan:
                continue
            name = "course_scan" if s.target == "course" else "scan"
            out += [Phase(name, m.category, m.duration + overhead, m.label) for m in s.moves]
            out.append(Phase(name, "data_collection", s.data_collection_time, s.label))
        elif isinstance(s, MotionStep):
            out.append(Phase(state, s.category, s.duration + overhead, s.label))
        elif isinstance(s, Project):
            out.append(Phase("project", "traversal", s.duration, s.label))
        elif isinstance(s, WaitForOperator):
            adhesive, confirm = (s.adhesive_time, s.confirmation_time) if worker is None \
                else worker
            out += [Phase("wait", "adhesive", adhesive, "adhesive"),
                    Phase("wait", "operator_wait", confirm, "confirm")]
            state = "place"
        else:
            out.append(Phase(state, "traversal", s.duration, s.label))
    return out


class SimBackend(Backend):
    """The cell in simulation (see the module docstring).

    Args:
      wall, cell: the design and the cell.
      cfg: the tolerance model of the true world (``sensor`` is forced to ``raycast``).
      seed: seed of the true world and of every measurement.
    """

    name = "sim"

    def __init__(self, wall: WallDesign, cell: Workcell, cfg: ToleranceConfig, seed: int):
        from drake_masonry.tolerance.study import Simulator

        self.cfg = cfg.model_copy(update={"sensor": "raycast", "seed": seed})
        self.seed = seed
        self.wall, self.cell = wall, cell
        self.bricks = wall.in_build_order()
        self.index = {b.id: k for k, b in enumerate(self.bricks)}
        self.world = sample_world(wall, self.cfg, np.random.default_rng([seed, 0]))
        self.simulator = Simulator(wall, cell, self.cfg)
        self.X_OT = cell.tool.X_OT.to_rigid_transform()
        self.true: dict[str, PlacedBrick] = {}
        # how each true brick came to rest: footprint (cx, cy, ux, uy, h1, h2), bottom plane
        # (z0, gx, gy) and height [m] — the tolerance study's Landing, so tilts carry over
        self.rest: dict[str, tuple] = {}

    def true_pickup(self, k: int) -> RigidTransform:
        """True pose of the ``k``-th brick on the pickup platform (its scatter applied)."""
        dx, dy, dpsi = self.world.pickup[k]
        X_WO = self.cell.pickup_pose(self.world.size[k][2], length=self.world.size[k][0])
        return X_WO @ yaw_transform(dpsi, [dx, dy, 0.0])

    def scan_brick(self, k: int, brick: BrickSpec) -> Measurement:
        rng = np.random.default_rng([self.seed, k, 1])
        X_WO, size = self.simulator.sensor.measure_brick(brick, self.true_pickup(k),
                                                         self.world.size[k], rng)
        laser = self.cell.tool.laser
        passes = brick_scan_raster(self.cell.pickup_pose(brick.size[2], length=brick.size[0]),
                                   brick.size, laser)
        length = sum(float(np.linalg.norm(b.translation() - a.translation())) for a, b in passes)
        return Measurement(X_WO, np.asarray(size, float), [
            Phase("scan", "scanning", length / laser.scan_speed, f"{len(passes)} passes"),
            Phase("estimate", "data_collection", laser.data_collection_time, "estimate")])

    def execute(self, k: int, brick: BrickSpec, task: BrickTask, program: str,
                images: dict[str, bytes], measured: Measurement) -> Execution:
        X_WOrel, X_WTact = self._release_pose(k, measured.X_WO, task.X_WOtarget)
        s_true = np.asarray(self.world.size[k], float)
        landing = self.simulator.execution.land(brick, X_WOrel, s_true, X_WTact,
                                                float(self.world.adhesive[k]), self._true_boxes())
        hit = landing.collision
        collision = None if hit is None else (f"{hit.type} with {hit.other}, depth "
                                              f"{hit.depth * 1e3:.2f} mm")
        if collision is None:
            X_WOtrue = landing.pose(yaw_of(X_WOrel.rotation()), float(s_true[2]))
            self.true[brick.id] = PlacedBrick(brick.id, X_WOtrue, s_true.copy())
            r, g = landing.rect, landing.plane
            self.rest[brick.id] = ((r.cx, r.cy, r.ux, r.uy, r.h1, r.h2), (g.z0, g.gx, g.gy),
                                   float(s_true[2]))
        return Execution(self._phases(k, task), collision)

    def _phases(self, k: int, task: BrickTask) -> list[Phase]:
        """Brick ``k``'s phases as the simulated cell runs them: the cell's
        ``process.command_overhead`` on every motion command, the worker's adhesive and
        confirmation times drawn from the cell's distributions (``default_rng([seed, k, 3])``),
        so a measured log of a simulated build fits back to the cell's process."""
        proc = self.cell.process
        rng = np.random.default_rng([self.seed, k, 3])
        worker = (float(proc.adhesive_application.sample(rng, 1)[0]),
                  float(proc.operator_confirmation.sample(rng, 1)[0]))
        return task_phases(task, overhead=proc.command_overhead, worker=worker)

    def _release_pose(self, k: int, X_WOmeasured: RigidTransform, X_WOtarget: RigidTransform
                      ) -> tuple[RigidTransform, RigidTransform]:
        """True brick pose at the release (flat) and the true TCP there."""
        X_WTgrasp = X_WOmeasured @ self.X_OT
        sx, sy, sz, spsi = self.world.slip[k]
        X_TOtrue = X_WTgrasp.inverse() @ self.true_pickup(k) @ yaw_transform(spsi, [sx, sy, sz])
        X_WTcmd = X_WOtarget @ self.X_OT
        ex, ey, ez, epsi = self.world.execution[k]
        X_WTact = RigidTransform(RotationMatrix.MakeZRotation(epsi) @ X_WTcmd.rotation(),
                                 X_WTcmd.translation() + [ex, ey, ez])
        return flat_pose(X_WTact @ X_TOtrue), X_WTact

    def scan_course(self, k: int, course_ids: list[str],
                    estimated: dict[str, PlacedBrick]) -> np.ndarray:
        rng = np.random.default_rng([self.seed, k, 2])
        course = self.bricks[self.index[course_ids[0]]].course
        tops = self.simulator.sensor.measure_course(course, course_ids, self._true_boxes(),
                                                    self.true, estimated, rng)
        return np.asarray(tops, float)

    def _true_boxes(self) -> BoxSet:
        """The true bricks as the tolerance study holds them (boxes with their top planes)."""
        out = BoxSet(max(len(self.bricks), 1))
        for b in self.bricks:
            if b.id in self.rest:
                rect, plane, height = self.rest[b.id]
                box, top = Landing(None, Rect(*rect), RestPlane(*plane)).box(b.id, height)
                out.add(box, b.course, top)
        return out

    def snapshot(self) -> dict:
        return {"true": [brick_to_json(b) for b in self.true.values()],
                "rest": {i: [list(rect), list(plane), h] for i, (rect, plane, h) in
                         self.rest.items()}}

    def restore(self, record: dict) -> None:
        self.true = {d["id"]: brick_from_json(d) for d in record.get("true", [])}
        self.rest = {i: (tuple(rect), tuple(plane), float(h))
                     for i, (rect, plane, h) in record.get("rest", {}).items()}
