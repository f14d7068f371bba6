"""Tolerance simulator: open-loop vs adaptive execution of a wall, trial by trial, on all cores.

Frames: W world (+z up), T TCP, O brick (top-face centre, +x along the length), S laser.
``X_WOdesign`` nominal, ``X_WOtrue`` ground truth, ``X_WOmeasured`` scanned, ``X_WOtarget``
commanded. Units: metres [m], radians [rad] in the code; the YAML config
(:class:`~drake_masonry.spec.tolerance.ToleranceConfig`, ``planning/tolerance/default.yaml``)
states the unit of every field (brick tolerances in mm as EN 771-1 writes them, everything
else SI, angles in degrees).

One trial (:meth:`Simulator.run_trial`):

1. A **true world** is sampled from the trial's seed (:class:`~drake_masonry.tolerance.world.
   TrialSeeds`; the same world for every mode, so modes are compared on identical bricks):
   per brick its true size, its scatter on the pickup platform (x, y, yaw), the true adhesive
   thickness under it, the grasp slip (x, y, z, yaw of the brick in the gripper) and the
   placement execution error of the robot; per trial the systematic errors of
   :mod:`~drake_masonry.tolerance.accuracy` (the arm's absolute accuracy, the laser mount, the
   pickup platform's height, the laser's linearity), which move every true TCP and every scan.
2. Each brick is picked and placed by the **execution mode**: ``open-loop`` grasps at the
   nominal pickup pose and releases at ``X_WOdesign``; ``adaptive`` scans the brick, grasps at
   ``X_WOmeasured · X_OT``, releases at the corrected ``X_WOtarget``
   (:class:`~drake_masonry.tolerance.correction.Corrector`) after a re-check, and scans each
   finished course top (:class:`~drake_masonry.tolerance.sensors.TrialSensor`).
3. The **physical outcome** on the true geometry: the held brick's true pose at the release is
   ``X_WTactual · X_TOtrue`` (``X_TOtrue`` from the true pickup pose, the grasp and the slip);
   :meth:`~drake_masonry.tolerance.physics.Execution.land` decides the descent contact
   (exact vertical-box sweep), the push onto hard contact (the grip slips, or the force
   limit stops the robot) and the rest on the compliant bed, tilted where the supports
   differ by more than the bed reaches (:mod:`~drake_masonry.tolerance.contact`).
4. A trial stops at the first collision (``stop_at_first_collision``; as a real build would) or
   at a brick rejected by the re-check (a safe stop, not a collision). With
   ``stop_at_first_collision: false`` a colliding brick is left where it jams and the build
   goes on — used to study height errors past the first collision.

Heights are compared with each mode's *target* (open-loop: ``X_WOdesign``; adaptive: the
corrected ``X_WOtarget``) and with the design. :meth:`Simulator.run` runs the trials in
worker processes (one per core by default); every trial draws only from its own seeds, so
the results do not depend on the number of workers.
"""

from __future__ import annotations

import multiprocessing
import time
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.parallel import default_workers, pool_map
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import yaw_of, yaw_transform
from drake_masonry.spec.tolerance import MODES, ToleranceConfig
from drake_masonry.spec.wall import BrickSpec, WallDesign
from drake_masonry.state import AsBuiltWall, PlacedBrick
from drake_masonry.tolerance.accuracy import AccuracyModel, TrialErrors
from drake_masonry.tolerance.correction import Correction, Corrector
from drake_masonry.tolerance.geometry import (
    BoxSet,
    Rect,
    brick_box,
    protrusion,
    rect_of,
)
from drake_masonry.tolerance.physics import (
    Collision,
    Execution,
    Landing,
    full_recheck,
)
from drake_masonry.tolerance.sensors import TrialSensor
from drake_masonry.tolerance.world import TrialSeeds, TrueWorld, flat_pose, sample_world

#: Scan-metric points on a top face: fractions (along the length, along the width) of the
#: half sizes (a 5 × 3 grid kept 10 % inside the edges).
_SCAN_GRID = np.array([(s, t) for s in (-0.9, -0.45, 0.0, 0.45, 0.9) for t in (-0.8, 0.0, 0.8)])


# --------------------------------------------------------------------------------- results
@dataclass
class TrialResult:
    """One trial of one mode.

    Attributes:
      status: ``completed``, ``collision`` or ``rejected`` (safe stop by the re-check).
      placed: true placed bricks (``X_WOtrue``, true size) in build order.
      height_error: brick id → ``z_top_true − z_target`` [m] (the mode's own target).
      design_error: brick id → ``z_top_true − z_design`` [m].
      face_deviation: brick id → protrusion of the true footprint beyond the design's
        offset from the face plane [m] (positive = out of the face).
      end_deviation: course → protrusion of the course's last brick beyond the design
        position towards the end plane [m].
      scan_error: brick id → mean |deviation| [m] of the points of a simulated course-top scan
        of its true top face (with the laser's noise) from its target top height.
      scan_course_mae: course → the same over every scanned point of the course.
      collisions, drops (brick id, drop height [m]), rejected (brick id, reason).
      clearance: brick id → clearance [m] of its executed descent
        (:meth:`~drake_masonry.tolerance.physics.Execution.descent_clearance`), recorded
        only by a simulator built with ``clearance_reach``.
      timing: CPU seconds spent per stage (``sense``, ``correct``, ``recheck``,
        ``physics``).
    """

    mode: str
    trial: int
    status: str = "completed"
    placed: list[PlacedBrick] = field(default_factory=list)
    height_error: dict[str, float] = field(default_factory=dict)
    design_error: dict[str, float] = field(default_factory=dict)
    face_deviation: dict[str, float] = field(default_factory=dict)
    end_deviation: dict[int, float] = field(default_factory=dict)
    scan_error: dict[str, float] = field(default_factory=dict)
    scan_course_mae: dict[int, float] = field(default_factory=dict)
    collisions: list[Collision] = field(default_factory=list)
    drops: list[tuple[str, float]] = field(default_factory=list)
    rejected: tuple[str, str] | None = None
    clearance: dict[str, float] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=dict)

    @property
    def first_failure(self) -> Collision | None:
        return self.collisions[0] if self.collisions else None

    @property
    def n_attempted(self) -> int:
        """Bricks whose cycle ran: the placed ones and the one the trial stopped at."""
        return len(self.placed) + (self.status != "completed")

    def message(self) -> str:
        if self.status == "collision":
            c = self.collisions[0]
            return (f"stopped at the first collision: brick {c.brick} (course {c.course}), "
                    f"{c.type}, depth {c.depth * 1e3:.2f} mm")
        if self.status == "rejected":
            return f"safe stop: brick {self.rejected[0]} rejected by re-check ({self.rejected[1]})"
        return f"completed ({len(self.placed)} bricks)"


@dataclass(frozen=True)
class RecheckResult:
    """Verdict of the re-check of one corrected cycle.

    Attributes:
      ok: the cycle may run.
      reason: why it may not (empty when ``ok``).
      q_end: ``recheck: full`` only: joint positions [rad] at the end of the checked cycle.
      prefer: ``recheck: full`` only: the (IK branch, grasp flipped) it was planned with.
    """

    ok: bool
    reason: str = ""
    q_end: np.ndarray | None = None
    prefer: tuple[str, bool] | None = None


@dataclass
class _Command:
    """What the robot is told for one brick: release pose, grasp TCP, measured size [m]."""

    X_WOcmd: RigidTransform
    X_WTgrasp: RigidTransform
    s_meas: np.ndarray | None = None


@dataclass
class _Build:
    """One trial's build in progress: true and estimated walls, robot, clocks."""

    res: TrialResult
    rng: np.random.Generator
    true: BoxSet
    est: BoxSet
    q: np.ndarray
    prefer: tuple[str, bool] | None = None
    true_bricks: dict[str, PlacedBrick] = field(default_factory=dict)
    est_bricks: dict[str, PlacedBrick] = field(default_factory=dict)
    course_ids: dict[int, list[str]] = field(default_factory=dict)
    course_mean: dict[int, float] = field(default_factory=dict)
    scan_rng: np.random.Generator | None = None
    err: TrialErrors | None = None
    target_z: dict[str, float] = field(default_factory=dict)
    timing: dict[str, float] = field(default_factory=lambda: dict.fromkeys(
        ("sense", "correct", "recheck", "physics"), 0.0))

    @property
    def adaptive(self) -> bool:
        return self.res.mode == "adaptive"


# ------------------------------------------------------------------------------- simulator
class Simulator:
    """Monte Carlo of a wall in a cell under a :class:`ToleranceConfig`.

    Args:
      planner: a :class:`~drake_masonry.planner.planner.Planner` for ``recheck: full`` (built
        on demand). A forked worker process uses its copy; a spawned one receives the
        simulator without it and builds its own.
      clearance_reach: given, every trial records each brick's descent clearance
        (:attr:`TrialResult.clearance`), searched within this distance [m].
    """

    def __init__(self, wall: WallDesign, cell: Workcell, cfg: ToleranceConfig, planner=None,
                 clearance_reach: float | None = None):
        cell.require_fixed_base("the tolerance study")
        self.wall = wall
        self.clearance_reach = clearance_reach
        self.cell = cell
        self.cfg = cfg
        self.bricks = wall.in_build_order()
        self.corrector = Corrector(wall, vertical=cfg.vertical, lateral=cfg.lateral)
        self.sensor = TrialSensor(cell, cfg)
        self.execution = Execution(cell, wall.platform_z, cfg.adhesive, cfg.contact)
        self.X_OT = cell.tool.X_OT.to_rigid_transform()
        self.accuracy = AccuracyModel(wall, cell, cfg)
        self.order = {b.id: k for k, b in enumerate(self.bricks)}
        self._planner = planner
        al = wall.alignment
        self.face, self.end = al.face, al.end
        self.face0 = {b.id: protrusion(rect_of(b.X_WOdesign, b.size), al.face)
                      for b in self.bricks}
        self.end0 = {b.id: protrusion(rect_of(b.X_WOdesign, b.size), al.end)
                     for b in self.bricks}
        self.last_in_course = {b.id: wall.last_in_course(b) for b in self.bricks}
        # per brick: a long one may lie elsewhere on the platform (cell.pickup_long)
        self._X_pick0 = [(X.rotation(), X.translation()) for X in
                         (cell.pickup_pose(0.0, length=b.size[0]) for b in self.bricks)]

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_planner": None}  # a Drake planner stays in its process

    def planner(self):
        """The validator used by ``recheck: full`` (built on first use)."""
        if self._planner is None:
            from drake_masonry.planner.planner import Planner

            self._planner = Planner(self.wall, self.cell)
        return self._planner

    # ---------------------------------------------------------------- one trial
    def run_trial(self, mode: str, trial: int, world: TrueWorld | None = None) -> TrialResult:
        """Simulate one build of the wall in ``mode`` for trial number ``trial``.

        ``world`` defaults to the one sampled from the trial's seeds (as :meth:`run` does).
        """
        if mode not in MODES:
            raise InputError(f"unknown mode {mode!r}; choose from {', '.join(MODES)}")
        seeds = TrialSeeds.of(self.cfg.seed, trial)
        if world is None:
            world = sample_world(self.wall, self.cfg, np.random.default_rng(seeds.world))
        n = len(self.bricks)
        b = _Build(TrialResult(mode=mode, trial=trial), np.random.default_rng(seeds.modes[mode]),
                   BoxSet(n), BoxSet(n), self.cell.robot.q_home.copy(),
                   scan_rng=np.random.default_rng(seeds.scans[mode]),
                   err=self.accuracy.errors(world))
        for k, brick in enumerate(self.bricks):
            if not self._lay(b, k, brick, world):
                break
        b.res.timing = b.timing
        return b.res

    def _lay(self, b: _Build, k: int, brick: BrickSpec, world: TrueWorld) -> bool:
        """Pick and place brick ``k`` (build order); False once the trial stops."""
        s_true = world.size[k]
        dx, dy, dpsi = world.pickup[k]
        # the nominal pickup pose of a brick of height h is the one of height 0 raised by h
        R_pick0, p_pick0 = self._X_pick0[k]
        X_pick = RigidTransform(R_pick0, p_pick0 + (0.0, 0.0, s_true[2]))
        X_pick_true = X_pick @ yaw_transform(dpsi, [dx, dy, 0.0])
        if b.adaptive:
            cmd = self._adaptive_command(b, k, brick, X_pick_true, s_true)
            if cmd is None:
                return False
        else:
            cmd = _Command(brick.X_WOdesign,  # the believed platform top: + err.platform
                           self.cell.pickup_pose(brick.size[2] + b.err.platform,
                                                 length=brick.size[0]) @ self.X_OT)
        t0 = time.process_time()
        X_WTact, X_WOrel = self._release(k, world, b.err, X_pick_true, cmd)
        landing = self.execution.land(brick, X_WOrel, s_true, X_WTact,
                                      float(world.adhesive[k]), b.true, float(world.twist[k]))
        if self.clearance_reach is not None:
            b.res.clearance[brick.id] = self.execution.descent_clearance(
                brick, landing.held, X_WTact, b.true, self.clearance_reach)
        b.timing["physics"] += time.process_time() - t0
        if landing.drop:
            b.res.drops.append((brick.id, landing.drop))
        if landing.collision is not None:
            b.res.collisions.append(landing.collision)
            if b.res.status == "completed":
                b.res.status = "collision"
            if self.cfg.stop_at_first_collision:
                return False
        self._record(b, brick, X_WOrel, s_true, landing, cmd)
        if self.last_in_course[brick.id]:
            self._scan_metric(b, brick.course)
            self._finish_course(b, brick)
        return True

    def _adaptive_command(self, b: _Build, k: int, brick: BrickSpec,
                          X_pick_true: RigidTransform, s_true: np.ndarray) -> _Command | None:
        """Scan, correct and re-check brick ``k``; None if the re-check rejects it."""
        t0 = time.process_time()
        X_WOmeas, s_meas = self.sensor.measure_brick(brick, X_pick_true, s_true, b.rng, b.err, k)
        t1 = time.process_time()
        corr = self.corrector.correct(brick, s_meas, b.est, b.course_mean.get(brick.course - 1))
        t2 = time.process_time()
        check = self._recheck(b, brick, corr, s_meas, X_WOmeas)
        b.timing["sense"] += t1 - t0
        b.timing["correct"] += t2 - t1
        b.timing["recheck"] += time.process_time() - t2
        if not check.ok:
            b.res.status = "rejected"
            b.res.rejected = (brick.id, check.reason)
            return None
        if check.q_end is not None:
            b.q, b.prefer = check.q_end, check.prefer
        return _Command(corr.X_WOtarget, X_WOmeas @ self.X_OT, s_meas)

    def _release(self, k: int, world: TrueWorld, err: TrialErrors, X_pick_true: RigidTransform,
                 cmd: _Command) -> tuple[RigidTransform, RigidTransform]:
        """(X_WTactual, X_WOrelease): the TCP with its absolute and execution errors and the
        true brick (grasped by the true TCP of the commanded grasp)."""
        sx, sy, sz, spsi = world.slip[k]
        X_WTgrasp = err.tcp("grasp", k, cmd.X_WTgrasp)
        X_TOtrue = X_WTgrasp.inverse() @ X_pick_true @ yaw_transform(spsi, [sx, sy, sz])
        X_WTcmd = err.tcp("release", k, cmd.X_WOcmd @ self.X_OT)
        ex, ey, ez, epsi = world.execution[k]
        X_WTact = RigidTransform(RotationMatrix.MakeZRotation(epsi) @ X_WTcmd.rotation(),
                                 X_WTcmd.translation() + [ex, ey, ez])
        return X_WTact, flat_pose(X_WTact @ X_TOtrue)

    def _record(self, b: _Build, brick: BrickSpec, X_WOrel: RigidTransform,
                s_true: np.ndarray, landing: Landing, cmd: _Command) -> None:
        """Add the brick where it came to rest, its errors, and (adaptive) its estimate."""
        X_WOtrue = landing.pose(yaw_of(X_WOrel.rotation()), float(s_true[2]))
        p = X_WOtrue.translation()
        placed = PlacedBrick(brick.id, X_WOtrue, s_true.copy())
        box, top = landing.box(brick.id, float(s_true[2]))
        b.true.add(box, brick.course, top)
        b.true_bricks[brick.id] = placed
        r = b.res
        r.placed.append(placed)
        z_cmd = cmd.X_WOcmd.translation()[2]
        b.target_z[brick.id] = float(z_cmd)
        r.height_error[brick.id] = float(p[2] - z_cmd)
        r.design_error[brick.id] = float(p[2] - brick.X_WO.xyz[2])
        r.face_deviation[brick.id] = protrusion(box.rect, self.face) - self.face0[brick.id]
        b.course_ids.setdefault(brick.course, []).append(brick.id)
        if self.last_in_course[brick.id]:
            r.end_deviation[brick.course] = protrusion(box.rect, self.end) - self.end0[brick.id]
        if b.adaptive:
            b.est_bricks[brick.id] = PlacedBrick(brick.id, cmd.X_WOcmd, cmd.s_meas.copy())
            b.est.add(brick_box(brick.id, cmd.X_WOcmd, cmd.s_meas), brick.course)

    def _scan_metric(self, b: _Build, course: int) -> None:
        """Evaluate the finished ``course`` like a course-top scan: a 5 × 3 grid of points on
        each brick's true top face (its top plane, tilt and twist included) plus the laser's
        noise, against the brick's target top height (:attr:`TrialResult.scan_error`)."""
        ids = b.course_ids[course]
        rows = [b.true.index[i] for i in ids]
        g = np.array([(r.h1 * r.ux, r.h1 * r.uy, r.h2 * r.ux, r.h2 * r.uy)
                      for r in (b.true.boxes[k].rect for k in rows)])     # (k, 4)
        top = b.true.tops(rows)                                           # (k, 3)
        s, t = _SCAN_GRID[:, 0], _SCAN_GRID[:, 1]
        dx = s * g[:, :1] - t * g[:, 3:4]                                 # (k, points)
        dy = s * g[:, 1:2] + t * g[:, 2:3]
        z = top[:, :1] + top[:, 1:2] * dx + top[:, 2:3] * dy
        twist = b.true.twists(rows)
        if twist.any():
            z += twist[:, None] * (s * t)
        z += b.scan_rng.normal(0.0, float(self.sensor.laser.noise_sigma), z.shape)
        dev = np.abs(z - np.array([b.target_z[i] for i in ids])[:, None])
        b.res.scan_error.update(zip(ids, dev.mean(axis=1).tolist(), strict=True))
        b.res.scan_course_mae[course] = float(dev.mean())

    def _finish_course(self, b: _Build, brick: BrickSpec) -> None:
        """Adaptive: scan the finished course top; its tops replace the estimated heights."""
        if not b.adaptive:
            return
        t0 = time.process_time()
        c = brick.course
        ids = b.course_ids[c]
        tops = self.sensor.measure_course(c, ids, b.true, b.true_bricks, b.est_bricks, b.rng,
                                          b.err, np.array([self.order[i] for i in ids]))
        for i, (z, gx, gy) in zip(ids, tops.tolist(), strict=True):
            e = b.est_bricks[i]
            p = e.X_WO.translation().copy()
            p[2] = z
            b.est_bricks[i] = PlacedBrick(i, RigidTransform(e.X_WO.rotation(), p), e.size)
            b.est.set_top(b.est.index[i], z, gx, gy)
        b.course_mean[c] = float(np.mean(tops[:, 0]))
        b.timing["sense"] += time.process_time() - t0

    def _recheck(self, b: _Build, brick: BrickSpec, corr: Correction,
                 s_meas: np.ndarray, X_WOmeas: RigidTransform) -> RecheckResult:
        """The configured re-check of the corrected cycle (``cfg.recheck``)."""
        mode = self.cfg.recheck
        X_WOcmd = corr.X_WOtarget
        if mode == "none":
            return RecheckResult(True)
        if mode == "descent":
            over = self._predicted_overtravel(b, brick, corr, s_meas)
            ct = self.cfg.contact
            if over > 0 and (ct.slip_force >= ct.force_limit or over > ct.max_slip):
                return RecheckResult(False, f"predicted push {over * 1e3:.2f} mm onto hard "
                                            "contact exceeds what the grip absorbs")
            z_floor = float(X_WOcmd.translation()[2]) - float(s_meas[2]) + max(over, 0.0)
            r = self.execution.sweep.recheck(X_WOcmd, s_meas, b.est, brick.course, z_floor)
            c = self.execution.sweep.clearance
            if r.ok(c):
                return RecheckResult(True)
            return RecheckResult(False, f"place descent clearance {r.min_distance * 1e3:.2f} mm "
                                        f"< {c * 1e3:.2f} mm between {r.pair[0]} and {r.pair[1]}")
        as_built = AsBuiltWall([b.est_bricks[x.id] for x in self.bricks if x.id in b.est_bricks])
        course_scan = self.wall.course(brick.course) if self.last_in_course[brick.id] else None
        task = full_recheck(self.planner(), brick, as_built, b.q, X_WOmeas, X_WOcmd,
                            course_scan, b.prefer, size_measured=s_meas)
        if not task.ok:
            return RecheckResult(False, f"validator: {task.failure.step}: {task.failure.reason}")
        return RecheckResult(True, q_end=task.motions()[-1].q_end, prefer=task.combo)

    def _predicted_overtravel(self, b: _Build, brick: BrickSpec, corr: Correction,
                              s_meas: np.ndarray) -> float:
        """How far [m] the commanded bottom lies below the estimated hard contact (highest
        estimated support + the bed's minimum thickness)."""
        p = corr.X_WOtarget.translation()
        if self.cfg.vertical == "support":  # the correction used the highest support
            z_sup = corr.z_support
        else:
            fp = Rect.at(p[0], p[1], brick.yaw, s_meas[0], s_meas[1])
            z_sup = self.corrector.highest_support(brick, fp, b.est,
                                                   b.course_mean.get(brick.course - 1))
        return z_sup + self.cfg.adhesive.min_thickness - (float(p[2]) - float(s_meas[2]))

    # ---------------------------------------------------------------- Monte Carlo
    def run_modes(self, trial: int, modes: list[str]) -> list[TrialResult]:
        """Trial ``trial`` in each of ``modes``, on the same true world."""
        world = sample_world(self.wall, self.cfg, np.random.default_rng(
            TrialSeeds.of(self.cfg.seed, trial).world))
        return [self.run_trial(m, trial, world) for m in modes]

    def run(self, modes=None, trials: int | None = None, progress: bool = False,
            workers: int | None = None) -> dict[str, list[TrialResult]]:
        """All trials of every mode (same true world per trial number across modes).

        Worker processes are forked where the platform allows (Linux; they start at once
        with this simulator), else spawned; results come back in trial order.

        Args:
          trials: number of trials (default the config's).
          progress: show a progress bar.
          workers: processes (default :func:`default_workers`, one per core; 1 runs here, as
            does any run inside a daemonic process such as a Dask worker).
        """
        modes = list(modes or self.cfg.modes)
        n = trials or self.cfg.trials
        workers = min(default_workers() if workers is None else int(workers), n)
        if workers <= 1 or multiprocessing.current_process().daemon:
            per_trial = map(self.run_modes, range(n), [modes] * n)
            return _collect(per_trial, modes, n, progress, self.wall.name)
        per_trial = pool_map(self.run_modes, range(n), [modes] * n, workers=workers,
                             chunksize=max(1, n // (8 * workers)))
        return _collect(per_trial, modes, n, progress, self.wall.name)


def _collect(per_trial, modes: list[str], n: int, progress: bool, name: str,
             ) -> dict[str, list[TrialResult]]:
    """Results by mode, in trial order, from an iterable of per-trial lists."""
    if progress:
        from tqdm import tqdm

        per_trial = tqdm(per_trial, total=n, desc=f"tolerance {name}", unit="trial")
    out: dict[str, list[TrialResult]] = {m: [] for m in modes}
    for results in per_trial:
        for m, r in zip(modes, results, strict=True):
            out[m].append(r)
    return out
