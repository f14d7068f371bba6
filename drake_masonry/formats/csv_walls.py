"""A wall as a CSV of bricks: one row per brick.

Frames: W world (+z up), O brick (origin at the centre of the **top** face). Units are stated
in the header: every length column ends in ``_mm`` or ``_m`` (all lengths of a file use one
unit), the yaw column is ``yaw_deg``.

=============================  ===========================================================
column                         meaning
=============================  ===========================================================
``id``                         unique brick id
``x, y, z`` + ``_mm``/``_m``   position of the top-face centre ``p_WO`` in W
``yaw_deg``                    rotation about +z of W [deg] (bricks are laid flat)
``length, width, height``      brick size (+ the same unit suffix)
``course`` (optional)          course index, 0 on the platform (default: from the heights)
``order`` (optional)           build order (default: course by course, in file order)
=============================  ===========================================================

Example::

    id,x_mm,y_mm,z_mm,yaw_deg,length_mm,width_mm,height_mm,course,order
    c0b0,97,46,457.8,0,194,92,57,0,0
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path

from drake_masonry.formats.boxes import ImportedBrick, wall_from_bricks
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import CsvRow, atomic_write_text, read_csv
from drake_masonry.spec.poses import yaw_of, yaw_transform
from drake_masonry.spec.wall import WallDesign

LENGTHS = ("x", "y", "z", "length", "width", "height")
UNITS = {"mm": 1e-3, "m": 1.0}


def _unit(header, path) -> tuple[str, float]:
    """The unit suffix of the length columns (all ``_mm`` or all ``_m``) and its scale."""
    found = {c.rsplit("_", 1)[1] for c in header if "_" in c and c.rsplit("_", 1)[0] in LENGTHS}
    if len(found) != 1 or next(iter(found)) not in UNITS:
        raise InputError(f"{path}: the length columns must all end in _mm or _m "
                         f"({', '.join(f'{n}_mm' for n in LENGTHS)}), got {list(header)}")
    suffix = found.pop()
    return suffix, UNITS[suffix]


def _optional_int(row: CsvRow, col: str) -> int | None:
    raw = row.cells.get(col, "")
    if not raw:
        return None
    if not raw.isdigit():
        raise row.error(col, f"expected a whole number >= 0, got {raw!r}")
    return int(raw)


def read_csv_bricks(path: str | Path) -> list[ImportedBrick]:
    """The bricks of a CSV file (see the module docstring for the columns)."""
    rows = read_csv(path, ["id", "yaw_deg"], rows_called="bricks")
    header = list(rows[0].cells)
    suffix, scale = _unit(header, path)
    missing = [f"{n}_{suffix}" for n in LENGTHS if f"{n}_{suffix}" not in header]
    if missing:
        raise InputError(f"{path}: missing column(s) {', '.join(missing)}")
    out = []
    for row in rows:
        bid = row.cells["id"]
        if not bid:
            raise row.error("id", "empty")
        v = {n: row.number(f"{n}_{suffix}") * scale for n in LENGTHS}
        yaw = math.radians(row.number("yaw_deg"))
        size = (v["length"], v["width"], v["height"])
        if min(size) <= 0:
            raise row.error(None, f"brick '{bid}': size must be > 0, got {size} m")
        out.append(ImportedBrick(bid, yaw_transform(yaw, (v["x"], v["y"], v["z"])), size,
                                 _optional_int(row, "order"), _optional_int(row, "course")))
    return out


def read_csv_wall(path: str | Path, name: str | None = None, **wall_fields) -> WallDesign:
    """A validated wall design from a CSV of bricks (``wall_fields``: gap, adhesive,
    platform_z [m], see :func:`drake_masonry.formats.boxes.wall_from_bricks`)."""
    return wall_from_bricks(read_csv_bricks(path), name or Path(path).stem, str(path),
                            **wall_fields)


def wall_to_csv(wall: WallDesign, unit: str = "mm") -> str:
    """The CSV text of a wall's bricks in build order, lengths in ``unit`` ("mm" or "m")."""
    scale = 1.0 / UNITS[unit]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["id"] + [f"{n}_{unit}" for n in ("x", "y", "z")] + ["yaw_deg"]
               + [f"{n}_{unit}" for n in ("length", "width", "height")] + ["course", "order"])
    for b in wall.in_build_order():
        p = b.X_WOdesign.translation()
        w.writerow([b.id] + [repr(float(x * scale)) for x in p]
                   + [repr(math.degrees(yaw_of(b.X_WOdesign.rotation())))]
                   + [repr(float(s * scale)) for s in b.size] + [b.course, b.order])
    return buf.getvalue()


def write_csv_wall(wall: WallDesign, path: str | Path, unit: str = "mm") -> None:
    atomic_write_text(path, wall_to_csv(wall, unit))
