"""The command-line interface: ``drake-masonry COMMAND``; commands live in :mod:`.commands`.
"""
