"""The Drake scene: one diagram per (cell, wall), its collision/clearance/ray queries and the
conservative sweep checker.
"""
