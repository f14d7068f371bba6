"""The build planner: the named frames of each brick cycle, the motions between them, their
timing (Ruckig, TOPP-RA) and checks, assembled into a BuildPlan.
"""
