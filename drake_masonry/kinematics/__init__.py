"""Arm kinematics: one solver class per family (UR: DH, OPW: spherical wrist), the cell's TCP,
Drake IK and dense IK along straight TCP lines.

Frames: B robot base (the controller's base frame), F flange, T TCP. Units: m, rad.
"""
