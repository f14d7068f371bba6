"""Neutral exports: the plan as JSON and the timed joint trajectory as CSV.

Frames: W world, B robot base, T TCP. Units: SI — seconds [s], radians [rad], rad/s, metres
[m], m/s, kilograms [kg]; poses as ``{"xyz": [m], "quat_wxyz": [w, x, y, z]}``.
Schemas: ``docs/export.md``.

The timed trajectory concatenates every motion's validated :class:`~drake_masonry.plan.Timing`
samples in plan order (resampled at ``rate_hz`` by linear interpolation of ``q`` and ``qd``);
between motions — grip, release, projector switching, the operator wait (its nominal
duration), a scan's data collection — the robot holds still: ``q`` constant, ``qd = 0``.
"""

from __future__ import annotations

import io
import json
import math
from pathlib import Path

import numpy as np

from drake_masonry.export.gate import ExportRefused
from drake_masonry.export.program import BrickProgram, build_programs, instruction_to_json
from drake_masonry.kinematics.tcp import CellTcp
from drake_masonry.plan import BuildPlan, MotionStep, Relocate, Scan
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import atomic_write_text
from drake_masonry.spec.poses import pose_json_wxyz
from drake_masonry.spec.track import TrackSpec

SCHEMA = "drake_masonry.export/1"
CSV_HEADER = ["t"] + [f"q{i}" for i in range(1, 7)] + [f"qd{i}" for i in range(1, 7)]
TRACK_COLUMNS = ["track", "track_d"]  # carriage position [m] and speed [m/s] on a track


def _segments(plan: BuildPlan) -> list[tuple[float, object, Relocate | None]]:
    """``(duration [s], Timing | None, Relocate | None)`` in plan order; a None timing is a
    hold of the arm (during a relocation the carriage moves)."""
    segs: list[tuple[float, object, Relocate | None]] = []
    for task in plan.tasks:
        for s in task.steps:
            if isinstance(s, Scan):
                for m in s.moves:
                    segs.append((float(m.duration), m.timing, None))
                if s.data_collection_time > 0:
                    segs.append((float(s.data_collection_time), None, None))
            elif isinstance(s, MotionStep):
                segs.append((float(s.duration), s.timing, None))
            elif s.duration > 0:
                segs.append((float(s.duration), None, s if isinstance(s, Relocate) else None))
    return segs


def timed_trajectory(plan: BuildPlan, rate_hz: float = 250.0
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``t`` (n,) [s], ``q`` (n, 6) [rad], ``qd`` (n, 6) [rad/s] of the whole plan.

    Sampled every ``1 / rate_hz`` [s] from 0, plus the final instant.
    """
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise InputError(f"trajectory rate must be a positive number of Hz, got {rate_hz}")
    motions = [m for task in plan.tasks for m in task.motions()]
    if not motions:
        raise InputError("plan has no motions: no trajectory to write")
    segs = _segments(plan)
    total = float(sum(d for d, _, _ in segs))
    n = int(math.floor(total * rate_hz + 1e-9)) + 1
    t = np.arange(n) / rate_hz
    if total - t[-1] > 1e-9:
        t = np.append(t, total)
    q = np.empty((t.size, 6))
    qd = np.zeros((t.size, 6))
    q_hold = np.asarray(motions[0].q_start, float)
    t0 = 0.0
    filled = np.zeros(t.size, bool)
    for d, timing, _ in segs:
        t1 = t0 + d
        sel = (~filled) & (t <= t1 + 1e-12)
        if timing is not None and np.size(timing.t) > 0:
            tt = np.asarray(timing.t, float) - float(timing.t[0])
            tq = np.asarray(timing.q, float)
            tqd = np.asarray(timing.qd, float)
            tau = np.clip(t[sel] - t0, 0.0, tt[-1])
            for j in range(6):
                q[sel, j] = np.interp(tau, tt, tq[:, j])
                qd[sel, j] = np.interp(tau, tt, tqd[:, j])
            q_hold = tq[-1]
        else:
            q[sel] = q_hold
        filled |= sel
        t0 = t1
    q[~filled] = q_hold
    return t, q, qd


def on_track(plan: BuildPlan) -> bool:
    """Whether ``plan`` was built on a linear track (its bricks carry stations)."""
    return any(task.station is not None for task in plan.tasks)


def track_trajectory(plan: BuildPlan, t: np.ndarray, track: TrackSpec
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Carriage position ``s`` (n,) [m] and speed (n,) [m/s] of a track plan at the times
    ``t`` (n,) [s] of :func:`timed_trajectory`: the station of the motions, and during every
    :class:`~drake_masonry.plan.Relocate` the cell's relocation profile
    (:meth:`~drake_masonry.spec.track.TrackSpec.relocation_profile`)."""
    segs = _segments(plan)
    first = next((r for _, timing, r in segs if r is not None or timing is not None), None)
    s_now = first.s_from if isinstance(first, Relocate) else float(
        next(task.station for task in plan.tasks if task.station is not None))
    s = np.full(t.size, s_now)
    sd = np.zeros(t.size)
    t0 = 0.0
    for d, _, reloc in segs:
        t1 = t0 + d
        if reloc is not None:
            inside = (t >= t0 - 1e-12) & (t <= t1 + 1e-12)
            s[inside], sd[inside] = track.relocation_profile(reloc.s_from, reloc.s_to, d,
                                                             t[inside] - t0)
            s[t > t1 + 1e-12] = reloc.s_to
        t0 = t1
    return s, sd


def trajectory_columns(plan: BuildPlan) -> list[str]:
    """The trajectory's columns: ``t, q1..q6, qd1..qd6``, and ``track, track_d`` on a track."""
    return CSV_HEADER + (TRACK_COLUMNS if on_track(plan) else [])


def _track_of(plan: BuildPlan, cell: Workcell | None) -> TrackSpec | None:
    """The cell's track for a track plan (None for a plan without one)."""
    if not on_track(plan):
        return None
    if cell is None or cell.track is None:
        raise InputError("plan was built on a linear track: its trajectory needs the cell's "
                         "track (pass the track cell)")
    return cell.track


def trajectory_csv_text(plan: BuildPlan, rate_hz: float = 250.0,
                        cell: Workcell | None = None) -> str:
    """CSV text: header ``t,q1..q6,qd1..qd6`` (``,track,track_d`` for a plan on a track:
    carriage position [m] and speed [m/s], which needs ``cell``), one row per sample (s, rad,
    rad/s)."""
    track = _track_of(plan, cell)
    t, q, qd = timed_trajectory(plan, rate_hz)
    cols = [q, qd]
    if track is not None:
        s, sd = track_trajectory(plan, t, track)
        cols += [s[:, None], sd[:, None]]
    rows = np.hstack(cols)
    buf = io.StringIO()
    buf.write(",".join(trajectory_columns(plan)) + "\n")
    for k in range(t.size):
        buf.write(f"{t[k]:.6f}," + ",".join(f"{v:.10f}" for v in rows[k]) + "\n")
    return buf.getvalue()


def write_trajectory_csv(plan: BuildPlan, path: str | Path, rate_hz: float = 250.0,
                         cell: Workcell | None = None) -> Path:
    """Write :func:`trajectory_csv_text` atomically; returns ``path``.

    Refuses (:class:`~drake_masonry.export.gate.ExportRefused`) a plan with failed bricks;
    :func:`drake_masonry.export.export_plan` with ``fmt="csv"`` checks the plan fully.
    """
    if not plan.ok:
        raise ExportRefused({t.brick_id: [f"failed validation at step '{t.failure.step}'"]
                             for t in plan.failed()})
    atomic_write_text(path, trajectory_csv_text(plan, rate_hz, cell))
    return Path(path)


def plan_export_dict(plan: BuildPlan, cell: Workcell, programs: list[BrickProgram] | None = None,
                     rate_hz: float = 50.0) -> dict:
    """The JSON document (schema ``drake_masonry.export/1``, see ``docs/export.md``)."""
    if programs is None:
        programs = build_programs(plan, cell)
    kin = CellTcp.of(cell)
    t, q, qd = timed_trajectory(plan, rate_hz)
    track = _track_of(plan, cell)
    carriage = {}
    if track is not None:
        s, sd = track_trajectory(plan, t, track)
        carriage = {"track": np.round(s, 12).tolist(), "track_d": np.round(sd, 12).tolist()}

    X = pose_json_wxyz

    return {
        "schema": SCHEMA,
        "units": {"length": "m", "angle": "rad", "time": "s", "mass": "kg"},
        "wall": plan.wall, "cell": cell.name, "robot": cell.robot.model,
        "X_WB": X(kin.X_WB), "X_FT": X(kin.X_FT),
        "tcp_speed_max": cell.motion.tcp_speed_max,
        "io": cell.io.model_dump(mode="json"),
        "program": [{"brick_id": p.brick_id, "ident": p.ident, "course": p.course,
                     "order": p.order, "q_start": [float(v) for v in p.q_start],
                     "images": sorted(p.images),
                     "instructions": [instruction_to_json(i) for i in p.instructions]}
                    for p in programs],
        "trajectory": {"rate_hz": rate_hz, "columns": trajectory_columns(plan),
                       "t": np.round(t, 9).tolist(), "q": np.round(q, 12).tolist(),
                       "qd": np.round(qd, 12).tolist(), **carriage},
        "plan": plan.to_json_dict(trajectories=True),  # with every motion's timed samples
    }


def plan_json_text(plan: BuildPlan, cell: Workcell, programs=None, rate_hz: float = 50.0) -> str:
    return json.dumps(plan_export_dict(plan, cell, programs, rate_hz), indent=1,
                      allow_nan=False) + "\n"


def write_plan_json(plan: BuildPlan, cell: Workcell, path: str | Path,
                    rate_hz: float = 50.0) -> Path:
    """Validate and write the plan JSON atomically; returns ``path``."""
    atomic_write_text(path, plan_json_text(plan, cell, rate_hz=rate_hz))
    return Path(path)
