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
joint move, and descends straight down. If no such path exists the brick fails with the step
and the reason.

Every pose comes from the analytic IK (all branches) polished by Drake's
``InverseKinematics`` at the grasp, release and projection poses; a brick keeps one
configuration branch (and one of the two symmetric grasps) through all its steps; the first
(branch, grasp) combination — the previous brick's first — whose whole cycle checks out wins.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.kinematics.drake_ik import solve_pose_ik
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
    Provenance,
    Release,
    Scan,
    WaitForOperator,
)
from drake_masonry.planner.projection_pose import projection_pose
from drake_masonry.planner.timing.joint_move import time_joint_move
from drake_masonry.planner.timing.limits import JointLimits
from drake_masonry.planner.timing.path_move import time_path
from drake_masonry.scene.diagram import Scene
from drake_masonry.scene.sweep import PathChecker
from drake_masonry.sensing.projector import Projector, image_margin, project
from drake_masonry.sensing.raster import course_top_raster, scan_raster
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import PlanningError
from drake_masonry.spec.wall import BrickSpec, WallDesign, brick_corners
from drake_masonry.state import AsBuiltWall, PlacedBrick

LOCAL_TRANSIT = 0.35  # [m] TCP distance under which a direct joint move is tried first


BRICK_DENSITY = 1800.0  # [kg/m³] clay brick, for the payload switch


SCAN_PASS_ANGLE = math.pi / 4  # [rad] brick raster at 45° so every pass crosses two edges


class _Stopwatch:
    """Accumulates wall-clock time [s] per phase (IK, collision checking, timing)."""

    def __init__(self):
        self.totals = {"ik": 0.0, "collision": 0.0, "timing": 0.0}

    def __call__(self, phase: str):
        import contextlib
        import time

        @contextlib.contextmanager
        def run():
            t0 = time.perf_counter()
            try:
                yield
            finally:
                self.totals[phase] += time.perf_counter() - t0

        return run()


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


def _shift_z(X: RigidTransform, dz: float) -> RigidTransform:
    return RigidTransform(X.rotation(), X.translation() + [0.0, 0.0, dz])


def _at_z(X: RigidTransform, z: float) -> RigidTransform:
    p = X.translation().copy()
    p[2] = z
    return RigidTransform(X.rotation(), p)


class Planner:
    """Plans the build of ``wall`` in ``cell``; one :class:`Scene` reused for every brick."""

    def __init__(self, wall: WallDesign, cell: Workcell, scene: Scene | None = None):
        self.wall = wall
        self.cell = cell
        self.scene = scene or Scene(cell, wall)
        self.arm = arm_kinematics(cell.robot.model)
        m = cell.motion
        self.checker = PathChecker(self.scene, self.arm, step=m.max_sample_displacement,
                                   far=max(0.05, 4 * m.clearance_margin))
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
        self.below_T = self._tool_extent_below_T()
        self.stopwatch = _Stopwatch()
        self._line_cache: dict = {}

    # ----------------------------------------------------------------------- geometry
    def _tool_extent_below_T(self) -> float:
        """How far [m] the tool or a held brick reaches beyond T along +z_T (downwards)."""
        g = self.cell.tool.gripper
        ext = g.finger_tip_z
        X_TO = self.X_OT.inverse()
        for size in self.scene.held_bodies:
            for p_O in brick_corners(RigidTransform(), size, "both"):
                ext = max(ext, float((X_TO @ p_O)[2]))
        return ext

    def safe_z(self, as_built: AsBuiltWall) -> float:
        """TCP height [m] of the safe transit plane for the current as-built wall."""
        tops = [self.cell.pickup_platform.top_z + max(s[2] for s in self.scene.held_bodies),
                self.cell.construction_platform.top_z]
        tops += [b.X_WO.translation()[2] for b in as_built.bricks]
        return max(tops) + self.cell.motion.transit_clearance + self.below_T

    def X_WTgrasp(self, X_WO: RigidTransform, flip: bool) -> RigidTransform:
        """``X_WO · X_OT`` (or the brick's symmetric twin turned by π about +z_O)."""
        R = RotationMatrix.MakeZRotation(math.pi) if flip else RotationMatrix()
        return X_WO @ RigidTransform(R) @ self.X_OT

    # ----------------------------------------------------------------------------- IK
    def _X_BF(self, X_WT: RigidTransform) -> RigidTransform:
        return self.X_BW @ X_WT @ self.X_TF

    def ik(self, att: _Attempt, label: str, X_WT: RigidTransform, required: float,
           ignore=frozenset(), polish: bool = False) -> np.ndarray:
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
        if polish:
            with self.stopwatch("ik"):
                self.scene.set_q(q)
                res = solve_pose_ik(self.scene.plant, self.scene.plant_context,
                                    self.scene.frame_T, X_WT, q, self.scene.arm, arm=self.arm)
            if res is not None and res.same_branch is not False:
                q = np.asarray(res.q, float)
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
        X_WT0 = self.tcp.X_WT(att.q)
        m = self.cell.motion
        v = min(speed or m.tcp_speed_target, m.tcp_speed_target)
        # The dense IK and the timing of a line depend only on (start joints, goal pose,
        # speed): memoised (the same brick scan recurs for every brick). The collision check
        # depends on the wall at that moment and always runs.
        key = (att.q.tobytes(), X_WT_goal.GetAsMatrix34().tobytes(), v)
        cached = self._line_cache.get(key)
        if cached is None:
            try:
                with self.stopwatch("ik"):
                    path = line_ik(self.arm, self._X_BF(X_WT0), self._X_BF(X_WT_goal), att.q)
            except LineIKError as e:
                raise _StepFailed(label, f"straight line not executable: {e}",
                                  n_steps=len(att.steps)) from None
        else:
            path = cached[0]
        with self.stopwatch("collision"):
            chk = self.checker.check_polyline(path, required, ignore)
        if not chk.ok:
            self._check_fail(label, chk, att, path, ignore)
        if cached is None:
            try:
                with self.stopwatch("timing"):
                    timing = time_path(path, self.limits, self.tcp,
                                       v_tcp_max=m.tcp_speed_max, v_tcp_target=v)
            except PlanningError as e:
                raise _StepFailed(label, f"time parameterisation failed: {e}",
                                  n_steps=len(att.steps)) from None
            self._line_cache[key] = (path, timing)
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
        m = self.cell.motion
        with self.stopwatch("timing"):
            timing = time_joint_move(att.q, q_goal, self.limits, self.tcp,
                                     v_tcp_max=m.tcp_speed_max,
                                     v_tcp_target=m.tcp_speed_target)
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
            self.linear(att, f"{label}_retreat", _at_z(X_WT0, z_safe), req, ignore, out=out,
                        zone="transit")
        z_goal = X_WT_goal.translation()[2]
        X_above = _at_z(X_WT_goal, max(z_goal, z_safe))
        q_above = q_goal if z_goal >= z_safe - 1e-9 else self.ik(att, f"{label}_above",
                                                                  X_above, req)
        self.joint(att, f"{label}_traverse", q_above, req, out=out, zone="transit")
        if z_goal < z_safe - 1e-9:
            self.linear(att, f"{label}_descend", X_WT_goal, req, ignore, out=out)
            if not np.allclose(att.q, q_goal, atol=1e-6):
                # the line may end on a different joint representative: keep the line's end
                q_goal = att.q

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

    def _projection(self, att: _Attempt, brick: BrickSpec, X_WOtarget: RigidTransform,
                    as_built: AsBuiltWall, size) -> Project:
        """Search the projection pose (roll and a few approach directions)."""
        bottom = brick_corners(X_WOtarget, size, "bottom")
        Q_W = bottom - [0.0, 0.0, self.wall.adhesive]  # adhesive bed on the course below
        yaw = math.atan2(X_WOtarget.rotation().matrix()[1, 0], X_WOtarget.rotation().matrix()[0, 0])
        X_TP = self.projector.X_TP
        X_PT = X_TP.inverse()
        margin = self.projector_spec.image_margin
        standoff = self.projector_spec.standoff
        approaches = [(0, 0, 1), (0, -0.26, 0.97), (0.26, 0, 0.97), (-0.26, 0, 0.97)]
        rolls = [0.0, math.pi, 0.15, -0.15, math.pi + 0.15, math.pi - 0.15]
        reasons: dict[str, int] = {}
        last_bodies: tuple = ()
        edge_mid = 0.5 * (Q_W + np.roll(Q_W, -1, axis=0))
        targets = np.vstack([Q_W, edge_mid])
        for a in approaches:
            for dr in rolls:
                # P's +z points down, so a roll of -yaw about it aligns P's +x with the
                # brick's length (the footprint's long side along the wide image axis).
                X_WP = projection_pose(Q_W, standoff, a, -yaw + dr)
                mgn = image_margin(self.projector, Q_W, X_WP)
                if mgn < margin:
                    reasons["footprint outside the image margin"] = reasons.get(
                        "footprint outside the image margin", 0) + 1
                    continue
                X_WT = X_WP @ X_PT
                try:
                    q = self.ik(att, "projection", X_WT, self.cell.motion.clearance_margin,
                                polish=True)
                except _StepFailed as e:
                    key = e.failure.reason.split(":")[0]
                    reasons[key] = reasons.get(key, 0) + 1
                    last_bodies = e.failure.bodies or last_bodies
                    continue
                origins = np.repeat(X_WP.translation()[None, :], len(targets), axis=0)
                blocked = self.scene.ray_blockers(origins, targets, q)
                if blocked:
                    key = f"occluded by {blocked[0][1]}"
                    reasons[key] = reasons.get(key, 0) + 1
                    last_bodies = (blocked[0][1],)
                    continue
                self.transit(att, "to_projection", X_WT, q, as_built)
                uv, _ = project(self.projector, Q_W, X_WP)
                return Project(label="project", image=f"footprint_{brick.id}.png", X_WP=X_WP,
                               footprint_W=Q_W, footprint_uv=uv,
                               switch_time=self.cell.process.projector_switch_time)
        summary = "; ".join(f"{k} ({n})" for k, n in sorted(reasons.items()))
        raise _StepFailed("projection", f"no projection pose: {summary}", last_bodies,
                          n_steps=len(att.steps))

    def _cycle(self, att: _Attempt, brick: BrickSpec, X_WOpickup: RigidTransform,
               X_WOtarget: RigidTransform, as_built: AsBuiltWall,
               course_scan: list | None, size_measured=None) -> None:
        m = self.cell.motion
        scene = self.scene
        size = tuple(brick.size)  # the held-brick body (collision envelope) is nominal
        size_now = np.asarray(brick.size if size_measured is None else size_measured, float)
        scene.set_holding(None)
        scene.set_as_built(as_built, X_WOpickup)
        X_WTgrasp = self.X_WTgrasp(X_WOpickup, att.flip)
        # 1. scan the brick on the pickup platform, sensor oriented like the grasp
        R_WS = X_WTgrasp.rotation() @ self.X_TS.rotation()
        yaw_p = math.atan2(X_WOpickup.rotation().matrix()[1, 0],
                           X_WOpickup.rotation().matrix()[0, 0])
        passes = scan_raster(X_WOpickup.translation(), yaw_p, brick.size[:2],
                             self.laser.working_distance, self.laser.pass_spacing,
                             self.laser.scan_margin, R_WS=R_WS, pass_angle=SCAN_PASS_ANGLE)
        self._scan_moves(att, "scan_brick", passes, as_built, "brick", brick.course)
        # 2. pre-grasp -> grasp -> grip -> lift
        X_pre = _shift_z(X_WTgrasp, m.approach_distance)
        q_grasp = self.ik(att, "grasp", X_WTgrasp, m.clearance_margin, polish=True)
        self.transit(att, "pregrasp", X_pre, None, as_built)
        self.linear(att, "grasp", X_WTgrasp, m.clearance_margin)
        del q_grasp
        att.steps.append(Grip(label="grip", time=self.cell.process.grip_time,
                              mass=BRICK_DENSITY * float(np.prod(brick.size))))
        scene.set_holding(size, size_now)
        att.holding = size
        lift_ignore = frozenset({frozenset({"held_brick", "pickup_platform"})})
        self.linear(att, "lift", X_pre, m.clearance_margin, lift_ignore)
        # 3. projection pose and projection, 4. operator
        project_step = self._projection(att, brick, X_WOtarget, as_built, size_now)
        att.steps.append(project_step)
        p = self.cell.process
        att.steps.append(WaitForOperator(
            label="wait_operator", adhesive_time=p.adhesive_application,
            confirmation_time=p.operator_confirmation,
            message=f"Apply adhesive for brick {brick.id}, confirm, return to the safety zone"))
        # 5. pre-place -> place -> release -> retreat
        X_release = self.X_WTgrasp(X_WOtarget, att.flip)
        # Pre-place clears the neighbours' tops: one brick height + the approach distance.
        X_preplace = _shift_z(X_release, size_now[2] + m.approach_distance)
        self.ik(att, "place", X_release, m.place_clearance, polish=True)
        self.transit(att, "preplace", X_preplace, None, as_built)
        self.linear(att, "place", X_release, m.place_clearance)
        att.steps.append(Release(label="release", time=self.cell.process.release_time))
        att.placed = True
        placed = as_built.copy()
        placed.place(PlacedBrick(brick.id, X_WOtarget, size_now))
        scene.set_holding(None)
        att.holding = None
        scene.set_as_built(placed, None)
        self.linear(att, "retreat", X_preplace, m.place_clearance)
        # 6. course top scan after the last brick of a course
        if course_scan:
            passes = course_top_raster([(b.X_WOdesign, b.size) for b in course_scan],
                                       self.laser.working_distance, n_passes=2, margin=0.01,
                                       R_WS=X_release.rotation() @ self.X_TS.rotation())
            self._scan_moves(att, "scan_course", passes, placed, "course", brick.course)
        # 7. depart straight up to the safe plane: the cycle ends clear of the wall, so the
        # next brick starts from a pose that this brick's checks already cover.
        X_end = self.tcp.X_WT(att.q)
        z_safe = self.safe_z(placed)
        if X_end.translation()[2] < z_safe - 1e-9:
            self.linear(att, "depart", _at_z(X_end, z_safe), m.clearance_margin, zone="transit")

    def plan_brick(self, brick: BrickSpec, as_built: AsBuiltWall, q_start: np.ndarray,
                   X_WOpickup: RigidTransform, X_WOtarget: RigidTransform,
                   course_scan: list | None = None, prefer: tuple | None = None,
                   size_measured=None) -> BrickTask:
        """Plan one brick cycle; try every (branch, grasp flip) until one checks out.

        ``size_measured`` (3,) [m]: the brick's measured size (adaptive execution) for the
        projected footprint and the pre-place height; the design's nominal size otherwise.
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
            self._last_combo = (branch, flip)
            return task
        if best_fail is None:
            best_fail = _StepFailed("scan_brick", "unreachable: no IK solution for the pickup "
                                    "pose on any branch")
        task.failure = best_fail.failure
        return task

    def plan(self, progress: bool = False) -> BuildPlan:
        cell, wall = self.cell, self.wall
        plan = BuildPlan(wall=wall.name, cell=cell.name, robot=cell.robot.model,
                         q_home=cell.robot.q_home, settings=self.settings(),
                         provenance=Provenance.of(wall, cell))
        as_built = AsBuiltWall()
        q = cell.robot.q_home.copy()
        prefer = None
        self._last_combo = None
        bricks = wall.in_build_order()
        it = bricks
        if progress:
            from tqdm import tqdm

            it = tqdm(bricks, desc=f"validate {wall.name}", unit="brick", leave=False)
        for brick in it:
            X_WOpickup = cell.pickup_pose(brick.size[2])
            course_scan = wall.course(brick.course) if wall.last_in_course(brick) else None
            task = self.plan_brick(brick, as_built, q, X_WOpickup, brick.X_WOdesign,
                                   course_scan, prefer)
            if task.ok:
                q = task.motions()[-1].q_end
                prefer = self._last_combo
            # A failed brick is assumed laid by other means; the robot has not moved, so the
            # next brick starts where the last good one ended (no unchecked jump home).
            plan.tasks.append(task)
            as_built.place(PlacedBrick(brick.id, brick.X_WOdesign, np.asarray(brick.size)))
        self._return_home(plan, q, as_built)
        return plan

    def _return_home(self, plan: BuildPlan, q: np.ndarray, as_built: AsBuiltWall) -> None:
        last = next((t for t in reversed(plan.tasks) if t.ok), None)
        if last is None:
            return
        self.scene.set_holding(None)
        self.scene.set_as_built(as_built, None)
        att = _Attempt(branch=self.arm.branch_of(q), flip=False, q=q)
        try:
            self.transit(att, "return_home", self.tcp.X_WT(self.cell.robot.q_home),
                         self.cell.robot.q_home, as_built)
        except _StepFailed as e:
            last.failure = e.failure
            last.failure.q = np.asarray(att.q if e.failure.q is None else e.failure.q, float)
            return
        last.steps.extend(att.steps)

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
                      "drake_masonry.timing.time_path; verified by sampling at 1 ms",
        }


def plan_build(wall: WallDesign, cell: Workcell, progress: bool = False) -> BuildPlan:
    """Validate a wall design in a cell: the whole build plan with every check result."""
    return Planner(wall, cell).plan(progress=progress)
