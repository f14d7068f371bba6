"""Reports: terminal tables, matplotlib figures, Meshcat HTML, adhesive coverage and process logs.
"""
