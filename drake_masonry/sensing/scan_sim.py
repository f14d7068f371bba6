"""Simulated laser scans: ray casting of brick meshes with the sensor's noise.

Frames: W world, S laser sensor, O brick. Units: m, s.
"""

from __future__ import annotations

import math

import numpy as np
import trimesh
from pydrake.math import RigidTransform
from scipy.spatial.transform import Rotation, Slerp

from drake_masonry.sensing.scan import ScanData
from drake_masonry.spec.cell import LaserSpec
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.wall import brick_size3


def brick_mesh(X_WO: RigidTransform, size) -> trimesh.Trimesh:
    """Box mesh of a brick: ``size`` (3,) [length, width, height] [m] at ``X_WO`` (top centre)."""
    s = brick_size3(size, "brick mesh")
    X_WBox = X_WO @ RigidTransform([0.0, 0.0, -s[2] / 2])
    return trimesh.creation.box(extents=s, transform=X_WBox.GetAsMatrix4())


def simulate_scan(passes_X_WS, meshes, laser: LaserSpec, rng: np.random.Generator,
                  X_TS: RigidTransform | None = None) -> ScanData:
    """Simulate the laser along straight passes against the true geometry.

    Along each pass the sensor is sampled every ``ds = scan_speed / rate_hz`` from its start
    (position interpolated linearly, orientation by slerp); the beam is the ray from the sensor
    origin along +z_S, and its first hit on ``meshes`` gives the true distance. Distances outside
    [range_min, range_max] and dropouts (probability ``dropout_prob``) are NaN; the others get
    Gaussian noise of σ = ``noise_sigma``. Between passes the sensor moves straight at
    ``scan_speed`` without sampling (that time is in ``t``).

    Args:
      passes_X_WS: list of ``(X_WS_start, X_WS_end)``.
      meshes: a ``trimesh.Trimesh`` (e.g. ``trimesh.util.concatenate`` of boxes; reuse it across
        scans to keep its ray-casting acceleration structure) or a list of them.
      laser: sensor and scan settings.
      rng: the only source of randomness (noise and dropouts).
      X_TS: sensor on tool; default ``laser.X_TS``. Used to fill ``ScanData.X_WT``.

    Returns:
      ScanData with one sample per beam.
    """
    mesh = _one_mesh(meshes)
    if X_TS is None:
        X_TS = laser.X_TS.to_rigid_transform()
    t, X_WS, pass_index = _sample_passes(passes_X_WS, laser.sample_spacing, laser.scan_speed)
    origins, beams = X_WS[:, :3, 3], X_WS[:, :3, 2]
    n = len(t)
    locations, index_ray, _ = mesh.ray.intersects_location(origins, beams, multiple_hits=False)
    true_d = np.full(n, np.nan)
    true_d[index_ray] = np.einsum("ij,ij->i", locations - origins[index_ray], beams[index_ray])
    noise = rng.normal(0.0, laser.noise_sigma, n) if laser.noise_sigma > 0 else np.zeros(n)
    drop = rng.random(n) < laser.dropout_prob if laser.dropout_prob > 0 else np.zeros(n, bool)
    ok = np.isfinite(true_d) & (true_d >= laser.range_min) & (true_d <= laser.range_max) & ~drop
    distance = np.where(ok, true_d + noise, np.nan)
    p_W = origins + distance[:, None] * beams
    X_WT = X_WS @ X_TS.inverse().GetAsMatrix4()
    return ScanData(t=t, X_WS=X_WS, distance=distance, p_W=p_W, pass_index=pass_index, X_WT=X_WT)


def _one_mesh(meshes) -> trimesh.Trimesh:
    """``meshes`` itself if one mesh, else the concatenation of the list."""
    if isinstance(meshes, trimesh.Trimesh):
        return meshes
    meshes = list(meshes)
    if not meshes:
        raise InputError("simulate scan: no geometry to scan")
    return meshes[0] if len(meshes) == 1 else trimesh.util.concatenate(meshes)


def _sample_passes(passes_X_WS, ds: float, v: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Sensor poses every ``ds`` [m] along each pass at speed ``v`` [m/s]: (t (n,) [s],
    X_WS (n, 4, 4), pass index (n,) int); the straight moves between passes take time too."""
    t_list, X_list, k_list = [], [], []
    t0 = 0.0
    prev_end = None
    for k, (X_a, X_b) in enumerate(passes_X_WS):
        p_a, p_b = X_a.translation(), X_b.translation()
        if prev_end is not None:
            t0 += float(np.linalg.norm(p_a - prev_end)) / v
        length = float(np.linalg.norm(p_b - p_a))
        n = int(math.floor(length / ds + 1e-9)) + 1
        s = np.arange(n) * ds
        f = s / length if length > 0 else np.zeros(n)
        X = np.tile(np.eye(4), (n, 1, 1))
        X[:, :3, 3] = p_a + f[:, None] * (p_b - p_a)
        X[:, :3, :3] = _slerp(X_a.rotation().matrix(), X_b.rotation().matrix(), f)
        t_list.append(t0 + s / v)
        X_list.append(X)
        k_list.append(np.full(n, k, dtype=int))
        t0 += length / v
        prev_end = p_b
    if not X_list:
        raise InputError("simulate scan: no passes")
    return np.concatenate(t_list), np.concatenate(X_list), np.concatenate(k_list)


def _slerp(R_a: np.ndarray, R_b: np.ndarray, f: np.ndarray) -> np.ndarray:
    """(n, 3, 3) rotations at fractions ``f`` (n,) of the way from ``R_a`` to ``R_b``."""
    if np.allclose(R_a, R_b, atol=1e-12):
        return np.broadcast_to(R_a, (len(f), 3, 3))
    return Slerp([0.0, 1.0], Rotation.from_matrix(np.stack([R_a, R_b])))(f).as_matrix()
