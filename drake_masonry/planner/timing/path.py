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
class CubicSegments:
    """A piecewise cubic ``q(s)`` by its segment coefficients, evaluated vectorised (Horner):
    on segment ``i``, ``q(s) = Σ_j c_j (s − breaks[i])^j``.

    ``table`` rows: ``c0, c1, c2, c3``; one gather per evaluation, then the derivative
    coefficients ``2 c2, 3 c3, 6 c3`` per sample (so ``q'`` and ``q''`` are two more Horner
    steps).
    """

    breaks: np.ndarray  # (k,) [-] increasing
    table: np.ndarray  # (4, rows, k − 1) coefficients per segment [rad]

    @classmethod
    def hermite(cls, breaks: np.ndarray, q: np.ndarray, dq: np.ndarray) -> CubicSegments:
        """The cubic Hermite through values ``q`` and slopes ``dq`` ``(k, rows)`` at
        ``breaks`` ``(k,)``: every cubic is fixed by its end values and slopes, so with the
        slopes of a Drake spline it is that spline (to rounding)."""
        h = np.diff(breaks)
        q, dq = q.T, dq.T
        delta = (q[:, 1:] - q[:, :-1]) / h
        m0, m1 = dq[:, :-1], dq[:, 1:]
        c2 = (3.0 * delta - 2.0 * m0 - m1) / h
        c3 = (m0 + m1 - 2.0 * delta) / h ** 2
        return cls(np.asarray(breaks, float),
                   np.stack([q[:, :-1], m0, c2, c3]))

    @classmethod
    def line(cls, breaks: np.ndarray, q: np.ndarray) -> CubicSegments:
        """The straight segment through the two rows of ``q`` ``(2, rows)`` at ``breaks``."""
        slope = (q[1] - q[0]) / (breaks[1] - breaks[0])
        zero = np.zeros_like(slope)
        return cls(np.asarray(breaks, float),
                   np.stack([q[0], slope, zero, zero])[:, :, None])

    def _segments(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(u, c)``: ``s`` ``(n,)`` local to its segment (segment i holds
        ``breaks[i] ≤ s < breaks[i+1]``, the end segments beyond) and each sample's segment
        coefficients ``(4, rows, n)``. Sorted ``s`` (the samples of
        a timed path) are runs per segment: the coefficients are repeated, not gathered."""
        b = self.breaks
        if len(s) > 1 and (s[1:] >= s[:-1]).all():
            edges = np.empty(len(b), dtype=np.intp)
            edges[0], edges[-1] = 0, len(s)
            edges[1:-1] = s.searchsorted(b[1:-1])
            counts = edges[1:] - edges[:-1]
            return s - b[:-1].repeat(counts), self.table.repeat(counts, axis=2)
        i = b[1:-1].searchsorted(s, side="right")  # = clip(searchsorted(b, s, "right") − 1)
        return s - b[i], self.table.take(i, axis=2)

    def positions(self, s: np.ndarray) -> np.ndarray:
        """``q(s)`` ``(n, rows)`` at ``s`` ``(n,)`` (the end segments extended beyond)."""
        u, c = self._segments(s)
        return _horner(u, c[3], c[2], c[1], c[0]).T

    def derivatives(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, q', q'')`` ``(n, rows)`` at ``s`` ``(n,)`` (derivatives by ``s``)."""
        return tuple(x.T for x in self.derivatives_by_row(s))

    def derivatives_by_row(self, s: np.ndarray) -> np.ndarray:
        """As :meth:`derivatives`, stacked ``(3, rows, n)`` (one row per joint, contiguous)."""
        u, (c0, c1, c2, c3) = self._segments(s)
        out = np.empty((3,) + c0.shape)
        _horner(u, c3, c2, c1, c0, out=out[0])
        c2 *= 2.0  # 2 c2
        c0 = np.multiply(c3, 3.0, out=c0)  # 3 c3 (into c0, no longer needed)
        _horner(u, c0, c2, c1, out=out[1])
        c3 *= 6.0  # 6 c3
        _horner(u, c3, c2, out=out[2])
        return out


def _horner(u: np.ndarray, *c: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """``(…(c[0] u + c[1]) u + …) + c[-1]`` elementwise, in place in one new array (or
    ``out``)."""
    x = np.multiply(c[0], u, out=out)
    for ci in c[1:-1]:
        x += ci
        x *= u
    x += c[-1]
    return x


@dataclass(frozen=True)
class SplinePath:
    """``q(s)``, ``s ∈ [0, 1]``, through every IK sample (see :func:`spline_path`)."""

    q_of_s: PiecewisePolynomial  # q(s) [rad], 6 rows, over s ∈ [0, 1] [-]
    samples: np.ndarray  # (k, 6) [rad] the IK samples it interpolates (k ≥ 2)
    breaks: np.ndarray  # (k,) [-] s of each sample (normalised joint-space chord length)
    deviation_q: float  # [rad] max |q(s) − linear interpolation of the samples|
    deviation_tcp: float  # [m] max TCP distance from the chord between adjacent samples
    cubic: CubicSegments  # q_of_s by segment coefficients (fast vectorised evaluation)
    tcp_gain: float  # [m] max ‖dp_WT/ds‖ over the arc samples (finite differences)
    d1_max: np.ndarray  # (6,) [rad] max |q'(s)| over the arc samples and the breaks
    d2_max: np.ndarray  # (6,) [rad] max |q''(s)| over the arc samples and the breaks


ARC_SAMPLES_PER_SEGMENT = 16  # uniform samples of s per spline segment (the arc samples)


def arc_samples(breaks: np.ndarray) -> np.ndarray:
    """``(n + 1,)`` uniform values of ``s`` over the spline: ARC_SAMPLES_PER_SEGMENT per
    segment of ``breaks``, at least 16 and at most 2000 intervals."""
    n = int(min(2000, ARC_SAMPLES_PER_SEGMENT * (len(breaks) - 1)))
    return np.linspace(breaks[0], breaks[-1], max(n, 16) + 1)


def spline_path(path_q: np.ndarray, tcp: TcpModel, chord: np.ndarray | None = None
                ) -> SplinePath:
    """C2 cubic spline (not-a-knot ends; a straight segment for 2 samples) through the samples
    ``path_q`` ``(k, 6)`` [rad] (distinct consecutive samples) over ``s ∈ [0, 1]``
    proportional to the cumulative joint-space chord length, with its deviation from the
    sample polyline (:func:`path_deviation`, 4 points per segment), its TCP gain
    ``max ‖dp_WT/ds‖`` at the arc samples (:func:`arc_samples`) and the bounds of ``|q'|``
    and ``|q''|`` at the arc samples and the breaks (where ``|q''|`` of a cubic, piecewise
    linear, has its maxima). ``chord``: the ``(k − 1,)`` chord lengths [rad] if the caller
    has them.

    Drake builds the spline; its slopes at the samples give the segment coefficients that
    the timing evaluates (:class:`CubicSegments`, equal to Drake's ``vector_values`` to
    rounding, without a per-sample call)."""
    if chord is None:
        chord = np.linalg.norm(np.diff(path_q, axis=0), axis=1)
    s = np.concatenate(([0.0], np.cumsum(chord))) / chord.sum()
    if len(path_q) == 2:
        q_of_s = PiecewisePolynomial.FirstOrderHold(s, path_q.T)
        cubic = CubicSegments.line(s, path_q)
    else:
        q_of_s = PiecewisePolynomial.CubicWithContinuousSecondDerivatives(s, path_q.T, False)
        cubic = CubicSegments.hermite(s, path_q, q_of_s.MakeDerivative(1).vector_values(s).T)
    # One evaluation (the deviation's interior points, the arc samples, the breaks) and one
    # FK call (the samples, the interior points, the arc samples).
    s_dev, seg, u = _interior_points(s, 4)
    s_arc = arc_samples(s)
    m, n_arc = len(s_dev), len(s_arc)
    q, d1, d2 = cubic.derivatives_by_row(np.concatenate((s_dev, s_arc, s)))  # (6, ·) each
    q_dev = q[:, :m].T
    p = tcp.p_WT(np.vstack([path_q, q_dev, q[:, m:m + n_arc].T]))
    k = len(path_q)
    dev_q, dev_tcp = _deviations(path_q, q_dev, p[:k], p[k:k + m], seg, u)
    gain = np.linalg.norm(np.diff(p[k + m:], axis=0), axis=1).max() / (s_arc[1] - s_arc[0])
    d1_max, d2_max = (np.abs(d[:, m:]).max(axis=1) for d in (d1, d2))
    return SplinePath(q_of_s, path_q, s, dev_q, dev_tcp, cubic, float(gain), d1_max, d2_max)


def path_deviation(cubic: CubicSegments, path_q: np.ndarray, tcp: TcpModel,
                   n_per_seg: int = 4) -> tuple[float, float]:
    """Max deviation of the spline ``cubic`` from the sample polyline at ``n_per_seg − 1``
    interior points of each segment: in joint space [rad] (against linear interpolation of
    the samples) and of the TCP [m] (distance from the chord between the TCP positions of
    the two adjacent samples). ``path_q`` ``(k, 6)``: the samples at ``cubic.breaks``."""
    s, seg, u = _interior_points(cubic.breaks, n_per_seg)
    q_spline = cubic.positions(s)
    p = tcp.p_WT(np.vstack([path_q, q_spline]))  # one FK call: the samples, then the spline
    return _deviations(path_q, q_spline, p[:len(path_q)], p[len(path_q):], seg, u)


def _interior_points(breaks: np.ndarray, n_per_seg: int) -> tuple:
    """``(s, seg, u)``: the ``n_per_seg − 1`` interior points of every segment, their
    segment index and fraction of it."""
    u = (np.arange(1, n_per_seg) / n_per_seg)[None, :]  # interior fractions of a segment
    s = (breaks[:-1, None] + u * np.diff(breaks)[:, None]).reshape(-1)
    seg = np.repeat(np.arange(len(breaks) - 1), n_per_seg - 1)
    return s, seg, np.tile(u[0], len(breaks) - 1)


def _deviations(path_q: np.ndarray, q_spline: np.ndarray, p_samples: np.ndarray,
                p: np.ndarray, seg: np.ndarray, u: np.ndarray) -> tuple[float, float]:
    """``(deviation_q, deviation_tcp)`` of :func:`path_deviation` from the spline's points
    ``q_spline`` and the TCP positions ``p_samples`` (of ``path_q``) and ``p`` (of
    ``q_spline``) [m]."""
    q_lin = path_q[seg] + u[:, None] * (path_q[seg + 1] - path_q[seg])
    dev_q = float(np.abs(q_spline - q_lin).max())
    a, b = p_samples[seg], p_samples[seg + 1]
    ab = b - a
    L2 = np.maximum((ab * ab).sum(axis=1), 1e-300)
    w = np.clip(((p - a) * ab).sum(axis=1) / L2, 0.0, 1.0)
    dev_tcp = float(np.linalg.norm(p - a - w[:, None] * ab, axis=1).max())
    return dev_q, dev_tcp
