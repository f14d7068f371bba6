"""Simulated measurements of a tolerance trial: a brick on the pickup platform, a course top.

Frames: W world (+z up), O brick (top-face centre), S laser. Units: metres [m], radians
[rad] (the config's yaw σ in degrees).

``sensor: model`` draws estimate = truth + N(0, σ²) with the calibrated σ of the config's
``measurement`` (fast); ``sensor: raycast`` casts the laser's scan rays at the true meshes
(:func:`~drake_masonry.sensing.scan_sim.simulate_scan`) and runs the estimators (slow).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import yaw_of
from drake_masonry.spec.tolerance import MeasurementModel, ToleranceConfig
from drake_masonry.spec.wall import BrickSpec
from drake_masonry.state import PlacedBrick
from drake_masonry.tolerance.accuracy import TrialErrors, transform_points
from drake_masonry.tolerance.geometry import BoxSet


class TrialSensor:
    """The brick and course-top measurements of a trial under ``cfg.sensor``.

    The laser is ``cfg.laser`` (a named triangulation sensor): per-sample noise σ = its
    repeatability (or ``cfg.laser_noise_sigma``), its linearity a systematic distance error
    (:meth:`~drake_masonry.spec.tolerance.LaserSensor.linearity_error`, zero at the working
    distance where the mount is calibrated). A trial's systematic errors
    (:class:`~drake_masonry.tolerance.accuracy.TrialErrors`: arm, mount, platform height) move
    every scanned point by ``D⁻¹`` and offset the platform the brick heights are taken from.

    Args:
      cell: the work cell (pickup and construction platforms, the laser's scan settings).
      cfg: the study (sensor kind, laser, measurement σ, laser noise override).

    Raises:
      InputError: the cell's working distance outside the laser's measuring range.
    """

    def __init__(self, cell: Workcell, cfg: ToleranceConfig):
        self.cell = cell
        self.cfg = cfg
        self.pickup_top = cell.pickup_platform.top_z
        ls = cfg.laser
        wd = cell.tool.laser.working_distance
        if not ls.start_of_range <= wd <= ls.start_of_range + ls.measuring_range:
            raise InputError(
                f"laser: the cell's working distance {wd * 1e3:g} mm lies outside the "
                f"{ls.model} measuring range {ls.start_of_range * 1e3:g}–"
                f"{(ls.start_of_range + ls.measuring_range) * 1e3:g} mm")
        noise = ls.repeatability if cfg.laser_noise_sigma is None else cfg.laser_noise_sigma
        self.laser = cell.tool.laser.model_copy(update={"noise_sigma": noise})
        self._pickup_mesh = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_pickup_mesh": None}  # rebuilt on demand

    def _linearity(self, distance, err: TrialErrors | None):
        """Systematic reading error [m] at ``distance`` [m] (0 without trial errors)."""
        if err is None:
            return 0.0 * np.asarray(distance)
        return self.cfg.laser.linearity_error(distance, err.linearity_phase,
                                              self.laser.working_distance)

    def measure_brick(self, brick: BrickSpec, X_WOtrue: RigidTransform, s_true: np.ndarray,
                      rng: np.random.Generator, err: TrialErrors | None = None, k: int = 0,
                      ) -> tuple[RigidTransform, np.ndarray]:
        """(X_WOmeasured, size_measured (3,) [m]) of brick ``k`` (build order) on the pickup
        platform, under the trial's systematic errors ``err`` (none if None).

        The measured height is the measured top minus the platform top the controller uses
        (the true top + ``err.platform``).
        """
        platform = self.pickup_top + (0.0 if err is None else err.platform)
        if self.cfg.sensor != "model":
            return self._scan_brick(brick, X_WOtrue, s_true, rng, err, k, platform)
        if err is not None:  # what the laser reads from its true pose
            X_WOtrue = RigidTransform.MakeUnchecked(err.read("scan", k)[:3]) @ X_WOtrue
        m = self.cfg.measurement
        e = rng.normal(0.0, 1.0, 6)
        p = X_WOtrue.translation() + [e[0] * m.position_sigma, e[1] * m.position_sigma,
                                      e[5] * m.top_sigma]
        z_nom = self.pickup_top + brick.size[2]  # the nominal top, where the scan is aimed
        p[2] -= self._linearity(self.laser.working_distance + z_nom - p[2], err)
        R = RotationMatrix.MakeZRotation(e[2] * math.radians(m.yaw_sigma_deg)
                                         + yaw_of(X_WOtrue.rotation()))
        size = np.array([s_true[0] + e[3] * m.size_sigma, s_true[1] + e[4] * m.size_sigma,
                         p[2] - platform])
        return RigidTransform(R, p), size

    def _scan_brick(self, brick, X_WOtrue, s_true, rng, err, k, platform,
                    ) -> tuple[RigidTransform, np.ndarray]:
        import trimesh

        from drake_masonry.sensing.brick_estimate import estimate_brick
        from drake_masonry.sensing.raster import brick_scan_raster
        from drake_masonry.sensing.scan_sim import brick_mesh

        if self._pickup_mesh is None:
            pp = self.cell.pickup_platform
            self._pickup_mesh = trimesh.creation.box(
                extents=pp.size, transform=pp.X_WC.to_rigid_transform().GetAsMatrix4())
        X_nom = self.cell.pickup_pose(brick.size[2], length=brick.size[0])
        mesh = trimesh.util.concatenate([self._pickup_mesh, brick_mesh(X_WOtrue, s_true)])
        passes = brick_scan_raster(X_nom, brick.size, self.laser)
        M = None if err is None else err.read("scan", k)
        scan = self._simulate(passes, mesh, rng, err, M)
        est = estimate_brick(scan, platform, X_nom, brick.size, label=brick.id)
        return est.X_WO, np.asarray(est.size, float)

    def _simulate(self, passes, mesh, rng, err, M, true: BoxSet | None = None):
        """A ray-cast scan read at the commanded sensor poses ``passes`` while the laser sits at
        ``D ·`` them (the scene moved by ``M = D⁻¹`` instead), its readings with the linearity
        error; the hits on the top faces of ``true`` follow their twists
        (:func:`twisted_hits`)."""
        from drake_masonry.sensing.scan_sim import simulate_scan

        if M is not None:
            mesh = mesh.copy()
            mesh.apply_transform(M)
        scan = simulate_scan(passes, mesh, self.laser, rng)
        if true is not None:
            scan = twisted_hits(scan, true, M)
        if err is None:
            return scan
        d = scan.distance + self._linearity(scan.distance, err)
        return dataclasses.replace(scan, distance=d, p_W=scan.p_WS + d[:, None] * scan.beam_W)

    def measure_course(self, course: int, ids: list[str], true: BoxSet,
                       true_bricks: dict[str, PlacedBrick], est_bricks: dict[str, PlacedBrick],
                       rng: np.random.Generator, err: TrialErrors | None = None,
                       rows: np.ndarray | None = None) -> np.ndarray:
        """Measured top planes ``(k, 3)`` of the bricks ``ids`` of a finished ``course``: per
        brick the top height [m] at its estimated footprint centre and the slopes x, y.

        Args:
          true: the true bricks as boxes with their top planes.
          true_bricks: every true brick placed so far (what the laser sees; ``raycast``).
          est_bricks: the estimated bricks (where the scan is aimed).
          err, rows: the trial's systematic errors and the build-order indices of ``ids``.

        ``model``: the true top plane at the estimated centre, seen from the laser's true pose
        over each brick (the plane moved by that brick's ``D⁻¹``), its height + N(0, σ²)
        (``course_top_sigma``) minus the linearity error; the slopes are those of the moved
        plane (a plane fit over a whole top face: the noise's slope error ≈ σ_laser / length
        is neglected). ``raycast``: one scan of the course with the laser at the ``D`` of the
        course's middle brick; per footprint the course-top estimate's height and a
        least-squares plane through its top-face points (:func:`top_plane`).
        """
        if self.cfg.sensor == "model":
            return self._model_course(ids, true, est_bricks, rng, err, rows)
        import trimesh

        from drake_masonry.sensing.course_top import estimate_course_top
        from drake_masonry.sensing.raster import course_top_raster
        from drake_masonry.sensing.scan_sim import brick_mesh

        cp = self.cell.construction_platform
        meshes = [trimesh.creation.box(extents=cp.size,
                                       transform=cp.X_WC.to_rigid_transform().GetAsMatrix4())]
        meshes += [brick_mesh(b.X_WO, b.size) for b in true_bricks.values()]
        fps = [(est_bricks[i].X_WO, est_bricks[i].size) for i in ids]
        passes = course_top_raster(fps, self.laser.working_distance, n_passes=2, margin=0.01)
        M = None if err is None else err.read("course", rows[len(rows) // 2])
        scan = self._simulate(passes, trimesh.util.concatenate(meshes), rng, err, M, true)
        # One estimate per footprint: estimate_course_top rejects outliers around the course
        # median, which discards a whole brick whose top differs from its neighbours' by more
        # than 4 robust sigmas (≈ 0.2 mm at σ 0.05 mm) — normal for bricks of varying height.
        z = [estimate_course_top(scan, [fp], label=f"course {course} brick {i}").z_top_mean
             for i, fp in zip(ids, fps, strict=True)]
        return np.array([top_plane(scan, X_WO, size, z_i)
                         for (X_WO, size), z_i in zip(fps, z, strict=True)])

    def _model_course(self, ids, true: BoxSet, est_bricks, rng, err, rows) -> np.ndarray:
        xy = np.array([est_bricks[i].X_WO.translation()[:2] for i in ids])
        planes = np.array([(true.top_at(true.index[i], [p])[0], *true.top_slope(true.index[i]))
                           for p, i in zip(xy.tolist(), ids, strict=True)])
        if err is not None:
            planes = _moved_planes(planes, xy, err.read("course", rows))
            top = planes[:, 0].max()
            planes[:, 0] -= self._linearity(self.laser.working_distance + top - planes[:, 0],
                                            err)
        planes[:, 0] += rng.normal(0.0, 1.0, len(ids)) * self.cfg.measurement.course_top_sigma
        return planes


def twisted_hits(scan, true: BoxSet, M: np.ndarray | None):
    """``scan`` (cast at the untwisted boxes, scene moved by the 4 × 4 ``M`` or not) with
    every hit on a twisted top face moved along its beam onto that face: a hit inside brick
    ``i``'s footprint above its mid-height lies on its top plane; the face is that plane
    plus ``a·(2u/L)·(2v/W)`` (:meth:`~drake_masonry.tolerance.geometry.BoxSet.top_at`), so
    the distance changes by ``a·φ / b_z`` (``b`` the beam in the scene; exact for a vertical
    beam, to first order in the beam's tilt otherwise)."""
    twist = true.twists(list(range(true.n)))
    if not twist.any():
        return scan
    p, b = scan.p_W, scan.beam_W
    if M is not None:  # back into the unmoved scene, where the boxes are
        M_inv = np.linalg.inv(M)
        p, b = p @ M_inv[:3, :3].T + M_inv[:3, 3], b @ M_inv[:3, :3].T
    d = scan.distance.copy()
    for i in np.flatnonzero(twist):
        box = true.boxes[i]
        r = box.rect
        dx, dy = p[:, 0] - r.cx, p[:, 1] - r.cy
        u, v = dx * r.ux + dy * r.uy, -dx * r.uy + dy * r.ux
        on = (np.abs(u) <= r.h1 + 1e-9) & (np.abs(v) <= r.h2 + 1e-9) \
            & (p[:, 2] > 0.5 * (box.z_lo + box.z_hi))
        d[on] += twist[i] * u[on] * v[on] / (r.h1 * r.h2) / b[on, 2]
    return dataclasses.replace(scan, distance=d, p_W=scan.p_WS + d[:, None] * scan.beam_W)


def _moved_planes(planes: np.ndarray, xy: np.ndarray, M: np.ndarray) -> np.ndarray:
    """Planes ``(z, gx, gy)`` (k, 3) at points ``xy`` (k, 2) [m] moved by rigid transforms
    ``M`` (k, 4, 4), evaluated at ``xy``: the normal ``(−gx, −gy, 1)`` and the point at ``xy``
    are moved, the moved plane cut at ``xy``."""
    R = M[:, :3, :3]
    n = np.einsum("kij,kj->ki", R, np.column_stack([-planes[:, 1:], np.ones(len(planes))]))
    p = transform_points(M, np.column_stack([xy, planes[:, 0]]))
    gx, gy = -n[:, 0] / n[:, 2], -n[:, 1] / n[:, 2]
    z = p[:, 2] + gx * (xy[:, 0] - p[:, 0]) + gy * (xy[:, 1] - p[:, 1])
    return np.column_stack([z, gx, gy])


TOP_PLANE_INSET = 0.005  # [m] points this far inside a footprint's edges fit its top plane
TOP_PLANE_BAND = 0.002  # [m] and within this of the plane (first: of the estimated height)
TOP_PLANE_ITERATIONS = 10  # most refits of the plane to the points within the band of the last


def top_plane(scan, X_WO: RigidTransform, size, z_top: float) -> tuple[float, float, float]:
    """(z [m] at the footprint centre, slope x, slope y) of a brick's top from the scan points
    inside its footprint ``X_WO`` / ``size`` (inset by :data:`TOP_PLANE_INSET`): least squares
    ``z = z0 + gx·dx + gy·dy`` over the points within :data:`TOP_PLANE_BAND` of ``z_top``,
    then refitted over the points within the band of the last plane until that set no longer
    changes (a tilted top reaches beyond a level band around its mean height: 1.7 mm at the
    inset ends of a 194 mm brick tilted 1°). Fewer than 3 such points, or points that do not
    span the face, give a level top at ``z_top``."""
    ok = np.isfinite(scan.distance)
    p_W = scan.p_WS[ok] + scan.distance[ok, None] * scan.beam_W[ok]
    c = X_WO.translation()
    R = X_WO.rotation().matrix()[:2, :2]
    d_O = (p_W[:, :2] - c[:2]) @ R                     # (n, 2) in the brick's axes
    face = (np.abs(d_O[:, 0]) <= size[0] / 2 - TOP_PLANE_INSET) & \
           (np.abs(d_O[:, 1]) <= size[1] / 2 - TOP_PLANE_INSET)
    A = np.column_stack([np.ones(len(p_W)), p_W[:, :2] - c[:2]])
    fit = (float(z_top), 0.0, 0.0)
    inside = face & (np.abs(p_W[:, 2] - z_top) <= TOP_PLANE_BAND)
    for _ in range(TOP_PLANE_ITERATIONS):
        if inside.sum() < 3 or np.linalg.matrix_rank(A[inside]) < 3:
            break
        coef, *_ = np.linalg.lstsq(A[inside], p_W[inside, 2], rcond=None)
        fit = tuple(float(v) for v in coef)
        refit = face & (np.abs(p_W[:, 2] - A @ coef) <= TOP_PLANE_BAND)
        if np.array_equal(refit, inside):
            break
        inside = refit
    return fit


def calibrate_measurement(cell: Workcell, cfg: ToleranceConfig, wall, n: int = 40,
                          seed: int = 0) -> MeasurementModel:
    """The ``sensor: model`` σ measured with the ray-cast sensor at ``cfg``'s laser: ``n``
    seeded scans of a brick of ``wall``'s first course on the pickup platform (pickup scatter of
    ``cfg``) and of that course's tops standing at their design poses, each through the
    estimators; the σ are the standard deviations of the estimate errors (position and size
    pooled over x, y and length, width). No systematic error is applied (those are modelled
    separately)."""
    rng = np.random.default_rng(seed)
    sensor = TrialSensor(cell, cfg.model_copy(update={"sensor": "raycast"}))
    course = wall.course(min(b.course for b in wall.bricks))
    brick = course[0]
    ps = cfg.pickup_scatter
    d_p, d_yaw, d_s, d_top, d_course = [], [], [], [], []
    placed = {b.id: PlacedBrick(b.id, b.X_WOdesign, np.asarray(b.size, float)) for b in course}
    ids = list(placed)
    for _ in range(n):
        dx, dy = rng.normal(0.0, ps.sigma_xy, 2)
        dpsi = rng.normal(0.0, math.radians(ps.sigma_yaw_deg))
        X_true = cell.pickup_pose(brick.size[2], length=brick.size[0]) @ RigidTransform(
            RotationMatrix.MakeZRotation(dpsi), [dx, dy, 0.0])
        X_m, s_m = sensor.measure_brick(brick, X_true, np.asarray(brick.size, float), rng)
        d_p += list(X_m.translation()[:2] - X_true.translation()[:2])
        d_yaw.append(yaw_of(X_m.rotation()) - yaw_of(X_true.rotation()))
        d_s += list(s_m[:2] - brick.size[:2])
        d_top.append(X_m.translation()[2] - X_true.translation()[2])
        tops = sensor.measure_course(0, ids, None, placed, placed, rng)
        d_course += list(tops[:, 0] - [placed[i].X_WO.translation()[2] for i in ids])
    sd = [float(np.std(d)) for d in (d_p, d_yaw, d_s, d_top, d_course)]
    return MeasurementModel(position_sigma=sd[0], yaw_sigma_deg=math.degrees(sd[1]),
                            size_sigma=sd[2], top_sigma=sd[3], course_top_sigma=sd[4])
