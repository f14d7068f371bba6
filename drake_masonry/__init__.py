"""drake_masonry: planning and verification of adaptive human-robot brickwork on Drake.

Frames (monogram notation, see Drake's *Multibody Terminology and Notation*):
W world, B robot base, F robot flange, T tool centre point (TCP), P projector optical frame,
S laser sensor, O brick (origin at the centre of the brick's top face, +z up, +x along its length).
Units: metres, radians, seconds, kilograms inside the code.
"""

import site
import sys
from pathlib import Path

__version__ = "0.1.0"


def _data_root() -> Path:
    """Where ``models/`` and ``planning/`` are: next to the package in a source checkout (or an
    editable install), else the data files of an installed wheel
    (``<prefix>/share/drake_masonry``, or the user base for ``pip install --user``)."""
    checkout = Path(__file__).resolve().parent.parent
    candidates = [checkout, Path(sys.prefix) / "share" / "drake_masonry",
                  Path(site.USER_BASE or "") / "share" / "drake_masonry"]
    for root in candidates:
        if (root / "models" / "package.xml").is_file() and (root / "planning").is_dir():
            return root
    return checkout


#: Root of the data: the robot models (``models/``) and the shipped inputs (``planning/``).
DATA_ROOT = _data_root()
MODELS_DIR = DATA_ROOT / "models"
PLANNING_DIR = DATA_ROOT / "planning"
