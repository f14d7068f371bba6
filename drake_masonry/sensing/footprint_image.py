"""Footprint images: the picture the projector shows, a black image with the brick's outline.

Frames: W world, P projector optical frame (see :mod:`drake_masonry.sensing.projector`).
Units: points in metres; image coordinates in pixels ``(u·width, v·height)``, where pixel
``(i, j)`` covers ``[i, i+1) × [j, j+1)``; colours RGB 0–255.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import Iterable

import numpy as np
from PIL import Image, ImageDraw, ImageFont
from pydrake.math import RigidTransform

from drake_masonry.sensing.projector import Projector, as_points, displayable, project
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import atomic_output


@dataclasses.dataclass(frozen=True)
class RenderStyle:
    """How a footprint is drawn (colours are RGB 0–255)."""

    line_width_px: int = 4  #: outline width [px]; 0 draws no outline
    line_color: tuple[int, int, int] = (255, 255, 255)
    fill_color: tuple[int, int, int] | None = None  #: None leaves the inside black
    text_color: tuple[int, int, int] = (255, 255, 255)
    text_size_px: int = 48


def _font(size: int):
    """Pillow's default font at ``size`` [px] (fixed size before Pillow 10.1)."""
    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        return ImageFont.load_default()


def render_footprint(projector: Projector, Q_W, X_WP: RigidTransform,
                     brick_id: str | None = None, style: RenderStyle = RenderStyle()
                     ) -> Image.Image:
    """The RGB image the projector shows: black, with the footprint polygon (and brick id).

    Vertex ``j`` is drawn at pixel coordinates ``px_j`` (so the pixel whose centre is nearest
    ``px_j`` is lit). Raises :class:`InputError` when the footprint is not displayable.
    """
    Q = as_points(Q_W, "Q_W")
    if not displayable(projector, Q, X_WP):
        raise InputError(f"brick {brick_id}: footprint does not fit the projector image"
                         if brick_id is not None else "footprint does not fit the projector image")
    _, px = project(projector, Q, X_WP)
    img = Image.new("RGB", (projector.width, projector.height), (0, 0, 0))
    draw = ImageDraw.Draw(img)
    # Pillow addresses pixel centres at integer coordinates: shift by half a pixel.
    verts = [(float(x) - 0.5, float(y) - 0.5) for x, y in px]
    if style.fill_color is not None:
        draw.polygon(verts, fill=tuple(style.fill_color))
    if style.line_width_px > 0:
        draw.line(verts + [verts[0]], fill=tuple(style.line_color), width=style.line_width_px,
                  joint="curve")
    if brick_id is not None:
        cx, cy = px.mean(axis=0)
        draw.text((float(cx), float(cy)), str(brick_id), fill=tuple(style.text_color),
                  font=_font(style.text_size_px), anchor="mm")
    return img


def write_footprint_pngs(projector: Projector,
                         cues: Iterable[tuple[str, np.ndarray, RigidTransform]],
                         out_dir: str | os.PathLike, style: RenderStyle = RenderStyle(),
                         draw_id: bool = True) -> list[Path]:
    """One PNG per brick, ``<out_dir>/footprint_<id>.png``, from ``(brick_id, Q_W, X_WP)``."""
    paths = []
    for brick_id, Q_W, X_WP in cues:
        img = render_footprint(projector, Q_W, X_WP, str(brick_id) if draw_id else None, style)
        path = Path(out_dir) / f"footprint_{brick_id}.png"
        with atomic_output(path, "wb") as f:
            img.save(f, format="PNG")
        paths.append(path)
    return paths
