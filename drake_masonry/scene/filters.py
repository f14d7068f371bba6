"""The permanent collision filters of a scene (:mod:`drake_masonry.scene.diagram`, module
docstring) and the geometry sets they are declared on.

Frames: none (sets of SceneGraph geometries). Units: none.

Bricks never collide with each other, the platforms, the floor or the safety zone; the held
brick is filtered against the bodies welded to it and the link before joint 6 (what Drake
filters itself at construction), and against everything while the gripper is empty; the
carriage of a track and what is welded to it are filtered against the floor.
``SceneGraph.ChangeShape`` drops a changed geometry's filters in that context:
:meth:`FilterSets.after_reshape` declares them again.
"""

from __future__ import annotations

from dataclasses import dataclass

from pydrake.geometry import CollisionFilterDeclaration, GeometrySet, SceneGraph
from pydrake.multibody.plant import MultibodyPlant


@dataclass(frozen=True)
class FilterSets:
    """The geometry sets of the permanent filters."""

    bricks: GeometrySet  # every free brick (wall bricks and the pickup brick)
    world: GeometrySet  # anchored geometry
    held: GeometrySet  # the held brick
    held_neighbours: GeometrySet  # what Drake filters automatically for the held brick
    all: GeometrySet

    def after_reshape(self, mine: GeometrySet, is_held: bool, holding: bool
                      ) -> CollisionFilterDeclaration:
        """The filters of the reshaped geometries ``mine`` (of the held brick if
        ``is_held``, else of a free brick), with the empty gripper's unless ``holding``."""
        decl = CollisionFilterDeclaration()
        if is_held:
            decl.ExcludeBetween(mine, self.held_neighbours)
        else:
            decl.ExcludeBetween(mine, self.bricks).ExcludeBetween(mine, self.world)
        if not holding:
            decl.ExcludeBetween(self.held, self.all)
        return decl


def filter_collisions(plant: MultibodyPlant, scene_graph: SceneGraph, bricks: list, held,
                      arm, carriage=None, floor=None) -> FilterSets:
    """Apply the permanent filters (module docstring) to the free brick bodies ``bricks``,
    the held brick body ``held`` and the arm's model instance ``arm`` (the ``carriage`` body
    and the ``floor`` geometry id of a track cell) and return the sets they use."""
    anchored = [plant.world_body()] + ([] if carriage is None else [carriage])
    sets = FilterSets(
        bricks=plant.CollectRegisteredGeometries(list(bricks)),
        world=plant.CollectRegisteredGeometries(anchored),
        held=plant.CollectRegisteredGeometries([held]),
        # the bodies welded to the held brick (tool, last link) and the link before joint 6
        held_neighbours=plant.CollectRegisteredGeometries(
            list(plant.GetBodiesWeldedTo(held))
            + [plant.GetJointByName("joint_6", arm).parent_body()]),
        all=GeometrySet(list(scene_graph.model_inspector().GetAllGeometryIds())))
    scene_graph.collision_filter_manager().Apply(
        CollisionFilterDeclaration().ExcludeWithin(sets.bricks)
        .ExcludeBetween(sets.bricks, sets.world))
    if carriage is not None:  # the carriage runs on the floor
        scene_graph.collision_filter_manager().Apply(CollisionFilterDeclaration().ExcludeBetween(
            plant.CollectRegisteredGeometries(plant.GetBodiesWeldedTo(carriage)),
            GeometrySet(floor)))
    return sets
