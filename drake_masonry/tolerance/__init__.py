"""Tolerance analysis: the true world of a trial, the adaptive correction, the physics of
execution and the Monte Carlo study with its summary.
"""
