"""The linear track (``track:`` in a workcell): a 7th, prismatic axis that carries the robot.

Frames: W world, B robot base (the controller's base frame), B0 the base at track position 0
(the cell's ``robot.X_WB``). Units: metres [m], seconds [s], m/s, m/s².

The carriage moves along the unit direction ``axis`` (given in W): at track position ``s`` [m]

    ``X_WB(s) = translation(s · axis_W) · X_WB0 = X_WB0 · translation(s · R_B0W · axis_W)``,

so the arm's kinematics relative to its carriage never change. The robot's pedestal and the
pickup platform (the brick pallet, with ``pickup_X_WO``) ride on the carriage; the construction
platform, the wall and the safety zone stay in W. The track is held still during every arm
motion: it moves only in a ``Relocate`` step between two *stations* (track positions the
planner picks, :mod:`drake_masonry.planner.stations`), with the arm standing at home.

A relocation takes ``relocation_time`` when given, else the rest-to-rest time of a trapezoidal
speed profile (``max_speed``, ``max_acceleration``) plus ``settle_time``.
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import Field, model_validator
from pydrake.math import RigidTransform

from drake_masonry.spec.poses import Schema, Vector3


class TrackSpec(Schema):
    """A linear track under the robot (a prismatic external axis, e.g. ABB's ``eax_a``)."""

    axis: Vector3 = Field(description="direction of travel in W (normalised when used) [-]")
    travel: list[float] = Field(
        min_length=2, max_length=2,
        description="[lowest, highest] track position [m]; 0 (robot.X_WB) must lie in it")
    max_speed: float = Field(0.5, gt=0, le=5.0, description="carriage speed limit [m/s]")
    max_acceleration: float = Field(0.5, gt=0, le=20.0,
                                    description="carriage acceleration limit [m/s²]")
    settle_time: float = Field(1.0, ge=0, le=60, description="standstill after a move [s]")
    relocation_time: float | None = Field(
        None, gt=0, le=3600,
        description="fixed duration of every relocation [s]; None = from speed and settling")
    station_step: float = Field(0.05, ge=0.001, le=10.0,
                                description="spacing of the candidate stations [m]")
    reach_margin: float = Field(
        0.5, ge=0.0, le=10.0,
        description="a station reaches a brick only if every track position within this "
        "distance does too [m] (keeps bricks off the edge of the arm's reach)")

    @model_validator(mode="after")
    def _check(self) -> TrackSpec:
        if not np.linalg.norm(self.axis) > 1e-9:
            raise ValueError(f"axis must be a non-zero direction, got {self.axis}")
        if abs(self.axis[2]) > 1e-9 * np.linalg.norm(self.axis):
            raise ValueError(f"axis must be horizontal (a floor track: z = 0), got {self.axis}")
        lo, hi = self.travel
        if not (lo <= 0.0 <= hi and lo < hi and max(-lo, hi) <= 1000.0):
            raise ValueError(f"travel must be [lowest, highest] with lowest <= 0 <= highest "
                             f"and lowest < highest, within ±1000 m, got {self.travel}")
        if (self.travel[1] - self.travel[0]) / self.station_step > 100_000:
            raise ValueError(f"station_step {self.station_step} m gives more than 100000 "
                             f"candidate stations over travel {self.travel} m")
        return self

    @property
    def axis_W(self) -> np.ndarray:
        """Unit direction of travel in W, (3,)."""
        a = np.asarray(self.axis, float)
        return a / np.linalg.norm(a)

    def X_WB(self, X_WB0: RigidTransform, s: float) -> RigidTransform:
        """Base pose at track position ``s`` [m] given the base ``X_WB0`` at 0."""
        return RigidTransform(float(s) * self.axis_W) @ X_WB0

    def relocation_profile(self, s_from: float, s_to: float, duration: float, t
                           ) -> tuple[np.ndarray, np.ndarray]:
        """Carriage position [m] and speed [m/s] at times ``t`` [s] (array) from the start of
        a relocation from ``s_from`` to ``s_to`` [m] lasting ``duration`` [s]: the rest-to-rest
        trapezoidal (or triangular) profile of ``max_speed`` and ``max_acceleration``, then
        standstill at ``s_to`` for ``settle_time``. A fixed ``relocation_time`` stretches (or
        compresses) that profile in time to fill ``duration − settle_time`` (the whole
        ``duration`` if that is not positive)."""
        t = np.asarray(t, float)
        d = abs(float(s_to) - float(s_from))
        sign = 1.0 if s_to >= s_from else -1.0
        if d == 0.0:
            return np.full(t.shape, float(s_from)), np.zeros(t.shape)
        a = self.max_acceleration
        t_acc, T, v = self._move(d)
        move = duration - self.settle_time if duration > self.settle_time else duration
        k = T / move  # profile time per second of the relocation
        tau = np.clip(t * k, 0.0, T)
        pos = np.where(tau < t_acc, 0.5 * a * tau ** 2,
                       np.where(tau <= T - t_acc, 0.5 * a * t_acc ** 2 + v * (tau - t_acc),
                                d - 0.5 * a * (T - tau) ** 2))
        speed = np.where(tau < t_acc, a * tau, np.where(tau <= T - t_acc, v, a * (T - tau)))
        speed = np.where((t * k > 0.0) & (t * k < T), speed, 0.0)
        return float(s_from) + sign * pos, sign * k * speed

    def candidates(self) -> np.ndarray:
        """Candidate stations [m]: every multiple of ``station_step`` inside ``travel``
        (0 among them), ascending, (k,)."""
        lo, hi = self.travel
        k = np.arange(math.ceil(lo / self.station_step - 1e-9),
                      math.floor(hi / self.station_step + 1e-9) + 1)
        return np.round(k * self.station_step, 9)

    def relocation_duration(self, s_from: float, s_to: float) -> float:
        """Duration [s] of moving the carriage from ``s_from`` to ``s_to`` [m] and settling."""
        if self.relocation_time is not None:
            return float(self.relocation_time)
        return self._move(abs(float(s_to) - float(s_from)))[1] + self.settle_time

    def _move(self, d: float) -> tuple[float, float, float]:
        """``(t_acc, T, v_peak)`` [s, s, m/s] of the rest-to-rest move over ``d`` [m]: the
        trapezoidal profile of ``max_speed`` and ``max_acceleration``, or its triangle when
        ``d`` is too short to reach ``max_speed``."""
        v, a = self.max_speed, self.max_acceleration
        if d >= v * v / a:  # accelerate for v / a, cruise, brake
            return v / a, d / v + v / a, v
        t_acc = math.sqrt(d / a)  # the speed peaks at a · t_acc < v
        return t_acc, 2.0 * t_acc, a * t_acc
