"""The wall designs shipped in ``planning/walls/``, each regenerable from its generator.

Units: metres (see :mod:`drake_masonry.spec.wall`).
"""

from __future__ import annotations

from pathlib import Path

from drake_masonry.spec.bonds import generate, shipped_specs
from drake_masonry.spec.wall import WallDesign
from drake_masonry.spec.wall import shipped_walls as straight_walls


def shipped_walls() -> dict[str, WallDesign]:
    """Every shipped design by file stem: the straight walls and the generated ones."""
    walls = dict(straight_walls())
    walls.update({name: generate(spec) for name, spec in shipped_specs().items()})
    return walls


def regenerate(directory: str | Path) -> list[Path]:
    """Write every shipped design into ``directory`` (``planning/walls``)."""
    paths = []
    for name, design in shipped_walls().items():
        path = Path(directory) / f"{name}.yaml"
        design.save(path)
        paths.append(path)
    return paths
