"""Calibration of the projector pose on the tool, ``X_TP``, and its field of view (αx, αy).

Frames: W world, T tool centre point (TCP), P projector optical frame (+z projection
direction, +x right, +y down in the image).
Units: metres and radians inside the code; the report prints mm and deg and says so.

Method (see docs/projector.md): a full-frame rectangle is projected onto a flat surface from ≥ 3 TCP
poses ``X_WT_i``; its four corners are probed in W, ``p_W[i, k]`` (k = top-left, top-right,
bottom-right, bottom-left: clockwise as seen from the projector), and moved into T,
``p_T[i, k] = X_WT_i⁻¹ · p_W[i, k]``. Each corner's points lie on one ray from the lens apex:
fit one 3D line per corner (PCA), take the optical centre as the least-squares point nearest
the four lines, the optical axis as the normalised mean line direction, the image axes from
the opposite-line averages orthonormalised against the axis, and the FOV from the cone.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple, Sequence

import numpy as np
from pydantic import Field, field_validator
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import PoseSpec, Schema, Vector3

CORNER_NAMES = ("top-left", "top-right", "bottom-right", "bottom-left")


#: Signs of (X, Y) of each corner ray in P (+x right, +y down), in CORNER_NAMES order.
CORNER_SIGNS = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


class CalibrationPose(Schema):
    """One projection pose: the recorded TCP pose and the four probed corners."""

    X_WT: PoseSpec = Field(description="recorded TCP pose in W (xyz [m], rpy_deg [deg])")
    corners_W: list[Vector3] = Field(
        description="probed corners p_W [m]: top-left, top-right, bottom-right, bottom-left "
                    "(clockwise as seen from the projector)")

    @field_validator("corners_W")
    @classmethod
    def _four(cls, v):
        if len(v) != 4:
            raise ValueError(f"expected 4 corners ({', '.join(CORNER_NAMES)}), got {len(v)}")
        return v


class CalibrationData(Schema):
    """``drake-masonry calibrate DATA.yaml`` input."""

    description: str = Field("", description="free text: cell, date, surface")
    probe_noise: float | None = Field(
        None, ge=0.0, description="probe noise σ [m] if known (else estimated from residuals)")
    poses: list[CalibrationPose] = Field(description="≥ 3 projection poses")

    @field_validator("poses")
    @classmethod
    def _enough(cls, v):
        if len(v) < 3:
            raise ValueError(f"need at least 3 projection poses, got {len(v)}")
        return v

    def arrays(self) -> tuple[list[RigidTransform], np.ndarray]:
        """(list of X_WT_i, (m, 4, 3) float p_W [m])."""
        return ([p.X_WT.to_rigid_transform() for p in self.poses],
                np.array([p.corners_W for p in self.poses], dtype=float))


@dataclasses.dataclass
class CalibrationResult:
    """Calibrated ``X_TP`` and FOV, with residuals and uncertainty.

    Attributes:
        X_TP: pose of P in T.
        fov_x, fov_y: full field of view [rad].
        line_points_T: (4, 3) float a point on each corner line [m] in T.
        line_dirs_T: (4, 3) float unit direction of each corner line in T (away from the lens).
        line_rms: (4,) float RMS point-to-line distance per corner [m].
        centre_to_line: (4,) float distance of the optical centre to each line [m].
        condition_number: of the 3×3 least-squares system for the optical centre.
        distances: (m,) float lens-to-surface distance along the axis per pose [m].
        axis_spread: largest angle between the optical axes of two poses, in W [rad].
        sigma_probe: probe noise σ used for the uncertainty [m] (given or estimated).
        cov_centre: (3, 3) float covariance of the optical centre in T [m²] (or None).
        axis_std: RMS angular deviation of the optical axis [rad] (or None).
        fov_std: (2,) float standard deviation of (αx, αy) [rad] (or None).
        warnings: human-readable warnings (poses too alike, ...).
    """

    X_TP: RigidTransform
    fov_x: float
    fov_y: float
    line_points_T: np.ndarray
    line_dirs_T: np.ndarray
    line_rms: np.ndarray
    centre_to_line: np.ndarray
    condition_number: float
    distances: np.ndarray
    axis_spread: float
    sigma_probe: float = 0.0
    cov_centre: np.ndarray | None = None
    axis_std: float | None = None
    fov_std: np.ndarray | None = None
    warnings: list[str] = dataclasses.field(default_factory=list)

    def snippet(self) -> dict:
        """The calibrated fields of a workcell's ``tool: projector:`` block (deg / m), under
        that key path, ready to paste."""
        spec = PoseSpec.from_rigid_transform(self.X_TP)
        return {"tool": {"projector": {
            "fov_x_deg": round(math.degrees(self.fov_x), 6),
            "fov_y_deg": round(math.degrees(self.fov_y), 6),
            "X_TP": {"xyz": [round(x, 7) for x in spec.xyz],
                     "rpy_deg": [round(a, 6) for a in spec.rpy_deg]},
        }}}

    def report(self) -> dict:
        """Residuals and uncertainty in mm / deg (keys say the unit)."""
        out = {
            "fov_x_deg": math.degrees(self.fov_x),
            "fov_y_deg": math.degrees(self.fov_y),
            "line_rms_mm": {n: float(r * 1e3) for n, r in zip(CORNER_NAMES, self.line_rms)},
            "centre_to_line_mm": {n: float(r * 1e3)
                                  for n, r in zip(CORNER_NAMES, self.centre_to_line)},
            "condition_number": float(self.condition_number),
            "distances_mm": [float(d * 1e3) for d in self.distances],
            "axis_spread_deg": math.degrees(self.axis_spread),
            "sigma_probe_mm": float(self.sigma_probe * 1e3),
        }
        if self.cov_centre is not None:
            out["centre_std_mm"] = [float(s * 1e3) for s in np.sqrt(np.diag(self.cov_centre))]
            out["axis_std_deg"] = math.degrees(self.axis_std)
            out["fov_std_deg"] = [math.degrees(s) for s in self.fov_std]
        out["warnings"] = list(self.warnings)
        return out


@dataclasses.dataclass(frozen=True)
class CalibrationLimits:
    """Thresholds of the data checks."""

    plane_tol: float = 0.002  #: largest corner offset from the pose's best-fit plane [m]
    min_distance_ratio: float = 1.02  #: largest/smallest rectangle size below it: one distance
    warn_distance_span: float = 0.10  #: warn when lens distances span less than this [m]
    warn_axis_spread: float = math.radians(3.0)  #: warn when axes differ less than this [rad]
    max_residual: float = 0.005  #: largest per-pose RMS off the corner rays, σ unknown [m]
    residual_sigmas: float = 6.0  #: largest per-pose RMS off the rays in stated probe σ [-]
    min_residual_bound: float = 0.0005  #: floor of that bound (a σ of 0 is not exact) [m]


def _check_arrays(X_WT_list: Sequence[RigidTransform], p_W) -> np.ndarray:
    m = len(X_WT_list)
    if m < 3:
        raise InputError(f"need at least 3 projection poses, got {m}")
    p = np.asarray(p_W, dtype=float)
    if p.ndim != 3 or p.shape[0] != m or p.shape[2] != 3:
        raise InputError(f"corners: expected shape ({m}, 4, 3), got {p.shape}")
    if p.shape[1] != 4:
        raise InputError(f"corners: expected 4 corners per pose ({', '.join(CORNER_NAMES)}), "
                         f"got {p.shape[1]}")
    for i, X in enumerate(X_WT_list):
        if not np.all(np.isfinite(X.GetAsMatrix4())):
            raise InputError(f"poses.{i}.X_WT: must be finite")
        for k in range(4):
            if not np.all(np.isfinite(p[i, k])):
                raise InputError(f"poses.{i}.corners_W.{k} ({CORNER_NAMES[k]}): must be finite")
    return p


def _check_planes(p_W: np.ndarray, limits: CalibrationLimits) -> None:
    for i, quad in enumerate(p_W):
        c = quad.mean(axis=0)
        s = np.linalg.svd(quad - c, compute_uv=False)
        if s[1] < 1e-6 * max(s[0], 1e-12) or s[0] < 1e-9:
            raise InputError(f"poses.{i}.corners_W: corners are collinear or coincident")
        _, _, Vt = np.linalg.svd(quad - c)
        off = np.abs((quad - c) @ Vt[2])
        if off.max() > limits.plane_tol:
            raise InputError(f"poses.{i}.corners_W: corners not on one plane (a corner is "
                             f"{off.max() * 1e3:.2f} mm off the best-fit plane, tolerance "
                             f"{limits.plane_tol * 1e3:.2f} mm)")


def _check_winding(p_T: np.ndarray) -> None:
    """Every pose's corners must turn the same way in T as the majority of poses' (the
    projector is fixed in T, so a pose probed in the reverse order turns the other way)."""
    n = np.cross(p_T[:, 1] - p_T[:, 0], p_T[:, 3] - p_T[:, 0])  # (m, 3) quad normals in T
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    total = n.sum(axis=0)
    odd = np.flatnonzero(n @ total < 0.0)
    if 0 < odd.size < len(p_T) / 2:
        raise InputError(f"poses.{odd[0]}.corners_W: corners are in the reverse order of the "
                         f"other poses' (expected {', '.join(CORNER_NAMES)}, clockwise as "
                         "seen from the projector)")


def pose_residuals(p_T: np.ndarray, x: np.ndarray, d: np.ndarray) -> np.ndarray:
    """(m,) float per-pose RMS distance [m] of the corners ``p_T`` (m, 4, 3) from the corner
    lines through ``x`` (4, 3) along unit ``d`` (4, 3)."""
    a = p_T - x[None]  # (m, 4, 3)
    along = np.einsum("mkj,kj->mk", a, d)
    perp = a - along[..., None] * d[None]
    return np.sqrt(np.mean(np.sum(perp ** 2, axis=2), axis=1))


def _check_residuals(p_T: np.ndarray, fit: _Fit, probe_noise: float | None,
                     limits: CalibrationLimits) -> None:
    """Refuse a pose whose corners lie implausibly far off the fitted corner rays for the
    stated probe noise (or, unstated, ``limits.max_residual``), naming the worst pose."""
    if probe_noise is None:
        bound, why = limits.max_residual, "the largest plausible for a hand probe"
    else:
        bound = max(limits.residual_sigmas * probe_noise, limits.min_residual_bound)
        why = f"{limits.residual_sigmas:g} x the stated probe noise {probe_noise * 1e3:.3f} mm"
    r = pose_residuals(p_T, fit.x, fit.d)
    if r.max() <= bound:
        return
    # Name the pose that fits worst to the rays of all the other poses (leave one out).
    m = len(p_T)
    loo = [pose_residuals(p_T[i:i + 1], *_fit_lines(np.delete(p_T, i, axis=0))[:2])[0]
           for i in range(m)]
    i = int(np.argmax(loo))
    raise InputError(f"poses.{i}.corners_W: corners are {r[i] * 1e3:.2f} mm RMS off the fitted "
                     f"corner rays ({loo[i] * 1e3:.2f} mm off the other poses' rays), above "
                     f"{bound * 1e3:.2f} mm ({why}): check the order "
                     f"({', '.join(CORNER_NAMES)}) and the probing of this pose")


def _fit_lines(p_T: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per corner: (4, 3) centroids, (4, 3) unit directions (unsigned), (4,) RMS distances."""
    x = p_T.mean(axis=0)  # (4, 3)
    d = np.empty((4, 3))
    rms = np.empty(4)
    for k in range(4):
        A = p_T[:, k, :] - x[k]
        _, _, Vt = np.linalg.svd(A, full_matrices=False)
        d[k] = Vt[0]
        perp = A - np.outer(A @ d[k], d[k])
        rms[k] = math.sqrt(np.mean(np.sum(perp ** 2, axis=1)))
    return x, d, rms


def _solve_centre(x: np.ndarray, d: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares point nearest to the lines (x_k, d_k): (o (3,), condition number)."""
    A = np.zeros((3, 3))
    b = np.zeros(3)
    for xk, dk in zip(x, d):
        M = np.eye(3) - np.outer(dk, dk)
        A += M
        b += M @ xk
    cond = float(np.linalg.cond(A))
    if not math.isfinite(cond) or cond > 1e12:
        raise InputError("corner lines are parallel: the optical centre is undetermined "
                         "(are the corners in the documented order?)")
    return np.linalg.solve(A, b), cond


def _frame_from_lines(d: np.ndarray) -> tuple[RotationMatrix, float, float]:
    z = d.mean(axis=0)
    z /= np.linalg.norm(z)
    x_raw = (d[1] + d[2]) - (d[0] + d[3])  # right lines minus left lines
    y_raw = (d[2] + d[3]) - (d[0] + d[1])  # bottom lines minus top lines
    x = x_raw - (x_raw @ z) * z
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    if y @ y_raw <= 0.0:
        raise InputError("corners are not clockwise as seen from the projector (expected "
                         f"{', '.join(CORNER_NAMES)})")
    R = np.column_stack([x, y, z])
    d_P = d @ R  # (4, 3) directions in P
    tx = np.mean(np.abs(d_P[:, 0] / d_P[:, 2]))
    ty = np.mean(np.abs(d_P[:, 1] / d_P[:, 2]))
    return RotationMatrix(R), 2.0 * math.atan(tx), 2.0 * math.atan(ty)


class _Fit(NamedTuple):
    o: np.ndarray
    R_TP: RotationMatrix
    fov_x: float
    fov_y: float
    x: np.ndarray
    d: np.ndarray
    rms: np.ndarray
    cond: float


def _fit(p_T: np.ndarray) -> _Fit:
    x, d, rms = _fit_lines(p_T)
    o, cond = _solve_centre(x, d)
    # Orient every line away from the lens.
    for k in range(4):
        if d[k] @ (x[k] - o) < 0.0:
            d[k] = -d[k]
    R_TP, fx, fy = _frame_from_lines(d)
    return _Fit(o, R_TP, fx, fy, x, d, rms, cond)


def to_tcp_frame(X_WT_list: Sequence[RigidTransform], p_W) -> np.ndarray:
    """(m, 4, 3) float ``p_T[i, k] = X_WT_i⁻¹ · p_W[i, k]`` [m]."""
    p_W = np.asarray(p_W, dtype=float)
    return np.array([(X.inverse() @ p_W[i].T).T for i, X in enumerate(X_WT_list)])


def calibrate(X_WT_list: Sequence[RigidTransform], p_W, *, probe_noise: float | None = None,
              n_bootstrap: int = 200, seed: int = 0,
              limits: CalibrationLimits = CalibrationLimits()) -> CalibrationResult:
    """Fit ``X_TP`` and (αx, αy) from probed corners.

    Args:
        X_WT_list: m ≥ 3 recorded TCP poses ``X_WT_i``.
        p_W: (m, 4, 3) float probed corners [m] in W, order :data:`CORNER_NAMES`.
        probe_noise: probe σ [m] for the uncertainty; None estimates it from the line
            residuals (pooled, degrees of freedom corrected).
        n_bootstrap: parametric bootstrap resamples (0 skips the uncertainty).
        seed: seed of the bootstrap's ``np.random.default_rng``.
    Raises:
        InputError: fewer than 3 poses, a missing or NaN corner, all poses at one distance,
            corners not on one plane, parallel lines, corners out of order (overall or in
            one pose), a pose whose corners lie implausibly far off the fitted rays.
    """
    p_W = _check_arrays(X_WT_list, p_W)
    _check_planes(p_W, limits)
    size = np.array([np.sum(np.linalg.norm(np.roll(q, -1, axis=0) - q, axis=1)) for q in p_W])
    if size.max() / size.min() < limits.min_distance_ratio:
        raise InputError("all poses project from one distance (rectangle sizes differ by "
                         f"{(size.max() / size.min() - 1) * 100:.2f} % < "
                         f"{(limits.min_distance_ratio - 1) * 100:.0f} %): vary the distance")
    p_T = to_tcp_frame(X_WT_list, p_W)
    _check_winding(p_T)
    fit = _fit(p_T)
    _check_residuals(p_T, fit, probe_noise, limits)
    centre_to_line = np.array([
        np.linalg.norm((np.eye(3) - np.outer(dk, dk)) @ (fit.o - xk))
        for xk, dk in zip(fit.x, fit.d)])

    # Per-pose distance along the axis and the spread of the axes in W.
    z_T = fit.R_TP.col(2)
    distances = np.array([(p_T[i].mean(axis=0) - fit.o) @ z_T for i in range(len(p_T))])
    z_W = np.array([X.rotation().matrix() @ z_T for X in X_WT_list])
    cosines = np.clip(z_W @ z_W.T, -1.0, 1.0)
    axis_spread = float(np.max(np.arccos(cosines)))

    warnings = []
    span = float(distances.max() - distances.min())
    if span < limits.warn_distance_span:
        warnings.append(f"projection distances span only {span * 1e3:.0f} mm (< "
                        f"{limits.warn_distance_span * 1e3:.0f} mm): the lines are short and "
                        "the optical centre poorly determined")
    if axis_spread < limits.warn_axis_spread:
        warnings.append(f"optical axis changes by only {math.degrees(axis_spread):.1f} deg "
                        f"between poses (< {math.degrees(limits.warn_axis_spread):.0f} deg): "
                        "tilt the tool between poses")

    m = len(p_T)
    if probe_noise is None:
        dof = 4 * (2 * m - 4)
        sigma = math.sqrt(float(np.sum(fit.rms ** 2) * m / dof)) if dof > 0 else 0.0
    else:
        sigma = float(probe_noise)

    result = CalibrationResult(
        X_TP=RigidTransform(fit.R_TP, fit.o), fov_x=fit.fov_x, fov_y=fit.fov_y,
        line_points_T=fit.x, line_dirs_T=fit.d, line_rms=fit.rms,
        centre_to_line=centre_to_line, condition_number=fit.cond, distances=distances,
        axis_spread=axis_spread, sigma_probe=sigma, warnings=warnings)
    if n_bootstrap > 0:
        _bootstrap(result, p_T, sigma, n_bootstrap, seed)
    return result


def _bootstrap(result: CalibrationResult, p_T: np.ndarray, sigma: float, n: int,
               seed: int) -> None:
    """Parametric bootstrap: project points onto the fitted lines, add σ noise, refit."""
    rng = np.random.default_rng(seed)
    ideal = np.empty_like(p_T)
    for k in range(4):
        a = p_T[:, k, :] - result.line_points_T[k]
        ideal[:, k, :] = result.line_points_T[k] + np.outer(a @ result.line_dirs_T[k],
                                                            result.line_dirs_T[k])
    z0 = result.X_TP.rotation().col(2)
    centres, angles, fovs = [], [], []
    for _ in range(n):
        try:
            f = _fit(ideal + rng.normal(0.0, sigma, size=ideal.shape))
        except InputError:
            continue
        centres.append(f.o)
        angles.append(math.acos(min(1.0, abs(float(f.R_TP.col(2) @ z0)))))
        fovs.append((f.fov_x, f.fov_y))
    centres = np.array(centres)
    result.cov_centre = np.cov(centres.T) if len(centres) > 1 else np.zeros((3, 3))
    result.axis_std = float(math.sqrt(np.mean(np.square(angles)))) if angles else 0.0
    result.fov_std = np.std(np.array(fovs), axis=0) if fovs else np.zeros(2)


def calibrate_data(data: CalibrationData, **kwargs) -> CalibrationResult:
    """:func:`calibrate` on a loaded :class:`CalibrationData` (its ``probe_noise`` if set)."""
    X_WT_list, p_W = data.arrays()
    kwargs.setdefault("probe_noise", data.probe_noise)
    return calibrate(X_WT_list, p_W, **kwargs)


class SyntheticSpec(Schema):
    """Ground truth and poses of a synthetic calibration run.

    The surface is the horizontal plane ``z = surface_z`` of W. Pose ``i`` puts the lens at
    height ``distances[i]`` above the point ``(0, 0, surface_z)`` shifted by ``offsets_xy[i]``,
    with the optical axis tilted from straight-down by ``tilts_deg[i]`` (rotations about W's
    x and y) and turned by ``rolls_deg[i]`` about itself; the TCP pose follows from the true
    ``X_TP``. Every probed coordinate gets N(0, σ²) noise.
    """

    X_TP: PoseSpec = Field(default_factory=lambda: PoseSpec(xyz=[0.06, -0.015, 0.09],
                                                            rpy_deg=[3.0, -2.0, 90.0]),
                           description="true pose of P in T")
    fov_x_deg: float = Field(42.0, gt=0.0, lt=180.0, description="true αx [deg]")
    fov_y_deg: float = Field(24.5, gt=0.0, lt=180.0, description="true αy [deg]")
    surface_z: float = Field(0.0, description="height of the probed plane in W [m]")
    distances: list[float] = Field(default_factory=lambda: [0.30, 0.38, 0.45, 0.52],
                                   description="lens height above the surface per pose [m]")
    tilts_deg: list[list[float]] | None = Field(
        None, description="(tilt about W x, tilt about W y) per pose [deg]; default: ±8 deg")
    rolls_deg: list[float] | None = Field(None, description="roll about the axis per pose [deg]")
    offsets_xy: list[list[float]] | None = Field(
        None, description="(x, y) lens offset per pose [m]")
    probe_noise: float = Field(0.0, ge=0.0, description="probe noise σ per coordinate [m]")
    seed: int = Field(0, description="seed of np.random.default_rng for the noise")

    def projector_true(self):
        from drake_masonry.sensing.projector import Projector
        return Projector(math.radians(self.fov_x_deg), math.radians(self.fov_y_deg),
                         X_TP=self.X_TP.to_rigid_transform())


_DEFAULT_TILTS = [(0.0, 0.0), (8.0, 0.0), (0.0, -8.0), (-6.0, 6.0), (5.0, 5.0), (-8.0, -3.0),
                  (3.0, -7.0), (-4.0, 0.0)]


def synthetic_data(spec: SyntheticSpec) -> CalibrationData:
    """Generate probed corners (with noise) for the true ``X_TP`` and FOV of ``spec``."""
    m = len(spec.distances)
    tilts = spec.tilts_deg or [list(_DEFAULT_TILTS[i % len(_DEFAULT_TILTS)]) for i in range(m)]
    rolls = spec.rolls_deg or [15.0 * i for i in range(m)]
    offsets = spec.offsets_xy or [[0.02 * math.cos(i), 0.02 * math.sin(i)] for i in range(m)]
    for name, v in (("tilts_deg", tilts), ("rolls_deg", rolls), ("offsets_xy", offsets)):
        if len(v) != m:
            raise InputError(f"{name}: expected {m} entries (one per distance), got {len(v)}")
    rng = np.random.default_rng(spec.seed)
    X_TP = spec.X_TP.to_rigid_transform()
    tx = math.tan(math.radians(spec.fov_x_deg) / 2.0)
    ty = math.tan(math.radians(spec.fov_y_deg) / 2.0)
    rays_P = np.column_stack([CORNER_SIGNS[:, 0] * tx, CORNER_SIGNS[:, 1] * ty, np.ones(4)])
    poses = []
    for i in range(m):
        R_down = RotationMatrix.MakeXRotation(math.pi)  # +z of P points down W's -z
        R_tilt = RotationMatrix(RollPitchYaw(math.radians(tilts[i][0]),
                                             math.radians(tilts[i][1]), 0.0))
        R_WP = R_tilt @ R_down @ RotationMatrix.MakeZRotation(math.radians(rolls[i]))
        p_WP = np.array([offsets[i][0], offsets[i][1], spec.surface_z + spec.distances[i]])
        X_WP = RigidTransform(R_WP, p_WP)
        d_W = (R_WP.matrix() @ rays_P.T).T
        if np.any(d_W[:, 2] >= 0.0):
            raise InputError(f"pose {i}: a corner ray misses the surface (tilt too large)")
        t = (spec.surface_z - p_WP[2]) / d_W[:, 2]
        corners = p_WP + t[:, None] * d_W
        corners = corners + rng.normal(0.0, spec.probe_noise, size=corners.shape)
        X_WT = X_WP @ X_TP.inverse()
        poses.append(CalibrationPose(X_WT=PoseSpec.from_rigid_transform(X_WT),
                                     corners_W=[list(map(float, c)) for c in corners]))
    return CalibrationData(description=f"synthetic: {m} poses, probe noise "
                                       f"{spec.probe_noise * 1e3:.3g} mm, seed {spec.seed}",
                           poses=poses)


def synthetic_arrays(spec: SyntheticSpec) -> tuple[list[RigidTransform], np.ndarray]:
    """:func:`synthetic_data` without the YAML round trip (full float precision)."""
    return synthetic_data(spec).arrays()


class CalibrationError(NamedTuple):
    centre: float  #: optical-centre position error [m]
    axis: float  #: optical-axis angle error [rad]
    rotation: float  #: full R_TP angle error [rad]
    fov_x: float  #: |αx error| [rad]
    fov_y: float  #: |αy error| [rad]


def calibration_error(result: CalibrationResult, spec: SyntheticSpec) -> CalibrationError:
    """Errors of a calibration against the synthetic truth."""
    X_TPtrue = spec.X_TP.to_rigid_transform()
    dp = float(np.linalg.norm(result.X_TP.translation() - X_TPtrue.translation()))
    z, z_true = result.X_TP.rotation().col(2), X_TPtrue.rotation().col(2)
    axis = math.acos(min(1.0, float(z @ z_true)))
    rot = (result.X_TP.rotation().inverse() @ X_TPtrue.rotation()).ToAngleAxis().angle()
    return CalibrationError(dp, axis, float(rot),
                            abs(result.fov_x - math.radians(spec.fov_x_deg)),
                            abs(result.fov_y - math.radians(spec.fov_y_deg)))
