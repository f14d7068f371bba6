"""Where long bricks lie on the pickup platform (``pickup_long:`` in a workcell).

Frames: W world, O brick (top-face centre, +x along its length). Units: metres [m]; the YAML
stores angles in degrees (``rpy_deg``).

Every brick is picked at the cell's ``pickup_X_WO`` unless it is at least ``min_length``
long: then it lies at ``pickup_long.X_WO``, e.g. a lintel turned across the platform so that
neither its scan raster nor its grasp reaches into the arm's inner workspace. As with
``pickup_X_WO``, the pose's height is the nominal one; the brick's own height sets where its
top face is (:meth:`drake_masonry.spec.cell.Workcell.pickup_pose`), and on a track the pose
rides on the carriage.
"""

from __future__ import annotations

from pydantic import Field

from drake_masonry.spec.poses import PoseSpec, Schema


class LongPickupSpec(Schema):
    """The pickup pose of the bricks at least ``min_length`` long."""

    min_length: float = Field(gt=0, description="bricks at least this long lie here [m]")
    X_WO: PoseSpec = Field(description="nominal pose of such a brick on the pickup platform "
                           "(top-face centre, over the platform)")
