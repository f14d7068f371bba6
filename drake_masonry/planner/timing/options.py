"""The options of the timing functions: one frozen record in, checked once.

Units: s, m, m/s (as each field's comment says).
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Literal

from drake_masonry.planner.timing.limits import TCP_SPEED_CAP
from drake_masonry.spec.errors import InputError

LineMethod = Literal["auto", "toppra", "ruckig"]
JointSynchronization = Literal["phase", "scalar"]


@dataclass(frozen=True)
class TimingOptions:
    """How :func:`~drake_masonry.planner.timing.joint_move.time_joint_move` and
    :func:`~drake_masonry.planner.timing.path_move.time_path` time a motion.

    Every timed motion is verified by sampling every ``verify_dt``: ‖v_WT‖ ≤
    ``tcp_speed_max``, joint velocities and accelerations within the limits. The timing aims
    at ``tcp_speed_target`` (a little below the cap, so that sampling between the verified
    points cannot exceed it). ``tcp_speed_max`` may lower :data:`TCP_SPEED_CAP`, never raise it.

    ``line_method`` (``time_path`` only): ``"ruckig"`` a jerk-limited 1-DOF Ruckig profile
    of the path parameter; ``"toppra"`` Drake TOPP-RA (needs a ``PlantTcpModel`` of an
    arm-only plant); ``"auto"`` TOPP-RA when the TCP model is such a plant, else Ruckig.
    ``joint_synchronization`` (``time_joint_move`` only): ``"phase"`` a 6-DOF
    phase-synchronised Ruckig profile (the 1-DOF profile where Ruckig cannot keep the joint
    line); ``"scalar"`` always the 1-DOF profile of the path parameter.
    """

    tcp_speed_max: float = TCP_SPEED_CAP  # [m/s] verified ceiling on ‖v_WT‖, ≤ TCP_SPEED_CAP
    tcp_speed_target: float = 0.24  # [m/s] TCP speed aimed at, in (0, tcp_speed_max]
    verify_dt: float = 1e-3  # [s] sampling period of the verification
    store_dt: float = 0.01  # [s] period of the samples stored in the Timing (+ the end point)
    max_iterations: int = 8  # [-] time-scaling rounds before the verification must pass
    line_method: LineMethod = "auto"  # time_path: "auto" | "toppra" | "ruckig"
    grid_spacing_tcp: float = 2e-3  # [m] TOPP-RA grid: max TCP travel between grid points
    min_grid_segments: int = 100  # [-] TOPP-RA grid: at least this many segments
    joint_synchronization: JointSynchronization = "phase"  # time_joint_move: "phase" | "scalar"

    def __post_init__(self):
        for name in ("tcp_speed_max", "tcp_speed_target", "verify_dt", "store_dt",
                     "grid_spacing_tcp"):
            _check_real(name, getattr(self, name))
        _check_speeds(self.tcp_speed_max, self.tcp_speed_target)
        for name in ("verify_dt", "store_dt", "grid_spacing_tcp"):
            if not getattr(self, name) > 0.0:
                raise InputError(f"TimingOptions.{name}: must be > 0, got {getattr(self, name)}")
        for name in ("max_iterations", "min_grid_segments"):
            value = getattr(self, name)
            if isinstance(value, bool) or not (isinstance(value, numbers.Integral)
                                               and value >= 1):
                raise InputError(f"TimingOptions.{name}: must be an integer >= 1, got {value!r}")
        _check_choice("line_method", self.line_method, ("auto", "toppra", "ruckig"))
        _check_choice("joint_synchronization", self.joint_synchronization, ("phase", "scalar"))


def _check_real(name: str, value) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InputError(f"TimingOptions.{name}: expected a number, got {value!r}")
    if not math.isfinite(value):
        raise InputError(f"TimingOptions.{name}: must be finite, got {value}")


def _check_speeds(tcp_speed_max: float, tcp_speed_target: float) -> None:
    if not 0.0 < tcp_speed_max <= TCP_SPEED_CAP:
        raise InputError(f"TimingOptions.tcp_speed_max: {tcp_speed_max} m/s is not in (0, "
                         f"{TCP_SPEED_CAP}] m/s; the TCP speed cap (ISO 10218-1 reduced "
                         "speed) may be lowered, never raised")
    if not 0.0 < tcp_speed_target <= tcp_speed_max:
        raise InputError(f"TimingOptions.tcp_speed_target: {tcp_speed_target} m/s is not in "
                         f"(0, tcp_speed_max = {tcp_speed_max}] m/s")


def _check_choice(name: str, value: str, choices: tuple[str, ...]) -> None:
    if value not in choices:
        raise InputError(f"TimingOptions.{name}: must be one of {'|'.join(choices)}, "
                         f"got {value!r}")
