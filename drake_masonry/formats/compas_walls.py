"""COMPAS data: a ``compas_model`` Model of box elements, or a list of ``compas`` Boxes.

Frames: W world = the COMPAS model's world frame (+z up), O brick (top-face centre). Units:
metres (COMPAS is unit-less; a file in millimetres is read with ``scale=1e-3``).

Read (:func:`read_compas_wall`): the file is loaded with :func:`compas.json_load`; every element
of a :class:`compas_model.models.Model` whose geometry is a box (8 vertices), or every
:class:`compas.geometry.Box` of a list, becomes a brick: its corners in W (element geometry
through the element's model transformation) give the brick's pose and size
(:func:`drake_masonry.formats.boxes.brick_from_corners`). The element's ``name`` is the brick
id; the build order is course by course (courses from the bottom heights), in the
model's element order within a course. What is not a flat box is named in the report and skipped.

Write (:func:`write_compas_wall`): a Model of :class:`compas_model.elements.BeamElement` boxes,
one per brick in build order, ``name`` = the brick id (a beam's local z is the brick's
length axis, x its width, y up).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_masonry.formats import optional_module
from drake_masonry.formats.boxes import ImportedBrick, brick_from_corners, wall_from_bricks
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.wall import WallDesign


def _require():
    optional_module("compas_model", "COMPAS files")
    return optional_module("compas", "COMPAS files")


def _element_corners(element) -> np.ndarray:
    geometry = element.elementgeometry
    p_local = np.asarray(geometry.vertices_attributes("xyz"), float)
    X = np.asarray(element.modeltransformation.matrix, float)
    return (X[:3, :3] @ p_local.T).T + X[:3, 3]


def _items(data, source: str):
    from compas.geometry import Box
    from compas_model.models import Model

    if isinstance(data, Model):
        for i, e in enumerate(data.elements()):
            yield i, e.name or f"element{i}", lambda e=e: _element_corners(e)
    elif isinstance(data, (list, tuple)):
        for i, b in enumerate(data):
            if not isinstance(b, Box):
                yield i, f"item{i}", None
                continue
            yield i, b.name if b.name and b.name != "Box" else f"box{i}", (
                lambda b=b: np.asarray(b.points, float))
    else:
        raise InputError(f"{source}: expected a compas_model Model or a list of compas Boxes, "
                         f"got {type(data).__name__}")


def read_compas_wall(path: str | Path, name: str | None = None, scale: float = 1.0,
                     **wall_fields) -> tuple[WallDesign, list[str]]:
    """(validated wall, what could not be read) from a COMPAS JSON file."""
    compas = _require()
    try:
        data = compas.json_load(str(path))
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except Exception as e:  # compas raises plain exceptions for malformed data
        raise InputError(f"{path}: not COMPAS data ({type(e).__name__}: {e})") from None
    bricks, skipped = [], []
    for _, bid, corners in _items(data, str(path)):
        try:
            if corners is None:
                raise InputError("not a box")
            p = corners() * scale
            X_WO, size = brick_from_corners(p, f"{path}: {bid}")
        except InputError as e:
            skipped.append(f"{bid}: {str(e).split(': ')[-1]}")
            continue
        except Exception as e:
            skipped.append(f"{bid}: no box geometry ({type(e).__name__})")
            continue
        bricks.append(ImportedBrick(bid, X_WO, size))
    wall = wall_from_bricks(bricks, name or Path(path).stem, str(path), **wall_fields)
    return wall, skipped


def wall_to_compas_model(wall: WallDesign):
    """A :class:`compas_model.models.Model` with one BeamElement box per brick."""
    _require()
    from compas.geometry import Frame, Transformation
    from compas_model.elements import BeamElement
    from compas_model.models import Model

    model = Model(name=wall.name)
    for b in wall.in_build_order():
        L, w, h = b.size
        X = b.X_WOdesign
        d = X.rotation().col(0)  # length axis
        n = X.rotation().col(1)  # width axis
        start = X.translation() - d * (L / 2) - np.array([0.0, 0.0, h / 2])
        frame = Frame(start.tolist(), n.tolist(), [0.0, 0.0, 1.0])
        model.add_element(BeamElement(width=w, depth=h, length=L,
                                      transformation=Transformation.from_frame(frame),
                                      name=b.id))
    return model


def write_compas_wall(wall: WallDesign, path: str | Path) -> None:
    """Write the wall as COMPAS JSON (a compas_model Model)."""
    compas = _require()
    from drake_masonry.spec.io import atomic_write_text

    atomic_write_text(path, compas.json_dumps(wall_to_compas_model(wall)))
