"""Benchmark (prints, never asserts a time): scene build and collision queries per second.

Run: ``pytest tests/benchmarks/bench_scene.py -m benchmark -s``
"""

import statistics
import time

import numpy as np
import pytest

from drake_masonry import PLANNING_DIR
from drake_masonry.cli.inputs import load_inputs
from drake_masonry.scene.diagram import Scene
from drake_masonry.state import AsBuiltWall, PlacedBrick


@pytest.mark.benchmark
def test_bench_scene_build_and_queries():
    wall, cell = load_inputs(PLANNING_DIR / "walls" / "nonstandard_28.yaml")
    builds = []
    for _ in range(7):
        t0 = time.perf_counter()
        scene = Scene(cell, wall)
        builds.append(time.perf_counter() - t0)
    moves = []
    for k in range(7):
        t0 = time.perf_counter()
        scene.set_as_built(AsBuiltWall.from_design(wall, before_order=k * 4))
        moves.append(time.perf_counter() - t0)
    scene.set_as_built(AsBuiltWall.from_design(wall))
    rng = np.random.default_rng(0)
    qs = cell.robot.q_home + rng.uniform(-0.3, 0.3, size=(5000, 6))
    rates, sd_rates = [], []
    for _ in range(5):
        t0 = time.perf_counter()
        n_coll = sum(scene.in_collision(q) for q in qs)
        rates.append(len(qs) / (time.perf_counter() - t0))
        t0 = time.perf_counter()
        for q in qs[:1000]:
            scene.clearance(q, max_distance=0.05)
        sd_rates.append(1000 / (time.perf_counter() - t0))
    print(f"\n[bench_scene] {time.strftime('%Y-%m-%d')} 2-core machine, nonstandard_28 + UR10e "
          f"cell ({len(scene.brick_bodies)} brick bodies)")
    print(f"  scene build (diagram + plant + SceneGraph): median "
          f"{statistics.median(builds) * 1e3:.1f} ms over {len(builds)}")
    print(f"  new as-built state (move bricks):          median "
          f"{statistics.median(moves) * 1e6:.0f} us")
    print(f"  HasCollisions queries/s (single thread):   median {statistics.median(rates):,.0f}"
          f"  ({n_coll} of {len(qs)} random configurations in collision)")
    print(f"  signed-distance clearance (0.05 m)/s:      median "
          f"{statistics.median(sd_rates):,.0f}  ({len(scene.fixed_pairs)} robot pairs of one "
          f"distance reported without a query, {sum(p.distance <= 0.05 for p in scene.fixed_pairs)}"
          " of them within 0.05 m)")
    _bench_mixed_sizes()
    _bench_broad_phase()
    _bench_gap_bound()
    _bench_far_field()


def _bench_mixed_sizes():
    """Alternating whole bricks and half bats: the pickup and held bricks are reshaped to each
    brick (SceneGraph.ChangeShape + filters declared again), CPU time per brick."""
    wall, cell = load_inputs(PLANNING_DIR / "walls" / "running_bond_halves.yaml")
    scene = Scene(cell, wall)
    X_WO = cell.pickup_pose(0.057)
    bricks = wall.in_build_order()
    t0 = time.process_time()
    n = 0
    for _ in range(20):
        for b in bricks:
            as_built = AsBuiltWall.from_design(wall, before_order=b.order)
            scene.set_holding(None)
            scene.set_as_built(as_built, PlacedBrick(b.id, X_WO, b.size))
            scene.set_holding(b.size)
            n += 1
    dt = time.process_time() - t0
    print(f"  running_bond_halves: pickup + held brick at each brick's size: "
          f"{dt / n * 1e6:.0f} us CPU per brick ({n} bricks)")


def _bench_broad_phase():
    """A signed-distance query on a 300-brick wall (IRB 4600 cell,
    tests/benchmarks/bench_scaling.py), every brick placed, at configurations along one
    planned cycle: in the scene with a body per brick against the anchored scene
    (drake_masonry.scene.local, the planner's for walls of more than ANCHOR_ABOVE bricks);
    and the anchored scene's update when a brick is placed."""
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).parent))
    from bench_scaling import _cell, _wall

    from drake_masonry.scene.local import AnchoredScene

    cell = _cell()
    wall = _wall(30, 10, cell)
    n = len(wall.bricks)
    scene, anchored = Scene(cell, wall), AnchoredScene(cell, wall)
    t0 = time.process_time()
    anchored.set_as_built(AsBuiltWall.from_design(wall, before_order=n - 20))
    t_load = time.process_time() - t0
    t0 = time.process_time()
    for k in range(n - 20, n):  # then one brick more at a time
        anchored.set_as_built(AsBuiltWall.from_design(wall, before_order=k + 1))
    t_add = (time.process_time() - t0) / 20
    scene.set_as_built(AsBuiltWall.from_design(wall))
    qs = _along_a_cycle(cell, wall, 200, "c16b5")
    t_wall = t_anchored = 0.0
    for q in qs:
        t0 = time.process_time()
        scene.distance_pairs(q, 0.05)
        t1 = time.process_time()
        anchored.distance_pairs(q, 0.05)
        t_wall, t_anchored = t_wall + t1 - t0, t_anchored + time.process_time() - t1
    print(f"  signed-distance query (0.05 m), {n} bricks placed, {len(qs)} configurations: "
          f"a body per brick {t_wall / len(qs) * 1e6:.0f} us, anchored "
          f"{t_anchored / len(qs) * 1e6:.0f} us CPU; anchored scene loaded with {n - 20} "
          f"bricks in {t_load:.2f} s, then {t_add * 1e3:.2f} ms per brick placed")


def _cycle_scene(n: int):
    """``(configurations (n, 6) [rad] along brick 15's cycle of nonstandard_28, its scene with
    the 14 bricks before it placed and it held)``."""
    wall, cell = load_inputs(PLANNING_DIR / "walls" / "nonstandard_28.yaml")
    brick = wall.in_build_order()[14]
    qs = _along_a_cycle(cell, wall, n, brick.id)
    scene = Scene(cell, wall)
    scene.set_as_built(AsBuiltWall.from_design(wall, before_order=brick.order))
    scene.set_holding(brick.size)
    return qs, scene


def _bench_gap_bound(n: int = 20000, chunk: int = 1000, required: float = 0.005):
    """The box-gap broad phase of the collision check (drake_masonry.scene.broadphase),
    batched over ``n`` configurations along a planned cycle of nonstandard_28 on the UR10e
    cell (brick 15 held, the 14 before it placed): configurations per CPU second evaluated and
    certified to keep more than ``required`` [m] from the static geometry and the bricks, from
    the carrier poses (which the check has at every sample; computing them with the plant is
    timed apart)."""
    from drake_masonry.scene.bound import SweepBound
    from drake_masonry.scene.broadphase import GapBound

    qs, scene = _cycle_scene(n)
    sweep = SweepBound(scene)
    gap, bricks = GapBound(sweep), scene.present_bricks()
    t0 = time.process_time()
    X_WC = []
    for q in qs:
        scene.set_q(q)
        X_WC.append(sweep.carrier_poses())
    t_poses = time.process_time() - t0
    X_WC = np.array(X_WC)
    gap.certified_free(X_WC[:chunk], bricks, required)  # the partner boxes, once
    best, n_free = np.inf, 0
    for _ in range(3):
        t0 = time.process_time()
        n_free = sum(int(gap.certified_free(X_WC[k:k + chunk], bricks, required).sum())
                     for k in range(0, n, chunk))
        best = min(best, time.process_time() - t0)
    print(f"  box-gap broad phase (nonstandard_28, {len(bricks)} bricks, {X_WC.shape[0]} "
          f"configurations along a cycle, batches of {chunk}): {n / best:,.0f} "
          f"configurations/s evaluated, {n_free / best:,.0f}/s certified free of the static "
          f"geometry and bricks by > {required * 1e3:.0f} mm ({n_free} of {n}); carrier poses "
          f"from the plant {n / t_poses:,.0f}/s (CPU, best of 3)")


def _bench_far_field(n: int = 200000, required: float = 0.005):
    """The compiled far-field broad phase (drake_masonry.scene.farfield.FarField.certified_free,
    drake_masonry.scene.freebatch): ``n`` configurations along a planned cycle of
    nonstandard_28 on the UR10e cell (brick 15 held, the 14 before it placed), from the joint
    angles (carrier poses in closed form included), certified to keep more than ``required``
    [m] between every unfiltered pair — the robot's own pairs included; CPU seconds, one
    thread, best of 3 after the compilation, Drake's HasCollisions on the same configurations
    for comparison; then with every numba thread (wall-clock)."""
    import numba

    from drake_masonry.scene.bound import SweepBound
    from drake_masonry.scene.farfield import FarField

    qs, scene = _cycle_scene(n)
    field, bricks = FarField(SweepBound(scene)), scene.present_bricks()
    t0 = time.process_time()
    field.certified_free(qs, bricks, required)  # compiles (or loads the cache)
    t_first = time.process_time() - t0
    rates = {}
    for threads in (1, numba.config.NUMBA_NUM_THREADS):
        numba.set_num_threads(threads)
        best_cpu = best_wall = np.inf
        for _ in range(3):
            t0, w0 = time.process_time(), time.perf_counter()
            free = field.certified_free(qs, bricks, required)
            best_cpu = min(best_cpu, time.process_time() - t0)
            best_wall = min(best_wall, time.perf_counter() - w0)
        rates[threads] = (n / best_cpu, free.sum() / best_cpu, free.sum() / best_wall)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    sub = qs[:: max(1, n // 5000)]
    t0 = time.process_time()
    hits = sum(scene.in_collision(q) for q in sub)
    t_drake = (time.process_time() - t0) / len(sub)
    one = rates[1]
    print(f"  far-field broad phase (nonstandard_28, {len(bricks)} bricks, {n} configurations "
          f"along a cycle, robot pairs included, from the joint angles): one thread "
          f"{one[0]:,.0f} configurations/s evaluated, {one[1]:,.0f}/s certified free by > "
          f"{required * 1e3:.0f} mm ({free.sum()} of {n}), CPU, best of 3; first call "
          f"{t_first:.2f} s (numba compile or cache load); Drake HasCollisions "
          f"{1 / t_drake:,.0f}/s on {len(sub)} of them ({hits} in collision)")
    for threads, (_, cpu, wall) in rates.items():
        print(f"    {threads} thread(s): {cpu:,.0f} certified free per CPU second, "
              f"{wall:,.0f} per wall-clock second")


def _along_a_cycle(cell, wall, n: int, brick_id: str) -> np.ndarray:
    """``n`` joint configurations (n, 6) [rad] evenly along the motions of one planned cycle:
    brick ``brick_id`` with every brick before it placed."""
    from drake_masonry.planner.planner import Planner

    brick = wall.brick(brick_id)
    task = Planner(wall, cell).plan_brick(
        brick, AsBuiltWall.from_design(wall, before_order=brick.order), cell.robot.q_home,
        cell.pickup_pose(brick.size[2]), brick.X_WOdesign)
    assert task.ok
    path = np.vstack([m.path_q for m in task.motions()])
    s = np.linspace(0.0, len(path) - 1, n)
    k = np.minimum(s.astype(int), len(path) - 2)
    return path[k] + (s - k)[:, None] * (path[k + 1] - path[k])
