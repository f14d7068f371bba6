"""The adaptive build on line: one brick at a time, scanned, corrected, re-checked, programmed
and placed (``drake-masonry run``).

Frames: W world, T TCP, O brick (top-face centre). Units: m, rad, s.

- :class:`~drake_masonry.run.loop.OnlineRun` — the per-brick state machine and its event log;
- :class:`~drake_masonry.run.state.RunState` — the state persisted after every brick (resume);
- :class:`~drake_masonry.run.backend.Backend` — the cell it drives:
  :class:`~drake_masonry.run.backend.SimBackend` (``sim``, no hardware),
  :class:`~drake_masonry.run.hardware.UrRtdeBackend` (``ur-rtde``) and
  :class:`~drake_masonry.run.hardware.AbbRwsBackend` (``abb-rws``), optional extras.

See ``docs/run.md``.
"""
