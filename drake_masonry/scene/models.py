"""The project's model package ``drake_masonry_models`` (the ``models/`` directory).

Frames: none (file locations only). Units: none.

Every model of the project is addressed as ``package://drake_masonry_models/<path>``; register the
package once per parser with :func:`add_package` (``drake_models`` is never used: no download).
"""

from __future__ import annotations

from pathlib import Path

from pydrake.multibody.parsing import PackageMap

from drake_masonry import MODELS_DIR
from drake_masonry.spec.errors import InputError

#: The ``package://`` name of ``models/`` (the ``<name>`` in ``models/package.xml``).
PACKAGE_NAME = "drake_masonry_models"


#: Arm model name → URDF path inside the package.
ARM_MODEL_FILES = {
    "ur10e": "ur10e/ur10e.urdf",
    "irb4600": "irb4600/irb4600.urdf",
}


#: Arm model name → model directives that weld the arm's ``base_link`` to the world at identity.
ARM_DIRECTIVES_FILES = {
    "ur10e": "ur10e/ur10e.dmd.yaml",
    "irb4600": "irb4600/irb4600.dmd.yaml",
}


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


def model_path(relative: str) -> Path:
    """Absolute path of a file inside ``models/`` (for tools that do not resolve ``package://``)."""
    return MODELS_DIR / relative
