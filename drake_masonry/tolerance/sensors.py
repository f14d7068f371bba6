"""Simulated measurements of a tolerance trial: a brick on the pickup platform, a course top.

Frames: W world (+z up), O brick (top-face centre), S laser. Units: metres [m], radians
[rad] (the config's yaw σ in degrees).

``sensor: model`` draws estimate = truth + N(0, σ²) with the calibrated σ of the config's
``measurement`` (fast); ``sensor: raycast`` casts the laser's scan rays at the true meshes
(:func:`~drake_masonry.sensing.scan_sim.simulate_scan`) and runs the estimators (slow).
"""

from __future__ import annotations

import math

import numpy as np
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.tolerance import ToleranceConfig
from drake_masonry.spec.wall import BrickSpec
from drake_masonry.state import PlacedBrick
from drake_masonry.tolerance.geometry import BoxSet


class TrialSensor:
    """The brick and course-top measurements of a trial under ``cfg.sensor``.

    Args:
      cell: the work cell (pickup and construction platforms, the laser).
      cfg: the study (sensor kind, measurement σ, laser noise override).
    """

    def __init__(self, cell: Workcell, cfg: ToleranceConfig):
        self.cell = cell
        self.cfg = cfg
        self.pickup_top = cell.pickup_platform.top_z
        self.laser = cell.tool.laser
        if cfg.laser_noise_sigma is not None:
            self.laser = self.laser.model_copy(update={"noise_sigma": cfg.laser_noise_sigma})
        self._pickup_mesh = None

    def __getstate__(self) -> dict:
        return {**self.__dict__, "_pickup_mesh": None}  # rebuilt on demand

    def measure_brick(self, brick: BrickSpec, X_WOtrue: RigidTransform, s_true: np.ndarray,
                      rng: np.random.Generator) -> tuple[RigidTransform, np.ndarray]:
        """(X_WOmeasured, size_measured (3,) [m]) of the brick on the pickup platform.

        The measured height is the measured top minus the platform top.
        """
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
        return self._scan_brick(brick, X_WOtrue, s_true, rng)

    def _scan_brick(self, brick, X_WOtrue, s_true, rng) -> tuple[RigidTransform, np.ndarray]:
        import trimesh

        from drake_masonry.sensing.brick_estimate import estimate_brick
        from drake_masonry.sensing.raster import brick_scan_raster
        from drake_masonry.sensing.scan_sim import brick_mesh, simulate_scan

        if self._pickup_mesh is None:
            pp = self.cell.pickup_platform
            self._pickup_mesh = trimesh.creation.box(
                extents=pp.size, transform=pp.X_WC.to_rigid_transform().GetAsMatrix4())
        X_nom = self.cell.pickup_pose(brick.size[2])
        mesh = trimesh.util.concatenate([self._pickup_mesh, brick_mesh(X_WOtrue, s_true)])
        passes = brick_scan_raster(X_nom, brick.size, self.laser)
        scan = simulate_scan(passes, mesh, self.laser, rng)
        est = estimate_brick(scan, self.pickup_top, X_nom, brick.size, label=brick.id)
        return est.X_WO, np.asarray(est.size, float)

    def measure_course(self, course: int, ids: list[str], true: BoxSet,
                       true_bricks: dict[str, PlacedBrick], est_bricks: dict[str, PlacedBrick],
                       rng: np.random.Generator) -> np.ndarray:
        """Measured top planes ``(k, 3)`` of the bricks ``ids`` of a finished ``course``: per
        brick the top height [m] at its estimated footprint centre and the slopes x, y.

        Args:
          true: the true bricks as boxes with their top planes.
          true_bricks: every true brick placed so far (what the laser sees; ``raycast``).
          est_bricks: the estimated bricks (where the scan is aimed).

        ``model``: the true top plane at the estimated centre, its height + N(0, σ²)
        (``course_top_sigma``), its slopes exact (a plane fit over a whole top face; their
        error ≈ σ_laser / length ≈ 3e-4 is neglected). ``raycast``: per footprint the course-top
        estimate's height and a least-squares plane through its top-face points
        (:func:`top_plane`).
        """
        if self.cfg.sensor == "model":
            s = self.cfg.measurement.course_top_sigma
            out = np.empty((len(ids), 3))
            for k, i in enumerate(ids):
                row = true.index[i]
                xy = est_bricks[i].X_WO.translation()[None, :2]
                out[k] = (float(true.top_at(row, xy)[0]), *true.top_slope(row))
            out[:, 0] += rng.normal(0.0, 1.0, len(ids)) * s
            return out
        import trimesh

        from drake_masonry.sensing.course_top import estimate_course_top
        from drake_masonry.sensing.raster import course_top_raster
        from drake_masonry.sensing.scan_sim import brick_mesh, simulate_scan

        cp = self.cell.construction_platform
        meshes = [trimesh.creation.box(extents=cp.size,
                                       transform=cp.X_WC.to_rigid_transform().GetAsMatrix4())]
        meshes += [brick_mesh(b.X_WO, b.size) for b in true_bricks.values()]
        fps = [(est_bricks[i].X_WO, est_bricks[i].size) for i in ids]
        passes = course_top_raster(fps, self.laser.working_distance, n_passes=2, margin=0.01)
        scan = simulate_scan(passes, trimesh.util.concatenate(meshes), self.laser, rng)
        # One estimate per footprint: estimate_course_top rejects outliers around the course
        # median, which discards a whole brick whose top differs from its neighbours' by more
        # than 4 robust sigmas (≈ 0.2 mm at σ 0.05 mm) — normal for bricks of varying height.
        z = [estimate_course_top(scan, [fp], label=f"course {course} brick {i}").z_top_mean
             for i, fp in zip(ids, fps, strict=True)]
        return np.array([top_plane(scan, X_WO, size, z_i)
                         for (X_WO, size), z_i in zip(fps, z, strict=True)])


TOP_PLANE_INSET = 0.005  # [m] points this far inside a footprint's edges fit its top plane
TOP_PLANE_BAND = 0.002  # [m] and within this of the footprint's estimated height


def top_plane(scan, X_WO: RigidTransform, size, z_top: float) -> tuple[float, float, float]:
    """(z [m] at the footprint centre, slope x, slope y) of a brick's top from the scan points
    inside its footprint ``X_WO`` / ``size`` (inset by :data:`TOP_PLANE_INSET`, within
    :data:`TOP_PLANE_BAND` of ``z_top``): least squares ``z = z0 + gx·dx + gy·dy``. Fewer than
    3 such points, or points that do not span the face, give a level top at ``z_top``."""
    ok = np.isfinite(scan.distance)
    p_W = scan.p_WS[ok] + scan.distance[ok, None] * scan.beam_W[ok]
    c = X_WO.translation()
    R = X_WO.rotation().matrix()[:2, :2]
    d_O = (p_W[:, :2] - c[:2]) @ R                     # (n, 2) in the brick's axes
    inside = (np.abs(d_O[:, 0]) <= size[0] / 2 - TOP_PLANE_INSET) & \
             (np.abs(d_O[:, 1]) <= size[1] / 2 - TOP_PLANE_INSET) & \
             (np.abs(p_W[:, 2] - z_top) <= TOP_PLANE_BAND)
    if inside.sum() < 3:
        return float(z_top), 0.0, 0.0
    dxy = p_W[inside, :2] - c[:2]
    A = np.column_stack([np.ones(len(dxy)), dxy])
    if np.linalg.matrix_rank(A) < 3:
        return float(z_top), 0.0, 0.0
    (z0, gx, gy), *_ = np.linalg.lstsq(A, p_W[inside, 2], rcond=None)
    return float(z0), float(gx), float(gy)
