"""The project's model package ``drake_masonry_models`` (the ``models/`` directory).

Frames: none (file locations only). Units: none.

Every model of the project is addressed as ``package://drake_masonry_models/<path>``; register the
package once per parser with :func:`add_package` (``drake_models`` is never used: no download).
An OPW arm given by a cell's ``robot.opw`` block has no shipped model: :func:`robot_model_url`
writes its URDF (from :mod:`drake_masonry.kinematics.urdf`) into the temporary directory.
"""

from __future__ import annotations

import hashlib
import tempfile
from pathlib import Path

from pydrake.multibody.parsing import PackageMap

from drake_masonry import MODELS_DIR
from drake_masonry.kinematics.arm import ARMS, robot_arm
from drake_masonry.kinematics.urdf import arm_urdf
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import atomic_write_text

#: The ``package://`` name of ``models/`` (the ``<name>`` in ``models/package.xml``).
PACKAGE_NAME = "drake_masonry_models"


#: Arm model name → URDF path inside the package (every shipped arm of
#: :data:`drake_masonry.kinematics.arm.ARMS`).
ARM_MODEL_FILES = {name: f"{name}/{name}.urdf" for name in ARMS}


#: Arm model name → model directives that weld the arm's ``base_link`` to the world at identity.
ARM_DIRECTIVES_FILES = {name: f"{name}/{name}.dmd.yaml" for name in ARMS}


def add_package(package_map: PackageMap) -> None:
    """Add ``drake_masonry_models`` → ``MODELS_DIR`` to ``package_map`` unless it is there already.

    Use as ``add_package(parser.package_map())``. An existing entry that points elsewhere is left
    alone (Drake would refuse a conflicting ``Add``).
    """
    if not package_map.Contains(PACKAGE_NAME):
        package_map.Add(PACKAGE_NAME, str(MODELS_DIR))


def _check_arm(name: str) -> None:
    if name not in ARM_MODEL_FILES:
        raise InputError(f"unknown arm model {name!r}; known: {', '.join(sorted(ARM_MODEL_FILES))}")


def arm_model_url(name: str) -> str:
    """``package://`` URL of an arm's URDF, e.g. ``package://drake_masonry_models/ur10e/ur10e.urdf``."""
    _check_arm(name)
    return f"package://{PACKAGE_NAME}/{ARM_MODEL_FILES[name]}"


def arm_directives_url(name: str) -> str:
    """``package://`` URL of an arm's stand-alone model directives (``*.dmd.yaml``)."""
    _check_arm(name)
    return f"package://{PACKAGE_NAME}/{ARM_DIRECTIVES_FILES[name]}"


def robot_model_url(robot) -> str:
    """URL of the URDF of a cell's ``robot:`` block: the shipped model's ``package://`` URL, or
    for ``model: opw`` a ``file://`` URL of the URDF generated from ``robot.opw`` (written once
    per parameter set into the temporary directory, named by a hash of the text)."""
    if robot.model != "opw":
        return arm_model_url(robot.model)
    text = arm_urdf(robot_arm(robot), robot.opw.mass)
    digest = hashlib.sha256(text.encode()).hexdigest()[:16]
    path = Path(tempfile.gettempdir()) / "drake_masonry_models" / f"{robot.opw.name}_{digest}.urdf"
    if not path.exists():
        path.parent.mkdir(parents=True, exist_ok=True)
        atomic_write_text(path, text)
    return path.as_uri()
