"""The Drake scene of a workcell and a wall: building the diagram and keeping its state.

Frames: W world, B robot base, F flange, T TCP (body frame of the tool body), P projector,
S laser, O brick (top-face centre; the body frame of every brick body).
Units: metres, radians.

One diagram (``MultibodyPlant`` + ``SceneGraph``) per (workcell, wall): every brick of the wall
is a free body that is *parked* far below the floor until it is placed, so a new as-built
state only moves bodies (microseconds) instead of rebuilding the diagram (tens of
milliseconds, see ``tests/benchmarks/bench_scene.py``); a wall of many bricks is better served
by :class:`~drake_masonry.scene.local.AnchoredScene` (its bricks as anchored geometry: no free
body to re-pose at every query). Besides the wall's bricks there is one *pickup brick* (the
brick waiting on the pickup platform) and one *held brick* welded to the tool at ``X_TO =
X_OT⁻¹``. Every brick's collision box is reshaped to the size of the brick it
stands for (``SceneGraph.ChangeShape`` in the query context): the placed bricks, the pickup
brick and the held brick each have their own size — nominal in validation, measured in an
adaptive re-check — so walls of several brick sizes are checked with the right boxes.

Drake's collision filtering is set up once:

* bricks never collide with each other, the platforms, the floor or the safety zone (placed
  bricks touch through adhesive; the safety zone keeps out the robot only);
* the held brick is welded to the tool (so it is filtered against the tool body
  automatically); while the gripper is empty it is filtered against everything (a transient
  declaration in a dedicated context);
* adjacent links and bodies welded together are filtered by Drake itself;
* pairs of robot geometries whose distance is the same at every configuration (bodies of
  revolution about the joints between them, :mod:`drake_masonry.scene.chain`; on the UR arms,
  among others, ``base_link`` and ``link_2``, ``link_3`` and ``link_5``, ``link_4`` and
  ``link_6``, ``link_5`` and the gripper housing) are filtered too and reported at that
  distance by every query (:attr:`Scene.fixed_pairs`,
  :meth:`~drake_masonry.scene.queries.SceneQueries.distance_pairs`).

A cell with a ``track:`` (:mod:`drake_masonry.spec.track`) gets a ``track`` model instance: a
``carriage`` body on a prismatic joint ``track`` (axis in W, position ``s`` [m]) to the world;
the arm's base is welded to the carriage at ``robot.X_WB``, and the pedestal and the pickup
platform are geometry of the carriage, so ``X_WB(s) = translation(s · axis_W) · X_WB0``. The
scene holds the track at the station set by :meth:`Scene.set_track` (0 by default) in every
query; the carriage and what is welded to it are filtered against the floor only.

The arm and the whole cell are loaded through model directives (:func:`cell_directives`), with
our own package ``drake_masonry_models`` registered in the parser's ``PackageMap``. The
queries (collision, clearance, rays) are in :mod:`drake_masonry.scene.queries`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.geometry import (
    Box,
    CollisionFilterDeclaration,
    GeometrySet,
    Meshcat,
    MeshcatVisualizer,
    MeshcatVisualizerParams,
    Role,
    SceneGraph,
)
from pydrake.math import RigidTransform
from pydrake.multibody.parsing import (
    LoadModelDirectivesFromString,
    Parser,
    ProcessModelDirectives,
)
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, CoulombFriction, MultibodyPlant
from pydrake.multibody.tree import FixedOffsetFrame, PrismaticJoint, SpatialInertia, UnitInertia
from pydrake.systems.framework import DiagramBuilder

from drake_masonry.scene.angles import AngleBounds
from drake_masonry.scene.chain import ArmChain, PairProbe, exclude_fixed_pairs
from drake_masonry.scene.filters import filter_collisions
from drake_masonry.scene.models import add_package, robot_model_url
from drake_masonry.scene.queries import FixedPair, SceneQueries
from drake_masonry.scene.recheck import brick_aabbs, grown_items
from drake_masonry.scene.tool import tool_boxes
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.wall import US_MODULAR_BRICK, WallDesign
from drake_masonry.state import AsBuiltWall, PlacedBrick

PARK_Z = -100.0  # [m] height where unplaced bricks wait (far from everything)


BRICK_MASS = 2.0  # [kg] inertia of the brick bodies (no dynamics is simulated)


PICKUP_BRICK = "pickup_brick"  # body name of the brick waiting on the pickup platform


TRACK = "track"  # model instance (and prismatic joint) of a cell's linear track


_FRICTION = CoulombFriction(0.8, 0.6)


_COLORS = {
    "brick": [0.72, 0.33, 0.22, 1.0],
    "held": [0.85, 0.45, 0.25, 1.0],
    "platform": [0.55, 0.55, 0.58, 1.0],
    "zone": [1.0, 0.85, 0.1, 0.25],
    "tool": [0.2, 0.2, 0.22, 1.0],
    "projector": [0.1, 0.3, 0.8, 1.0],
    "laser": [0.8, 0.1, 0.1, 1.0],
    "floor": [0.9, 0.9, 0.9, 1.0],
}


# -------------------------------------------------------------------------- directives
def cell_directives(cell: Workcell) -> str:
    """Drake model directives (``*.dmd.yaml`` text) that add the arm and weld its base."""
    model = cell.robot.model
    X = cell.robot.X_WB
    parent = "world" if cell.track is None else f"{TRACK}::carriage"
    return f"""# Generated by drake_masonry.scene.diagram.cell_directives for cell '{cell.name}'.
directives:
- add_model:
    name: {model}
    file: {robot_model_url(cell.robot)}
- add_weld:
    parent: {parent}
    child: {model}::base_link
    X_PC:
      translation: [{X.xyz[0]!r}, {X.xyz[1]!r}, {X.xyz[2]!r}]
      rotation: !Rpy {{ deg: [{X.rpy_deg[0]!r}, {X.rpy_deg[1]!r}, {X.rpy_deg[2]!r}] }}
"""


# ------------------------------------------------------------------------------- build
def _register_box(plant: MultibodyPlant, body, X_BG: RigidTransform, size, name: str,
                  color):
    """A collision and a visual box of full extents ``size`` [m] at ``X_BG`` on ``body``;
    returns the collision geometry's id."""
    shape = Box(*[float(s) for s in size])
    gid = plant.RegisterCollisionGeometry(body, X_BG, shape, name, _FRICTION)
    plant.RegisterVisualGeometry(body, X_BG, shape, name, np.asarray(color))
    return gid


def _add_track(plant: MultibodyPlant, cell: Workcell):
    """The carriage body on the prismatic ``track`` joint (its frame is W's at s = 0), or None
    for a cell without a track."""
    if cell.track is None:
        return None
    instance = plant.AddModelInstance(TRACK)
    carriage = plant.AddRigidBody("carriage", instance, SpatialInertia(
        100.0, np.zeros(3), UnitInertia.SolidBox(1.0, 1.0, 0.2)))
    lo, hi = cell.track.travel
    plant.AddJoint(PrismaticJoint(TRACK, plant.world_frame(), carriage.body_frame(),
                                  cell.track.axis_W, lo, hi))
    return carriage


def _brick_body(plant: MultibodyPlant, name: str, instance, size, roles=("collision", "visual"),
                color=_COLORS["brick"], geometry: str = "brick"):
    """A body whose frame is the top-face centre O of a box brick of ``size`` [m], with a
    collision and/or a visual box (``roles``)."""
    body = plant.AddRigidBody(name, instance,
                              SpatialInertia(BRICK_MASS, np.zeros(3), UnitInertia.SolidBox(*size)))
    X_OC = RigidTransform([0.0, 0.0, -size[2] / 2])
    if "collision" in roles:
        plant.RegisterCollisionGeometry(body, X_OC, Box(*size), geometry, _FRICTION)
    if "visual" in roles:
        plant.RegisterVisualGeometry(body, X_OC, Box(*size), geometry, np.asarray(color))
    return body


def _add_static_geometry(plant: MultibodyPlant, cell: Workcell, carriage=None):
    """Floor (a large box: a HalfSpace breaks signed distances to cylinders), platforms,
    pedestal and safety zone, anchored to the world — the pedestal and the pickup platform to
    the ``carriage`` of a track instead. Returns the floor's geometry id."""
    world = plant.world_body()
    on_carriage = world if carriage is None else carriage
    floor = _register_box(plant, world, RigidTransform([0, 0, -0.05]), [20, 20, 0.1], "floor",
                          _COLORS["floor"])
    for name, box, body in (("pickup_platform", cell.pickup_platform, on_carriage),
                            ("construction_platform", cell.construction_platform, world)):
        _register_box(plant, body, box.X_WC.to_rigid_transform(), box.size, name,
                      _COLORS["platform"])
    r = cell.robot
    if r.pedestal_height > 0:
        p = r.X_WBase.translation() - [0, 0, r.pedestal_height / 2]
        _register_box(plant, on_carriage, RigidTransform(p),
                      [r.pedestal_size_xy[0], r.pedestal_size_xy[1], r.pedestal_height],
                      "pedestal", _COLORS["platform"])
    zone = cell.safety_zone
    _register_box(plant, world, zone.X_WC.to_rigid_transform(), zone.size, "safety_zone",
                  _COLORS["zone"])
    return floor


def _add_tool(plant: MultibodyPlant, cell: Workcell, arm, frame_F):
    """The tool body (frame T) welded to the flange at ``X_FT`` with the boxes of
    :func:`~drake_masonry.scene.tool.tool_boxes`, and the frames P and S."""
    tool = cell.tool
    body = plant.AddRigidBody("tool", arm, SpatialInertia(
        tool.gripper.mass, np.zeros(3), UnitInertia.SolidBox(*tool.gripper.housing_size)))
    plant.WeldFrames(frame_F, body.body_frame(), tool.X_FT.to_rigid_transform())
    color = {"projector": _COLORS["projector"], "laser": _COLORS["laser"]}
    for b in tool_boxes(tool):
        _register_box(plant, body, b.X_TC, b.size, b.name, color.get(b.name, _COLORS["tool"]))
    frame_T = body.body_frame()
    frame_P = plant.AddFrame(FixedOffsetFrame("projector", frame_T,
                                              tool.projector.X_TP.to_rigid_transform()))
    frame_S = plant.AddFrame(FixedOffsetFrame("laser", frame_T,
                                              tool.laser.X_TS.to_rigid_transform()))
    return body, frame_P, frame_S


@dataclass(frozen=True)
class _Bodies:
    """The brick bodies of a scene (see the module docstring)."""

    held: object  # welded to T at X_TO, collision only
    display: dict  # ("held" | "pickup", nominal size) -> visual-only twin, moved when publishing
    bricks: dict  # brick id (and PICKUP_BRICK) -> free body
    nominal: dict  # body index -> size [m] its box was built with


def _add_bricks(plant: MultibodyPlant, arm, frame_T, X_OT: RigidTransform,
                sizes: list[tuple], wall: WallDesign | None) -> _Bodies:
    """The held brick, the wall's bricks, the pickup brick and visual-only twins of the held
    and the pickup brick (one per nominal size in ``sizes`` [m]: Meshcat draws the twin of the
    brick's size). The held and pickup bricks are built at the largest size and reshaped to
    each brick they stand for; they have no visual geometry (an empty gripper is drawn empty)."""
    largest = max(sizes, key=lambda s: float(np.prod(s)))
    held = _brick_body(plant, "held_brick", arm, largest, roles=("collision",),
                       geometry="held_brick")
    plant.WeldFrames(frame_T, held.body_frame(), X_OT.inverse())
    display_instance = plant.AddModelInstance("display")
    display = {(kind, size): _brick_body(plant, f"display_{kind}_{k}", display_instance, size,
                                         roles=("visual",), color=_COLORS[color])
               for kind, color in (("held", "held"), ("pickup", "brick"))
               for k, size in enumerate(sizes)}
    instance = plant.AddModelInstance("bricks")
    bricks = {b.id: _brick_body(plant, f"brick_{b.id}", instance, tuple(b.size))
              for b in (wall.in_build_order() if wall else [])}
    bricks[PICKUP_BRICK] = _brick_body(plant, PICKUP_BRICK, instance, largest,
                                       roles=("collision",))
    nominal = {held.index(): largest, bricks[PICKUP_BRICK].index(): largest}
    nominal.update({bricks[b.id].index(): tuple(b.size) for b in (wall.bricks if wall else [])})
    return _Bodies(held, display, bricks, nominal)


def _park_poses(bodies: _Bodies) -> dict:
    """Where each free brick waits while it is not placed (3 m apart, far below the floor)."""
    return {bid: RigidTransform([3.0 * (k % 10), 3.0 * (k // 10), PARK_Z])
            for k, bid in enumerate(bodies.bricks)}


def _display_park(k: int) -> RigidTransform:
    return RigidTransform([-3.0 * (k + 1), 0.0, PARK_Z])


_HELD = object()  # owner of the held brick's geometry (:func:`_geometry_owners`)


def _geometry_owners(plant: MultibodyPlant, bodies: _Bodies) -> dict:
    """Collision geometry id → the free brick's id (``PICKUP_BRICK`` too) or ``_HELD``, for
    the geometry of the brick bodies (the rest of the scene is never parked)."""
    owners = {gid: _HELD for gid in plant.GetCollisionGeometriesForBody(bodies.held)}
    for bid, body in bodies.bricks.items():
        owners.update({gid: bid for gid in plant.GetCollisionGeometriesForBody(body)})
    return owners


# ------------------------------------------------------------------------------- scene
class Scene(SceneQueries):
    """A workcell + wall diagram, its current state and fast collision/clearance queries.

    Args:
      cell: the workcell.
      wall: the design whose bricks become (parked) bodies; None for an empty cell.
      meshcat: attach a ``MeshcatVisualizer`` (illustration role) to this Meshcat.
      brick_bodies: False builds no body for the wall's bricks (only the held and pickup
        bricks and the display twins of its sizes), for a scene that shows them otherwise
        (:class:`~drake_masonry.scene.local.AnchoredScene`).

    State: :meth:`set_as_built` (placed bricks and the pickup brick), :meth:`set_holding` (the
    held brick's size or an empty gripper), :meth:`set_q` (arm joints). Queries: see
    :class:`~drake_masonry.scene.queries.SceneQueries`.
    """

    def __init__(self, cell: Workcell, wall: WallDesign | None = None,
                 meshcat: Meshcat | None = None, brick_bodies: bool = True):
        self.cell = cell
        self.wall = wall
        self._wall_ids = frozenset(b.id for b in wall.bricks) if wall else frozenset()
        builder = DiagramBuilder()
        plant, scene_graph = AddMultibodyPlantSceneGraph(builder, time_step=0.0)
        self.plant: MultibodyPlant = plant
        self.scene_graph: SceneGraph = scene_graph
        self.carriage = _add_track(plant, cell)
        parser = Parser(plant)
        add_package(parser.package_map())
        ProcessModelDirectives(LoadModelDirectivesFromString(cell_directives(cell)), plant,
                               parser)
        self.arm = plant.GetModelInstanceByName(cell.robot.model)
        self.frame_F = plant.GetFrameByName("flange", self.arm)
        floor = _add_static_geometry(plant, cell, self.carriage)
        self.tool_body, self.frame_P, self.frame_S = _add_tool(plant, cell, self.arm,
                                                               self.frame_F)
        self.frame_T = self.tool_body.body_frame()
        self.X_OT = cell.tool.X_OT.to_rigid_transform()
        self.brick_sizes = sorted({tuple(float(x) for x in b.size) for b in wall.bricks}
                                  if wall else {US_MODULAR_BRICK})
        self._bodies = _add_bricks(plant, self.arm, self.frame_T, self.X_OT, self.brick_sizes,
                                   wall if brick_bodies else None)
        self.held_body = self._bodies.held
        plant.Finalize()
        self._park = _park_poses(self._bodies)
        for bid, body in self._bodies.bricks.items():
            plant.SetDefaultFloatingBaseBodyPose(body, self._park[bid])
        for k, body in enumerate(self._bodies.display.values()):
            plant.SetDefaultFloatingBaseBodyPose(body, _display_park(k))
        self._sets = filter_collisions(plant, scene_graph, self._bodies.bricks.values(),
                                       self._bodies.held, self.arm, self.carriage, floor)
        self.meshcat = meshcat
        if meshcat is not None:
            MeshcatVisualizer.AddToBuilder(
                builder, scene_graph, meshcat,
                MeshcatVisualizerParams(role=Role.kIllustration, prefix="cell"))
        self.diagram = builder.Build()
        self._inspector = scene_graph.model_inspector()
        self.chain = ArmChain(plant, scene_graph, self.arm, self.held_body)
        # pairs at one distance reported, never computed; other one-joint pairs: angle_bounds
        probe, key = (PairProbe(self.diagram, plant, scene_graph, self.arm),
                      cell.robot.model_dump_json() + cell.tool.model_dump_json())
        excluded, others = exclude_fixed_pairs(probe, scene_graph, self.chain, max(
            cell.motion.clearance_margin, cell.motion.place_clearance), model_key=key)
        self.fixed_pairs = [FixedPair(*p) for p in excluded]
        self.angle_bounds = AngleBounds(others, self.chain, probe, key)
        self._contexts: dict[bool, object] = {}  # holding -> diagram context
        self._versions: dict[bool, int] = {}  # context key -> as-built version its bricks show
        self._posed: dict[bool, dict] = {}  # context key -> unparked id -> (X_WO, size)
        self._version = 0
        self._shapes: dict = {}  # (context key, body index) -> box size in that context
        self._names: dict = {}
        self._owner = _geometry_owners(plant, self._bodies)
        self._placed = AsBuiltWall()
        self._pickup: PlacedBrick | None = None
        self._held_size: tuple | None = None
        self._present: tuple = (None, frozenset())
        self._placed_items: tuple = ([], frozenset())  # placed bricks, their items (same order)
        self._items: dict = {}  # brick id -> (X_WO, size, its present_bricks item)
        self._box_of: dict = {}  # brick id -> (X_WO, size, its box in W (2, 3) [m])
        self.q = cell.robot.q_home.copy()
        self.s_track = 0.0  # [m] track position (station) held in every query
        self.set_holding(None)

    # ------------------------------------------------------------------ state handling
    @property
    def brick_bodies(self) -> dict:
        """Brick id (and ``PICKUP_BRICK``) → free body."""
        return self._bodies.bricks

    def _context_for(self, key: bool):
        """The diagram context of an empty (filters on the held brick) or full gripper
        (``key``)."""
        if key not in self._contexts:
            ctx = self.diagram.CreateDefaultContext()
            if not key:
                mgr = self.scene_graph.collision_filter_manager(
                    self.scene_graph.GetMyContextFromRoot(ctx))
                mgr.Apply(CollisionFilterDeclaration().ExcludeBetween(self._sets.held,
                                                                      self._sets.all))
            self._contexts[key] = ctx
            self._posed[key] = {}
        return self._contexts[key]

    def set_holding(self, size) -> None:
        """The held brick's size ``(3,)`` [m] (nominal in validation, measured in adaptive
        execution), or None for an empty gripper. Its box keeps its top face at ``X_TO``."""
        self._held_size = None if size is None else tuple(float(s) for s in size)
        self._activate()

    def _activate(self) -> None:
        """Make the context of the current gripper state the active one."""
        self._ckey = self._held_size is not None
        self.context = self._context_for(self._ckey)
        self.plant_context = self.plant.GetMyContextFromRoot(self.context)
        self.sg_context = self.scene_graph.GetMyContextFromRoot(self.context)
        if self._held_size is not None:
            self._reshape(self.held_body, self._held_size)
        self._sync()

    @property
    def pickup(self) -> PlacedBrick | None:
        """The brick waiting on the pickup platform (:meth:`set_as_built`), or None."""
        return self._pickup

    @property
    def holding(self) -> tuple | None:
        """The held brick's size (3,) [m], or None (empty gripper)."""
        return self._held_size

    def set_as_built(self, as_built: AsBuiltWall, pickup: PlacedBrick | None = None) -> None:
        """Move the brick bodies: placed bricks to their poses at their own sizes, the rest to
        the park.

        ``pickup``: the brick waiting on the pickup platform — the brick about to be picked,
        with its pose and its own size (None = no brick there). It is present only while the
        gripper is empty (once gripped it is the held brick). Bricks of ``as_built`` must be
        bricks of the design.
        """
        unknown = [b.id for b in as_built.bricks if b.id not in self._wall_ids]
        if unknown:
            raise ValueError(f"bricks {unknown} are not part of this scene's wall")
        self._placed = as_built.copy()
        self._pickup = pickup
        self._version += 1
        self._sync()

    def _sync(self) -> None:
        """Bring the active context to the current state: its bricks
        (:meth:`_show_bricks`) if the as-built state changed since, then the arm joints and the
        track."""
        if self._versions.get(self._ckey) != self._version:
            self._show_bricks()
            self._versions[self._ckey] = self._version
        self.plant.SetPositions(self.plant_context, self.arm, self.q)
        if self.carriage is not None:
            self.plant.SetPositions(self.plant_context, self.carriage.model_instance(),
                                    [self.s_track])

    def _show_bricks(self) -> None:
        """Brick bodies whose pose or size differs from the one set in the active context are
        moved (and reshaped), bricks no longer shown go back to the park. The cost grows with
        the shown bricks, not with the parked ones."""
        bricks = self._bodies.bricks
        posed = self._posed[self._ckey]  # brick id -> (X_WO, size) of an unparked brick
        shown = {b.id: b for b in self.shown_bricks()}
        for bid in [bid for bid in posed if bid not in shown]:
            self.plant.SetFreeBodyPose(self.plant_context, bricks[bid], self._park[bid])
            del posed[bid]
        for bid, b in shown.items():
            was = posed.get(bid)
            if was is None or was[0] is not b.X_WO or was[1] is not b.size:
                self._reshape(bricks[bid], tuple(float(x) for x in b.size))
                if was is None or was[0] is not b.X_WO:
                    self.plant.SetFreeBodyPose(self.plant_context, bricks[bid], b.X_WO)
                posed[bid] = (b.X_WO, b.size)

    def set_track(self, s: float) -> None:
        """Hold the track at position ``s`` [m] (a station) for the queries that follow."""
        if self.carriage is None:
            raise ValueError(f"cell '{self.cell.name}' has no track")
        self.s_track = float(s)
        self._sync()

    @property
    def X_WB(self) -> RigidTransform:
        """The robot base pose in W now (at the track's current station)."""
        return self.cell.X_WB(self.s_track)

    def shown_bricks(self) -> list[PlacedBrick]:
        """The free bricks that take part in queries now: the placed ones, and the pickup
        brick (id ``PICKUP_BRICK``) while the gripper is empty."""
        shown = list(self._placed.bricks)
        if self._pickup is not None and self._held_size is None:
            shown.append(PlacedBrick(PICKUP_BRICK, self._pickup.X_WO, self._pickup.size))
        return shown

    def present_bricks(self) -> frozenset:
        """``{(id, X_WO as the bytes of a (3, 4) float array, size (3,) [m])}`` of every free
        brick that takes part in queries now (:meth:`shown_bricks`); the same object until the
        as-built state or the gripper changes."""
        key = (self._version, self._held_size is not None)
        if self._present[0] != key:  # the placed bricks' items: the last set's and the new
            self._placed_items = grown_items(self._placed.bricks, self._placed_items,
                                             self._present_item)
            extra = self.shown_bricks()[len(self._placed.bricks):]  # the pickup brick
            self._present = (key, self._placed_items[1].union(map(self._present_item, extra)))
        return self._present[1]

    def _present_item(self, b: PlacedBrick) -> tuple:
        """The :meth:`present_bricks` item of ``b``, made again only when its pose or size
        object changed (the items of the bricks placed earlier are reused)."""
        was = self._items.get(b.id)
        if was is None or was[0] is not b.X_WO or was[1] is not b.size:
            was = (b.X_WO, b.size, (b.id, b.X_WO.GetAsMatrix34().tobytes(),
                                    tuple(float(x) for x in b.size)))
            self._items[b.id] = was
        return was[2]

    def _reshape(self, body, size: tuple) -> None:
        """Make ``body``'s box (top face at its frame origin) ``size`` in the active context."""
        holding = self._held_size is not None
        key = (self._ckey, body.index())
        if self._shapes.get(key, self._bodies.nominal[body.index()]) == size:
            return
        sg_ctx = self.scene_graph.GetMyMutableContextFromRoot(self.context)
        gids = self.plant.GetCollisionGeometriesForBody(body)
        for gid in gids:
            self.scene_graph.ChangeShape(sg_ctx, self.plant.get_source_id(), gid, Box(*size),
                                         RigidTransform([0.0, 0.0, -size[2] / 2]))
        # ChangeShape drops the geometry's filters in this context: declared again, as built
        decl = self._sets.after_reshape(GeometrySet(gids),
                                        body.index() == self.held_body.index(), holding)
        self.scene_graph.collision_filter_manager(sg_ctx).Apply(decl)
        self._shapes[key] = size

    # -------------------------------------------------------------------- kinematics
    def set_q(self, q: np.ndarray) -> None:
        """Set the arm joint angles [rad] (controller convention)."""
        self.q = np.asarray(q, float)
        self.plant.SetPositions(self.plant_context, self.arm, self.q)

    def X_W(self, frame, q: np.ndarray | None = None) -> RigidTransform:
        """Pose in W of a plant frame (e.g. ``scene.frame_T``) at ``q`` (current if None)."""
        if q is not None:
            self.set_q(q)
        return frame.CalcPoseInWorld(self.plant_context)

    def X_WT(self, q=None) -> RigidTransform:
        return self.X_W(self.frame_T, q)

    @property
    def X_FT(self) -> RigidTransform:
        return self.cell.tool.X_FT.to_rigid_transform()

    # ------------------------------------------------------------- geometry identity
    def geometry_name(self, geometry_id) -> str:
        """The name a query reports for a geometry: the geometry's own name on the world and
        the tool (``floor``, ``finger_left``, ``held_brick``, ...), else its body's name
        (``link_3``, ``brick_c0b1``, ``pickup_brick``)."""
        name = self._names.get(geometry_id)
        if name is None:
            body = self.plant.GetBodyFromFrameId(self._inspector.GetFrameId(geometry_id))
            if body.index() in (self.plant.world_body().index(), self.tool_body.index(),
                                self.held_body.index()) or (
                    self.carriage is not None and body.index() == self.carriage.index()):
                name = self._inspector.GetName(geometry_id).split("::")[-1]
            else:
                name = body.name()
            self._names[geometry_id] = name
        return name

    def is_present(self, geometry_id, query_object=None) -> bool:
        """False for geometry that takes part in no query now: the held brick while the
        gripper is empty, and bricks in the park."""
        qo = self.query_object() if query_object is None else query_object
        body = self.plant.GetBodyFromFrameId(self._inspector.GetFrameId(geometry_id))
        if body.index() == self.held_body.index():
            return self._held_size is not None
        return qo.GetPoseInWorld(geometry_id).translation()[2] > PARK_Z / 2

    def present_ids(self, ids: list, region=None) -> list:
        """The collision geometry ids of ``ids`` that take part in queries now (:meth:`is_present`
        in the active context), in their order, without the free bricks whose boxes keep more
        than 1 mm outside ``region`` (``(lo, hi)`` (3,) [m] corners of an axis-aligned box in W;
        None: keep them all); read from the scene's state (not growing with the parked bricks)."""
        owner, posed = self._owner, self._posed[self._ckey]
        holding = self._held_size is not None
        out = [gid for gid in ids if (o := owner.get(gid)) is None
               or (holding if o is _HELD else o in posed)]
        bricks = [k for k, gid in enumerate(out) if isinstance(owner.get(gid), str)]
        if region is None or not bricks:
            return out
        boxes = np.array([self._brick_box(owner[out[k]], posed[owner[out[k]]]) for k in bricks])
        lo, hi = (np.asarray(c, float) for c in region)
        outside = ((boxes[:, 0] > hi + 1e-3) | (boxes[:, 1] < lo - 1e-3)).any(axis=1)
        drop = {bricks[k] for k in np.flatnonzero(outside)}
        return [gid for k, gid in enumerate(out) if k not in drop]

    def _brick_box(self, bid: str, posed: tuple) -> np.ndarray:
        """``(2, 3)`` [m] box in W of free brick ``bid`` at ``posed = (X_WO, size)`` (cached)."""
        was = self._box_of.get(bid)
        if was is None or was[0] is not posed[0] or was[1] is not posed[1]:
            X_WO, size = posed
            was = (X_WO, size, brick_aabbs([(bid, X_WO.GetAsMatrix34().tobytes(), size)])[0])
            self._box_of[bid] = was
        return was[2]

    # ------------------------------------------------------------------ visualisation
    @property
    def display_bodies(self) -> dict:
        """``("held" | "pickup", nominal size (3,) [m])`` → visual-only display twin."""
        return dict(self._bodies.display)

    def display_twin(self, kind: str, size):
        """The display twin (``kind`` "held" or "pickup") that draws a brick of ``size`` (3,)
        [m]: the twin of the nearest nominal size."""
        nearest = min(self.brick_sizes, key=lambda s: float(np.linalg.norm(np.subtract(
            s, size))))
        return self._bodies.display[(kind, nearest)]

    def publish(self) -> None:
        """Draw the current state in Meshcat: the held brick under the gripper, or the pickup
        brick on its platform, as its :meth:`display_twin`."""
        shown = {}  # twin's body index -> X_WO
        if self._held_size is not None:
            shown[self.display_twin("held", self._held_size).index()] = (
                self.X_WT() @ self.X_OT.inverse())
        elif self._pickup is not None:
            shown[self.display_twin("pickup", self._pickup.size).index()] = self._pickup.X_WO
        for k, body in enumerate(self._bodies.display.values()):
            self.plant.SetFreeBodyPose(self.plant_context, body,
                                       shown.get(body.index(), _display_park(k)))
        self.diagram.ForcedPublish(self.context)
