"""Projector model: the inverse pinhole, image margins, and distortion and error figures.

Frames: W world, T tool centre point (TCP), P projector optical frame (origin at the lens
apex, +z along the projection direction, +x right, +y down in the image).
Units: metres and radians inside the code; image coordinates are normalised ``(u, v)`` in
[0, 1] (u left→right, v top→bottom) or pixels ``(u·width, v·height)`` where pixel ``(i, j)``
covers ``[i, i+1) × [j, j+1)`` (its centre is at ``(i + 0.5, j + 0.5)``).

The mapping: a point ``p_PQ = (X, Y, Z)`` maps to
``u = ½(1 + X / (Z tan(αx/2)))``, ``v = ½(1 + Y / (Z tan(αy/2)))``; a cue is displayable only
if every point has ``Z > 0`` and ``(u, v)`` in ``[m, 1 − m]²`` (margin ``m``, a fraction of the
image). Equivalently pixels are ``K_P · p_PQ / Z`` with the intrinsics ``K_P`` below. The image
itself is drawn by :mod:`drake_masonry.sensing.footprint_image`.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.spec.cell import ProjectorSpec
from drake_masonry.spec.errors import InputError

_WORLD_Z = np.array([0.0, 0.0, 1.0])


@dataclasses.dataclass(frozen=True)
class Projector:
    """An inverse pinhole projector mounted on the tool.

    Attributes:
        fov_x: full horizontal field of view αx [rad], in (0, π).
        fov_y: full vertical field of view αy [rad], in (0, π).
        width: image width [px].
        height: image height [px].
        X_TP: pose of the optical frame P in the TCP frame T.
    """

    fov_x: float
    fov_y: float
    width: int = 1280
    height: int = 720
    X_TP: RigidTransform = dataclasses.field(default_factory=RigidTransform)

    def __post_init__(self):
        for name in ("fov_x", "fov_y"):
            a = getattr(self, name)
            if not (math.isfinite(a) and 0.0 < a < math.pi):
                raise InputError(f"projector {name}: must be in (0, 180) deg, got "
                                 f"{math.degrees(a):.6g} deg")
        if self.width < 1 or self.height < 1:
            raise InputError(f"projector resolution must be positive, got "
                             f"{self.width} x {self.height} px")

    @property
    def K_P(self) -> np.ndarray:
        """(3, 3) float intrinsics [px]: ``[u·w, v·h, 1]ᵀ = K_P · p_PQ / Z``."""
        fx = self.width / (2.0 * math.tan(self.fov_x / 2.0))
        fy = self.height / (2.0 * math.tan(self.fov_y / 2.0))
        return np.array([[fx, 0.0, self.width / 2.0],
                         [0.0, fy, self.height / 2.0],
                         [0.0, 0.0, 1.0]])

    @classmethod
    def from_spec(cls, spec: ProjectorSpec) -> Projector:
        """The projector of a cell's ``projector:`` block (FOV from degrees, ``X_TP``)."""
        return cls(fov_x=math.radians(spec.fov_x_deg), fov_y=math.radians(spec.fov_y_deg),
                   width=spec.width_px, height=spec.height_px, X_TP=spec.X_TP.to_rigid_transform())

    def with_X_TP(self, X_TP: RigidTransform) -> Projector:
        """The same projector mounted at ``X_TP`` (e.g. a calibrated pose)."""
        return dataclasses.replace(self, X_TP=X_TP)

    def project(self, p_WQ, X_WP: RigidTransform) -> tuple[np.ndarray, np.ndarray]:
        """See :func:`project`."""
        return project(self, p_WQ, X_WP)

    def displayable(self, p_WQ, X_WP: RigidTransform, margin: float = 0.0) -> bool:
        """See :func:`displayable`."""
        return displayable(self, p_WQ, X_WP, margin)


def as_points(p, name: str = "points") -> np.ndarray:
    """(n, 3) float finite points [m] from (3,) or (n, 3) input; else an InputError naming it."""
    a = np.asarray(p, dtype=float)
    if a.ndim == 1 and a.shape[0] == 3:
        a = a[None, :]
    if a.ndim != 2 or a.shape[1] != 3 or a.shape[0] == 0:
        raise InputError(f"{name}: expected an (n, 3) array, got shape {np.shape(p)}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name}: contains NaN or infinite values")
    return a


def project(projector: Projector, p_WQ, X_WP: RigidTransform) -> tuple[np.ndarray, np.ndarray]:
    """Map world points through the projector at ``X_WP``.

    Args:
        p_WQ: (n, 3) float points [m] in W.
        X_WP: pose of the optical frame in W.
    Returns:
        ``(uv, px)``: (n, 2) float normalised image coordinates and (n, 2) float pixel
        coordinates ``(u·width, v·height)``. Points with ``Z ≤ 0`` (behind the lens) get NaN.
    """
    p_PQ = X_WP.inverse() @ as_points(p_WQ, "p_WQ").T  # (3, n)
    X, Y, Z = p_PQ
    with np.errstate(divide="ignore", invalid="ignore"):
        u = 0.5 * (1.0 + X / (Z * math.tan(projector.fov_x / 2.0)))
        v = 0.5 * (1.0 + Y / (Z * math.tan(projector.fov_y / 2.0)))
    behind = ~(Z > 0.0)
    u[behind] = np.nan
    v[behind] = np.nan
    uv = np.column_stack([u, v])
    px = uv * np.array([projector.width, projector.height], dtype=float)
    return uv, px


def image_margin(projector: Projector, p_WQ, X_WP: RigidTransform) -> float:
    """Smallest distance of any projected point to the image border [fraction of the image].

    Negative when a point falls outside the image; ``-inf`` when a point is behind the lens.
    """
    uv, _ = project(projector, p_WQ, X_WP)
    if np.any(np.isnan(uv)):
        return -math.inf
    return float(np.min(np.minimum(uv, 1.0 - uv)))


def displayable(projector: Projector, p_WQ, X_WP: RigidTransform, margin: float = 0.0) -> bool:
    """True iff every point has Z > 0 in P and ``(u, v)`` in ``[margin, 1 − margin]²``."""
    return image_margin(projector, p_WQ, X_WP) >= margin


def pixel_rays_P(projector: Projector, px) -> np.ndarray:
    """(n, 3) float ray directions in P (with Z = 1) through pixel coordinates ``px`` (n, 2)."""
    px = np.atleast_2d(np.asarray(px, dtype=float))
    uv = px / np.array([projector.width, projector.height], dtype=float)
    X = (2.0 * uv[:, 0] - 1.0) * math.tan(projector.fov_x / 2.0)
    Y = (2.0 * uv[:, 1] - 1.0) * math.tan(projector.fov_y / 2.0)
    return np.column_stack([X, Y, np.ones_like(X)])


def unproject_to_plane(projector: Projector, px, X_WP: RigidTransform, p_WS, n_W) -> np.ndarray:
    """Where the light of pixel coordinates ``px`` (n, 2) lands on a plane.

    Args:
        px: (n, 2) float pixel coordinates.
        X_WP: projector pose in W.
        p_WS: (3,) float a point on the plane [m] in W.
        n_W: (3,) float the plane normal in W.
    Returns:
        (n, 3) float points [m] in W; NaN where the ray is parallel to or points away from
        the plane.
    """
    d_W = (X_WP.rotation().matrix() @ pixel_rays_P(projector, px).T).T  # (n, 3)
    o_W = X_WP.translation()
    n_W = np.asarray(n_W, float)
    denom = d_W @ n_W
    with np.errstate(divide="ignore", invalid="ignore"):
        t = ((np.asarray(p_WS, float) - o_W) @ n_W) / denom
    t = np.where(t > 0.0, t, np.nan)
    return o_W + t[:, None] * d_W


def fit_plane(p_WQ) -> tuple[np.ndarray, np.ndarray, float]:
    """Least-squares plane through (n, 3) points: (centroid [m], unit normal, RMS offset [m])."""
    p = as_points(p_WQ, "p_WQ")
    c = p.mean(axis=0)
    _, s, Vt = np.linalg.svd(p - c)
    n = Vt[-1] if len(s) == 3 else np.cross(Vt[0], Vt[1])
    rms = float(np.sqrt(np.mean(((p - c) @ n) ** 2)))
    return c, n / np.linalg.norm(n), rms


class Distortion(NamedTuple):
    """Scale of a projected footprint's edges (:func:`footprint_distortion`)."""

    edge_px: np.ndarray  #: (n,) float pixel length of each polygon edge [px]
    edge_m: np.ndarray  #: (n,) float true length of each edge [m]
    ratio: np.ndarray  #: (n,) float ``edge_px / edge_m`` [px/m]
    figure: float  #: max(ratio) / min(ratio) − 1; 0 for a distortion-free (fronto-parallel) view


def footprint_distortion(projector: Projector, Q_W, X_WP: RigidTransform) -> Distortion:
    """Ratio of the projected footprint's pixel edge lengths to its true edge lengths.

    Edges run ``Q_W[j] → Q_W[j+1]`` (closing back to ``Q_W[0]``). A projector square to the
    surface shows every edge at the same px/m scale; tilt or perspective makes them differ.
    """
    Q = as_points(Q_W, "Q_W")
    _, px = project(projector, Q, X_WP)
    if np.any(np.isnan(px)):
        raise InputError("footprint: a point lies behind the projector")
    edge_px = np.linalg.norm(np.roll(px, -1, axis=0) - px, axis=1)
    edge_m = np.linalg.norm(np.roll(Q, -1, axis=0) - Q, axis=1)
    if np.any(edge_m <= 0.0):
        raise InputError("footprint: repeated consecutive points (zero-length edge)")
    ratio = edge_px / edge_m
    return Distortion(edge_px, edge_m, ratio, float(ratio.max() / ratio.min() - 1.0))


class SurfaceError(NamedTuple):
    """Where a footprint lands with a wrong projector model (:func:`surface_error`)."""

    p_W_shown: np.ndarray  #: (n, 3) float where the corners actually land [m]
    corner_error: np.ndarray  #: (n,) float corner displacement on the surface [m]
    #: (n,) float max in-plane offset of each shown edge from the true edge line [m]
    edge_error: np.ndarray


def surface_error(projector: Projector, Q_W, X_WP: RigidTransform,
                  projector_true: Projector) -> SurfaceError:
    """Projected-edge error on the surface when the model (``projector``) is wrong.

    The robot moves the TCP to ``X_WT = X_WP · X_TP⁻¹`` with the model's ``X_TP`` and the
    image is drawn with the model's FOV; the real projector (``projector_true``: its
    ``X_TP`` and FOV) then sits at ``X_WT · X_TPtrue`` and casts that image onto the plane
    fitted through ``Q_W`` (n, 3) [m].
    """
    Q = as_points(Q_W, "Q_W")
    c, n, _ = fit_plane(Q) if len(Q) >= 3 else (Q[0], _WORLD_Z, 0.0)
    _, px = project(projector, Q, X_WP)
    X_WT = X_WP @ projector.X_TP.inverse()
    X_WPtrue = X_WT @ projector_true.X_TP
    shown = unproject_to_plane(projector_true, px, X_WPtrue, c, n)
    corner = np.linalg.norm(shown - Q, axis=1)
    edge = np.empty(len(Q))
    for j in range(len(Q)):
        a, b = Q[j], Q[(j + 1) % len(Q)]
        t = (b - a) / np.linalg.norm(b - a)
        lateral = np.cross(n, t)  # in-plane normal of the true edge
        edge[j] = max(abs((shown[j] - a) @ lateral), abs((shown[(j + 1) % len(Q)] - a) @ lateral))
    return SurfaceError(shown, corner, edge)


def pixel_footprint(projector: Projector, distance: float) -> tuple[float, float]:
    """Size [m] of one pixel (x, y) on a surface square to the axis at ``distance`` [m]."""
    return (2.0 * distance * math.tan(projector.fov_x / 2.0) / projector.width,
            2.0 * distance * math.tan(projector.fov_y / 2.0) / projector.height)
