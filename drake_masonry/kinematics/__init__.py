"""Arm kinematics: one solver class per family (``ur.URKinematics``: DH, ``opw.OPWKinematics``:
spherical wrist) on ``base.ArmKinematics``, batched analytic IK, the shipped arms (``arm``), the
cell's TCP, Drake IK, dense IK along straight lines and URDFs written from the kinematics.

Frames: B robot base (the controller's base frame), F flange, T TCP. Units: m, rad.
"""
