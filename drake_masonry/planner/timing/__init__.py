"""Time parameterisation of joint and TCP-line motions under joint and TCP-speed limits,
and the dense verification every timed motion passes.

Units: s, rad, m; speeds m/s and rad/s.
"""
