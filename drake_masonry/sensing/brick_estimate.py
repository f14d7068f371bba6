"""Brick estimate: the pose and size of a brick on the pickup platform from a laser scan over it.

Frames: W world (+z up), S laser sensor (+z along the beam), O brick (origin at the centre of the
**top** face, +z up, +x along the length). Units: metres [m], radians [rad] everywhere.

Method (:func:`estimate_brick`): samples are labelled top face / off the top by height; the
edges are located at the *transitions* along each pass (midway between the last sample on the
top face and the first sample off it, both intersected with the top plane ``z = z_top``), not
by a minimum-area rectangle of the top points (which lies inside the true rectangle by up to
one sample and one pass spacing and wraps noise and outliers). A minimum-area rectangle
(:func:`trimesh.bounds.oriented_bounds_2D`) of the top points only gives the initial
orientation that assigns transitions to the four edges; one common direction is then fitted to
all four edges (total least squares: the normal ``n₀`` minimises ``Σ_k Σ_i (n_k·p_i − d_k)²``
with ``n_k = R(kπ/2) n₀``) and each edge's offset ``d_k`` is the mean of ``n_k·p_i`` over its
transitions. The default brick raster (:func:`~drake_masonry.sensing.raster.brick_scan_raster`)
runs its passes at 45° to the brick's nominal axes, so every pass crosses two edges and all
four edges are crossed by many passes at a steep angle.

Accuracy at zero noise (the bound the sampling sets; asserted in
``tests/sensing/test_perception.py``): every transition lies within ``e = ds / 2`` of its edge
(``ds = scan_speed / rate_hz`` the sample spacing along a pass; along the pass, hence also
perpendicular to the edge). Over an edge whose transitions span ``D``, the least-squares
direction is off by at most ``3 e / D`` (evenly spaced points, worst-case signs); with
``D ≥ width − 2 (h + c)`` (``h = pass_spacing / sin 40°`` the transition spacing along an edge
for a brick within ±5° of nominal, ``c`` the corner exclusion) that is ≤ 1.8 mrad (0.105°) for
a 240 × 115 mm brick. Each edge offset is then within ``e + (h / 2 + c) · δψ`` and the centre
(per axis) within the same, the length and width within twice that: translation ≤ 0.1 mm,
size ≤ 0.13 mm, yaw ≤ 0.105°. Range noise moves points along the (vertical) beam only, so it
leaves the in-plane estimate unchanged and only enters the height (σ / √n).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import trimesh
from pydrake.math import RigidTransform
from scipy import ndimage
from scipy.spatial import ConvexHull, QhullError

from drake_masonry.sensing.scan import ScanData
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import wrap_angle, yaw_of, yaw_transform
from drake_masonry.spec.wall import brick_size3

#: Corners of the unit rectangle in the order +u+v, +u−v, −u−v, −u+v.
_UNIT_CORNERS = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]])


@dataclass
class BrickEstimate:
    """A brick measured by a scan.

    Attributes:
      X_WO: measured pose (top-face centre, yaw resolved toward the nominal, flat).
      size: (3,) float, measured [length, width, height] [m]; height = top − platform.
      n_points: top-face points used.
      residual_rms: RMS distance of the top-face points from their best-fit plane [m].
      edge_residual: RMS distance of the edge transitions from the fitted edges [m].
      n_edge_points: (4,) int transitions used on the edges +x, +y, −x, −y (brick frame).
      fill_ratio: fraction of the samples inside the fitted rectangle that hit the top face.
      platform_z: platform surface height used for the height [m].
      edge_points_W: (m, 2) float, the transitions used, in W (x, y) [m].
      label: the brick's name in messages.
    """

    X_WO: RigidTransform
    size: np.ndarray
    n_points: int
    residual_rms: float
    edge_residual: float
    n_edge_points: tuple[int, int, int, int]
    fill_ratio: float
    platform_z: float
    edge_points_W: np.ndarray = field(repr=False)
    label: str = ""


@dataclass(frozen=True)
class _Rectangle:
    """A rectangle in W's (x, y) plane: its +u axis at ``theta`` [rad] from +x_W, its centre
    (2,) [m] and half sizes (2,) along u and v [m]."""

    theta: float
    center: np.ndarray
    half: np.ndarray

    def R(self) -> np.ndarray:
        """(2, 2) float rotation whose columns are the u and v axes in W."""
        c, s = math.cos(self.theta), math.sin(self.theta)
        return np.array([[c, -s], [s, c]])

    def uv(self, xy: np.ndarray) -> np.ndarray:
        """(m, 2) float coordinates along u, v [m] of (m, 2) points in W [m]."""
        return (xy - self.center) @ self.R()

    def corners(self) -> np.ndarray:
        """(4, 2) float corners in W [m] (+u+v, +u−v, −u−v, −u+v)."""
        return self.center + (_UNIT_CORNERS * self.half) @ self.R().T


@dataclass(frozen=True)
class _TopFace:
    """The samples labelled by height: ``labels`` (n,) int −1 unknown, 0 off the top face,
    1 on it; ``on`` the indices on it; ``z_top`` their mean height [m]."""

    labels: np.ndarray
    on: np.ndarray
    z_top: float


def estimate_brick(scan: ScanData, platform_z: float | None, nominal_X_WO: RigidTransform,
                   nominal_size, *, label: str = "", min_points: int = 50,
                   min_edge_points: int = 3, corner_exclusion: float = 1e-3,
                   size_tolerance: float = 0.1, min_fill_ratio: float = 0.98,
                   max_edge_residual: float = 1e-3, max_edge_gap: float | None = None
                   ) -> BrickEstimate:
    """Measure a brick lying flat on the pickup platform from a scan over it.

    Args:
      scan: the scan (simulated or recorded); beams must point down.
      platform_z: platform surface height [m]; None estimates it as the median height of the
        platform points (samples off the brick).
      nominal_X_WO: nominal pose; picks the brick (the top-face region nearest to it), resolves
        the 90°/180° symmetry of the rectangle and is the reference for ``size_tolerance``.
      nominal_size: (3,) float, nominal [length, width, height] [m].
      label: brick name used in error messages.
      min_points: fewest top-face points accepted.
      min_edge_points: fewest transitions accepted on each of the four edges.
      corner_exclusion: transitions within this distance of a corner are not used [m].
      size_tolerance: largest accepted relative deviation of length/width from nominal [-].
      min_fill_ratio: smallest accepted fraction of samples inside the fitted rectangle that hit
        the top face (and largest fraction 1 − this of top points outside it).
      max_edge_residual: largest accepted RMS distance of transitions from the fitted edges [m].
      max_edge_gap: largest accepted distance between the two samples of a transition [m];
        default 3× the median sample step.

    Returns:
      BrickEstimate.

    Raises:
      InputError: too few top points, an edge not crossed, points not forming a rectangle, the
        brick partly outside the scan, or a size far from nominal.
    """
    who = f"scan of brick {label}" if label else "brick scan"
    size_nom = brick_size3(nominal_size, who)
    valid = _valid_returns(scan, who)
    z = scan.p_W[:, 2]
    if platform_z is None:
        platform_z = _platform_height(z, valid, size_nom[2])
    top = _label_top_face(scan, valid, platform_z, nominal_X_WO.translation(), size_nom[2],
                          min_points, who)
    q = _in_plane(scan, top.z_top)
    labels = _drop_short_runs(top.labels, scan.pass_index, min_run=3)
    step = _median_step(q, scan.pass_index)
    _check_passes_leave_the_top(labels, scan.pass_index, who)
    edge_pts = _transitions(q, labels, scan.pass_index,
                            3 * step if max_edge_gap is None else max_edge_gap)
    rect, assign, edge_rms = _fit_edges(edge_pts, q[top.on], step, corner_exclusion,
                                        min_edge_points, who)
    if edge_rms > max_edge_residual:
        raise InputError(f"{who}: points do not form a rectangle (edge residual "
                         f"{edge_rms * 1e3:.2f} mm > {max_edge_residual * 1e3:.2f} mm)")
    fill = _fill_ratio(q, labels, len(top.on), rect, step, min_fill_ratio, who)
    if not _inside_hull(rect.corners(), q[labels >= 0]):
        raise InputError(f"{who}: brick partly outside the scan (a corner lies outside the scanned "
                         "area); widen the scan margin or check the pickup pose")
    yaw, length_width, counts = _toward_nominal(rect, assign, yaw_of(nominal_X_WO.rotation()))
    size = np.array([*length_width, top.z_top - platform_z])
    _check_size(size, size_nom, size_tolerance, who)
    return BrickEstimate(X_WO=yaw_transform(yaw, [*rect.center, top.z_top]), size=size,
                         n_points=int(len(top.on)),
                         residual_rms=_plane_rms(q[top.on], z[top.on]), edge_residual=edge_rms,
                         n_edge_points=counts, fill_ratio=fill, platform_z=float(platform_z),
                         edge_points_W=edge_pts[assign >= 0], label=label)


def _valid_returns(scan: ScanData, who: str) -> np.ndarray:
    """(n,) bool samples with a return; refuses a scan without any or with an upward beam."""
    valid = np.isfinite(scan.distance) & np.all(np.isfinite(scan.p_W), axis=1)
    if not np.any(valid):
        raise InputError(f"{who}: no laser returns")
    if np.any(scan.beam_W[valid, 2] > -0.5):
        raise InputError(f"{who}: the beam must point down (more than 60° from vertical seen)")
    return valid


def _platform_height(z: np.ndarray, valid: np.ndarray, height_nom: float) -> float:
    """Platform height [m]: the median of the lowest cluster of returns, those below the 5th
    percentile height + half the nominal brick height ``height_nom`` [m]."""
    z_low = np.percentile(z[valid], 5)
    low = valid & (z < z_low + 0.5 * height_nom)
    return float(np.median(z[low]))


def _label_top_face(scan: ScanData, valid: np.ndarray, platform_z: float, p_WOnom: np.ndarray,
                    height_nom: float, min_points: int, who: str) -> _TopFace:
    """Label the samples by height: on this brick's top face, off it, or unknown.

    Returns above ``platform_z + height_nom / 2`` [m] are raised; of those, the grid-connected
    region nearest to ``p_WOnom`` (3,) [m] is this brick (neighbouring bricks count as off).
    Its points within 6 robust sigmas (1.4826 · MAD, at least 0.5 mm) of their median height
    are on the top face; higher ones (debris, outliers) are unknown; lower ones (a side face, a
    chamfer: the beam crossed the top plane outside the top face) are off.
    """
    z = scan.p_W[:, 2]
    cand = valid & (z > platform_z + 0.5 * height_nom)
    if np.count_nonzero(cand) < min_points:
        raise InputError(f"{who}: only {np.count_nonzero(cand)} points on the top face, "
                         f"need ≥ {min_points}")
    comp = _component_near(scan.p_W[cand, :2], p_WOnom[:2], cell=max(_pass_gap(scan), 1e-3))
    top_idx = np.flatnonzero(cand)[comp]
    z_top0 = float(np.median(z[top_idx]))
    mad = float(np.median(np.abs(z[top_idx] - z_top0)))
    z_tol = max(6 * 1.4826 * mad, 5e-4)
    labels = np.full(len(scan), -1, dtype=int)
    labels[valid] = 0
    on = top_idx[np.abs(z[top_idx] - z_top0) <= z_tol]
    labels[on] = 1
    labels[top_idx[z[top_idx] - z_top0 > z_tol]] = -1
    if len(on) < min_points:
        raise InputError(f"{who}: only {len(on)} points on the top face, need ≥ {min_points}")
    return _TopFace(labels=labels, on=on, z_top=float(np.mean(z[on])))


def _in_plane(scan: ScanData, z: float) -> np.ndarray:
    """(n, 2) float: where every sample's beam crosses the horizontal plane at ``z`` [m]."""
    p_WS, beams = scan.p_WS, scan.beam_W
    t = (z - p_WS[:, 2]) / beams[:, 2]
    return p_WS[:, :2] + t[:, None] * beams[:, :2]


def _check_passes_leave_the_top(labels: np.ndarray, pass_index: np.ndarray, who: str) -> None:
    """Refuse a scan where a pass begins or ends on the top face (the brick is partly out)."""
    known = np.flatnonzero(labels >= 0)
    kp = pass_index[known]
    first = known[np.r_[True, kp[1:] != kp[:-1]]]
    last = known[np.r_[kp[1:] != kp[:-1], True]]
    if np.any(labels[first] == 1) or np.any(labels[last] == 1):
        raise InputError(f"{who}: brick partly outside the scan (a pass starts or ends on its top "
                         "face); widen the scan margin or check the pickup pose")


def _transitions(q: np.ndarray, labels: np.ndarray, pass_index: np.ndarray,
                 gap_max: float) -> np.ndarray:
    """(m, 2) float edge points [m]: midway between successive known samples of one pass, one
    on the top face and one off it, at most ``gap_max`` [m] apart (in the top plane, ``q``)."""
    known = np.flatnonzero(labels >= 0)
    ka, kb = known[:-1], known[1:]
    change = (pass_index[ka] == pass_index[kb]) & (labels[ka] != labels[kb])
    change &= np.linalg.norm(q[kb] - q[ka], axis=1) <= gap_max
    return 0.5 * (q[ka[change]] + q[kb[change]])


def _fit_edges(edge_pts: np.ndarray, q_on: np.ndarray, step: float, corner: float,
               min_edge_points: int, who: str) -> tuple[_Rectangle, np.ndarray, float]:
    """Fit the rectangle to the transitions: (rectangle, (m,) int edge of each transition or
    −1, RMS edge residual [m]).

    Starts from the minimum-area rectangle of the top points ``q_on`` (k, 2) [m], then three
    rounds of assigning transitions to edges (within a tolerance that shrinks to 5× the RMS
    residual, at least 0.5 mm and 5 sample steps ``step`` [m]) and refitting.
    """
    T2, ext = trimesh.bounds.oriented_bounds_2D(q_on)
    T_inv = np.linalg.inv(T2)
    rect = _Rectangle(math.atan2(T_inv[1, 0], T_inv[0, 0]), T_inv[:2, 2].copy(),
                      np.asarray(ext, dtype=float) / 2)
    tol = max(2e-3, 20 * step)
    for _ in range(3):
        assign = _assign_edges(edge_pts, rect, tol, corner)
        _check_edge_counts(assign, rect.half, min_edge_points, who)
        rect, resid = _fit_rectangle(edge_pts, assign, rect.theta)
        tol = max(5e-4, 5 * step, 5 * float(np.sqrt(np.mean(resid ** 2))))
    return rect, assign, float(np.sqrt(np.mean(resid ** 2)))


def _check_edge_counts(assign: np.ndarray, half: np.ndarray, min_edge_points: int,
                       who: str) -> None:
    """Refuse an assignment with fewer than ``min_edge_points`` transitions on an edge."""
    counts = [int(np.count_nonzero(assign == k)) for k in range(4)]
    if min(counts) >= min_edge_points:
        return
    k_bad = int(np.argmin(counts))
    edge_len = 2 * (half[1] if k_bad % 2 == 0 else half[0])
    which = "an end (short edge)" if edge_len <= 2 * min(half) else "a long edge"
    raise InputError(f"{who}: only {counts[k_bad]} scan passes cross {which}, "
                     f"need ≥ {min_edge_points}; the passes must cross all four edges "
                     "(use an angled raster) or the points do not form a rectangle")


def _assign_edges(pts: np.ndarray, rect: _Rectangle, tol: float, corner: float) -> np.ndarray:
    """(m,) int edge of each transition (0 +u, 1 +v, 2 −u, 3 −v of the rectangle) or −1: the
    nearest edge if within ``tol`` [m] of it and farther than ``corner`` [m] from its ends."""
    uv = rect.uv(pts)
    half = rect.half
    d = np.stack([np.abs(uv[:, 0] - half[0]), np.abs(uv[:, 1] - half[1]),
                  np.abs(uv[:, 0] + half[0]), np.abs(uv[:, 1] + half[1])], axis=1)
    k = np.argmin(d, axis=1)
    along = np.where(k % 2 == 0, np.abs(uv[:, 1]), np.abs(uv[:, 0]))
    along_half = np.where(k % 2 == 0, half[1], half[0])
    ok = (d[np.arange(len(k)), k] <= tol) & (along <= along_half - corner)
    return np.where(ok, k, -1)


def _fit_rectangle(pts: np.ndarray, assign: np.ndarray,
                   theta0: float) -> tuple[_Rectangle, np.ndarray]:
    """Common-direction fit of the 4 edges (module docstring): (rectangle, residuals [m] of the
    assigned points in index order); ``theta0`` [rad] picks the sign of the normal."""
    groups = [pts[assign == k] for k in range(4)]
    Q = []
    for k, P in enumerate(groups):
        a = -k * math.pi / 2
        Rk = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        Pp = P @ Rk.T  # p' = R(−kπ/2) p, so n_k·p = n_0·p'
        Q.append(Pp - Pp.mean(axis=0))
    Qa = np.concatenate(Q)
    _, V = np.linalg.eigh(Qa.T @ Qa)
    n0 = V[:, 0]
    if n0 @ np.array([math.cos(theta0), math.sin(theta0)]) < 0:
        n0 = -n0
    theta = math.atan2(n0[1], n0[0])
    d = []
    resid = np.empty(len(pts))
    for k, P in enumerate(groups):
        a = theta + k * math.pi / 2
        proj = P @ np.array([math.cos(a), math.sin(a)])
        d.append(float(proj.mean()))
        resid[assign == k] = proj - proj.mean()
    n1 = np.array([-n0[1], n0[0]])
    center = (d[0] - d[2]) / 2 * n0 + (d[1] - d[3]) / 2 * n1
    half = np.array([(d[0] + d[2]) / 2, (d[1] + d[3]) / 2])
    return _Rectangle(theta, center, half), resid[assign >= 0]


def _fill_ratio(q: np.ndarray, labels: np.ndarray, n_on: int, rect: _Rectangle, step: float,
                min_fill_ratio: float, who: str) -> float:
    """Fraction of the known samples inside the rectangle (shrunk by max(0.5 mm, 3 ``step``))
    that are on the top face; refuses a fill below ``min_fill_ratio`` or more than
    ``1 − min_fill_ratio`` of the ``n_on`` top points outside the (grown) rectangle."""
    uv = rect.uv(q)
    shrink = max(5e-4, 3 * step)
    inside = np.all(np.abs(uv) <= rect.half - shrink, axis=1) & (labels >= 0)
    outside = np.any(np.abs(uv) >= rect.half + shrink, axis=1) & (labels == 1)
    n_inside = int(np.count_nonzero(inside))
    fill = float(np.mean(labels[inside] == 1)) if n_inside else 0.0
    spill = float(np.count_nonzero(outside)) / max(n_on, 1)
    if fill < min_fill_ratio or spill > 1 - min_fill_ratio:
        raise InputError(f"{who}: points do not form a rectangle (fill ratio {fill:.3f}, "
                         f"{spill:.1%} of the top points outside the fitted rectangle)")
    return fill


def _toward_nominal(rect: _Rectangle, assign: np.ndarray, yaw_nom: float
                    ) -> tuple[float, tuple[float, float], tuple[int, int, int, int]]:
    """Resolve the rectangle's 90°/180° symmetry toward ``yaw_nom`` [rad]: (yaw [rad],
    (length, width) [m], transitions on the brick-frame edges +x, +y, −x, −y)."""
    best = min(range(4), key=lambda j: abs(wrap_angle(rect.theta + j * math.pi / 2 - yaw_nom)))
    yaw = wrap_angle(rect.theta + best * math.pi / 2)
    full = 2 * rect.half
    length_width = (full[0], full[1]) if best % 2 == 0 else (full[1], full[0])
    # Brick-frame edge k is rectangle edge k + best.
    counts = tuple(int(np.count_nonzero(assign == (k + best) % 4)) for k in range(4))
    return yaw, length_width, counts


def _check_size(size: np.ndarray, size_nom: np.ndarray, tolerance: float, who: str) -> None:
    """Refuse a measured size (3,) [m] off the nominal by more than ``tolerance`` relative."""
    if np.all(np.abs(size - size_nom) / size_nom <= tolerance):
        return
    (length, width, height), nom = size * 1e3, size_nom * 1e3
    raise InputError(f"{who}: measured {length:.1f} × {width:.1f} × {height:.1f} mm does not "
                     f"match the nominal {nom[0]:.1f} × {nom[1]:.1f} × {nom[2]:.1f} mm "
                     f"within {tolerance:.0%}")


def _plane_rms(xy: np.ndarray, z: np.ndarray) -> float:
    """RMS residual [m] of the least-squares plane ``z = a x + b y + c`` through the points."""
    A = np.c_[xy, np.ones(len(xy))]
    coef, *_ = np.linalg.lstsq(A, z, rcond=None)
    return float(np.sqrt(np.mean((z - A @ coef) ** 2)))


def _component_near(xy: np.ndarray, p_near: np.ndarray, cell: float) -> np.ndarray:
    """(m,) bool: the points of the grid-connected region (cell [m]) nearest to ``p_near``."""
    lo = xy.min(axis=0)
    ij = np.floor((xy - lo) / cell).astype(int)
    shape = ij.max(axis=0) + 1
    if int(np.prod(shape)) > 4_000_000:
        return np.ones(len(xy), dtype=bool)
    grid = np.zeros(shape, dtype=bool)
    grid[ij[:, 0], ij[:, 1]] = True
    grid = ndimage.binary_dilation(grid, structure=np.ones((3, 3), bool))
    lab, n = ndimage.label(grid, structure=np.ones((3, 3), bool))
    pt_lab = lab[ij[:, 0], ij[:, 1]]
    if n <= 1:
        return np.ones(len(xy), dtype=bool)
    best, best_d = 1, math.inf
    for k in range(1, n + 1):
        sel = pt_lab == k
        d = float(np.min(np.linalg.norm(xy[sel] - p_near, axis=1)))
        if d < best_d:
            best, best_d = k, d
    return pt_lab == best


def _pass_gap(scan: ScanData) -> float:
    """Typical distance between neighbouring passes [m] (cell size for region labelling): the
    median spacing of the pass starts across the longest pass; 10 mm for a single pass."""
    k = scan.pass_index
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    if len(starts) < 2:
        return 0.01
    p = scan.p_WS[:, :2]
    ends = np.r_[starts[1:] - 1, len(k) - 1]
    dirs = p[ends] - p[starts]
    L = np.linalg.norm(dirs, axis=1)
    i = int(np.argmax(L))
    if L[i] <= 0:
        return 0.01
    nrm = np.array([-dirs[i, 1], dirs[i, 0]]) / L[i]
    off = np.sort(p[starts] @ nrm)
    dif = np.diff(off)
    dif = dif[dif > 1e-6]
    return float(np.median(dif)) if len(dif) else 0.01


def _drop_short_runs(labels: np.ndarray, pass_index: np.ndarray, min_run: int) -> np.ndarray:
    """Known labels in runs shorter than ``min_run`` (along a pass) become unknown (−1)."""
    out = labels.copy()
    known = np.flatnonzero(labels >= 0)
    if len(known) == 0:
        return out
    lab = labels[known]
    kp = pass_index[known]
    brk = np.r_[True, (lab[1:] != lab[:-1]) | (kp[1:] != kp[:-1])]
    run_id = np.cumsum(brk) - 1
    run_len = np.bincount(run_id)
    short = run_len[run_id] < min_run
    out[known[short]] = -1
    return out


def _median_step(q: np.ndarray, pass_index: np.ndarray) -> float:
    """Median distance [m] between successive points ``q`` (n, 2) of one pass; 0.1 mm if none."""
    same = pass_index[1:] == pass_index[:-1]
    st = np.linalg.norm(np.diff(q, axis=0), axis=1)[same]
    st = st[np.isfinite(st)]
    return float(np.median(st)) if len(st) else 1e-4


def _inside_hull(points: np.ndarray, cloud: np.ndarray) -> bool:
    """True iff all ``points`` (k, 2) lie in the convex hull of ``cloud`` (m, 2) (1e-9 slack)."""
    try:
        hull = ConvexHull(cloud)
    except (QhullError, ValueError):  # degenerate (collinear or empty) cloud: nothing inside
        return False
    A, b = hull.equations[:, :2], hull.equations[:, 2]
    return bool(np.all(points @ A.T + b <= 1e-9))
