"""Laser scan data: samples with sensor poses and distances, read from and written to CSV.

Frames: W world (+z up), T tool centre point (TCP), S laser sensor (origin at the beam's emission
point, +z along the beam). Units: metres [m], seconds [s].

The laser measures one distance along S's +z per sample. A scan is a set of straight passes of
the sensor; samples are taken at ``rate_hz`` while the sensor moves at ``scan_speed``, so
successive samples along a pass are ``ds = scan_speed / rate_hz`` apart (0.1 mm at the
defaults). Each sample gives a world point ``p_WQ = p_WS + distance · z_S`` (``z_S`` the beam
direction in W).

Recorded scan CSV (:meth:`ScanData.from_csv` / :meth:`ScanData.to_csv`), read with
:func:`drake_masonry.spec.io.read_csv`: one header row, then one row per laser sample with the
columns (any order, extra columns ignored)

====================  =====================================================================
``t``                 sample time [s], non-decreasing
``x, y, z``           TCP position ``p_WT`` [m]
``qw, qx, qy, qz``    TCP orientation ``R_WT`` as a unit quaternion, scalar (w) first
``distance``          measured beam distance [m]; empty or ``nan`` for no return
====================  =====================================================================

The sensor pose is ``X_WS = X_WT · X_TS`` with the calibrated ``X_TS`` of the cell's laser.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import CsvRow, atomic_output, read_csv

CSV_COLUMNS = ("t", "x", "y", "z", "qw", "qx", "qy", "qz", "distance")


@dataclass
class ScanData:
    """One scan: per-sample time, sensor pose, distance and world point.

    Attributes:
      t: (n,) float, sample times [s].
      X_WS: (n, 4, 4) float, sensor pose per sample (homogeneous matrices).
      distance: (n,) float, beam distance [m]; NaN for no return / out of range / dropout.
      p_W: (n, 3) float, measured point in W [m]; NaN rows where there was no return.
      pass_index: (n,) int, index of the straight pass (or continuous segment) of each sample.
      X_WT: (n, 4, 4) float TCP pose per sample, or None when ``X_TS`` is unknown.
    """

    t: np.ndarray
    X_WS: np.ndarray
    distance: np.ndarray
    p_W: np.ndarray
    pass_index: np.ndarray
    X_WT: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def p_WS(self) -> np.ndarray:
        """(n, 3) float, sensor origin per sample [m]."""
        return self.X_WS[:, :3, 3]

    @property
    def beam_W(self) -> np.ndarray:
        """(n, 3) float, unit beam direction (+z_S) per sample, expressed in W."""
        return self.X_WS[:, :3, 2]

    @classmethod
    def from_tcp_samples(cls, t, X_WT, distance, X_TS: RigidTransform,
                         pass_index=None) -> ScanData:
        """From TCP poses ``X_WT`` (n, 4, 4) and distances (n,) [m], with the sensor ``X_TS``."""
        t = np.asarray(t, dtype=float)
        X_WT = np.asarray(X_WT, dtype=float)
        distance = np.asarray(distance, dtype=float)
        X_WS = X_WT @ X_TS.GetAsMatrix4()
        p_W = X_WS[:, :3, 3] + distance[:, None] * X_WS[:, :3, 2]
        if pass_index is None:
            pass_index = _segment_passes(t, X_WS[:, :3, 3])
        return cls(t=t, X_WS=X_WS, distance=distance, p_W=p_W,
                   pass_index=np.asarray(pass_index, dtype=int), X_WT=X_WT)

    @classmethod
    def from_csv(cls, path: str | os.PathLike, X_TS: RigidTransform) -> ScanData:
        """Read a recorded scan (schema in the module docstring) with the sensor ``X_TS``.

        Raises:
          InputError: naming ``file:line`` and the column of a bad value (not a number, not
            finite, a negative distance, a quaternion not of unit norm, time going backwards).
        """
        rows = read_csv(path, CSV_COLUMNS, rows_called="samples")
        a = _samples(rows)
        back = np.flatnonzero(np.diff(a[:, 0]) < 0)
        if len(back):
            raise rows[back[0] + 1].error("t", "time goes backwards")
        q = a[:, 4:8] / np.linalg.norm(a[:, 4:8], axis=1, keepdims=True)
        X_WT = np.tile(np.eye(4), (len(a), 1, 1))
        from scipy.spatial.transform import Rotation  # scipy.spatial: 0.3 CPU s to import

        X_WT[:, :3, :3] = Rotation.from_quat(q[:, [1, 2, 3, 0]]).as_matrix()
        X_WT[:, :3, 3] = a[:, 1:4]
        return cls.from_tcp_samples(a[:, 0], X_WT, a[:, 8], X_TS)

    def to_csv(self, path: str | os.PathLike) -> None:
        """Write the scan in the recorded-scan schema (needs ``X_WT``); written atomically."""
        if self.X_WT is None:
            raise InputError(f"{path}: scan has no TCP poses (X_WT); "
                             "build it with X_TS to write CSV")
        from scipy.spatial.transform import Rotation  # scipy.spatial: 0.3 CPU s to import

        q = Rotation.from_matrix(self.X_WT[:, :3, :3]).as_quat()  # x, y, z, w
        with atomic_output(path, "w") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(CSV_COLUMNS)
            for i in range(len(self)):
                p = self.X_WT[i, :3, 3]
                d = self.distance[i]
                w.writerow([repr(float(self.t[i])), *(repr(float(x)) for x in p),
                            repr(float(q[i, 3])), repr(float(q[i, 0])), repr(float(q[i, 1])),
                            repr(float(q[i, 2])), "nan" if not np.isfinite(d) else repr(float(d))])


def _samples(rows: list[CsvRow]) -> np.ndarray:
    """(n, 9) float ``[t, x, y, z, qw, qx, qy, qz, distance]`` of the rows, parsed at once; a
    row that fails a check is then parsed alone by :func:`_sample`, whose error names it."""
    try:
        a = np.array([[row.cells[c] or "nan" for c in CSV_COLUMNS] for row in rows], dtype=float)
    except ValueError:  # a cell numpy cannot parse
        return np.array([_sample(row) for row in rows])
    d = a[:, -1]
    ok = np.all(np.isfinite(a[:, :-1]), axis=1) & ~np.isinf(d) & ~(d < 0)
    ok &= np.abs(np.linalg.norm(a[:, 4:8], axis=1) - 1.0) <= 1e-3
    for i in np.flatnonzero(~ok):
        a[i] = _sample(rows[i])  # raises, naming the row and the column
    return a


def _sample(row: CsvRow) -> list[float]:
    """``[t, x, y, z, qw, qx, qy, qz, distance]`` of one CSV row; distance NaN for no return."""
    vals = [row.number(c) for c in CSV_COLUMNS[:-1]]
    d = row.cells["distance"]
    distance = math.nan if d.lower() in ("", "nan") else row.number("distance")
    if distance < 0:
        raise row.error("distance", f"negative ({distance})")
    qn = math.sqrt(sum(x * x for x in vals[4:8]))
    if abs(qn - 1.0) > 1e-3:
        raise row.error(None, f"columns qw, qx, qy, qz: quaternion norm {qn:.6g} is not 1")
    return [*vals, distance]


def _segment_passes(t: np.ndarray, p_WS: np.ndarray) -> np.ndarray:
    """(n,) int pass index: a new pass starts where the step or time gap exceeds 3× the median."""
    n = len(t)
    if n < 2:
        return np.zeros(n, dtype=int)
    step = np.linalg.norm(np.diff(p_WS, axis=0), axis=1)
    dt = np.diff(t)
    med_step = float(np.median(step))
    med_dt = float(np.median(dt))
    brk = (step > 3 * med_step + 1e-12) | (dt > 3 * med_dt + 1e-12)
    return np.concatenate([[0], np.cumsum(brk)]).astype(int)
