"""What exists, as typed schemas read from and written to YAML: walls, the workcell, tolerance
configurations, poses, errors and the YAML/CSV input-output helpers.

Nothing in this package builds a Drake diagram or imports trimesh, PIL or scipy.ndimage:
loading a wall or a cell is cheap.
"""
