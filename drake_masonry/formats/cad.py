"""The wall as CAD geometry: Rhino ``.3dm`` (``rhino3dm``) and glTF (``trimesh``).

Frames: W world (+z up) = the CAD file's world; O brick (top-face centre); T TCP.
Units: metres in the files (Rhino's unit system is set to metres).

Export (:func:`write_3dm`, :func:`write_gltf`): one closed box per brick on a layer per course
(``course_00``, …), the bricks that failed validation on their own layer ``failed`` in red,
and the plan's TCP targets (every motion's end pose ``X_WT``) as points on the layer
``tcp_targets`` (.3dm; in glTF small spheres). Every brick object is named by its id and
carries the user strings ``id``, ``course``, ``order``, ``status``.

Import (:func:`read_3dm_wall`): boxes (closed Breps or Extrusions with 8 vertices) and block
instances of a box on a layer (default: every layer) become bricks; the build order comes from
the user string ``order`` when every brick has one, else course by course (courses from the
heights) in file order; the course from a user string ``course`` where present. Objects that
are not flat boxes are named in the returned list of what could not be read.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from pydrake.math import RigidTransform

from drake_masonry.formats import optional_module
from drake_masonry.formats.boxes import (
    ImportedBrick,
    box_corners,
    brick_from_corners,
    wall_from_bricks,
)
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import atomic_write_bytes
from drake_masonry.spec.wall import WallDesign

COURSE_COLOURS = [(196, 98, 62), (176, 84, 52), (206, 120, 80)]  # brick reds, by course
FAILED_COLOUR = (230, 20, 20)
TARGET_COLOUR = (30, 90, 220)


@dataclass(frozen=True)
class CadBrick:
    id: str
    course: int
    order: int
    X_WO: RigidTransform
    size: tuple
    failed: bool


def cad_bricks(wall: WallDesign, plan=None) -> list[CadBrick]:
    """The wall's bricks for export: as designed, or as planned (targets and failures)."""
    tasks = {t.brick_id: t for t in plan.tasks} if plan is not None else {}
    out = []
    for b in wall.in_build_order():
        task = tasks.get(b.id)
        X_WO = task.X_WOtarget if task is not None else b.X_WOdesign
        out.append(CadBrick(b.id, b.course, b.order, X_WO, tuple(b.size),
                            task is not None and not task.ok))
    return out


def tcp_targets(plan) -> np.ndarray:
    """``(n, 3)`` [m] end positions of every motion of the plan (empty without a plan)."""
    if plan is None:
        return np.zeros((0, 3))
    pts = [m.X_WT_end.translation() for t in plan.tasks for m in t.motions()]
    return np.array(pts) if pts else np.zeros((0, 3))


def _rhino():
    return optional_module("rhino3dm", "Rhino files")


def _layer(r, model, name: str, colour) -> int:
    layer = r.Layer()
    layer.Name = name
    layer.Color = (*colour, 255)
    return model.Layers.Add(layer)


def _brep_box(r, X_WO: RigidTransform, size):
    L, w, h = size
    brep = r.Brep.CreateFromBox(r.Box(r.BoundingBox(-L / 2, -w / 2, -h, L / 2, w / 2, 0.0)))
    M = X_WO.GetAsMatrix4()
    xf = r.Transform(1.0)
    for i in range(4):
        for j in range(4):
            setattr(xf, f"M{i}{j}", float(M[i, j]))
    brep.Transform(xf)
    return brep


def build_3dm(bricks: list[CadBrick], targets: np.ndarray):
    """A ``rhino3dm.File3dm`` of the bricks (a layer per course, failures apart) and targets."""
    r = _rhino()
    model = r.File3dm()
    model.Settings.ModelUnitSystem = r.UnitSystem.Meters
    layers: dict[str, int] = {}
    for b in bricks:
        name = "failed" if b.failed else f"course_{b.course:02d}"
        if name not in layers:
            colour = FAILED_COLOUR if b.failed else COURSE_COLOURS[b.course % 3]
            layers[name] = _layer(r, model, name, colour)
        attrs = r.ObjectAttributes()
        attrs.LayerIndex = layers[name]
        attrs.Name = b.id
        for key, value in (("id", b.id), ("course", b.course), ("order", b.order),
                           ("status", "failed" if b.failed else "ok")):
            attrs.SetUserString(key, str(value))
        model.Objects.AddBrep(_brep_box(r, b.X_WO, b.size), attrs)
    if len(targets):
        attrs = r.ObjectAttributes()
        attrs.LayerIndex = _layer(r, model, "tcp_targets", TARGET_COLOUR)
        for p in targets:
            model.Objects.AddPoint(r.Point3d(*map(float, p)), attrs)
    return model


def write_3dm(path: str | Path, bricks: list[CadBrick], targets: np.ndarray) -> None:
    """Write a Rhino 7 ``.3dm`` file (atomically)."""
    import tempfile

    model = build_3dm(bricks, targets)
    with tempfile.TemporaryDirectory() as tmp:
        tmp_file = Path(tmp) / "wall.3dm"
        if not model.Write(str(tmp_file), 7):
            raise InputError(f"{path}: rhino3dm could not write the file")
        atomic_write_bytes(path, tmp_file.read_bytes())


def _colour_mesh(mesh, colour):
    mesh.visual.face_colors = np.tile([*colour, 255], (len(mesh.faces), 1))
    return mesh


def write_gltf(path: str | Path, bricks: list[CadBrick], targets: np.ndarray) -> None:
    """Write a binary glTF (``.glb``) scene: a node per brick, named by its id."""
    import trimesh

    scene = trimesh.Scene()
    for b in bricks:
        box = trimesh.creation.box(extents=b.size)
        box.apply_translation([0.0, 0.0, -b.size[2] / 2])
        box.apply_transform(b.X_WO.GetAsMatrix4())
        colour = FAILED_COLOUR if b.failed else COURSE_COLOURS[b.course % 3]
        scene.add_geometry(_colour_mesh(box, colour), node_name=b.id, geom_name=b.id)
    for i, p in enumerate(targets):
        dot = trimesh.creation.icosphere(subdivisions=1, radius=0.004)
        dot.apply_translation(p)
        scene.add_geometry(_colour_mesh(dot, TARGET_COLOUR), node_name=f"tcp_target_{i}")
    atomic_write_bytes(path, scene.export(file_type="glb"))


def read_gltf_bricks(path: str | Path) -> list[ImportedBrick]:
    """Bricks (nodes whose mesh is a box) of a glTF written by :func:`write_gltf`."""
    import trimesh

    scene = trimesh.load(str(path), force="scene")
    out = []
    for node in scene.graph.nodes_geometry:
        if node.startswith("tcp_target_"):
            continue
        T, geom = scene.graph[node]
        mesh = scene.geometry[geom]
        p = trimesh.transform_points(np.unique(np.round(mesh.vertices, 12), axis=0), T)
        X_WO, size = brick_from_corners(p, f"{path}: {node}")
        out.append(ImportedBrick(node, X_WO, size))
    return out


# ------------------------------------------------------------------------------- import
def _object_corners(r, model, obj) -> np.ndarray | None:
    geo = obj.Geometry
    if isinstance(geo, r.Extrusion):
        geo = geo.ToBrep(False)
    if isinstance(geo, r.Brep):
        pts = [(v.Location.X, v.Location.Y, v.Location.Z) for v in geo.Vertices]
        return np.array(pts) if len(pts) == 8 else None
    if isinstance(geo, r.InstanceReference):
        return _instance_corners(r, model, geo)
    return None


def _instance_corners(r, model, ref) -> np.ndarray | None:
    idef = model.InstanceDefinitions.FindId(ref.ParentIdefId)
    if idef is None:
        return None
    ids = set(str(i) for i in idef.GetObjectIds())
    members = [o for o in model.Objects if str(o.Attributes.Id) in ids]
    if len(members) != 1:
        return None
    local = _object_corners(r, model, members[0])
    if local is None:
        return None
    xf = ref.Xform
    M = np.array([[getattr(xf, f"M{i}{j}") for j in range(4)] for i in range(4)])
    return (M[:3, :3] @ local.T).T + M[:3, 3]


def _user_int(attrs, key: str) -> int | None:
    raw = attrs.GetUserString(key)
    return int(raw) if raw is not None and raw.strip().isdigit() else None


def read_3dm_wall(path: str | Path, name: str | None = None, layer: str | None = None,
                  **wall_fields) -> tuple[WallDesign, list[str]]:
    """(validated wall, what could not be read) from a Rhino ``.3dm`` file."""
    r = _rhino()
    if not Path(path).is_file():
        raise InputError(f"{path}: file not found")
    model = r.File3dm.Read(str(path))
    if model is None:
        raise InputError(f"{path}: not a Rhino .3dm file")
    names = sorted({model.Layers[k].Name for k in range(len(model.Layers))})
    if layer is not None and layer not in names:
        raise InputError(f"{path}: no layer {layer!r} (its layers: "
                         f"{', '.join(repr(n) for n in names) or 'none'})")
    bricks, skipped = [], []
    for i, obj in enumerate(model.Objects):
        attrs = obj.Attributes
        if attrs.IsInstanceDefinitionObject:
            continue
        layer_name = model.Layers[attrs.LayerIndex].Name
        if layer is not None and layer_name != layer:
            continue
        bid = attrs.GetUserString("id") or attrs.Name or f"object{i}"
        corners = _object_corners(r, model, obj)
        if corners is None:
            if layer_name != "tcp_targets":
                skipped.append(f"{bid} on layer '{layer_name}': "
                               f"{type(obj.Geometry).__name__} is not a box")
            continue
        try:
            X_WO, size = brick_from_corners(corners, f"{path}: {bid}")
        except InputError as e:
            skipped.append(f"{bid}: {str(e).split(': ')[-1]}")
            continue
        bricks.append(ImportedBrick(bid, X_WO, size, _user_int(attrs, "order"),
                                    _user_int(attrs, "course")))
    wall = wall_from_bricks(bricks, name or Path(path).stem, str(path), **wall_fields)
    return wall, skipped


def brick_corners_for(b: CadBrick) -> np.ndarray:
    """The 8 corners [m] of an exported brick (the box written to the file)."""
    return box_corners(b.X_WO, b.size)
