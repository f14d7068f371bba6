"""The planner's per-phase stopwatch: blocks add up per phase, nested blocks each count, a
block left by an exception still counts."""

import pytest

from drake_masonry.planner import stopwatch as sw


def test_stopwatch_adds_each_block_to_its_phase(monkeypatch):
    clock = iter([1.0, 1.5, 2.0, 2.25, 2.5, 4.0, 10.0, 10.125])
    monkeypatch.setattr(sw.time, "perf_counter", lambda: next(clock))
    s = sw.Stopwatch()
    with s("ik"):  # 1.0 -> 1.5
        pass
    with s("collision"):  # 2.0 ... 4.0, with a timing block 2.25 -> 2.5 inside
        with s("timing"):
            pass
    with pytest.raises(ValueError), s("ik"):  # 10.0 -> 10.125, left by the exception
        raise ValueError
    assert s.totals == {"ik": 0.625, "collision": 2.0, "timing": 0.25}
