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
          f"{statistics.median(sd_rates):,.0f}")
    _bench_mixed_sizes()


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
