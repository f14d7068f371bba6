"""The file formats designers already use: brick lists in CSV, COMPAS data (``compas`` /
``compas_model`` JSON), Rhino ``.3dm`` (``rhino3dm``) and glTF (``trimesh``).

Imports read a file into a validated :class:`~drake_masonry.spec.wall.WallDesign` and name what
they could not read; exports write the as-designed or as-built wall (and the TCP targets of a
plan) for Rhino/Grasshopper or a web viewer. ``compas``, ``compas_model`` and ``rhino3dm`` are
an optional extra (``pip install drake_masonry[formats]``).
"""


def optional_module(name: str, what: str):
    """Import the optional dependency ``name`` or raise an InputError saying how to install it
    (``what``: the files that need it)."""
    import importlib

    from drake_masonry.spec.errors import InputError

    try:
        return importlib.import_module(name)
    except ImportError:  # depends on the installed extras
        raise InputError(f"{what} need the optional extra: pip install "
                         f"'drake_masonry[formats]' ({name})") from None
