"""Time parameterisation of joint and TCP-line motions under joint limits and the TCP speed
cap, and the dense verification every timed motion passes.

The API is a few nouns: a :class:`~drake_masonry.planner.timing.options.TimingOptions` in
(caps, sampling periods, method), a :class:`~drake_masonry.plan.Timing` out whose
``trajectory`` is one of the declared types of
:mod:`~drake_masonry.planner.timing.trajectories`.

- JointMove: :func:`~drake_masonry.planner.timing.joint_move.time_joint_move` — Ruckig,
  phase-synchronised and jerk-limited, on the joint-space line; the TCP cap enforced by
  cruise limits and exact time scaling.
- LinearMove: :func:`~drake_masonry.planner.timing.path_move.time_path` — a jerk-limited
  1-DOF Ruckig profile of the path parameter along a C2 spline through the IK samples. Drake
  TOPP-RA (``AddFrameTranslationalSpeedLimit``, dense grid, ``kInterpolation``) runs instead
  only for a TCP model that is an arm-only Drake plant (``PlantTcpModel``); the planner
  passes its analytic TCP model, so its LinearMoves are always Ruckig-timed.
- Every result is sampled every ``TimingOptions.verify_dt`` (1 ms):
  :func:`~drake_masonry.planner.timing.verify.verify`. The trajectories evaluate position,
  velocity and acceleration in one vectorised pass over all samples (Ruckig's phases, the
  spline's segment coefficients); a joint move's 1 ms line check and its 1 ms verification
  share one evaluation.

Frames: W world, T TCP. Units: s, rad, m; speeds m/s and rad/s.
"""
