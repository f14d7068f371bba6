"""Tolerance simulator: true worlds, open-loop vs adaptive execution, physics, Monte Carlo.

Frames: W world (+z up), T TCP, O brick (top-face centre, +x along the length), S laser.
``X_WOdesign`` nominal, ``X_WOtrue`` ground truth, ``X_WOmeasured`` scanned, ``X_WOtarget``
commanded. Units: metres [m], radians [rad] in the code; the YAML config
(:class:`ToleranceConfig`, ``planning/tolerance/default.yaml``) states the unit of every field
(brick tolerances in mm as EN 771-1 writes them, everything else SI, angles in degrees).

One trial (:meth:`Simulator.run_trial`):

1. A **true world** is sampled with ``np.random.default_rng([seed, trial])`` (the same world for
   every mode, so modes are compared on identical bricks): per brick its true size, its scatter
   on the pickup platform (x, y, yaw), the true adhesive thickness under it, the grasp slip
   (x, y, z, yaw of the brick in the gripper) and the placement execution error of the robot.
2. Each brick is picked and placed by the **execution mode**: ``open-loop`` grasps at the
   nominal pickup pose and releases at ``X_WOdesign``; ``adaptive`` scans the brick, grasps at
   ``X_WOmeasured · X_OT``, releases at the corrected ``X_WOtarget``
   (:class:`~drake_masonry.adaptation.Corrector`) after a re-check, and scans each finished
   course top. Sensing is ``model`` (estimate = truth + Gaussian error of the calibrated
   accuracy; fast) or ``raycast`` (:func:`~drake_masonry.perception.simulate_scan` on the true
   meshes + the estimators; slow).
3. The **physical outcome** on the true geometry: the held brick's true pose at the release is
   ``X_WTactual · X_TOtrue`` (``X_TOtrue`` from the true pickup pose, the grasp and the slip).
   In order: the descent (held brick and open fingers swept vertically from the pre-place
   height, python-fcl boxes against the true bricks of its course) — a touch is a collision
   ``lateral overlap`` if the released footprint overlaps a neighbour's, else
   ``descent contact`` (finger or held brick); then the bed: with the surface ``z_s`` (highest
   true top under the true footprint, or the platform), the true adhesive ``t_a`` and its
   minimum squeezed thickness ``t_min``, a commanded bottom below ``z_s + t_min`` is a collision
   ``driven into the wall`` (depth = ``z_s + t_min − z_bottom``); between ``z_s + t_min`` and
   ``z_s + t_a`` the adhesive is squeezed and the brick stays where released; above it the brick
   is released in the air and drops onto the bed (``dropped`` event with the drop height when it
   exceeds ``drop_tolerance``; bricks stay flat).
4. A trial stops at the first collision (``stop_at_first_collision``; as a real build would) or
   at a brick rejected by the re-check (a safe stop, not a collision). With
   ``stop_at_first_collision: false`` a colliding brick is left where it jams (on the squeezed
   bed, or overlapping) and the build goes on — used to study height errors past the first
   collision.

Heights are compared with each mode's *target* (open-loop: ``X_WOdesign``; adaptive: the
corrected ``X_WOtarget``) and with the design.
"""

from __future__ import annotations

import math
import time
import tracemalloc
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import yaw_transform
from drake_masonry.spec.tolerance import MODES, ToleranceConfig
from drake_masonry.spec.wall import WallDesign
from drake_masonry.state import AsBuiltWall, PlacedBrick
from drake_masonry.tolerance.correction import Corrector, rect_penetration, rect_xy
from drake_masonry.tolerance.physics import (
    brick_box,
    descent_boxes,
    full_recheck,
    recheck_descent,
    sweep_test,
)
from drake_masonry.tolerance.world import TrueWorld, flat_pose, sample_world


# --------------------------------------------------------------------------------- results
@dataclass
class Collision:
    """A collision: brick, course, type, depth [m], and what it touched."""

    brick: str
    course: int
    type: str
    depth: float
    other: str = ""

    def as_dict(self) -> dict:
        return {"brick": self.brick, "course": self.course, "type": self.type,
                "depth_m": self.depth, "other": self.other}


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
      collisions, drops (brick id, drop height [m]), rejected (brick id, reason).
    """

    mode: str
    trial: int
    status: str = "completed"
    placed: list[PlacedBrick] = field(default_factory=list)
    height_error: dict[str, float] = field(default_factory=dict)
    design_error: dict[str, float] = field(default_factory=dict)
    face_deviation: dict[str, float] = field(default_factory=dict)
    end_deviation: dict[int, float] = field(default_factory=dict)
    collisions: list[Collision] = field(default_factory=list)
    drops: list[tuple[str, float]] = field(default_factory=list)
    rejected: tuple[str, str] | None = None
    timing: dict[str, float] = field(default_factory=dict)

    @property
    def first_failure(self) -> Collision | None:
        return self.collisions[0] if self.collisions else None

    def message(self) -> str:
        if self.status == "collision":
            c = self.collisions[0]
            return (f"stopped at the first collision: brick {c.brick} (course {c.course}), "
                    f"{c.type}, depth {c.depth * 1e3:.2f} mm")
        if self.status == "rejected":
            return f"safe stop: brick {self.rejected[0]} rejected by re-check ({self.rejected[1]})"
        return f"completed ({len(self.placed)} bricks)"


# ------------------------------------------------------------------------------- simulator
class Simulator:
    """Monte Carlo of a wall in a cell under a :class:`ToleranceConfig`.

    Args:
      planner: a :class:`~drake_masonry.planner.Planner` for ``recheck: full`` (built on demand).
    """

    def __init__(self, wall: WallDesign, cell: Workcell, cfg: ToleranceConfig, planner=None):
        self.wall = wall
        self.cell = cell
        self.cfg = cfg
        self.bricks = wall.in_build_order()
        self.index = {b.id: k for k, b in enumerate(self.bricks)}
        self.corrector = Corrector(wall, vertical=cfg.vertical)
        self.X_OT = cell.tool.X_OT.to_rigid_transform()
        self.pickup_top = cell.pickup_platform.top_z
        self.rise = {b.id: b.size[2] + cell.motion.approach_distance for b in self.bricks}
        self._planner = planner
        al = wall.alignment
        self.n_face = np.asarray(al.face.normal[:2])
        self.p_face = np.asarray(al.face.point[:2])
        self.n_end = np.asarray(al.end.normal[:2])
        self.p_end = np.asarray(al.end.point[:2])
        self.face0 = {b.id: float(np.max((rect_xy(b.X_WOdesign, b.size) - self.p_face)
                                         @ self.n_face)) for b in self.bricks}
        self.end0 = {b.id: float(np.max((rect_xy(b.X_WOdesign, b.size) - self.p_end)
                                        @ self.n_end)) for b in self.bricks}
        self.last_in_course = {b.id: wall.last_in_course(b) for b in self.bricks}
        self._laser = cell.tool.laser
        if cfg.laser_noise_sigma is not None:
            self._laser = self._laser.model_copy(update={"noise_sigma": cfg.laser_noise_sigma})
        self._pickup_mesh = None

    # ---------------------------------------------------------------- sensing
    def _measure_brick(self, brick, X_WOtrue, s_true, rng):
        """(X_WOmeasured, size_measured) of the brick on the pickup platform."""
        if self.cfg.sensor == "model":
            m = self.cfg.measurement
            e = rng.normal(0.0, 1.0, 6)
            p = X_WOtrue.translation() + [e[0] * m.position_sigma, e[1] * m.position_sigma,
                                          e[5] * m.top_sigma]
            R = RotationMatrix.MakeZRotation(e[2] * math.radians(m.yaw_sigma_deg)) \
                @ X_WOtrue.rotation()
            size = np.array([s_true[0] + e[3] * m.size_sigma, s_true[1] + e[4] * m.size_sigma,
                             p[2] - self.pickup_top])
            return RigidTransform(R, p), size
        import trimesh

        from drake_masonry.sensing.brick_estimate import estimate_brick
        from drake_masonry.sensing.raster import brick_scan_raster
        from drake_masonry.sensing.scan_sim import brick_mesh

        if self._pickup_mesh is None:
            pp = self.cell.pickup_platform
            self._pickup_mesh = trimesh.creation.box(
                extents=pp.size, transform=pp.X_WC.to_rigid_transform().GetAsMatrix4())
        X_nom = self.cell.pickup_pose(brick.size[2])
        mesh = trimesh.util.concatenate([self._pickup_mesh, brick_mesh(X_WOtrue, s_true)])
        passes = brick_scan_raster(X_nom, brick.size, self._laser)
        from drake_masonry.sensing.scan_sim import simulate_scan

        scan = simulate_scan(passes, mesh, self._laser, rng)
        est = estimate_brick(scan, self.pickup_top, X_nom, brick.size, label=brick.id)
        return est.X_WO, np.asarray(est.size, float)

    def _measure_course(self, course_ids, true_bricks, est_bricks, rng):
        """Measured per-brick tops ``(k,)`` [m] and their mean of a finished course."""
        if self.cfg.sensor == "model":
            s = self.cfg.measurement.course_top_sigma
            tops = np.array([true_bricks[i].X_WO.translation()[2] for i in course_ids])
            tops = tops + rng.normal(0.0, 1.0, len(tops)) * s
            return tops, float(np.mean(tops))
        import trimesh

        from drake_masonry.sensing.course_top import estimate_course_top
        from drake_masonry.sensing.raster import course_top_raster
        from drake_masonry.sensing.scan_sim import brick_mesh, simulate_scan

        cp = self.cell.construction_platform
        meshes = [trimesh.creation.box(extents=cp.size,
                                       transform=cp.X_WC.to_rigid_transform().GetAsMatrix4())]
        meshes += [brick_mesh(b.X_WO, b.size) for b in true_bricks.values()]
        fps = [(est_bricks[i].X_WO, est_bricks[i].size) for i in course_ids]
        passes = course_top_raster(fps, self._laser.working_distance, n_passes=2, margin=0.01)
        scan = simulate_scan(passes, trimesh.util.concatenate(meshes), self._laser, rng)
        label = f"course {self.bricks[self.index[course_ids[0]]].course}"
        # One estimate per footprint: estimate_course_top rejects outliers around the course
        # median, which discards a whole brick whose top differs from its neighbours' by more
        # than 4 robust sigmas (≈ 0.2 mm at σ 0.05 mm) — normal for bricks of varying height.
        per = np.array([estimate_course_top(scan, [fp], label=f"{label} brick {i}").z_top_mean
                        for i, fp in zip(course_ids, fps)])
        return per, float(np.mean(per))

    # ---------------------------------------------------------------- the planner
    def planner(self):
        if self._planner is None:
            from drake_masonry.planner.planner import Planner

            self._planner = Planner(self.wall, self.cell)
        return self._planner

    # ---------------------------------------------------------------- one trial
    def run_trial(self, mode: str, trial: int, world: TrueWorld | None = None) -> TrialResult:
        """Simulate one build of the wall in ``mode`` for trial number ``trial``."""
        if mode not in MODES:
            raise InputError(f"unknown mode {mode!r}; choose from {', '.join(MODES)}")
        cfg = self.cfg
        if world is None:
            world = sample_world(self.wall, cfg, np.random.default_rng([cfg.seed, trial]))
        rng = np.random.default_rng([cfg.seed, trial, 1 + MODES.index(mode)])
        res = TrialResult(mode=mode, trial=trial)
        adaptive = mode == "adaptive"
        true_bricks: dict[str, PlacedBrick] = {}
        est_bricks: dict[str, PlacedBrick] = {}
        course_ids: dict[int, list[str]] = {}
        course_mean: dict[int, float] = {}
        q = self.cell.robot.q_home.copy()
        prefer = None
        t = {"sense": 0.0, "correct": 0.0, "recheck": 0.0, "physics": 0.0}
        a_cfg = cfg.adhesive
        for k, brick in enumerate(self.bricks):
            c = brick.course
            s_true = world.size[k]
            s_nom = np.asarray(brick.size, float)
            X_pick_nom = self.cell.pickup_pose(s_nom[2])
            dx, dy, dpsi = world.pickup[k]
            X_pick_true = self.cell.pickup_pose(s_true[2]) @ yaw_transform(dpsi, [dx, dy, 0.0])
            t0 = time.perf_counter()
            if adaptive:
                X_WOmeas, s_meas = self._measure_brick(brick, X_pick_true, s_true, rng)
                t1 = time.perf_counter()
                corr = self.corrector.correct(brick, s_meas, est_bricks,
                                              course_mean.get(c - 1))
                X_WOcmd = corr.X_WOtarget
                X_WTgrasp = X_WOmeas @ self.X_OT
                t2 = time.perf_counter()
                t["sense"] += t1 - t0
                t["correct"] += t2 - t1
                reason = self._recheck(brick, X_WOcmd, s_meas, X_WOmeas, est_bricks, q, prefer)
                t["recheck"] += time.perf_counter() - t2
                if isinstance(reason, tuple):  # (q_end, prefer) of a full re-check
                    q, prefer = reason
                    reason = None
                if reason is not None:
                    res.status = "rejected"
                    res.rejected = (brick.id, reason)
                    break
            else:
                X_WOcmd = brick.X_WOdesign
                X_WTgrasp = X_pick_nom @ self.X_OT
            t3 = time.perf_counter()
            # --- the true brick in the gripper and at the release
            sx, sy, sz, spsi = world.slip[k]
            X_TOtrue = X_WTgrasp.inverse() @ X_pick_true @ yaw_transform(spsi, [sx, sy, sz])
            X_WTcmd = X_WOcmd @ self.X_OT
            ex, ey, ez, epsi = world.execution[k]
            X_WTact = RigidTransform(RotationMatrix.MakeZRotation(epsi) @ X_WTcmd.rotation(),
                                     X_WTcmd.translation() + [ex, ey, ez])
            X_WOrel = flat_pose(X_WTact @ X_TOtrue)
            fp = rect_xy(X_WOrel, s_true)
            collision = self._descent(brick, X_WOrel, s_true, X_WTact, fp, true_bricks)
            # --- the bed
            z_bot_cmd = float(X_WOrel.translation()[2]) - s_true[2]
            below = [b for b in true_bricks.values()
                     if self.bricks[self.index[b.id]].course < c
                     and rect_penetration(fp, rect_xy(b.X_WO, b.size)) > 0]
            z_s = max([self.wall.platform_z] + [float(b.X_WO.translation()[2]) for b in below])
            t_a = float(world.adhesive[k])
            t_min = min(a_cfg.min_thickness, t_a)
            z_bot = z_bot_cmd
            if collision is None and z_bot_cmd < z_s + t_min - 1e-12:
                sup = max(below, key=lambda b: b.X_WO.translation()[2]).id if below \
                    else "platform"
                collision = Collision(brick.id, c, "driven into the wall",
                                      z_s + t_min - z_bot_cmd, sup)
            if z_bot_cmd < z_s + t_min:
                z_bot = z_s + t_min  # jammed on the squeezed bed (only kept if continuing)
            elif z_bot_cmd > z_s + t_a:
                z_bot = z_s + t_a
                drop = z_bot_cmd - z_bot
                if drop > a_cfg.drop_tolerance:
                    res.drops.append((brick.id, drop))
            t["physics"] += time.perf_counter() - t3
            if collision is not None:
                res.collisions.append(collision)
                if res.status == "completed":
                    res.status = "collision"
                if cfg.stop_at_first_collision:
                    break
            p = X_WOrel.translation().copy()
            p[2] = z_bot + s_true[2]
            X_WOtrue = RigidTransform(X_WOrel.rotation(), p)
            true_bricks[brick.id] = PlacedBrick(brick.id, X_WOtrue, s_true.copy())
            res.placed.append(true_bricks[brick.id])
            res.height_error[brick.id] = float(p[2] - X_WOcmd.translation()[2])
            res.design_error[brick.id] = float(p[2] - brick.X_WO.xyz[2])
            P = rect_xy(X_WOtrue, s_true)
            res.face_deviation[brick.id] = float(np.max((P - self.p_face) @ self.n_face)
                                                 - self.face0[brick.id])
            course_ids.setdefault(c, []).append(brick.id)
            if adaptive:
                est_bricks[brick.id] = PlacedBrick(brick.id, X_WOcmd, s_meas.copy())
            if self.last_in_course[brick.id]:
                res.end_deviation[c] = float(np.max((P - self.p_end) @ self.n_end)
                                             - self.end0[brick.id])
                if adaptive:
                    t4 = time.perf_counter()
                    tops, mean = self._measure_course(course_ids[c], true_bricks, est_bricks,
                                                      rng)
                    for i, z in zip(course_ids[c], tops):
                        e = est_bricks[i]
                        pe = e.X_WO.translation().copy()
                        pe[2] = z
                        est_bricks[i] = PlacedBrick(i, RigidTransform(e.X_WO.rotation(), pe),
                                                    e.size)
                    course_mean[c] = mean
                    t["sense"] += time.perf_counter() - t4
        res.timing = t
        return res

    def _descent(self, brick, X_WOrel, s_true, X_WTact, fp, true_bricks) -> Collision | None:
        """Collision of the held brick / fingers with the true bricks of its course."""
        c = brick.course
        same = [b for b in true_bricks.values() if self.bricks[self.index[b.id]].course >= c]
        if not same:
            return None
        for b in same:  # released footprint overlapping a neighbour: lateral overlap
            d = rect_penetration(fp, rect_xy(b.X_WO, b.size))
            z_lo = float(X_WOrel.translation()[2]) - s_true[2]
            z_hi = float(X_WOrel.translation()[2])
            zb = float(b.X_WO.translation()[2])
            if d > 0 and min(z_hi, zb) - max(z_lo, zb - b.size[2]) > 0:
                return Collision(brick.id, c, "lateral overlap", d, b.id)
        moving = descent_boxes(X_WOrel, s_true, self.X_OT, self.cell, self.rise[brick.id],
                               X_WTrelease=X_WTact)
        fixed = [brick_box(b.id, b.X_WO, b.size) for b in same]
        r = sweep_test(moving, fixed, 0.0, want_distance=False)
        if r.min_distance < 0:
            what = "finger" if r.pair[0].startswith("finger") else "held brick"
            return Collision(brick.id, c, f"descent contact ({what})", -r.min_distance,
                             r.pair[1])
        return None

    def _recheck(self, brick, X_WOcmd, s_meas, X_WOmeas, est_bricks, q, prefer):
        mode = self.cfg.recheck
        if mode == "none":
            return None
        if mode == "descent":
            r = recheck_descent(X_WOcmd, s_meas, list(est_bricks.values()), self.cell)
            if not r.ok(self.cell.motion.place_clearance):
                return (f"place descent clearance {r.min_distance * 1e3:.2f} mm < "
                        f"{self.cell.motion.place_clearance * 1e3:.2f} mm between "
                        f"{r.pair[0]} and {r.pair[1]}")
            return None
        planner = self.planner()
        as_built = AsBuiltWall([est_bricks[b.id] for b in self.bricks if b.id in est_bricks])
        course_scan = self.wall.course(brick.course) if self.last_in_course[brick.id] else None
        task = full_recheck(planner, brick, as_built, q, X_WOmeas, X_WOcmd, course_scan, prefer,
                            size_measured=s_meas)
        if not task.ok:
            f = task.failure
            return f"validator: {f.step}: {f.reason}"
        return (task.motions()[-1].q_end, planner._last_combo)

    # ---------------------------------------------------------------- for the online loop
    def measure_brick(self, brick, X_WOtrue, s_true, rng):
        """(X_WOmeasured, size_measured) of ``brick`` lying at ``X_WOtrue`` with true size
        ``s_true`` [m] on the pickup platform, sensed as ``cfg.sensor`` says."""
        return self._measure_brick(brick, X_WOtrue, s_true, rng)

    def measure_course(self, course_ids, true_bricks, est_bricks, rng):
        """Measured per-brick tops ``(k,)`` [m] and their mean of a finished course."""
        return self._measure_course(course_ids, true_bricks, est_bricks, rng)

    def descent_collision(self, brick, X_WOrel, s_true, X_WTact, true_bricks):
        """The collision of a place descent with the true bricks, or None."""
        return self._descent(brick, X_WOrel, s_true, X_WTact, rect_xy(X_WOrel, s_true),
                             true_bricks)

    # ---------------------------------------------------------------- Monte Carlo
    def run(self, modes=None, trials: int | None = None, progress: bool = False,
            ) -> dict[str, list[TrialResult]]:
        """All trials of every mode (same true world per trial number across modes)."""
        modes = list(modes or self.cfg.modes)
        n = trials or self.cfg.trials
        out: dict[str, list[TrialResult]] = {m: [] for m in modes}
        it = range(n)
        if progress:
            from tqdm import tqdm

            it = tqdm(it, desc=f"tolerance {self.wall.name}", unit="trial")
        for i in it:
            world = sample_world(self.wall, self.cfg, np.random.default_rng([self.cfg.seed, i]))
            for m in modes:
                out[m].append(self.run_trial(m, i, world))
        return out


def benchmark(wall: WallDesign, cell: Workcell, cfg: ToleranceConfig, mode: str,
              trials: int, memory_trials: int = 3) -> dict:
    """Trials per second of ``trials`` trials of ``mode`` and the peak traced memory [bytes].

    The timing runs untraced (``tracemalloc`` slows allocation-heavy Python ≈ 10×); the
    peak memory is then traced over ``memory_trials`` further trials (one trial's working set;
    results are not kept across trials here).
    """
    sim = Simulator(wall, cell, cfg)
    sim.run_trial(mode, 10_000)  # warm-up (imports, caches)
    t0 = time.perf_counter()
    parts = {"sense": 0.0, "correct": 0.0, "recheck": 0.0, "physics": 0.0}
    for i in range(trials):
        r = sim.run_trial(mode, i)
        for k in parts:
            parts[k] += r.timing.get(k, 0.0)
    dt = time.perf_counter() - t0
    tracemalloc.start()
    for i in range(memory_trials):
        sim.run_trial(mode, trials + i)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"trials_per_s": trials / dt, "seconds": dt, "peak_bytes": peak,
            "parts_s": {k: v / trials for k, v in parts.items()}}
