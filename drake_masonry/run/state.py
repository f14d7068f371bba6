"""The persisted state of an online build: where the robot is and what stands on the wall.

Frames: W world, O brick (top-face centre). Units: m, rad, s.

Written as JSON after every brick (atomically), so a run stopped for any reason — a failed
re-check, Ctrl-C, a crash, a killed process — resumes from the next brick with exactly the state
the uninterrupted run would have had there: the robot's joint values, the branch preference
of the planner, the *estimated* as-built wall (what the loop believes: corrected targets with
the measured tops of finished courses), the measured course means, the simulated clock, and the
backend's own record (the simulator's *true* as-built wall).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import atomic_write_text
from drake_masonry.state import AsBuiltWall, PlacedBrick

SCHEMA = "drake_masonry.run_state/1"


def brick_to_json(b: PlacedBrick) -> dict:
    """``{id, xyz [m], R (3x3 rows of R_WO), yaw_deg (for reading), size [m]}`` of a placed
    brick. The rotation is stored as its matrix so that a reloaded pose is bit-identical (a
    roll-pitch-yaw round trip is not, and a resumed run must repeat the uninterrupted one)."""
    R = b.X_WO.rotation()
    return {"id": b.id, "xyz": [float(v) for v in b.X_WO.translation()],
            "R": R.matrix().tolist(),
            "yaw_deg": float(np.degrees(RollPitchYaw(R).yaw_angle())),
            "size": [float(v) for v in b.size]}


def brick_from_json(d: dict) -> PlacedBrick:
    R = RotationMatrix(np.asarray(d["R"], float))
    return PlacedBrick(str(d["id"]), RigidTransform(R, d["xyz"]), np.asarray(d["size"], float))


@dataclass
class RunState:
    """Everything the loop needs to go on with brick ``next_index`` (build order).

    Attributes:
      wall, cell, backend, seed: what the run is (a resume must match them).
      next_index: build-order position of the next brick to lay.
      q: (6,) joint values [rad] where the robot stands.
      prefer: the planner's (branch, flipped grasp) of the last brick, or None.
      estimated: the loop's as-built wall by brick id (targets, measured course tops).
      tops: measured top plane per brick of a finished course: (z [m] at its estimated
        centre, slope x, slope y), as the course-top scan gives it.
      course_mean: measured mean top [m] per finished course.
      clock: simulated time [s] at the end of the last brick.
      backend_state: the backend's own record (JSON-ready).
      status: ``running``, ``completed`` or ``stopped: <reason>``.
    """

    wall: str
    cell: str
    backend: str
    seed: int
    q: np.ndarray
    next_index: int = 0
    prefer: tuple[str, bool] | None = None
    estimated: dict[str, PlacedBrick] = field(default_factory=dict)
    tops: dict[str, tuple] = field(default_factory=dict)
    course_mean: dict[int, float] = field(default_factory=dict)
    clock: float = 0.0
    backend_state: dict = field(default_factory=dict)
    status: str = "running"

    def as_built(self, order: list[str]) -> AsBuiltWall:
        """The estimated wall as an :class:`AsBuiltWall`, bricks in build ``order``."""
        return AsBuiltWall([self.estimated[i] for i in order if i in self.estimated])

    def to_json(self) -> dict:
        return {"schema": SCHEMA, "wall": self.wall, "cell": self.cell, "backend": self.backend,
                "seed": self.seed, "next_index": self.next_index,
                "q": [float(v) for v in self.q],
                "prefer": None if self.prefer is None else list(self.prefer),
                "estimated": [brick_to_json(b) for b in self.estimated.values()],
                "tops": {i: [float(v) for v in t] for i, t in self.tops.items()},
                "course_mean": {str(k): v for k, v in self.course_mean.items()},
                "clock": self.clock, "backend_state": self.backend_state,
                "status": self.status}

    def save(self, path: Path) -> None:
        atomic_write_text(path, json.dumps(self.to_json(), indent=1, allow_nan=False) + "\n")

    @classmethod
    def load(cls, path: Path) -> RunState:
        try:
            d = json.loads(Path(path).read_text())
            if d.get("schema") != SCHEMA:
                raise InputError(f"{path}: not a drake_masonry run state (schema "
                                 f"{d.get('schema')!r})")
            return cls(wall=d["wall"], cell=d["cell"], backend=d["backend"], seed=int(d["seed"]),
                       q=np.asarray(d["q"], float), next_index=int(d["next_index"]),
                       prefer=None if d["prefer"] is None else (str(d["prefer"][0]),
                                                                bool(d["prefer"][1])),
                       estimated={b["id"]: brick_from_json(b) for b in d["estimated"]},
                       tops={i: tuple(float(v) for v in t) for i, t in d["tops"].items()},
                       course_mean={int(k): float(v) for k, v in d["course_mean"].items()},
                       clock=float(d["clock"]), backend_state=d["backend_state"],
                       status=str(d["status"]))
        except json.JSONDecodeError as e:
            raise InputError(f"{path}: malformed run state JSON at line {e.lineno}") from None
        except (KeyError, TypeError, ValueError, IndexError) as e:
            raise InputError(f"{path}: malformed run state ({type(e).__name__}: {e})") from None

    def check_matches(self, path: Path, wall: str, cell: str, backend: str, seed: int) -> None:
        """A resumed state must be of the same wall, cell, backend and seed."""
        for name, have, want in (("wall", self.wall, wall), ("cell", self.cell, cell),
                                 ("backend", self.backend, backend), ("seed", self.seed, seed)):
            if have != want:
                raise InputError(f"{path}: field '{name}' is {have!r}, this run has {want!r} "
                                 "(use another --log or delete the state to start afresh)")
