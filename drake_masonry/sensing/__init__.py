"""Sensing and projection: laser rasters, recorded and simulated scans, brick and course-top
estimates, the projector model and its calibration.
"""
