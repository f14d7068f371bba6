"""Sensing and projection: laser rasters (``raster``), recorded scans (``scan``), simulated
scans (``scan_sim``), brick and course-top estimates (``brick_estimate``, ``course_top``), the
projector's pinhole model (``projector``), its footprint images (``footprint_image``) and its
calibration (``calibration``).
"""
