"""The online build: per brick scan → estimate → correct → re-check → generate → send and run
(pick, project, wait, place) → course-top scan, with the state persisted after every brick.

Frames: W world, T TCP, O brick (top-face centre). Units: m, rad, s.

Per brick ``k`` (build order) :meth:`OnlineRun.lay_brick`:

1. **scan / estimate** — :meth:`Backend.scan_brick` gives ``X_WOmeasured`` and the size;
2. **correct** — :class:`~drake_masonry.tolerance.correction.Corrector` gives ``X_WOtarget``
   from the measured size and the estimated as-built wall (the measured tops of the course
   below);
3. **recheck** — the validator's whole cycle for the corrected brick against the estimated
   wall (:func:`~drake_masonry.tolerance.physics.full_recheck`, i.e.
   ``Planner.plan_brick`` from where the robot stands, as the tolerance study's ``full``
   re-check does). A brick that fails is never sent: the loop stops with the reason;
4. **generate** — that brick's program (:func:`~drake_masonry.export.export_brick_task`,
   RAPID or URScript after the cell's robot) and its footprint image, both written to
   ``<log>_bricks/`` (the image is what the projector shows);
5. **execute** — :meth:`Backend.execute` runs it: ``pick``, ``project``, ``wait`` (adhesive,
   confirmation), ``place``, and ``course_scan`` after the last brick of a course, whose
   measured tops (:meth:`Backend.scan_course`) replace the estimated tops of that course;
6. the state (:class:`~drake_masonry.run.state.RunState`) is saved to ``<log>.state.json``.

Every state is an event of the log CSV ``brick_id, event, start, end, state, detail``
(``event`` ∈ the cycle categories, so ``drake-masonry cycle LOG.csv`` reads it; ``start``/
``end`` in seconds of the run's clock: the backend's phase durations, and the measured compute
time of correct / recheck / generate as ``data_collection``). A resumed run keeps the log rows
of the bricks already laid and drops the rest.
"""

from __future__ import annotations

import csv
import io
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.export import ExportRefused, export_brick_task, render_brick_images
from drake_masonry.run.backend import Backend, Measurement, Phase
from drake_masonry.run.files import bricks_dir, state_path
from drake_masonry.run.state import RunState
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.io import atomic_write_bytes, atomic_write_text
from drake_masonry.spec.wall import BrickSpec, WallDesign
from drake_masonry.state import PlacedBrick
from drake_masonry.tolerance.correction import Corrector
from drake_masonry.tolerance.geometry import box_set
from drake_masonry.tolerance.physics import full_recheck

#: The controller language of each robot.
PROGRAM_FORMAT = {"ur10e": "urscript", "irb4600": "rapid"}
LOG_COLUMNS = ("brick_id", "event", "start", "end", "state", "detail")


@dataclass
class RunResult:
    """How a run ended: ``status`` (completed / stopped / interrupted), bricks laid in total,
    the stop ``reason`` and the CLI exit code (0, 1 stopped by a check, 130 interrupted)."""

    status: str
    laid: int
    reason: str = ""
    exit_code: int = 0


class EventLog:
    """The event CSV (see the module docstring), flushed row by row."""

    def __init__(self, path: Path, keep: set[str]):
        self.path = Path(path)
        rows = []
        if keep and self.path.exists():
            with open(self.path, newline="") as f:
                rows = [r for r in csv.DictReader(f) if r.get("brick_id") in keep]
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(LOG_COLUMNS)
        w.writerows([r.get(c, "") for c in LOG_COLUMNS] for r in rows)
        atomic_write_text(self.path, buf.getvalue())
        self._f = open(self.path, "a", newline="")
        self._w = csv.writer(self._f, lineterminator="\n")

    def add(self, brick_id: str, phase: Phase, start: float) -> float:
        """Log ``phase`` from ``start`` [s]; returns its end [s]."""
        end = start + max(0.0, float(phase.duration))
        self._w.writerow([brick_id, phase.category, repr(start), repr(end), phase.state,
                          phase.detail])
        self._f.flush()
        return end

    def close(self) -> None:
        self._f.close()


def _prefer(branch: str) -> tuple[str, bool]:
    """The planner's (branch, flipped grasp) from a task's ``branch`` label."""
    flip = branch.endswith("/flipped-grasp")
    return (branch[: -len("/flipped-grasp")] if flip else branch), flip


class OnlineRun:
    """The online loop of ``wall`` in ``cell`` on ``backend`` (see the module docstring).

    Args:
      log: the event CSV [path]; the state is ``<log>.state.json``, programs and footprint
        images go to ``<log>_bricks/``.
      seed: the run's seed (recorded; a resume must use the same).
      progress: print brick, state and elapsed time (default: when stderr is a terminal).
    """

    def __init__(self, wall: WallDesign, cell: Workcell, backend: Backend, log: Path,
                 seed: int, progress: bool | None = None, planner=None):
        cell.require_fixed_base("the online run")
        self.wall, self.cell, self.backend = wall, cell, backend
        self.log_path = Path(log)
        self.state_path = state_path(self.log_path)
        self.out_dir = bricks_dir(self.log_path)
        self.seed = seed
        self.bricks = wall.in_build_order()
        self.fmt = PROGRAM_FORMAT[cell.robot.model]
        self.corrector = Corrector(wall)
        self.progress = sys.stderr.isatty() if progress is None else progress
        self._planner = planner
        self._t0 = time.monotonic()

    @property
    def planner(self):
        if self._planner is None:
            from drake_masonry.planner.planner import Planner

            self._planner = Planner(self.wall, self.cell)
        return self._planner

    # ------------------------------------------------------------------ state
    def load_or_start(self) -> RunState:
        """The saved state next to the log (checked to be this run's), or a fresh one."""
        if self.state_path.exists():
            state = RunState.load(self.state_path)
            state.check_matches(self.state_path, self.wall.name, self.cell.name,
                                self.backend.name, self.seed)
            self.backend.restore(state.backend_state)
            return state
        return RunState(wall=self.wall.name, cell=self.cell.name, backend=self.backend.name,
                        seed=self.seed, q=self.cell.robot.q_home.copy())

    def run(self) -> RunResult:
        """Lay every brick not yet laid; stops at the first brick that cannot be laid."""
        state = self.load_or_start()
        if state.status == "completed":
            return RunResult("completed", state.next_index)
        done = {b.id for b in self.bricks[: state.next_index]}
        log = EventLog(self.log_path, done)
        try:
            for k in range(state.next_index, len(self.bricks)):
                reason = self.lay_brick(k, state, log)
                if reason is not None:
                    state.status = f"stopped: {reason}"
                    state.save(self.state_path)
                    return RunResult("stopped", state.next_index, reason, 1)
        except KeyboardInterrupt:  # the state of the last laid brick is saved already
            return RunResult("interrupted", state.next_index, "interrupted", 130)
        finally:
            log.close()
            self._say("", end="\n")
        state.status = "completed"
        state.save(self.state_path)
        return RunResult("completed", state.next_index)

    # ------------------------------------------------------------------ one brick
    def lay_brick(self, k: int, state: RunState, log: EventLog) -> str | None:
        """Run the states of brick ``k``; returns the stop reason, or None when laid."""
        brick = self.bricks[k]
        t = state.clock
        self._show(k, brick, "scan")
        meas = self.backend.scan_brick(k, brick)
        for ph in meas.phases:
            t = log.add(brick.id, ph, t)
        task, t, reason = self._recheck(k, brick, meas, state, log, t)
        if reason is not None:
            return reason
        program, images, t, reason = self._generate(k, brick, task, state, log, t)
        if reason is not None:
            return reason
        self._show(k, brick, "execute")
        ex = self.backend.execute(k, brick, task, program, images, meas)
        for ph in ex.phases:
            t = log.add(brick.id, ph, t)
        if ex.collision is not None:
            return f"brick '{brick.id}': {ex.collision}"
        state.estimated[brick.id] = PlacedBrick(brick.id, task.X_WOtarget, meas.size.copy())
        if self.wall.last_in_course(brick):
            self._course_top(k, brick, state)
        state.q = np.asarray(task.motions()[-1].q_end, float)
        state.prefer = _prefer(task.branch)
        state.next_index = k + 1
        state.clock = t
        state.backend_state = self.backend.snapshot()
        state.save(self.state_path)
        return None

    def _recheck(self, k: int, brick: BrickSpec, meas: Measurement, state: RunState,
                 log: EventLog, t: float):
        """Correct and re-check: (task, clock, stop reason or None)."""
        self._show(k, brick, "correct")
        c0 = time.perf_counter()
        courses = {b.id: b.course for b in self.bricks}
        estimated = box_set((state.estimated[b.id] for b in self.bricks
                             if b.id in state.estimated), courses, state.tops)
        corr = self.corrector.correct(brick, meas.size, estimated,
                                      state.course_mean.get(brick.course - 1))
        c1 = time.perf_counter()
        t = log.add(brick.id, Phase("correct", "data_collection", c1 - c0), t)
        self._show(k, brick, "recheck")
        order = [b.id for b in self.bricks]
        course_scan = self.wall.course(brick.course) if self.wall.last_in_course(brick) else None
        task = full_recheck(self.planner, brick, state.as_built(order), state.q, meas.X_WO,
                            corr.X_WOtarget, course_scan, state.prefer, size_measured=meas.size)
        detail = "ok" if task.ok else f"{task.failure.step}: {task.failure.reason}"
        t = log.add(brick.id, Phase("recheck", "data_collection", time.perf_counter() - c1,
                                    detail), t)
        if not task.ok:
            return task, t, (f"brick '{brick.id}' failed the re-check of its corrected cycle "
                             f"at step '{task.failure.step}': {task.failure.reason} "
                             "(not sent)")
        return task, t, None

    def _generate(self, k: int, brick: BrickSpec, task, state: RunState, log: EventLog,
                  t: float):
        """The brick's program and images, written: (text, images, clock, stop reason)."""
        self._show(k, brick, "generate")
        c0 = time.perf_counter()
        try:
            program = export_brick_task(task, self.cell, self.fmt, index=k, wall=self.wall.name,
                                        q_prev=state.q)
        except ExportRefused as e:
            return "", {}, t, f"{e} (not sent)"
        suffix = ".mod" if self.fmt == "rapid" else ".script"
        atomic_write_text(self.out_dir / f"brick_{k:03d}{suffix}", program)
        images = render_brick_images(task, self.cell, k)
        for name, data in images.items():
            atomic_write_bytes(self.out_dir / name, data)
        t = log.add(brick.id, Phase("generate", "data_collection", time.perf_counter() - c0,
                                    self.fmt), t)
        return program, images, t, None

    def _course_top(self, k: int, brick: BrickSpec, state: RunState) -> None:
        """Replace the estimated tops of the finished course by the measured ones."""
        ids = [b.id for b in self.bricks[: k + 1] if b.course == brick.course]
        tops = np.asarray(self.backend.scan_course(k, ids, state.estimated), float)
        if tops.ndim == 1:  # heights only: level tops
            tops = np.column_stack([tops, np.zeros((len(tops), 2))])
        for i, (z, gx, gy) in zip(ids, tops, strict=True):
            e = state.estimated[i]
            p = e.X_WO.translation().copy()
            p[2] = float(z)
            state.estimated[i] = PlacedBrick(i, RigidTransform(e.X_WO.rotation(), p), e.size)
            state.tops[i] = (float(z), float(gx), float(gy))
        state.course_mean[brick.course] = float(np.mean(tops[:, 0]))

    # ------------------------------------------------------------------ terminal
    def _show(self, k: int, brick: BrickSpec, what: str) -> None:
        self._say(f"\rbrick {k + 1}/{len(self.bricks)} {brick.id:>8s} {what:<9s} "
                  f"{time.monotonic() - self._t0:8.1f} s", end="")

    def _say(self, text: str, end: str) -> None:
        if self.progress:
            print(text, end=end, file=sys.stderr, flush=True)
