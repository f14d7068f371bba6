"""Planning a whole build, brick by brick, exactly as the robot would run it.

Frames: W world, B robot base, F flange, T TCP, P projector, S laser, O brick (top-face
centre). Units: metres, radians, seconds.

For every brick in build order the planner produces the typed steps of one cycle
(:mod:`drake_masonry.plan`): scan the brick on the pickup platform, pre-grasp → grasp → grip
→ lift, move to a projection pose and project the footprint, wait for the operator, pre-place
→ place → release → retreat, and after the last brick of a course scan the course top.

Transit rule (deterministic and explainable): between two poses the TCP first tries the
direct joint-space move when the two poses are close (< ``LOCAL_TRANSIT`` apart); otherwise,
or when that move is not free, it retreats straight up to the *safe plane* (the highest
obstacle top + ``transit_clearance`` + the tool's extent below T), traverses there with a
joint move (by way of the home configuration, two joint moves, where the one does not clear),
and descends straight down. If no such path exists the brick fails with the step and the
reason.

The targets of a cycle are computed first, as one record of named frames
(:func:`drake_masonry.planner.frames.cycle_frames`); the motions are then planned between
them. Every joint target comes from the closed-form IK (all branches, exact to 1e-9 m by FK);
a brick keeps one configuration branch (and one of the two symmetric grasps) through all its
steps; the first (branch, grasp) combination — the previous brick's first — whose whole cycle
checks out wins. Before the robot approaches the grasp or the place, the target pose itself is
checked reachable and collision-free on that branch, so a doomed attempt fails early.

On a cell with a track the bricks are built station by station
(:func:`drake_masonry.planner.stations.plan_stations`, :mod:`drake_masonry.planner.build`):
after each station the robot returns home (checked), a
:class:`~drake_masonry.plan.Relocate` moves the carriage (checked,
:mod:`drake_masonry.planner.relocation`) and every motion that follows is planned and checked
with the base at that station (:meth:`Planner.set_station`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.kinematics.arm import robot_arm
from drake_masonry.kinematics.line_ik import LineIKError, line_ik
from drake_masonry.kinematics.tcp import CellTcp
from drake_masonry.plan import (
    BrickTask,
    BuildPlan,
    CheckResult,
    Failure,
    Grip,
    JointMove,
    LinearMove,
    Project,
    Release,
    Scan,
    WaitForOperator,
)
from drake_masonry.planner.build import build
from drake_masonry.planner.frames import at_z, cycle_frames, grasp_target
from drake_masonry.planner.projection_pose import iter_projection_pose_candidates
from drake_masonry.planner.stopwatch import Stopwatch
from drake_masonry.planner.stations import safe_plane_z, tool_extent_below_T
from drake_masonry.planner.timing.joint_move import time_joint_move
from drake_masonry.planner.timing.limits import JointLimits
from drake_masonry.planner.timing.options import TimingOptions
from drake_masonry.planner.timing.path_move import time_path
from drake_masonry.scene.diagram import Scene
from drake_masonry.scene.local import wall_scene
from drake_masonry.scene.sweep import PathChecker
from drake_masonry.sensing.projector import Projector, project
from drake_masonry.sensing.raster import brick_scan_raster, course_top_raster
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import PlanningError
from drake_masonry.spec.poses import yaw_of
from drake_masonry.spec.wall import BrickSpec, WallDesign
from drake_masonry.state import AsBuiltWall, PlacedBrick

LOCAL_TRANSIT = 0.35  # [m] TCP distance under which a direct joint move is tried first


BRICK_DENSITY = 1800.0  # [kg/m³] clay brick, for the payload switch


# Projection-pose search, first success wins. The projector looks straight down or tilted by
# PROJECTION_TILT towards -y, +x and -x of W; its roll about +z_P is the brick's yaw aligned
# (P's +x along the brick's length), turned by 0 or π, then dithered by ±PROJECTION_ROLL_DITHER.
PROJECTION_TILT = math.atan2(0.26, 0.97)  # [rad] ≈ 15.0°
PROJECTION_APPROACHES = (
    (0.0, 0.0, 1.0),
    (0.0, -math.sin(PROJECTION_TILT), math.cos(PROJECTION_TILT)),
    (math.sin(PROJECTION_TILT), 0.0, math.cos(PROJECTION_TILT)),
    (-math.sin(PROJECTION_TILT), 0.0, math.cos(PROJECTION_TILT)),
)  # unit vectors in W from the footprint centre towards the projector
PROJECTION_ROLL_DITHER = 0.15  # [rad] ≈ 8.6°
PROJECTION_ROLLS = (0.0, math.pi, PROJECTION_ROLL_DITHER, -PROJECTION_ROLL_DITHER,
                    math.pi + PROJECTION_ROLL_DITHER, math.pi - PROJECTION_ROLL_DITHER)  # [rad]


class _StepFailed(Exception):
    """A step of an attempt failed; ``q`` (6,) [rad] the configuration it failed at (None:
    where the robot stood, filled in by :meth:`Planner.plan_brick`)."""

    def __init__(self, step: str, reason: str, bodies=(), n_steps: int = 0, q=None):
        super().__init__(f"{step}: {reason}")
        self.failure = Failure(step, reason, tuple(b for b in bodies if b), q)
        self.n_steps = n_steps


@dataclass
class _Attempt:
    """Mutable state while planning one brick on one (branch, grasp flip) combination."""

    branch: str
    flip: bool
    q: np.ndarray
    steps: list = field(default_factory=list)
    holding: tuple | None = None
    manip: list = field(default_factory=list)
    margins: list = field(default_factory=list)
    placed: bool = False  # the brick has been released into the wall


class Planner:
    """Plans the build of ``wall`` in ``cell``; one :class:`Scene` reused for every brick
    (by default :func:`~drake_masonry.scene.local.wall_scene`'s)."""

    def __init__(self, wall: WallDesign, cell: Workcell, scene: Scene | None = None):
        self.wall = wall
        self.cell = cell
        self.scene = scene or wall_scene(cell, wall)
        self.arm = robot_arm(cell.robot)
        m = cell.motion
        self.far = max(0.05, 4 * m.clearance_margin)  # [m] reach of the clearance queries
        self.checker = PathChecker(self.scene, self.arm, step=m.max_sample_displacement,
                                   far=self.far)
        v_lim, a_lim, j_lim = cell.robot.rate_limits(self.arm)
        self.limits = JointLimits(lower=self.arm.lower, upper=self.arm.upper, velocity=v_lim,
                                  acceleration=a_lim, jerk=j_lim)
        self.X_WB = cell.robot.X_WBase
        self.X_BW = self.X_WB.inverse()
        self.X_FT = cell.tool.X_FT.to_rigid_transform()
        self.X_TF = self.X_FT.inverse()
        self.X_OT = cell.tool.X_OT.to_rigid_transform()
        self.X_TS = cell.tool.laser.X_TS.to_rigid_transform()
        self.laser = cell.tool.laser
        self.projector_spec = cell.tool.projector
        self.projector = Projector.from_spec(cell.tool.projector)
        self.tcp = CellTcp(self.arm, self.X_WB, self.X_FT)
        self.below_T = tool_extent_below_T(cell, self.scene.brick_sizes)  # [m]
        self.stopwatch = Stopwatch()
        self._line_cache: dict = {}
        self._joint_cache: dict = {}  # (q_start, q_goal) bytes -> JointMove timing
        self._rasters: dict = {}  # (pickup pose, size, sensor rotation) -> brick scan passes
        self.station = 0.0  # [m] track position of the motions being planned

    def set_station(self, s: float) -> None:
        """Plan the motions that follow with the track held at ``s`` [m]: the base pose, the
        TCP and the scene follow the carriage; the path checker and the line and joint
        move caches (valid for one base pose: a timing's TCP speeds are computed in W) start
        afresh, so a station's plan does not depend on the stations planned before it."""
        self.station = float(s)
        self.X_WB = self.cell.X_WB(s)
        self.X_BW = self.X_WB.inverse()
        self.tcp = CellTcp(self.arm, self.X_WB, self.X_FT)
        self.scene.set_track(s)
        self.checker = PathChecker(self.scene, self.arm, step=self.checker.step, far=self.far)
        self._line_cache, self._joint_cache = {}, {}

    # ----------------------------------------------------------------------- geometry
    def safe_z(self, as_built: AsBuiltWall) -> float:
        """TCP height [m] of the safe transit plane for the current as-built wall."""
        return safe_plane_z(self.cell, self.scene.brick_sizes,
                            [b.X_WO.translation()[2] for b in as_built.bricks], self.below_T)

    def X_WTgrasp(self, X_WO: RigidTransform, flip: bool) -> RigidTransform:
        """``X_WO · X_OT`` (or the brick's symmetric twin turned by π about +z_O)."""
        return grasp_target(X_WO, self.X_OT, flip)

    # ----------------------------------------------------------------------------- IK
    def _X_BF(self, X_WT: RigidTransform) -> RigidTransform:
        return self.X_BW @ X_WT @ self.X_TF

    def ik(self, att: _Attempt, label: str, X_WT: RigidTransform, required: float,
           ignore=frozenset()) -> np.ndarray:
        """Joint solution on the attempt's branch for ``X_WT``, collision-free at ``required``."""
        with self.stopwatch("ik"):
            sols = self.arm.ik_all(self._X_BF(X_WT), q_ref=att.q)
        if not sols:
            raise _StepFailed(label, "unreachable: no IK solution within the joint limits",
                              n_steps=len(att.steps))
        same = [s for s in sols if s.branch == att.branch]
        if not same:
            raise _StepFailed(label, f"unreachable on branch {att.branch} (reachable only on "
                              f"{', '.join(sorted({s.branch for s in sols}))})",
                              n_steps=len(att.steps))
        q = same[0].q
        with self.stopwatch("collision"):
            chk = self.checker.check_config(q, required, ignore)
        if not chk.ok:
            raise _StepFailed(label, f"in collision at the target pose: clearance "
                              f"{chk.min_clearance * 1e3:.1f} mm < {required * 1e3:.1f} mm "
                              f"between {chk.pair[0]} and {chk.pair[1]}", chk.pair,
                              n_steps=len(att.steps), q=q)
        att.manip.append(self.arm.manipulability(q))
        att.margins.append(self.arm.joint_limit_margin(q))
        return q

    # ------------------------------------------------------------------------ motions
    def _check_fail(self, label: str, chk: CheckResult, att: _Attempt, path: np.ndarray,
                    ignore=frozenset()):
        raise _StepFailed(label, f"collision: clearance {chk.min_clearance * 1e3:.1f} mm < "
                          f"{chk.required * 1e3:.1f} mm between {chk.pair[0]} and {chk.pair[1]}",
                          chk.pair, n_steps=len(att.steps),
                          q=self._closest_sample(path, chk.required, ignore))

    def _closest_sample(self, path: np.ndarray, required: float, ignore) -> np.ndarray:
        """The configuration of the smallest clearance along the polyline ``path`` (k, 6)
        [rad], sampled every ≤ 0.01 rad of joint travel (for showing a failure)."""
        qs = [path[0]]
        for a, b in zip(path[:-1], path[1:], strict=True):
            n = max(1, int(np.ceil(np.max(np.abs(b - a)) / 0.01)))
            qs.extend(a + (b - a) * (k / n) for k in range(1, n + 1))
        with self.stopwatch("collision"):
            d = [self.checker.check_config(q, required, ignore).min_clearance for q in qs]
        return np.asarray(qs[int(np.argmin(d))], float)

    def linear(self, att: _Attempt, label: str, X_WT_goal: RigidTransform, required: float,
               ignore=frozenset(), category: str = "traversal", laser_on: bool = False,
               speed: float | None = None, zone: str = "fine", out: list | None = None,
               ) -> LinearMove:
        m = self.cell.motion
        v = min(speed or m.tcp_speed_target, m.tcp_speed_target)
        # The dense IK, the timing and the start pose of a line depend only on (start joints,
        # goal pose, speed): memoised (the same brick scan recurs for every brick). The
        # collision check depends on the wall at that moment and always runs.
        key = (att.q.tobytes(), X_WT_goal.GetAsMatrix34().tobytes(), v)
        cached = self._line_cache.get(key)
        if cached is None:
            X_WT0 = self.tcp.X_WT(att.q)
            try:
                with self.stopwatch("ik"):
                    path = line_ik(self.arm, self._X_BF(X_WT0), self._X_BF(X_WT_goal), att.q)
            except LineIKError as e:
                raise _StepFailed(label, f"straight line not executable: {e}",
                                  n_steps=len(att.steps)) from None
        else:
            path, _, X_WT0 = cached
        with self.stopwatch("collision"):
            chk = self.checker.check_polyline(path, required, ignore)
        if not chk.ok:
            self._check_fail(label, chk, att, path, ignore)
        if cached is None:
            try:
                with self.stopwatch("timing"):
                    timing = time_path(path, self.limits, self.tcp, TimingOptions(
                        tcp_speed_max=m.tcp_speed_max, tcp_speed_target=v))
            except PlanningError as e:
                raise _StepFailed(label, f"time parameterisation failed: {e}",
                                  n_steps=len(att.steps)) from None
            self._line_cache[key] = (path, timing, X_WT0)
        else:
            timing = cached[1]
        step = LinearMove(label=label, q_start=path[0], q_end=path[-1], X_WT_end=X_WT_goal,
                          path_q=path, timing=timing, check=chk, holding=att.holding is not None,
                          zone=zone, category=category, X_WT_start=X_WT0, tcp_speed=v,
                          laser_on=laser_on)
        (att.steps if out is None else out).append(step)
        att.q = path[-1]
        return step

    def joint(self, att: _Attempt, label: str, q_goal: np.ndarray, required: float,
              category: str = "traversal", zone: str = "fine", out: list | None = None,
              raise_on_fail: bool = True) -> JointMove | None:
        path = np.vstack([att.q, q_goal])
        with self.stopwatch("collision"):
            chk = self.checker.check_polyline(path, required)
        if not chk.ok:
            if not raise_on_fail:
                return None
            self._check_fail(label, chk, att, path)
        # the timing depends only on the two configurations (and the cell's limits): memoised
        key = (att.q.tobytes(), np.asarray(q_goal, float).tobytes())
        timing = self._joint_cache.get(key)
        if timing is None:
            m = self.cell.motion
            with self.stopwatch("timing"):
                timing = time_joint_move(att.q, q_goal, self.limits, self.tcp, TimingOptions(
                    tcp_speed_max=m.tcp_speed_max, tcp_speed_target=m.tcp_speed_target))
            self._joint_cache[key] = timing
        step = JointMove(label=label, q_start=path[0], q_end=path[-1],
                         X_WT_end=self.tcp.X_WT(q_goal), path_q=path, timing=timing, check=chk,
                         holding=att.holding is not None, zone=zone, category=category)
        (att.steps if out is None else out).append(step)
        att.q = np.asarray(q_goal, float)
        return step

    def transit(self, att: _Attempt, label: str, X_WT_goal: RigidTransform,
                q_goal: np.ndarray | None, as_built: AsBuiltWall, ignore=frozenset(),
                out: list | None = None) -> None:
        """Move to ``X_WT_goal`` (joint target ``q_goal`` if known) by the transit rule."""
        m = self.cell.motion
        req = m.clearance_margin
        X_WT0 = self.tcp.X_WT(att.q)
        if q_goal is None:
            q_goal = self.ik(att, label, X_WT_goal, req, ignore)
        dist = float(np.linalg.norm(X_WT_goal.translation() - X_WT0.translation()))
        if dist < LOCAL_TRANSIT:
            q_save = att.q.copy()
            if self.joint(att, label, q_goal, req, out=out, raise_on_fail=False) is not None:
                return
            att.q = q_save
        z_safe = self.safe_z(as_built)
        if X_WT0.translation()[2] < z_safe - 1e-9:
            self.linear(att, f"{label}_retreat", at_z(X_WT0, z_safe), req, ignore, out=out,
                        zone="transit")
        z_goal = X_WT_goal.translation()[2]
        X_above = at_z(X_WT_goal, max(z_goal, z_safe))
        q_above = q_goal if z_goal >= z_safe - 1e-9 else self.ik(att, f"{label}_above",
                                                                  X_above, req)
        self._traverse(att, label, q_above, req, out)
        if z_goal < z_safe - 1e-9:
            self.linear(att, f"{label}_descend", X_WT_goal, req, ignore, out=out)
            if not np.allclose(att.q, q_goal, atol=1e-6):
                # the line may end on a different joint representative: keep the line's end
                q_goal = att.q

    def _traverse(self, att: _Attempt, label: str, q_above: np.ndarray, req: float, out) -> None:
        """The joint move at the safe plane to ``q_above``, or where it does not clear, two:
        to the home configuration and on (``{label}_via_home``, ``{label}_traverse``), each
        checked; the direct move's failure stands if those do not clear either."""
        steps, q0 = att.steps if out is None else out, att.q.copy()
        n, home = len(steps), self.cell.robot.q_home
        try:
            self.joint(att, f"{label}_traverse", q_above, req, out=out, zone="transit")
        except _StepFailed as direct:
            if np.array_equal(q0, home) or np.array_equal(q_above, home):
                raise
            try:
                self.joint(att, f"{label}_via_home", home, req, out=out, zone="transit")
                self.joint(att, f"{label}_traverse", q_above, req, out=out, zone="transit")
            except _StepFailed:
                del steps[n:]
                att.q = q0
                raise direct from None

    # ------------------------------------------------------------------------ the cycle
    def _scan_moves(self, att: _Attempt, label: str, passes_X_WS, as_built, target: str,
                    course: int) -> Scan:
        m = self.cell.motion
        X_ST = self.X_TS.inverse()
        tcp_passes = [(a @ X_ST, b @ X_ST) for a, b in passes_X_WS]
        self.transit(att, f"{label}_approach", tcp_passes[0][0], None, as_built)
        scan = Scan(label=label, target=target, course=course,
                    data_collection_time=self.laser.data_collection_time)
        speed = min(self.laser.scan_speed, m.tcp_speed_target)
        for i, (X_a, X_b) in enumerate(tcp_passes):
            if i > 0:
                self.linear(att, f"{label}_hop{i}", X_a, m.clearance_margin, category="scanning",
                            speed=speed, out=scan.moves)
            self.linear(att, f"{label}_pass{i}", X_b, m.clearance_margin, category="scanning",
                        laser_on=True, speed=speed, out=scan.moves)
        att.steps.append(scan)
        return scan

    def _projection(self, att: _Attempt, brick: BrickSpec, frames, as_built: AsBuiltWall
                    ) -> Project:
        """The first projection pose (:data:`PROJECTION_APPROACHES` × :data:`PROJECTION_ROLLS`)
        whose footprint fits the image margin, whose TCP target is reachable and free, and
        whose rays from the lens to the footprint's corners and edge midpoints are unblocked."""
        Q_W = frames.footprint_W
        rolls = [-yaw_of(frames.X_WOtarget.rotation()) + dr for dr in PROJECTION_ROLLS]
        candidates = iter_projection_pose_candidates(
            Q_W, self.projector, standoffs=(self._standoff(Q_W),),
            approach_dirs=PROJECTION_APPROACHES, rolls=rolls,
            margin=self.projector_spec.image_margin)
        reasons: dict[str, int] = {}
        last_bodies: tuple = ()
        targets = np.vstack([Q_W, 0.5 * (Q_W + np.roll(Q_W, -1, axis=0))])
        for cand in candidates:
            reason, bodies, q = self._projection_candidate(att, cand, targets)
            if reason is None:
                self.transit(att, "to_projection", cand.X_WT, q, as_built)
                uv, _ = project(self.projector, Q_W, cand.X_WP)
                return Project(label="project", image=f"footprint_{brick.id}.png",
                               X_WP=cand.X_WP, footprint_W=Q_W, footprint_uv=uv,
                               switch_time=self.cell.process.projector_switch_time)
            reasons[reason] = reasons.get(reason, 0) + 1
            last_bodies = bodies or last_bodies
        summary = "; ".join(f"{k} ({n})" for k, n in sorted(reasons.items()))
        raise _StepFailed("projection", f"no projection pose: {summary}", last_bodies,
                          n_steps=len(att.steps))

    def _standoff(self, Q_W: np.ndarray) -> float:
        """Lens-to-footprint distance [m]: the cell's ``standoff``, or farther when the
        footprint (long side along the image's x, short side along y) would not fit the image
        inside its margins from there (a lintel), with 5 % headroom for tilted views."""
        spec = self.projector_spec
        usable = 1.0 - 2.0 * spec.image_margin
        long_side = float(np.linalg.norm(Q_W[1] - Q_W[0]))
        short_side = float(np.linalg.norm(Q_W[2] - Q_W[1]))
        fit = max(long_side / (usable * 2.0 * math.tan(self.projector.fov_x / 2)),
                  short_side / (usable * 2.0 * math.tan(self.projector.fov_y / 2)))
        return spec.standoff if 1.05 * fit <= spec.standoff else 1.05 * fit

    def _projection_candidate(self, att: _Attempt, cand, targets: np.ndarray):
        """``(None, (), q)`` when ``cand`` is usable, else ``(reason, bodies, None)``."""
        if not cand.fits:
            return "footprint outside the image margin", (), None
        try:
            q = self.ik(att, "projection", cand.X_WT, self.cell.motion.clearance_margin)
        except _StepFailed as e:
            return e.failure.reason.split(":")[0], e.failure.bodies, None
        origins = np.repeat(cand.X_WP.translation()[None, :], len(targets), axis=0)
        blocked = self.scene.ray_blockers(origins, targets, q)
        if blocked:
            return f"occluded by {blocked[0][1]}", (blocked[0][1],), None
        return None, (), q

    def _cycle(self, att: _Attempt, brick: BrickSpec, X_WOpickup: RigidTransform,
               X_WOtarget: RigidTransform, as_built: AsBuiltWall,
               course_scan: list | None, size_measured=None) -> None:
        m = self.cell.motion
        scene = self.scene
        size = tuple(brick.size)
        # the brick's own size: nominal in validation, measured in an adaptive re-check
        size_now = np.asarray(brick.size if size_measured is None else size_measured, float)
        scene.set_holding(None)
        scene.set_as_built(as_built, PlacedBrick(brick.id, X_WOpickup, size_now))
        frames = cycle_frames(X_WOpickup, X_WOtarget, self.X_OT, att.flip, size_now,
                              m.approach_distance, self.wall.adhesive)
        # 1. scan the brick on the pickup platform, sensor oriented like the grasp
        R_WS = frames.X_WTgrasp.rotation() @ self.X_TS.rotation()
        passes = self._brick_raster(X_WOpickup, brick.size, R_WS)
        self._scan_moves(att, "scan_brick", passes, as_built, "brick", brick.course)
        # 2. pre-grasp -> grasp -> grip -> lift
        self.ik(att, "grasp", frames.X_WTgrasp, m.clearance_margin)  # fail early
        self.transit(att, "pregrasp", frames.X_WTpregrasp, None, as_built)
        self.linear(att, "grasp", frames.X_WTgrasp, m.clearance_margin)
        att.steps.append(Grip(label="grip", time=self.cell.process.grip_time,
                              mass=BRICK_DENSITY * float(np.prod(brick.size))))
        scene.set_holding(size_now)
        att.holding = size
        lift_ignore = frozenset({frozenset({"held_brick", "pickup_platform"})})
        self.linear(att, "lift", frames.X_WTpregrasp, m.clearance_margin, lift_ignore)
        # 3. projection pose and projection, 4. operator
        project_step = self._projection(att, brick, frames, as_built)
        att.steps.append(project_step)
        p = self.cell.process
        att.steps.append(WaitForOperator(
            label="wait_operator", adhesive_time=p.adhesive_application.mean,
            confirmation_time=p.operator_confirmation.mean,
            message=f"Apply adhesive for brick {brick.id}, return to the safety zone, "
                    "then confirm"))
        # 5. pre-place -> place -> release -> retreat
        self.ik(att, "place", frames.X_WTrelease, m.place_clearance)  # fail early
        self.transit(att, "preplace", frames.X_WTpreplace, None, as_built)
        self.linear(att, "place", frames.X_WTrelease, m.place_clearance)
        att.steps.append(Release(label="release", time=self.cell.process.release_time))
        att.placed = True
        placed = as_built.copy()
        placed.place(PlacedBrick(brick.id, X_WOtarget, size_now))
        scene.set_holding(None)
        att.holding = None
        scene.set_as_built(placed, None)
        self.linear(att, "retreat", frames.X_WTpreplace, m.place_clearance)
        # 6. course top scan after the last brick of a course
        if course_scan:
            passes = course_top_raster([(b.X_WOdesign, b.size) for b in course_scan],
                                       self.laser.working_distance, n_passes=2, margin=0.01,
                                       R_WS=frames.X_WTrelease.rotation() @ self.X_TS.rotation())
            self._scan_moves(att, "scan_course", passes, placed, "course", brick.course)
        # 7. depart straight up to the safe plane: the cycle ends clear of the wall, so the
        # next brick starts from a pose that this brick's checks already cover.
        X_end = self.tcp.X_WT(att.q)
        z_safe = self.safe_z(placed)
        if X_end.translation()[2] < z_safe - 1e-9:
            self.linear(att, "depart", at_z(X_end, z_safe), m.clearance_margin, zone="transit")

    def _brick_raster(self, X_WOpickup: RigidTransform, size, R_WS) -> list:
        """:func:`brick_scan_raster` of a brick of ``size`` [m] waiting at ``X_WOpickup``,
        the sensor at ``R_WS``: the same passes for every brick of a size, made once."""
        key = (X_WOpickup.GetAsMatrix34().tobytes(), tuple(size), R_WS.matrix().tobytes())
        if key not in self._rasters:
            self._rasters[key] = brick_scan_raster(X_WOpickup, size, self.laser, R_WS=R_WS)
        return list(self._rasters[key])

    def plan_brick(self, brick: BrickSpec, as_built: AsBuiltWall, q_start: np.ndarray,
                   X_WOpickup: RigidTransform, X_WOtarget: RigidTransform,
                   course_scan: list | None = None, prefer: tuple | None = None,
                   size_measured=None) -> BrickTask:
        """Plan one brick cycle; try every (branch, grasp flip) until one checks out.

        ``size_measured`` (3,) [m]: the brick's measured size (adaptive execution) for the
        pickup and held brick of every check, the projected footprint and the pre-place
        height; the design's nominal size otherwise.
        """
        X_WTgrasp0 = self.X_WTgrasp(X_WOpickup, False)
        branches = []
        for sol in self.arm.ik_all(self._X_BF(X_WTgrasp0), q_ref=q_start):
            if sol.branch not in branches:
                branches.append(sol.branch)
        if not branches:
            branches = sorted({s.branch for s in self.arm.ik_raw(self._X_BF(X_WTgrasp0))})
        combos = [(b, f) for b in branches for f in (False, True)]
        if prefer in combos:
            combos.remove(prefer)
            combos.insert(0, prefer)
        task = BrickTask(brick_id=brick.id, course=brick.course, order=brick.order,
                         X_WOtarget=X_WOtarget, X_WOpickup=X_WOpickup)
        best_fail = None
        for branch, flip in combos:
            att = _Attempt(branch=branch, flip=flip, q=np.asarray(q_start, float))
            try:
                self._cycle(att, brick, X_WOpickup, X_WOtarget, as_built, course_scan,
                            size_measured)
            except _StepFailed as e:
                f = e.failure
                f.q = np.asarray(att.q if f.q is None else f.q, float)
                f.holding, f.placed = att.holding is not None, att.placed
                if best_fail is None or e.n_steps > best_fail.n_steps:
                    best_fail = e
                continue
            task.steps = att.steps
            task.branch = f"{branch}{'/flipped-grasp' if flip else ''}"
            task.manipulability_min = float(min(att.manip)) if att.manip else float("nan")
            task.joint_limit_margin_min = float(min(att.margins)) if att.margins else float("nan")
            task.combo = (branch, flip)
            return task
        if best_fail is None:
            best_fail = _StepFailed("scan_brick", "unreachable: no IK solution for the pickup "
                                    "pose on any branch")
        task.failure = best_fail.failure
        return task

    def plan(self, progress: bool = False, jobs: int | None = None,
             keep_samples: bool = True) -> BuildPlan:
        """The whole build, station by station (:func:`~drake_masonry.planner.build.build`:
        ``jobs`` worker processes, None: every core for a large wall; ``keep_samples``: keep
        each motion's timed samples)."""
        return build(self, progress, jobs, keep_samples)

    def return_home(self, tasks: list[BrickTask], q: np.ndarray, as_built: AsBuiltWall
                    ) -> np.ndarray:
        """Transit home from ``q`` [rad] after the last good brick of ``tasks`` (the bricks of
        the current station; the transit is appended to it, a failure is its failure).
        Returns where the arm ends [rad]: home, or ``q`` if the transit failed or no brick of
        ``tasks`` is good (the arm has not moved since it arrived)."""
        last = next((t for t in reversed(tasks) if t.ok), None)
        if last is None:
            return q
        self.scene.set_holding(None)
        self.scene.set_as_built(as_built, None)
        att = _Attempt(branch=self.arm.branch_of(q), flip=False, q=q)
        try:
            self.transit(att, "return_home", self.tcp.X_WT(self.cell.robot.q_home),
                         self.cell.robot.q_home, as_built)
        except _StepFailed as e:
            last.failure = e.failure
            last.failure.q = np.asarray(att.q if e.failure.q is None else e.failure.q, float)
            return q
        last.steps.extend(att.steps)
        return self.cell.robot.q_home.copy()

    def settings(self) -> dict:
        m = self.cell.motion
        return {
            "collision_check": "sampled, conservative advancement on SceneGraph signed "
                               "distances; max robot-point displacement between samples "
                               f"{m.max_sample_displacement * 1e3:.1f} mm near obstacles",
            "max_sample_displacement": m.max_sample_displacement,
            "clearance_margin": m.clearance_margin,
            "place_clearance": m.place_clearance,
            "tcp_speed_max": m.tcp_speed_max,
            "tcp_speed_target": m.tcp_speed_target,
            "transit_clearance": m.transit_clearance,
            "timing": "JointMove: Ruckig (phase-synchronised, jerk-limited); LinearMove: "
                      "jerk-limited 1-DOF Ruckig profile of the path parameter along a C2 "
                      "spline through the IK samples; verified by sampling at 1 ms",
        }


def plan_build(wall: WallDesign, cell: Workcell, progress: bool = False,
               jobs: int | None = None, keep_samples: bool = True) -> BuildPlan:
    """Validate a wall design in a cell: the whole build plan with every check result
    (``jobs``, ``keep_samples``: :func:`~drake_masonry.planner.build.build`)."""
    return Planner(wall, cell).plan(progress=progress, jobs=jobs, keep_samples=keep_samples)

