"""Tolerance analysis: the true world of a trial (``world``), its measurements (``sensors``),
the adaptive correction (``correction``), the exact geometry of flat bricks and vertical
fingers (``geometry``), the physics of execution (``physics``), the Monte Carlo study on every
core (``study``) with its summary (``summary``), and sweeps of studies on Dask (``sweep``).

Frames: W world, O brick (top-face centre), T TCP. Units: metres [m], radians [rad].
"""
