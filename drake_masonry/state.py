"""Where everything is now: the as-built wall (placed bricks with their best-known poses and
sizes). Kept apart from what exists (:mod:`drake_masonry.spec`); the scene consumes it.

Frames: W world, O brick (top-face centre). Units: m.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.spec.wall import WallDesign


# ------------------------------------------------------------------------------ state
@dataclass
class PlacedBrick:
    """A brick where it stands (or is believed to stand) — in the wall, or waiting on the
    pickup platform: pose of its top-face centre and its own size [m]."""

    id: str
    X_WO: RigidTransform
    size: np.ndarray  # (3,) [m] length, width, height


@dataclass
class AsBuiltWall:
    """Where everything is now: the bricks placed so far, in placement order.

    In design validation the poses are nominal; in adaptive execution they are estimates;
    in the simulator's ground truth they are the true poses.
    """

    bricks: list[PlacedBrick] = field(default_factory=list)

    def place(self, brick: PlacedBrick) -> None:
        if any(b.id == brick.id for b in self.bricks):
            raise ValueError(f"brick '{brick.id}' is already placed")
        self.bricks.append(brick)

    @property
    def ids(self) -> list[str]:
        return [b.id for b in self.bricks]

    def copy(self) -> AsBuiltWall:
        return AsBuiltWall(list(self.bricks))

    @classmethod
    def from_design(cls, wall: WallDesign, before_order: int | None = None) -> AsBuiltWall:
        """Nominal as-built state: every brick with ``order < before_order`` (all if None)."""
        return cls([
            PlacedBrick(b.id, b.X_WOdesign, np.asarray(b.size, float))
            for b in wall.in_build_order()
            if before_order is None or b.order < before_order
        ])
