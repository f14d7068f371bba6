"""1D laser scans of bricks and course tops: rasters, simulated or recorded scans, estimates.

Frames: W world (+z up), T tool centre point (TCP), S laser sensor (origin at the beam's emission
point, +z along the beam), O brick (origin at the centre of the **top** face, +z up, +x along the
length). Units: metres [m], radians [rad], seconds [s] everywhere in the code.

The laser measures one distance along S's +z per sample. A scan is a set of straight passes of the
sensor; samples are taken at ``rate_hz`` while the sensor moves at ``scan_speed``, so successive
samples along a pass are ``ds = scan_speed / rate_hz`` apart (0.1 mm at the defaults) and passes
are ``pass_spacing`` apart (10 mm). Each sample gives a world point
``p_W = p_WS + distance · z_S`` (``z_S`` the beam direction in W).

Brick estimate (:func:`estimate_brick`): samples are labelled top face / off the top by height;
the edges are located at the *transitions* along each pass (midway between the last sample on the
top face and the first sample off it, both intersected with the top plane), not by a
minimum-area rectangle of the top points (which lies inside the true rectangle by up to one sample
and one pass spacing and wraps noise and outliers). A minimum-area rectangle
(:func:`trimesh.bounds.oriented_bounds_2D`) of the top points only gives the initial orientation
that assigns transitions to the four edges; one common direction is then fitted to all four edges
(total least squares) and each edge's offset is the mean of its transitions. The default brick
raster (:func:`brick_scan_raster`) runs its passes at 45° to the brick's nominal axes, so every
pass crosses two edges and all four edges are crossed by many passes at a steep angle.

Accuracy at zero noise (the bound the sampling sets; asserted in ``tests/test_perception.py``):
every transition lies within ``e = ds / 2`` of its edge (along the pass, hence also perpendicular
to the edge). Over an edge whose transitions span ``D``, the least-squares direction is off by at
most ``3 e / D`` (evenly spaced points, worst-case signs); with ``D ≥ width − 2 (h + c)``
(``h = pass_spacing / sin 40°`` the transition spacing along an edge for a brick within ±5° of
nominal, ``c`` the corner exclusion) that is ≤ 1.8 mrad (0.105°) for a 240 × 115 mm brick. Each
edge offset is then within ``e + (h / 2 + c) · δψ`` and the centre (per axis) within the same,
the length and width within twice that: translation ≤ 0.1 mm, size ≤ 0.13 mm, yaw ≤ 0.105°.
Range noise moves points along the (vertical) beam only, so it leaves the in-plane estimate
unchanged and only enters the height (σ / √n).

Recorded scan CSV (:meth:`ScanData.from_csv` / :meth:`ScanData.to_csv`): one header row, then one
row per laser sample with the columns (any order, extra columns ignored)

====================  =====================================================================
``t``                 sample time [s], non-decreasing
``x, y, z``           TCP position ``p_WT`` [m]
``qw, qx, qy, qz``    TCP orientation ``R_WT`` as a unit quaternion, scalar (w) first
``distance``          measured beam distance [m]; empty or ``nan`` for no return
====================  =====================================================================

The sensor pose is ``X_WS = X_WT · X_TS`` with the calibrated ``X_TS`` of the cell's laser.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import trimesh
from pydrake.math import RigidTransform
from scipy import ndimage
from scipy.spatial import ConvexHull

from drake_masonry.sensing.scan import ScanData
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import wrap_angle, yaw_of, yaw_transform
from drake_masonry.spec.wall import brick_size3


# --------------------------------------------------------------------------------------------
# Brick estimate
# --------------------------------------------------------------------------------------------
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
    yaw_nom = yaw_of(nominal_X_WO.rotation())
    p_WOnom = nominal_X_WO.translation()
    beams = scan.beam_W
    p_WS = scan.p_WS
    valid = np.isfinite(scan.distance) & np.all(np.isfinite(scan.p_W), axis=1)
    if not np.any(valid):
        raise InputError(f"{who}: no laser returns")
    if np.any(beams[valid, 2] > -0.5):
        raise InputError(f"{who}: the beam must point down (more than 60° from vertical seen)")
    z = scan.p_W[:, 2]
    if platform_z is None:
        # Platform: the lowest cluster of returns; split at mid nominal height above its median.
        z_low = np.percentile(z[valid], 5)
        low = valid & (z < z_low + 0.5 * size_nom[2])
        platform_z = float(np.median(z[low]))
    z_thr_abs = platform_z + 0.5 * size_nom[2]
    cand = valid & (z > z_thr_abs)
    if np.count_nonzero(cand) < min_points:
        raise InputError(f"{who}: only {np.count_nonzero(cand)} points on the top face, "
                         f"need ≥ {min_points}")

    # Pick the connected top-face region nearest to the nominal brick (neighbours ignored).
    comp = _component_near(scan.p_W[cand, :2], p_WOnom[:2], cell=max(_pass_gap(scan), 1e-3))
    top_idx = np.flatnonzero(cand)[comp]
    z_top0 = float(np.median(z[top_idx]))
    mad = float(np.median(np.abs(z[top_idx] - z_top0)))
    z_tol = max(6 * 1.4826 * mad, 5e-4)
    labels = np.full(len(scan), -1, dtype=int)  # -1 unknown, 0 off the top, 1 on the top
    labels[valid & (z <= z_thr_abs)] = 0
    labels[cand] = 0  # other raised objects (neighbouring bricks) count as "off this brick"
    on = top_idx[np.abs(z[top_idx] - z_top0) <= z_tol]
    labels[on] = 1
    # Above the top face: debris or outliers (unknown). Below it (a side face, a chamfer) the
    # beam crossed the top plane outside the top face: off.
    labels[top_idx[z[top_idx] - z_top0 > z_tol]] = -1
    if len(on) < min_points:
        raise InputError(f"{who}: only {len(on)} points on the top face, need ≥ {min_points}")
    z_top = float(np.mean(z[on]))

    # Every sample's beam intersected with the top plane (edges are located in that plane).
    tb = (z_top - p_WS[:, 2]) / beams[:, 2]
    q = p_WS[:, :2] + tb[:, None] * beams[:, :2]
    labels = _drop_short_runs(labels, scan.pass_index, min_run=3)
    step = _median_step(q, scan.pass_index)
    gap_max = 3 * step if max_edge_gap is None else max_edge_gap

    # Partly outside: a pass begins/ends on the top face, or the brick reaches the scan's hull.
    known = np.flatnonzero(labels >= 0)
    kp = scan.pass_index[known]
    first = known[np.r_[True, kp[1:] != kp[:-1]]]
    last = known[np.r_[kp[1:] != kp[:-1], True]]
    if np.any(labels[first] == 1) or np.any(labels[last] == 1):
        raise InputError(f"{who}: brick partly outside the scan (a pass starts or ends on its top "
                         "face); widen the scan margin or check the pickup pose")

    # Transitions along each pass: midway between the last sample on and the first off the top.
    ka, kb = known[:-1], known[1:]
    same = scan.pass_index[ka] == scan.pass_index[kb]
    change = same & (labels[ka] != labels[kb])
    gap = np.linalg.norm(q[kb] - q[ka], axis=1)
    change &= gap <= gap_max
    edge_pts = 0.5 * (q[ka[change]] + q[kb[change]])

    # Initial rectangle: minimum-area rectangle of the top points (orientation and edges).
    T2, ext = trimesh.bounds.oriented_bounds_2D(q[on])
    T_inv = np.linalg.inv(T2)
    theta = math.atan2(T_inv[1, 0], T_inv[0, 0])
    center = T_inv[:2, 2].copy()
    half = np.asarray(ext, dtype=float) / 2
    tol = max(2e-3, 20 * step)
    fit = None
    for _ in range(3):
        assign = _assign_edges(edge_pts, theta, center, half, tol, corner_exclusion)
        counts = [int(np.count_nonzero(assign == k)) for k in range(4)]
        if min(counts) < min_edge_points:
            k_bad = int(np.argmin(counts))
            edge_len = 2 * (half[1] if k_bad % 2 == 0 else half[0])
            which = "an end (short edge)" if edge_len <= 2 * min(half) else "a long edge"
            raise InputError(f"{who}: only {counts[k_bad]} scan passes cross {which}, "
                             f"need ≥ {min_edge_points}; the passes must cross all four edges "
                             "(use an angled raster) or the points do not form a rectangle")
        fit = _fit_rectangle(edge_pts, assign, theta)
        theta, center, half, resid = fit
        tol = max(5e-4, 5 * step, 5 * float(np.sqrt(np.mean(resid ** 2))))
    theta, center, half, resid = fit
    used = assign >= 0
    edge_rms = float(np.sqrt(np.mean(resid ** 2)))
    if edge_rms > max_edge_residual:
        raise InputError(f"{who}: points do not form a rectangle (edge residual "
                         f"{edge_rms * 1e3:.2f} mm > {max_edge_residual * 1e3:.2f} mm)")

    # Fill check: inside the rectangle nearly every sample is on the top, outside none is.
    c, s_ = math.cos(theta), math.sin(theta)
    R2 = np.array([[c, -s_], [s_, c]])
    uv = (q - center) @ R2
    shrink = max(5e-4, 3 * step)
    inside = np.all(np.abs(uv) <= half - shrink, axis=1) & (labels >= 0)
    outside = np.any(np.abs(uv) >= half + shrink, axis=1) & (labels == 1)
    n_inside = int(np.count_nonzero(inside))
    fill = float(np.mean(labels[inside] == 1)) if n_inside else 0.0
    spill = float(np.count_nonzero(outside)) / max(len(on), 1)
    if fill < min_fill_ratio or spill > 1 - min_fill_ratio:
        raise InputError(f"{who}: points do not form a rectangle (fill ratio {fill:.3f}, "
                         f"{spill:.1%} of the top points outside the fitted rectangle)")
    corners = center + (np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]]) * half) @ R2.T
    scanned = q[labels >= 0]
    if not _inside_hull(corners, scanned):
        raise InputError(f"{who}: brick partly outside the scan (a corner lies outside the scanned "
                         "area); widen the scan margin or check the pickup pose")

    # Resolve the 90°/180° symmetry toward the nominal yaw.
    best = min(range(4), key=lambda j: abs(wrap_angle(theta + j * math.pi / 2 - yaw_nom)))
    yaw = wrap_angle(theta + best * math.pi / 2)
    length, width = (2 * half[0], 2 * half[1]) if best % 2 == 0 else (2 * half[1], 2 * half[0])
    order = [(k + best) % 4 for k in range(4)]  # brick-frame edge k is rectangle edge k + best
    counts = [int(np.count_nonzero(assign == order[k])) for k in range(4)]
    height = z_top - platform_z
    size = np.array([length, width, height])
    dev = np.abs(size - size_nom) / size_nom
    if np.any(dev > size_tolerance):
        raise InputError(f"{who}: measured {length * 1e3:.1f} × {width * 1e3:.1f} × "
                         f"{height * 1e3:.1f} mm does not match the nominal "
                         f"{size_nom[0] * 1e3:.1f} × {size_nom[1] * 1e3:.1f} × "
                         f"{size_nom[2] * 1e3:.1f} mm within {size_tolerance:.0%}")

    A = np.c_[q[on], np.ones(len(on))]
    coef, *_ = np.linalg.lstsq(A, z[on], rcond=None)
    plane_rms = float(np.sqrt(np.mean((z[on] - A @ coef) ** 2)))
    X_WO = yaw_transform(yaw, [center[0], center[1], z_top])
    return BrickEstimate(X_WO=X_WO, size=size, n_points=int(len(on)), residual_rms=plane_rms,
                         edge_residual=edge_rms, n_edge_points=tuple(counts), fill_ratio=fill,
                         platform_z=float(platform_z), edge_points_W=edge_pts[used], label=label)


def _assign_edges(pts: np.ndarray, theta: float, center: np.ndarray, half: np.ndarray,
                  tol: float, corner: float) -> np.ndarray:
    """(m,) int edge of each transition (0 +u, 1 +v, 2 −u, 3 −v of the rectangle) or −1."""
    c, s = math.cos(theta), math.sin(theta)
    uv = (pts - center) @ np.array([[c, -s], [s, c]])
    d = np.stack([np.abs(uv[:, 0] - half[0]), np.abs(uv[:, 1] - half[1]),
                  np.abs(uv[:, 0] + half[0]), np.abs(uv[:, 1] + half[1])], axis=1)
    k = np.argmin(d, axis=1)
    along = np.where(k % 2 == 0, np.abs(uv[:, 1]), np.abs(uv[:, 0]))
    along_half = np.where(k % 2 == 0, half[1], half[0])
    ok = (d[np.arange(len(k)), k] <= tol) & (along <= along_half - corner)
    return np.where(ok, k, -1)


def _fit_rectangle(pts: np.ndarray, assign: np.ndarray, theta0: float):
    """Common-direction fit of 4 edges: (theta, center (2,), half (2,), residuals (m_used,))."""
    Q, groups = [], []
    for k in range(4):
        P = pts[assign == k]
        a = -k * math.pi / 2
        Rk = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
        Pp = P @ Rk.T  # p' = R(−kπ/2) p, so n_k·p = n_0·p'
        Q.append(Pp - Pp.mean(axis=0))
        groups.append(P)
    Qa = np.concatenate(Q)
    w, V = np.linalg.eigh(Qa.T @ Qa)
    n0 = V[:, 0]
    if n0 @ np.array([math.cos(theta0), math.sin(theta0)]) < 0:
        n0 = -n0
    theta = math.atan2(n0[1], n0[0])
    d = []
    resid = []
    for k, P in enumerate(groups):
        a = theta + k * math.pi / 2
        nk = np.array([math.cos(a), math.sin(a)])
        proj = P @ nk
        d.append(float(proj.mean()))
        resid.append(proj - proj.mean())
    n1 = np.array([-n0[1], n0[0]])
    cu, cv = (d[0] - d[2]) / 2, (d[1] - d[3]) / 2
    half = np.array([(d[0] + d[2]) / 2, (d[1] + d[3]) / 2])
    center = cu * n0 + cv * n1
    # Residuals in the order of the used points.
    r = np.empty(int(np.count_nonzero(assign >= 0)))
    used_order = np.flatnonzero(assign >= 0)
    pos = {i: j for j, i in enumerate(used_order)}
    for k in range(4):
        idx = np.flatnonzero(assign == k)
        r[[pos[i] for i in idx]] = resid[k]
    return theta, center, half, r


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
    """Typical distance between neighbouring passes [m] (cell size for region labelling)."""
    k = scan.pass_index
    starts = np.flatnonzero(np.r_[True, k[1:] != k[:-1]])
    if len(starts) < 2:
        return 0.01
    p = scan.p_WS[:, :2]
    # Pass direction from the first pass, spacing = perpendicular offset of pass starts.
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
    same = pass_index[1:] == pass_index[:-1]
    st = np.linalg.norm(np.diff(q, axis=0), axis=1)[same]
    st = st[np.isfinite(st)]
    return float(np.median(st)) if len(st) else 1e-4


def _inside_hull(points: np.ndarray, cloud: np.ndarray) -> bool:
    try:
        hull = ConvexHull(cloud)
    except Exception:  # noqa: BLE001 - degenerate (collinear) cloud: nothing is inside
        return False
    A, b = hull.equations[:, :2], hull.equations[:, 2]
    return bool(np.all(points @ A.T + b <= 1e-9))






