"""Where ``drake-masonry run`` writes beside its event log ``<log>``: the state saved after every
brick, ``<log>.state.json`` (a rerun resumes from it), and each brick's program and footprint
image in ``<log>_bricks/``. One place for both names: the online loop writes them and the
command line checks them before the run starts.
"""

from __future__ import annotations

from pathlib import Path


def state_path(log) -> Path:
    """``<log>.state.json``: the log's suffix replaced (``build/run.csv`` →
    ``build/run.state.json``)."""
    return Path(log).with_suffix(".state.json")


def bricks_dir(log) -> Path:
    """``<log>_bricks/`` beside the log, named after its stem (``build/run_bricks``)."""
    log = Path(log)
    return log.parent / f"{log.stem}_bricks"
