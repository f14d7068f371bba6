"""Contact of a placed brick with its compliant bed: hard contact, gripper slip, resting tilt.

Frames: W world (+z up); plan coordinates are W's (x, y). Units: metres [m], newtons [N].

The model of one release (:class:`~drake_masonry.tolerance.physics.Execution` applies it):

* **Bed.** The adhesive is applied ``t`` thick on every support under the brick; fresh
  thin-bed mortar yields under the brick, so pressing it from ``t`` down to ``t_min`` takes a
  negligible force (assumed; see ``docs/tolerance.md``). ``t_min`` is hard: the bed squeezes
  no further.
* **Push.** The gripper holds the brick flat and the robot goes to the commanded pose. If the
  commanded bottom lies ``δ`` below the hard surface ``max(z_support) + t_min`` (a brick
  commanded low on a taller support), the contact force rises until either the grip slips
  (``F_slip = 2 μ F_grip``, two pads) or the robot's force limit trips a protective stop,
  whichever is lower. A slip leaves the brick on the hard surface, ``δ`` higher than
  commanded; a slip beyond ``max_slip`` or a protective stop is a collision.
* **Rest.** After the release the brick rests on the highest support points: the bottom
  plane is the lowest one above every bed point (the squeezed bed where the brick pressed it,
  the free bed surface ``z_support + t`` elsewhere) at the brick's centre (its centre of
  mass in plan). That plane is the upper convex envelope of the lifted points over the centre;
  a brick over two supports of different height tilts onto the lower one when the bed there
  does not reach its bottom.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

#: Barycentric round-off allowed when testing whether a triangle contains the centre.
_BARY_TOL = 1e-9

#: Envelope heights [m] closer than this count as equal (ties choose the flattest plane).
_TIE = 1e-12


@lru_cache(maxsize=64)
def _triples(m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Index arrays (i, j, k) of every triple of ``m`` points."""
    t = np.array(list(itertools.combinations(range(m), 3)), dtype=int).reshape(-1, 3)
    return t[:, 0].copy(), t[:, 1].copy(), t[:, 2].copy()


@dataclass(frozen=True)
class RestPlane:
    """The bottom plane of a resting brick: ``z = z0 + gx·(x − cx) + gy·(y − cy)`` [m].

    Attributes:
      z0: bottom height [m] under the brick centre ``(cx, cy)``.
      gx, gy: slopes (dimensionless; tan of the tilt about y and −x).
    """

    z0: float
    gx: float = 0.0
    gy: float = 0.0

    @property
    def tilt(self) -> float:
        """Tilt of the brick from the horizontal [rad]."""
        return math.atan(math.hypot(self.gx, self.gy))


def rest_plane(p_rel: np.ndarray, z: np.ndarray) -> RestPlane | None:
    """The lowest plane at the origin that lies on or above every point (the upper envelope).

    Args:
      p_rel: (m, 2) plan points relative to the brick centre [m].
      z: (m,) their heights [m].

    Returns None if the centre lies outside the points' convex hull (the brick would topple).
    Among planes of equal height at the centre (a brick on a ridge) the flattest is chosen.
    """
    i, j, k = _triples(len(z))
    x, y = p_rel[:, 0], p_rel[:, 1]
    ax, ay, za = x[i], y[i], z[i]
    e1x, e1y, e2x, e2y = x[j] - ax, y[j] - ay, x[k] - ax, y[k] - ay
    dz1, dz2 = z[j] - za, z[k] - za
    det = e1x * e2y - e1y * e2x
    good = np.abs(det) > 1e-14
    det[~good] = 1.0
    l1 = (ay * e2x - ax * e2y) / det
    l2 = (ax * e1y - ay * e1x) / det
    inside = good & (l1 >= -_BARY_TOL) & (l2 >= -_BARY_TOL) & (l1 + l2 <= 1.0 + _BARY_TOL)
    if not inside.any():
        return None
    val = np.where(inside, za + l1 * dz1 + l2 * dz2, -np.inf)
    top = np.flatnonzero(val >= val.max() - _TIE)
    d = det[top]
    gx = (dz1[top] * e2y[top] - dz2[top] * e1y[top]) / d
    gy = (dz2[top] * e1x[top] - dz1[top] * e2x[top]) / d
    z0 = val[top]
    if len(top) == 1:
        return RestPlane(float(z0[0]), float(gx[0]), float(gy[0]))
    # ties (the centre on an edge of the envelope) include planes through that edge which cut
    # below other points: keep those on or above every point, then the flattest
    above = np.all(z0[:, None] + gx[:, None] * p_rel[:, 0] + gy[:, None] * p_rel[:, 1]
                   >= z[None, :] - 1e-9, axis=1)
    k = int(np.argmin(np.where(above, gx * gx + gy * gy, np.inf)))
    return RestPlane(float(z0[k]), float(gx[k]), float(gy[k]))


@dataclass(frozen=True)
class Push:
    """What a push onto hard contact did.

    Attributes:
      overtravel: commanded bottom below the hard surface [m] (0: no hard contact).
      slip: how far the brick slid up in the grip [m].
      stop: a protective stop tripped (the force limit was reached before the grip slipped).
      excess: overtravel beyond what the grip absorbs [m] (> 0 → collision).
    """

    overtravel: float
    slip: float = 0.0
    stop: bool = False
    excess: float = 0.0


def push(overtravel: float, slip_force: float, force_limit: float, max_slip: float) -> Push:
    """The outcome of commanding the brick ``overtravel`` [m] below its hard contact.

    Args:
      slip_force: force [N] at which the brick slides in the grip.
      force_limit: the robot's protective-stop force [N].
      max_slip: the largest slip [m] the release tolerates.
    """
    if overtravel <= 0.0:
        return Push(0.0)
    if slip_force >= force_limit:
        return Push(overtravel, 0.0, True, overtravel)
    slip = min(overtravel, max_slip)
    return Push(overtravel, slip, False, overtravel - slip)
