"""Benchmark (prints, never asserts a time): planning CPU time per brick as the wall grows.

Running-bond walls of 28, 75, 150 and 300 bricks (4 × 7, 15 × 5, 15 × 10, 30 × 10, centred on
the platform) on the IRB 4600 cell with its construction platform widened to 3.6 m. From
course 17 up the 300-brick wall is beyond this robot (the first such brick fails, and the
bricks after it fail from where the robot stands); failed bricks still join the as-built wall
(the planner assumes them laid by other means), so the scene grows with every brick. The
figure is the CPU time of ``Planner.plan_brick`` per *buildable* brick (``time.process_time``),
beside the signed-distance queries it ran, and the same figure for the bricks of courses 1-4
alone (the 28-brick wall's height): the higher courses of the larger walls take the robot into
longer motions (about 200 queries per brick from course 11 up against 45 below), which the
whole-wall ratio mixes with the growth of the scene.

A second series keeps the height and grows the length: 4 courses of 7, 19, 38 and 75 bricks
(28 ... 300) from x = 0 on the IRB 4600 track cell with its construction platform and track
lengthened to 16 m (the stations and relocations of the shipped track cell), planned in one
process: the same motions brick for brick, so the figure is the cost of a larger scene alone.

Run: ``pytest tests/benchmarks/bench_scaling.py -m benchmark -s``
"""

import time

import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.planner.planner import Planner
from drake_masonry.spec.cell import BoxSpec, Workcell, shipped_irb4600_cell
from drake_masonry.spec.poses import PoseSpec
from drake_masonry.spec.wall import DEFAULT_GAP, US_MODULAR_BRICK, running_bond

SHAPES = ((4, 7), (15, 5), (15, 10), (30, 10))  # (courses, bricks per course): 28 ... 300


class _TimedPlanner(Planner):
    """A planner that records the course, CPU time [s] and queries of every brick it plans."""

    def __init__(self, *args):
        super().__init__(*args)
        self.per_brick: list[tuple[bool, float, int, int]] = []

    def plan_brick(self, brick, *args, **kwargs):
        n0, t0 = self.checker.n_queries, time.process_time()
        task = super().plan_brick(brick, *args, **kwargs)
        self.per_brick.append((task.ok, time.process_time() - t0, self.checker.n_queries - n0,
                               brick.course))
        return task


LOW = 4  # courses 0..3: the 28-brick wall's height, laid in every wall of the series


def _cell():
    cell = shipped_irb4600_cell()
    p = cell.construction_platform
    return cell.model_copy(update={"construction_platform": BoxSpec(
        X_WC=PoseSpec(xyz=p.X_WC.xyz), size=[3.6, p.size[1], p.size[2]])})


def _wall(n_courses: int, per_course: int, cell):
    L = US_MODULAR_BRICK[0]
    length = per_course * (L + DEFAULT_GAP) + L / 2  # odd courses shifted by half a pitch
    x_c = cell.construction_platform.X_WC.xyz[0]
    wall = running_bond(n_courses, per_course, origin=(x_c - length / 2, 0.0,
                                                       cell.construction_platform.top_z),
                        name=f"running_bond_{n_courses * per_course}")
    cell.check_wall(wall)
    return wall


ROUNDS = 2  # each wall planned this many times, alternated; the smallest figure is kept


@pytest.mark.benchmark
def test_bench_per_brick_scaling():
    cell = _cell()
    print(f"\n[bench_scaling] {time.strftime('%Y-%m-%d')} 2-core machine, IRB 4600 cell "
          "(platform 3.6 m), running bond, CPU s per buildable brick (plan_brick), "
          f"best of {ROUNDS} rounds alternated over the walls (a shared machine's load "
          "comes in bursts)")
    walls = [_wall(n_courses, per_course, cell) for n_courses, per_course in SHAPES]
    best: dict[int, tuple] = {}
    for _ in range(ROUNDS):
        for wall in walls:
            planner = _TimedPlanner(wall, cell)
            t0 = time.process_time()
            planner.plan()
            total = time.process_time() - t0
            ok = [(t, q, c) for good, t, q, c in planner.per_brick if good]
            per = sum(t for t, _, _ in ok) / len(ok)
            low = [t for t, _, c in ok if c < LOW]
            n = len(wall.bricks)
            if n not in best or per < best[n][0]:
                best[n] = (per, len(ok), sum(q for _, q, _ in ok) / len(ok), total,
                           sum(low) / len(low))
    for n, (per, n_ok, queries, total, low) in best.items():
        print(f"  {n:4d} bricks: {per * 1e3:6.1f} ms per buildable brick "
              f"({n_ok} buildable, {n - n_ok} out of reach), "
              f"{queries:5.0f} queries per buildable brick, whole plan {total:6.1f} CPU s; "
              f"courses 1-{LOW}: {low * 1e3:6.1f} ms per brick")
    print(f"  ratio 300/28: {best[300][0] / best[28][0]:.2f} (target <= 1.2); the same "
          f"courses 1-{LOW} in both walls: {best[300][4] / best[28][4]:.2f} (the higher "
          "courses of the larger walls take longer motions, not a larger scene)")


LONG_PER_COURSE = (7, 19, 38, 75)  # bricks per course of the 4-course walls: 28 ... 300
LONG_METRES = 16.0  # [m] the construction platform's length and the track's travel


def _track_cell() -> Workcell:
    cell = Workcell.load(PLANNING_DIR / "cells" / "irb4600_track_cell.yaml")
    p = cell.construction_platform
    return cell.model_copy(update={
        "construction_platform": BoxSpec(
            X_WC=PoseSpec(xyz=[LONG_METRES / 2 - 0.2, p.X_WC.xyz[1], p.X_WC.xyz[2]]),
            size=[LONG_METRES, p.size[1], p.size[2]]),
        "track": cell.track.model_copy(update={"travel": [-0.5, LONG_METRES - 0.6]})})


@pytest.mark.benchmark
def test_bench_per_brick_scaling_long_walls():
    cell = _track_cell()
    print(f"\n[bench_scaling] {time.strftime('%Y-%m-%d')} 2-core machine, IRB 4600 track cell "
          f"(platform and track {LONG_METRES:g} m), 4 courses of running bond, one process, "
          f"CPU s per buildable brick (plan_brick), best of {ROUNDS} rounds alternated")
    walls = [running_bond(LOW, n, origin=(0.0, 0.0, cell.construction_platform.top_z),
                          name=f"long_{LOW * n}") for n in LONG_PER_COURSE]
    best: dict[int, tuple] = {}
    for _ in range(ROUNDS):
        for wall in walls:
            cell.check_wall(wall)
            planner = _TimedPlanner(wall, cell)
            planner.plan(jobs=1)
            ok = [(t, q) for good, t, q, _ in planner.per_brick if good]
            per = sum(t for t, _ in ok) / len(ok)
            n = len(wall.bricks)
            if n not in best or per < best[n][0]:
                best[n] = (per, len(ok), sum(q for _, q in ok) / len(ok))
    for n, (per, n_ok, queries) in best.items():
        print(f"  {n:4d} bricks: {per * 1e3:6.1f} ms per buildable brick ({n_ok} buildable), "
              f"{queries:5.0f} queries per buildable brick")
    first, last = best[LOW * LONG_PER_COURSE[0]][0], best[LOW * LONG_PER_COURSE[-1]][0]
    print(f"  ratio 300/28: {last / first:.2f} (target <= 1.2)")
