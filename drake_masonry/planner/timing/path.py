"""The geometric path of a straight TCP line (LinearMove): a C2 cubic spline ``q(s)`` through
the IK samples, and how far it strays from them.

Frames: W world, T TCP. Units: rad, m; the path parameter ``s`` is dimensionless.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.trajectories import PiecewisePolynomial

from drake_masonry.planner.timing.limits import TcpModel


@dataclass(frozen=True)
class SplinePath:
    """``q(s)``, ``s ∈ [0, 1]``, through every IK sample (see :func:`spline_path`)."""

    q_of_s: PiecewisePolynomial  # q(s) [rad], 6 rows, over s ∈ [0, 1] [-]
    samples: np.ndarray  # (k, 6) [rad] the IK samples it interpolates (k ≥ 2)
    breaks: np.ndarray  # (k,) [-] s of each sample (normalised joint-space chord length)
    deviation_q: float  # [rad] max |q(s) − linear interpolation of the samples|
    deviation_tcp: float  # [m] max TCP distance from the chord between adjacent samples


def spline_path(path_q: np.ndarray, tcp: TcpModel) -> SplinePath:
    """C2 cubic spline (not-a-knot ends; a straight segment for 2 samples) through the samples
    ``path_q`` ``(k, 6)`` [rad] (distinct consecutive samples) over ``s ∈ [0, 1]``
    proportional to the cumulative joint-space chord length, with its deviation from the
    sample polyline (:func:`path_deviation`, 4 points per segment)."""
    chord = np.linalg.norm(np.diff(path_q, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(chord))) / chord.sum()
    if len(path_q) == 2:
        q_of_s = PiecewisePolynomial.FirstOrderHold(s, path_q.T)
    else:
        q_of_s = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(s, path_q.T, False)
    dev_q, dev_tcp = path_deviation(q_of_s, s, path_q, tcp)
    return SplinePath(q_of_s, path_q, s, dev_q, dev_tcp)


def path_deviation(q_of_s: PiecewisePolynomial, breaks: np.ndarray, path_q: np.ndarray,
                   tcp: TcpModel, n_per_seg: int = 4) -> tuple[float, float]:
    """Max deviation of the spline ``q_of_s`` from the sample polyline at ``n_per_seg − 1``
    interior points of each segment: in joint space [rad] (against linear interpolation of
    the samples) and of the TCP [m] (distance from the chord between the TCP positions of
    the two adjacent samples). ``breaks`` ``(k,)``: s of the samples ``path_q`` ``(k, 6)``."""
    u = (np.arange(1, n_per_seg) / n_per_seg)[None, :]  # interior fractions of a segment
    s = (breaks[:-1, None] + u * np.diff(breaks)[:, None]).reshape(-1)
    seg = np.repeat(np.arange(len(breaks) - 1), n_per_seg - 1)
    uu = np.tile(u[0], len(breaks) - 1)
    q_spline = q_of_s.vector_values(s).T
    q_lin = path_q[seg] + uu[:, None] * (path_q[seg + 1] - path_q[seg])
    dev_q = float(np.abs(q_spline - q_lin).max())
    p_samples = tcp.p_WT(path_q)
    p = tcp.p_WT(q_spline)
    a, b = p_samples[seg], p_samples[seg + 1]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    w = np.clip(((p - a) * ab).sum(axis=1) / L2, 0.0, 1.0)
    dev_tcp = float(np.linalg.norm(p - a - w[:, None] * ab, axis=1).max())
    return dev_q, dev_tcp
