"""Incremental re-checking: a motion certified once is re-certified against the bricks that
changed since, not against the whole wall.

Frames: W world. Units: metres.

**Why a verdict can be reused.** :meth:`~drake_masonry.scene.sweep.PathChecker.check_polyline`
is deterministic: its samples, and so its verdict, minimum clearance, pair and sample count,
are a function of the path, the required clearance, the ignored pairs, the held brick and the
answers of the signed-distance queries at its samples — every pair within ``far`` of the
robot. The only part of a scene that changes between the motions of a build is its set of
free bricks (placed bricks and the pickup brick, each with pose and size; the held brick's
size is part of the key). If every brick that was added, removed or moved since a check keeps
more than ``far`` from every robot geometry at every sample of that check, each query returns
exactly the pairs it returned then, so running the check again would take the same samples
and return the same result, guarantee included (module docstring of
:mod:`~drake_masonry.scene.sweep`). The stored result is then returned as it is.

**The test.** At every sample the axis-aligned bounding box in W of each robot collision
geometry is recorded (:meth:`~drake_masonry.scene.bound.SweepBound.geometry_aabbs`; it
contains the geometry). A changed brick's box (its own axis-aligned bound in W) grown by
``far`` + 1 µm that overlaps none of those boxes is farther than ``far`` from the robot at
every sample (the distance between two sets is at least the gap between boxes containing
them). Any overlap, or a key not seen before, means a full check.
"""

from __future__ import annotations

import operator
from dataclasses import dataclass

import numpy as np

from drake_masonry.plan import CheckResult

_TOP_FACE_BOX = np.array([[sx, sy, sz] for sx in (-0.5, 0.5) for sy in (-0.5, 0.5)
                          for sz in (-1.0, 0.0)])  # box corners / size, brick frame O (top face)


def brick_aabbs(bricks) -> np.ndarray:
    """``(m, 2, 3)`` [m] lower and upper corners in W of the boxes of ``bricks``, an iterable of
    ``(id, X_WO as the bytes of a (3, 4) float array, size (3,) [m])`` (O: the top-face
    centre; :meth:`~drake_masonry.scene.diagram.Scene.present_bricks`). Each item's box is
    computed once and kept (:data:`_AABBS`): the queries of a build ask for the same bricks
    again and again, a wall of a thousand bricks at every change of its as-built state."""
    bricks = list(bricks)
    if not bricks:
        return np.empty((0, 2, 3))
    cache = _AABBS
    try:
        missing = [b for b in bricks if b not in cache]
    except TypeError:  # an item holding an array (unhashable): computed, not kept
        return _compute_aabbs(bricks)
    if missing:
        if len(cache) + len(missing) > _AABBS_MAX:
            cache.clear()
        cache.update(zip(missing, _compute_aabbs(missing), strict=True))
    return np.array([cache[b] for b in bricks])


#: item -> its box (2, 3) [m] (:func:`brick_aabbs`); cleared when it would exceed _AABBS_MAX
_AABBS: dict = {}
_AABBS_MAX = 200_000


def _compute_aabbs(bricks: list) -> np.ndarray:
    """The boxes of :func:`brick_aabbs`, computed."""
    X = np.frombuffer(b"".join(pose for _, pose, _ in bricks)).reshape(-1, 3, 4)
    local = _TOP_FACE_BOX[None] * np.array([size for _, _, size in bricks])[:, None, :]
    p_W = np.einsum("mij,mkj->mki", X[:, :, :3], local) + X[:, None, :, 3]  # (m, 8, 3)
    return np.stack([p_W.min(axis=1), p_W.max(axis=1)], axis=1)


def grown_items(placed: list, last: tuple, item_of) -> tuple[list, frozenset]:
    """``(placed, items)``: the items ``item_of(b)`` of the bricks ``placed`` as a frozenset,
    built from ``last`` (the ``(placed, items)`` of an earlier call) when ``placed`` extends
    that list with the same objects — a build only adds bricks, so each new as-built state
    costs a set copy (C) and one item per new brick instead of one per brick."""
    was, items = last
    if len(was) > len(placed) or not all(map(operator.is_, was, placed)):
        was, items = [], frozenset()
    return list(placed), items.union(map(item_of, placed[len(was):]))


def near_mask(boxes: np.ndarray, robot_boxes: np.ndarray, gap: float) -> np.ndarray:
    """``(m,)`` bool: box ``i`` of ``boxes`` (m, 2, 3) grown by ``gap`` [m] overlaps some box of
    ``robot_boxes`` (g, 2, 3) [m]."""
    lo, hi = robot_boxes[:, 0], robot_boxes[:, 1]
    # first against the box around all of them, then each candidate against each box
    out = ((boxes[:, 1] + gap >= lo.min(axis=0)) & (boxes[:, 0] - gap <= hi.max(axis=0))).all(1)
    if not out.any():
        return out
    lo_c, hi_c = boxes[out, 0] - gap, boxes[out, 1] + gap
    overlap = np.ones((len(lo_c), len(lo)), bool)  # (candidates, g), one axis at a time
    for k in range(3):
        overlap &= (lo[:, k] <= hi_c[:, k, None]) & (hi[:, k] >= lo_c[:, k, None])
    out[out] = overlap.any(axis=1)
    return out


def any_near(boxes: np.ndarray, sample_boxes: np.ndarray, gap: float) -> bool:
    """True if some box of ``boxes`` (m, 2, 3) grown by ``gap`` [m] overlaps some box of
    ``sample_boxes`` (..., 2, 3) [m]."""
    if len(boxes) == 0 or sample_boxes.size == 0:
        return False
    return bool(near_mask(boxes, sample_boxes.reshape(-1, 2, 3), gap).any())


@dataclass
class _Entry:
    bricks: frozenset  # the free bricks at the time of the check (Scene.present_bricks)
    result: CheckResult
    boxes: object  # (n_samples, n_geometries, 2, 3) [m], or a callable that computes them

    def sample_boxes(self) -> np.ndarray:
        """The boxes at the samples (computed on the first call when stored as a callable)."""
        if callable(self.boxes):
            self.boxes = self.boxes()
        return self.boxes


class RecheckCache:
    """Certified check results keyed by the motion, reused while the bricks that changed
    since keep farther than ``far`` [m] from every sample (module docstring)."""

    def __init__(self, far: float):
        self.gap = far + 1e-6
        self._entries: dict = {}
        self.n_reused = 0

    def lookup(self, key, bricks: frozenset) -> CheckResult | None:
        """The stored result for ``key`` if still valid with the free bricks ``bricks`` now
        (:meth:`~drake_masonry.scene.diagram.Scene.present_bricks`); the entry then stands for
        the current bricks."""
        entry = self._entries.get(key)
        if entry is None:
            return None
        changed = entry.bricks ^ bricks if entry.bricks is not bricks else None
        if changed and any_near(brick_aabbs(changed), entry.sample_boxes(), self.gap):
            return None
        entry.bricks = bricks
        self.n_reused += 1
        return entry.result

    def store(self, key, bricks: frozenset, result: CheckResult, sample_boxes) -> None:
        """Keep ``result`` of the check ``key`` made with the free bricks ``bricks``, with the
        robot's geometry boxes at its samples ``sample_boxes`` (n_samples, n_geometries, 2, 3)
        [m] — or a callable that computes them, called only if a lookup finds a brick changed
        (most entries never need them)."""
        self._entries[key] = _Entry(bricks, result, sample_boxes)
