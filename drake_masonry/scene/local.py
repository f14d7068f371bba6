"""The scene of a large wall: the cell and the robot as bodies, the wall's bricks as anchored
geometry.

Frames: W world, O brick (top-face centre), G a brick's box (centre). Units: metres.

A :class:`~drake_masonry.scene.diagram.Scene` has one free body per brick of its wall, and
SceneGraph poses and bounds every free body again at every query — parked or not — so the
cost of a query grows with the size of the wall (``tests/benchmarks/bench_scene.py``: 1.0 ms
against 0.47 ms CPU per certified signed-distance query with 300 bricks placed), and so does
its memory (260 MB for the 1,093 bricks of facade_1000). :class:`AnchoredScene` is a scene of
the same cell and wall without a body per brick (its free bodies: the held brick, an always
parked pickup-brick body and the display twins) that shows its *present bricks* (the placed
bricks and the pickup brick, each at its own pose and size;
:meth:`~drake_masonry.scene.diagram.Scene.present_bricks`) as geometry registered on the world
frame in each of its contexts: anchored geometry is never re-posed, and SceneGraph's broad
phase leaves the far bricks out at the cost of a tree search. A registration in a context
costs more the more geometry is there (0.25 ms with 250, 1.25 ms with 1,000, a bare SceneGraph
too), so each context gets every brick of the wall once, when it is made, at its design pose
and size, filtered against every geometry of the model; a brick is then *shown* (its filters
those of a present brick) and *hidden* (filtered against everything again) by collision
filter declarations alone. The pickup brick is hidden between cycles too; a brick present away
from its design pose or size (adaptive execution) is registered (``SceneGraph.RegisterGeometry``
on the context) and removed when it is gone. SceneGraph's collision filters keep an entry per
pair of geometries (some 75 MB per context with the 1,093 bricks of facade_1000).

The robot, tool, held brick and static geometry are built by the same code as in
:class:`~drake_masonry.scene.diagram.Scene`, and every brick keeps the collision filters it
has there: against the other bricks (anchored geometry never collides with anchored
geometry), the world and what rides on the carriage, and — while the gripper is empty — the
held brick; each brick is reported under its body's name there (``brick_<id>``,
``pickup_brick``). So for any state and configuration the signed-distance pairs within range
are the same pairs with the same distances, and the same rays are blocked
(``tests/scene/test_anchored.py``). It has no Meshcat: the bricks have no illustration role.

:func:`wall_scene` chooses: an :class:`AnchoredScene` for a wall of more than
:data:`ANCHOR_ABOVE` bricks, else a :class:`~drake_masonry.scene.diagram.Scene` (a query of
its own scene costs as little, and its bricks are bodies that Meshcat can animate).
"""

from __future__ import annotations

import numpy as np
from pydrake.geometry import (
    Box,
    CollisionFilterDeclaration,
    GeometryInstance,
    GeometrySet,
    ProximityProperties,
    Role,
)
from pydrake.math import RigidTransform, RotationMatrix

from drake_masonry.scene.diagram import PICKUP_BRICK, Scene
from drake_masonry.scene.recheck import brick_aabbs
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.wall import WallDesign

#: walls of more bricks than this get an :class:`AnchoredScene` (:func:`wall_scene`)
ANCHOR_ABOVE = 32


class AnchoredScene(Scene):
    """The cell ``cell`` and the wall ``wall`` with the present bricks as anchored geometry
    (module docstring); state and queries as :class:`~drake_masonry.scene.diagram.Scene`'s."""

    def __init__(self, cell: Workcell, wall: WallDesign | None = None):
        self._anchored: dict = {}  # context key -> {present_bricks item: GeometryId}
        self._brick_name: dict = {}  # GeometryId of an anchored brick -> its name
        # the wall's bricks at their design poses and sizes (present_bricks items), registered
        # in every context as it is made and filtered against everything until present there
        self._design = [] if wall is None else [
            (b.id, b.X_WOdesign.GetAsMatrix34().tobytes(), tuple(float(x) for x in b.size))
            for b in wall.bricks]
        self._design_items = frozenset(self._design)
        self._hidden: dict = {}  # context key -> {design item: GeometryId, not present there}
        self._n_other = 0  # bricks registered away from their design pose and size (names)
        super().__init__(cell, wall, brick_bodies=False)
        self._context_for(True)  # both contexts made now: a forked worker inherits them
        inspector = self.scene_graph.model_inspector()
        self._model_ids = frozenset(inspector.GetAllGeometryIds())
        # the model's geometry on the world and the carriage by id: a set of those frames
        # would take in every anchored brick of a context, each Apply then costing more the
        # more bricks are there (0.41 ms against 0.014 ms with 1,000); the pairs it leaves
        # out are pairs of anchored geometry, which SceneGraph never tests
        frames = [self.plant.GetBodyFrameIdIfExists(b.index()) for b in
                  [self.plant.world_body()] + ([] if self.carriage is None else [self.carriage])]
        self._world_ids = GeometrySet([gid for f in frames
                                       for gid in inspector.GetGeometries(f, Role.kProximity)])

    def _context_for(self, key: bool):
        """:meth:`Scene._context_for`; a new context gets the wall's bricks at their design
        poses, each filtered against every geometry of the model (not present yet).
        Registering costs more the more geometry a context holds (0.25 ms with 250, 1.25 ms
        with 1,000): registered once, a design brick is then shown and hidden by its filters
        alone."""
        if key in self._contexts:
            return self._contexts[key]
        ctx = super()._context_for(key)
        if self._design:
            sg = self.scene_graph
            sg_ctx = sg.GetMyMutableContextFromRoot(ctx)
            source, world = self.plant.get_source_id(), sg.model_inspector().world_frame_id()
            hidden = self._hidden[key] = {item: sg.RegisterGeometry(sg_ctx, source, world,
                                                                     _brick_box(item))
                                          for item in self._design}
            sg.collision_filter_manager(sg_ctx).Apply(CollisionFilterDeclaration()
                                                      .ExcludeBetween(GeometrySet(list(
                                                          hidden.values())), self._sets.all))
        return ctx

    def _show_bricks(self) -> None:
        """The present bricks in the active context: show those not there yet (a design
        brick by its filters, another registered), hide or remove those no longer present
        (each shown with the filters of a brick, module docstring)."""
        shown = self.present_bricks()
        there = self._anchored.setdefault(self._ckey, {})
        hidden = self._hidden.setdefault(self._ckey, {})
        sg, ctx = self.scene_graph, self.scene_graph.GetMyMutableContextFromRoot(self.context)
        source = self.plant.get_source_id()
        decl, gone = CollisionFilterDeclaration(), []
        for item in there.keys() - shown:  # set operations: in C, not per brick in Python
            gid = there.pop(item)
            del self._brick_name[gid]
            if item in self._design_items or item[0] == PICKUP_BRICK:  # back in the next cycle
                hidden[item] = gid
                gone.append(gid)
            else:
                sg.RemoveGeometry(ctx, source, gid)
        if gone:
            decl.ExcludeBetween(GeometrySet(gone), self._sets.all)
        new = sorted(shown - there.keys())  # in order: the same ids in every run
        if new:
            world = sg.model_inspector().world_frame_id()
            for item in new:
                gid = hidden.pop(item, None)
                if gid is None:  # not at its design pose and size (or the pickup brick)
                    self._n_other += 1
                    gid = sg.RegisterGeometry(ctx, source, world,
                                              _brick_box(item, f"_as_built{self._n_other}"))
                there[item] = gid
                self._brick_name[gid] = (item[0] if item[0] == PICKUP_BRICK
                                         else f"brick_{item[0]}")
            mine = GeometrySet([there[item] for item in new])
            decl.AllowBetween(mine, self._sets.all).ExcludeBetween(mine, self._world_ids)
            decl.ExcludeBetween(mine, self._sets.bricks)
            if not self._ckey:  # the empty gripper's held brick collides with nothing
                decl.ExcludeBetween(mine, self._sets.held)
        if gone or new:
            sg.collision_filter_manager(ctx).Apply(decl)

    def _reshape(self, body, size: tuple) -> None:
        """:meth:`Scene._reshape`; ChangeShape drops the reshaped geometry's filters against
        the hidden design bricks of the context too: declared again."""
        before = self._shapes.get((self._ckey, body.index()))
        super()._reshape(body, size)
        hidden = self._hidden.get(self._ckey)
        if hidden and self._shapes.get((self._ckey, body.index())) != before:
            gids = self.plant.GetCollisionGeometriesForBody(body)
            sg_ctx = self.scene_graph.GetMyMutableContextFromRoot(self.context)
            self.scene_graph.collision_filter_manager(sg_ctx).Apply(
                CollisionFilterDeclaration().ExcludeBetween(GeometrySet(gids),
                                                            GeometrySet(list(hidden.values()))))

    def geometry_name(self, geometry_id) -> str:
        """:meth:`Scene.geometry_name`; an anchored brick's is its body's in a
        :class:`~drake_masonry.scene.diagram.Scene`."""
        name = self._brick_name.get(geometry_id)
        return super().geometry_name(geometry_id) if name is None else name

    def is_present(self, geometry_id, query_object=None) -> bool:
        """:meth:`Scene.is_present`; an anchored brick is present (only those are there)."""
        return geometry_id in self._brick_name or super().is_present(geometry_id, query_object)

    def present_ids(self, ids: list, region=None) -> list:
        """:meth:`Scene.present_ids` of the model's geometry among ``ids`` (ids read from a
        context's inspector may hold anchored bricks of another state: they are left out),
        then every anchored brick of the active context whose box comes within 1 mm of
        ``region`` (all of them if None)."""
        out = super().present_ids([gid for gid in ids if gid in self._model_ids], region)
        there = self._anchored.get(self._ckey, {})
        items = list(there)
        if region is None or not items:
            return out + [there[item] for item in items]
        boxes = brick_aabbs(items)
        lo, hi = (np.asarray(c, float) for c in region)
        inside = ~((boxes[:, 0] > hi + 1e-3) | (boxes[:, 1] < lo - 1e-3)).any(axis=1)
        return out + [there[items[k]] for k in np.flatnonzero(inside)]


def _brick_box(item: tuple, suffix: str = "") -> GeometryInstance:
    """The proximity box of a :meth:`Scene.present_bricks` item ``(id, X_WO bytes, size)``
    at ``X_WG = X_WO · X_OG`` (its top face at O, as every brick body's box), named
    ``anchored_<id><suffix>`` (a design brick's twin elsewhere needs another name)."""
    bid, pose, size = item
    M = np.frombuffer(pose).reshape(3, 4)
    X_WO = RigidTransform(RotationMatrix(M[:, :3]), M[:, 3])
    box = GeometryInstance(X_WO @ RigidTransform([0.0, 0.0, -size[2] / 2]), Box(*size),
                           f"anchored_{bid}{suffix}")
    box.set_proximity_properties(ProximityProperties())
    return box


def wall_scene(cell: Workcell, wall: WallDesign) -> Scene:
    """The scene to plan ``wall`` in ``cell`` with: an :class:`AnchoredScene` for a wall of
    more than :data:`ANCHOR_ABOVE` bricks, else a :class:`~drake_masonry.scene.diagram.Scene`."""
    return AnchoredScene(cell, wall) if len(wall.bricks) > ANCHOR_ABOVE else Scene(cell, wall)
