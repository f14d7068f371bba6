"""Stations on a linear track: reach per (brick, station), the build-order rule, the choice of
the fewest stations, the reach pre-check, and Relocate steps in a planned build."""

from __future__ import annotations

import json
import re
from functools import lru_cache

import numpy as np
import pytest

import drake_masonry.planner.stations as mut
from drake_masonry import PLANNING_DIR
from drake_masonry.cli.inputs import check_reach
from drake_masonry.plan import BuildPlan, Relocate
from drake_masonry.planner.planner import plan_build
from drake_masonry.spec.bonds import WallSpec, generate
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.wall import US_MODULAR_BRICK

L = US_MODULAR_BRICK[0]


def _track_cell() -> Workcell:
    return Workcell.load(PLANNING_DIR / "cells" / "irb4600_track_cell.yaml")


def _long_wall(courses: int, length: float = 4.0):
    return generate(WallSpec(name=f"long_{courses}", courses=courses, length=length))


# ------------------------------------------------------------- the choice, by hand
def test_greedy_covers_hand_made_intervals_with_the_fewest_stations():
    """Six bricks in one course, ten stations 0.5 m apart; brick i is reached from stations
    i..i+3. By hand, the +axis sweep: station 3 (the farthest laying brick 0: bricks 0-3), then
    the farthest laying brick 4, 7 (bricks 4, 5), centred among the stations laying both, 5..7
    -> 6. The -axis sweep: 5 (bricks 2-5), then 0 (bricks 0, 1). Most bricks first: stations
    3, 4, 5 lay four each, the nearest to 0 is 3; then 5, 6, 7 lay two, the nearest to 3 is 5.
    All need two relocations; the travel is 3.0, 5.0 and 2.5 m: stations 3 and 5 win."""
    reach = np.zeros((6, 10), bool)
    for i in range(6):
        reach[i, i:i + 4] = True
    stations = np.arange(10) * 0.5
    none = [[] for _ in range(6)]
    assert [k for k, _ in mut._centred(reach, none, mut._sweep(reach, none, np.arange(10)))
            ] == [3, 6]
    stops = mut.choose_stations(reach, none, stations)
    assert [k for k, _ in stops] == [3, 5]
    assert [np.flatnonzero(m).tolist() for _, m in stops] == [[0, 1, 2, 3], [4, 5]]
    assert mut._cost(stops, stations) == (2, 2.5)


def test_racking_back_a_brick_waits_for_both_bricks_under_it():
    """Two courses: course 0 bricks 0..3, course 1 bricks 4..6, brick 4+j resting on bricks
    j and j+1 (half-brick lap). Station 0 reaches every brick but 3, station 1 bricks 2, 3,
    5, 6. At station 0, brick 5 rests on 1 and 2 (both laid there) and is laid; brick 6 rests
    on 2 and 3 and waits though station 0 reaches it (racking back); station 1 lays 3, then 6.
    From an empty wall station 1 alone could lay 2, 3 and 6 (not 5: brick 1 is missing)."""
    reach = np.zeros((7, 2), bool)
    reach[[0, 1, 2, 4, 5, 6], 0] = True
    reach[[2, 3, 5, 6], 1] = True
    support = [[], [], [], [], [0, 1], [1, 2], [2, 3]]
    new = mut.layable(reach, np.zeros(7, bool), support)
    assert np.flatnonzero(new[:, 0]).tolist() == [0, 1, 2, 4, 5]
    assert np.flatnonzero(new[:, 1]).tolist() == [2, 3, 6]
    stops = mut.choose_stations(reach, support, np.array([0.0, 1.0]))
    assert [(k, np.flatnonzero(m).tolist()) for k, m in stops] == [(0, [0, 1, 2, 4, 5]),
                                                                    (1, [3, 6])]


def test_a_brick_no_station_reaches_stops_the_choice_naming_it():
    """Every reachable brick is laid eventually (its supports come earlier in the design's
    order); one that no station reaches is reported by its index."""
    reach = np.array([[True, False], [False, True], [False, False]])
    with pytest.raises(ValueError) as e:
        mut.choose_stations(reach, [[], [], [0, 1]], np.array([0.0, 1.0]))
    assert e.value.args == (2,)


def test_supports_of_a_running_bond_wall():
    wall = _long_wall(2, 1.0)
    bricks = wall.in_build_order()
    sup = mut.supports(wall)
    for b, s in zip(bricks, sup, strict=True):
        if b.course == 0:
            assert s == []
        else:  # a full brick over a head joint rests on two, the end bats on one
            assert 1 <= len(s) <= 2
            assert all(bricks[j].course == 0 for j in s)
    assert sum(len(s) == 2 for s in sup) >= 3


# ------------------------------------------------------------- reach on the real cell
def test_reach_matrix_matches_ik_of_single_poses():
    """Release, pre-place and the depart pose at the finished wall's safe plane each reachable
    (IK within the joint limits), the depart with a solution whose wrist keeps the tool clear
    of the arm (:class:`~drake_masonry.planner.stations.WristFold`)."""
    cell = _track_cell()
    wall = _long_wall(1, 2.0)
    bricks = wall.in_build_order()
    stations = np.array([-0.5, 0.0, 1.0, 4.0, 9.0])
    nomargin = cell.model_copy(update={"track": cell.track.model_copy(
        update={"reach_margin": 0.0})})
    reach = mut.reach_matrix(bricks, nomargin, stations)
    from drake_masonry.kinematics.arm import robot_arm
    from drake_masonry.planner.frames import at_z, grasp_target, shift_z

    arm = robot_arm(cell.robot)
    fold = mut.WristFold(cell)
    X_OT = cell.tool.X_OT.to_rigid_transform()
    X_TF = cell.tool.X_FT.to_rigid_transform().inverse()
    sizes = sorted({tuple(b.size) for b in bricks})
    z_safe = mut.safe_plane_z(cell, sizes, [b.X_WO.xyz[2] for b in bricks],
                              mut.tool_extent_below_T(cell, sizes))
    for i in (0, len(bricks) // 2, len(bricks) - 1):
        for k, s in enumerate(stations):
            X_BW = cell.X_WB(s).inverse()
            X_WT = grasp_target(bricks[i].X_WOdesign, X_OT, False)
            poses = (X_WT, shift_z(X_WT, bricks[i].size[2] + cell.motion.approach_distance))
            depart = arm.ik_all(X_BW @ at_z(X_WT, z_safe) @ X_TF)
            expected = all(arm.ik_all(X_BW @ X @ X_TF) for X in poses) and any(
                fold.unfolded(sol.q[None])[0] for sol in depart)
            assert reach[i, k] == expected, (i, s)
    assert reach[:, 1].all() and not reach[:, 4].any()  # near the robot / 9 m away


def test_reach_matrix_in_parts_and_on_two_workers_is_the_same_matrix(monkeypatch):
    """The pairs split into parts of 7 and judged in two forked workers (the wrist table's
    sides too) give the matrix of one batch in this process."""
    cell = _track_cell()
    bricks = _long_wall(2).in_build_order()
    stations = cell.track.candidates()
    whole = mut.reach_matrix(bricks, cell, stations, jobs=1)
    monkeypatch.setattr(mut, "PART", 7)
    monkeypatch.setattr(mut, "PARALLEL_PAIRS", 0)
    assert np.array_equal(mut.reach_matrix(bricks, cell, stations, jobs=1), whole)
    assert np.array_equal(mut.reach_matrix(bricks, cell, stations, jobs=2), whole)
    assert whole.any() and not whole.all()


def test_wrist_fold_bend_is_where_the_gripper_first_comes_within_the_margin_of_the_arm():
    """The shipped track cell: the tool clears the arm's links by 5 mm at every flange turn
    up to the bend found (1.71 rad), not 0.01 rad further; the depart pose of facade brick
    c0a35 seen from 4.9 m (link_4 4.7 mm from the gripper housing in the first facade run)
    is folded, the same wrist bent by 1.5 rad is clear."""
    from drake_masonry.scene.diagram import Scene

    cell = _track_cell()
    fold = mut.WristFold(cell)
    assert fold.bend == pytest.approx(1.71, abs=1e-9)
    scene = Scene(cell, None)
    q = np.array(cell.robot.q_home, float)

    def tool_to_links(q5, q6):
        q[4], q[5] = q5, q6
        _, pairs = scene.distance_pairs(q, 0.05)
        names = [{scene.geometry_name(r.id_A), scene.geometry_name(r.id_B)} for r in pairs]
        return min((r.distance for r, n in zip(pairs, names, strict=True)
                    if n & fold.tool and n & fold.links), default=np.inf)

    turns = np.arange(0.0, 2 * np.pi, fold.TURN)
    for side in (-1.0, 1.0):
        assert min(tool_to_links(side * fold.bend, t) for t in turns) >= 0.005
    assert min(tool_to_links(s * (fold.bend + 0.01), t) for s in (-1, 1) for t in turns) < 0.005
    folded = np.array([-0.884382225505, 0.954019065066, -1.19430216271, -np.pi,
                       -1.811079424439, 0.686414101289])
    assert fold.unfolded(np.array([folded, [0.0, 0.0, 0.0, 0.0, 1.5, 0.0]])).tolist() == [
        False, True]


def test_wrist_fold_table_is_a_query_at_every_grid_point():
    """The bends certified along a turn without a query (the tool's distance to the links
    changes by at most its radius about joint 5 per radian of bend) are exactly the grid
    points a query finds clear: 12 of the 72 turns, every bend the table holds, both sides;
    the walk needs far fewer queries than the grid has points."""
    cell = _track_cell()
    fold = mut.WristFold(cell)
    assert fold.n_queries < fold.clear.size / 2
    scene = fold.scene
    q = np.array(cell.robot.q_home, float)
    rows = fold.clear.shape[1]
    for side, sign in enumerate((-1.0, 1.0)):
        for j in range(0, fold.clear.shape[2], 6):
            q6 = j * fold.TURN
            for i in range(rows):
                q[4], q[5] = sign * i * fold.STEP, q6
                _, pairs = scene.distance_pairs(q, fold.required)
                clear = not any(
                    {scene.geometry_name(r.id_A), scene.geometry_name(r.id_B)} & fold.tool
                    and {scene.geometry_name(r.id_A), scene.geometry_name(r.id_B)} & fold.links
                    and r.distance < fold.required for r in pairs)
                last = not fold.clear[side, i].any() or i == rows - 1
                assert fold.clear[side, i, j] == clear, (side, i, j)
                if last:
                    break


def test_small_long_wall_needs_two_stations_and_no_one_station_reaches_it_all():
    cell = _track_cell()
    wall = _long_wall(1)
    stations = cell.track.candidates()
    reach = mut.reach_matrix(wall.in_build_order(), cell, stations)
    assert not reach.all(axis=0).any()  # one station cannot do it: two is the minimum
    got = mut.plan_stations(wall, cell)
    assert len(got) == 2
    assert sum(len(s.bricks) for s in got) == len(wall.bricks)
    ids = [b.id for s in got for b in s.bricks]
    assert sorted(ids) == sorted(b.id for b in wall.bricks)


def test_every_brick_is_laid_after_the_bricks_under_it():
    cell = _track_cell()
    wall = _long_wall(3, 5.0)
    got = mut.plan_stations(wall, cell)
    order = {b.id: k for k, b in enumerate(b for s in got for b in s.bricks)}
    bricks = wall.in_build_order()
    for b, sup in zip(bricks, mut.supports(wall), strict=True):
        assert all(order[bricks[j].id] < order[b.id] for j in sup), b.id
    # racking back: some course-2 brick is laid at the first station before course 0 is done
    first = got[0].bricks
    assert any(b.course == 2 for b in first) and len(got) >= 2


def test_a_cell_without_a_track_has_one_station_in_build_order():
    cell = Workcell.load(PLANNING_DIR / "cells" / "irb4600_cell.yaml")
    wall = generate(WallSpec(name="w", courses=2, length=1.0))
    (st,) = mut.plan_stations(wall, cell)
    assert st.s == 0.0 and list(st.bricks) == wall.in_build_order()


# ------------------------------------------------------------- the pre-check
def test_a_brick_beyond_every_station_is_refused_by_the_pre_check_naming_it():
    """Track cut to [-0.5, 1] m: the shoulder (0.495 m up axis 1 of the base at (0.45 + s,
    -1.3, 0.5) m, on its pedestal) runs along x from -0.05 to 1.45 m at z = 0.995 m; bricks
    farther than 2.688 + 0.245 m from that segment are out of reach, the first of them (file
    order) is named."""
    cell = _track_cell()
    short = cell.model_copy(update={"track": cell.track.model_copy(
        update={"travel": [-0.5, 1.0]})})
    wall = _long_wall(1, 8.0)
    p = np.array([b.X_WO.xyz for b in wall.bricks])
    d = np.sqrt((p[:, 0] - np.clip(p[:, 0], -0.05, 1.45)) ** 2 + (p[:, 1] + 1.3) ** 2
                + (p[:, 2] - 0.995) ** 2)
    out = np.flatnonzero(d > 2.688 + 0.245)
    assert 0 < out.size < len(wall.bricks)
    with pytest.raises(InputError, match=rf"^wall.yaml: brick '{wall.bricks[out[0]].id}' is "
                       rf"{d[out[0]]:.3f} m from the shoulder at every track position in "
                       r"\[-0.5, 1\] m, beyond the 2.688 m reach \(\+0\.245 m tool\) of the "
                       rf"irb4600 \({out.size} bricks out of reach\)$"):
        check_reach(wall, short, "wall.yaml")
    check_reach(wall, cell, "wall.yaml")  # the whole track reaches it


def test_pre_check_is_linear_and_fast_on_the_facade():
    import time

    from drake_masonry.spec.shipped import shipped_walls

    wall = shipped_walls()["facade_1000"]
    cell = _track_cell()
    t = time.process_time()
    check_reach(wall, cell, "facade")
    assert len(wall.bricks) >= 1000
    assert time.process_time() - t < 0.5  # milliseconds in practice; generous bound


# ------------------------------------------------------------- a planned build
@lru_cache(maxsize=1)
def _planned() -> tuple[Workcell, object, BuildPlan]:
    cell = _track_cell()
    wall = _long_wall(1)
    return cell, wall, plan_build(wall, cell)


def test_relocate_steps_start_each_station_in_the_planned_build():
    cell, wall, plan = _planned()
    assert plan.ok, [(t.brick_id, t.failure.reason) for t in plan.failed()]
    stations = mut.plan_stations(wall, cell)
    assert [t.brick_id for t in plan.tasks] == [b.id for s in stations for b in s.bricks]
    s_prev = 0.0
    for st in stations:
        first = next(t for t in plan.tasks if t.brick_id == st.bricks[0].id)
        reloc = first.steps[0]
        assert isinstance(reloc, Relocate)
        assert (reloc.s_from, reloc.s_to) == (s_prev, st.s)
        assert reloc.time == pytest.approx(cell.track.relocation_duration(s_prev, st.s))
        assert reloc.check.ok and reloc.check.n_samples >= 2
        np.testing.assert_allclose(reloc.q, cell.robot.q_home, atol=1e-12)
        assert first.motions()[0].q_start == pytest.approx(cell.robot.q_home, abs=1e-9)
        for t in plan.tasks:
            if t.brick_id in {b.id for b in st.bricks}:
                assert t.station == st.s
                assert (t is first) == any(isinstance(s, Relocate) for s in t.steps)
        s_prev = st.s
    # the relocations count in the cycle time (as traversal)
    total = sum(s.time for t in plan.tasks for s in t.steps if isinstance(s, Relocate))
    assert total > 0 and plan.total_time == pytest.approx(
        sum(t.cycle_time for t in plan.tasks))


def test_planned_track_build_round_trips_and_exports_eax_a(tmp_path):
    import drake_masonry.export as export

    cell, wall, plan = _planned()
    text = plan.to_json(trajectories=True)
    doc = json.loads(text)
    assert [b["station"] for b in doc["bricks"]] == [t.station for t in plan.tasks]
    assert sum(s["kind"] == "Relocate" for b in doc["bricks"] for s in b["steps"]) == 2
    back = BuildPlan.from_json(text)
    assert back.to_json(trajectories=True) == text
    mod = export.render_plan(back, cell, "rapid")[f"DM_{wall.name}.mod"].decode()
    for t in plan.tasks:
        ident = next(m for m in re.findall(r"PROC (brick_\d+_\w+)\(\)", mod)
                     if m.endswith(t.brick_id))
        k = int(ident.split("_")[1])
        eax = re.findall(rf"CONST (?:robtarget|jointtarget) (?:rt|jt)_{k:03d}_\d+ := .*"
                         r"\[([-0-9.]+),9E9,9E9,9E9,9E9,9E9\]\];", mod)
        assert eax and np.allclose([float(v) for v in eax], t.station * 1e3, atol=1e-6)


def test_stations_planned_on_two_workers_give_the_serial_plan_byte_for_byte():
    cell, wall, plan = _planned()  # 2 stations, planned in one process (a small wall)
    assert len(mut.plan_stations(wall, cell)) == 2
    serial = plan.to_json(trajectories=True)
    assert plan_build(wall, cell, jobs=2).to_json(trajectories=True) == serial


def test_a_station_after_a_failed_return_home_is_planned_again_from_where_the_arm_stood(
        monkeypatch):
    """Every return home made to fail: the workers' second station (which assumed the arm
    arrives at home) is planned again in order from the first station's last pose, and the
    plan equals the serial one; its relocation moves the arm as it stood, not at home."""
    import drake_masonry.planner.build as build_mod
    from drake_masonry.planner.planner import Planner

    def no_home(self, tasks, q, as_built):
        return q

    monkeypatch.setattr(Planner, "return_home", no_home)
    cell, wall = _track_cell(), _long_wall(1)
    serial = plan_build(wall, cell, jobs=1)
    replanned = []
    station = build_mod.build_station

    def spy(planner, stations, k, q, bar=None):
        replanned.append(k)
        return station(planner, stations, k, q, bar)

    monkeypatch.setattr(build_mod, "build_station", spy)
    replanned.clear()
    parallel = plan_build(wall, cell, jobs=2)
    assert replanned == [1]  # in this process; the workers' calls are not seen here
    assert parallel.to_json(trajectories=True) == serial.to_json(trajectories=True)
    second = mut.plan_stations(wall, cell)[1].bricks[0].id
    reloc = parallel.task(second).steps[0]
    assert isinstance(reloc, Relocate)
    assert np.abs(reloc.q - cell.robot.q_home).max() > 1e-3


def test_bricks_that_no_station_reaches_by_ik_are_refused_naming_one():
    """With a reach margin wider than the track (10 m) no station keeps any brick within
    reach on both sides: the IK-level check refuses the wall naming its first brick."""
    cell = _track_cell()
    strict = cell.model_copy(update={"track": cell.track.model_copy(
        update={"reach_margin": 10.0})})
    wall = _long_wall(1, 1.0)
    first = wall.in_build_order()[0]
    with pytest.raises(InputError, match=rf"^w.yaml: brick '{first.id}' is out of reach \(no IK "
                       r"solution within the joint limits\) from every station of the track "
                       rf"in \[-0.5, 10\] m \({len(wall.bricks)} bricks\)$"):
        mut.plan_stations(wall, strict, "w.yaml")


def test_the_relocate_step_is_documented_key_for_key():
    _, _, plan = _planned()
    step = next(s for t in plan.tasks for s in t.steps if isinstance(s, Relocate))
    text = (PLANNING_DIR.parent / "docs" / "plan_json.md").read_text()
    block = text.split("<!-- keys:Relocate -->")[1].split("<!-- /keys -->")[0]
    assert set(re.findall(r"`([a-zA-Z_0-9]+)`", block)) - {"Relocate"} == set(step.to_json())


def test_cli_validate_refuses_a_wall_beyond_the_track_with_exit_2(tmp_path, capsys):
    from drake_masonry.cli.main import main

    cell = _track_cell()
    short = cell.model_copy(update={"track": cell.track.model_copy(
        update={"travel": [-0.5, 1.0]})})
    short.save(tmp_path / "short.yaml")
    wall = _long_wall(1, 8.0)
    wall.save(tmp_path / "long.yaml")
    out = tmp_path / "plan.json"
    assert main(["validate", str(tmp_path / "long.yaml"), "--cell", str(tmp_path / "short.yaml"),
                 "--json", str(out), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert re.search(r"long.yaml: brick 'c0a\d+' is \d\.\d{3} m from the shoulder at every "
                     r"track position in \[-0.5, 1\] m", err), err
    assert not out.exists()


def test_cli_validate_passes_jobs_and_keeps_samples_only_when_read(tmp_path, monkeypatch,
                                                                   capsys):
    import drake_masonry.planner.build as build_mod
    from drake_masonry.cli.main import main

    _track_cell().save(tmp_path / "cell.yaml")
    _long_wall(1, 0.3).save(tmp_path / "w.yaml")
    calls = []
    real = build_mod.build

    def spy(planner, progress=False, jobs=None, keep_samples=True, hook=None, stations=None):
        calls.append((jobs, keep_samples))
        return real(planner, progress, jobs, keep_samples, hook, stations)

    monkeypatch.setattr(build_mod, "build", spy)
    args = ["validate", str(tmp_path / "w.yaml"), "--cell", str(tmp_path / "cell.yaml"),
            "--quiet", "--json", str(tmp_path / "p.json")]
    assert main([*args, "--jobs", "2"]) == 0
    assert main([*args, "--trajectories"]) == 0
    assert calls == [(2, False), (None, True)]
    doc = json.loads((tmp_path / "p.json").read_text())
    assert all("t" in s["timing"] for b in doc["bricks"] for s in b["steps"]
               if s.get("timing"))
    assert main([*args, "--jobs", "0"]) == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert re.search(r"argument --jobs: '0' is not in \[1, 256\]", err), err


@pytest.mark.slow
def test_the_whole_facade_is_built_station_by_station():
    """facade_1000 (1,093 bricks) on the track cell, every brick built, the lintel c15lintel0
    picked across the platform (the cell's pickup_long): minutes of CPU (see
    tests/benchmarks/bench_track.py)."""
    from drake_masonry.cli.inputs import load_inputs
    from drake_masonry.spec.poses import yaw_of

    wall, cell = load_inputs(PLANNING_DIR / "walls" / "facade_1000.yaml",
                             PLANNING_DIR / "cells" / "irb4600_track_cell.yaml")
    stations = mut.plan_stations(wall, cell)
    plan = plan_build(wall, cell)
    assert [t.brick_id for t in plan.tasks] == [b.id for s in stations for b in s.bricks]
    relocs = [s for t in plan.tasks for s in t.steps if isinstance(s, Relocate)]
    assert [r.s_to for r in relocs] == [s.s for s in stations]  # the first is away from 0
    assert all(r.check.ok for r in relocs)
    assert plan.ok, [(t.brick_id, t.failure.step, t.failure.reason) for t in plan.failed()][:5]
    lintel = next(t for t in plan.tasks if t.brick_id == "c15lintel0")
    assert yaw_of(lintel.X_WOpickup.rotation()) == pytest.approx(np.pi / 2, abs=1e-12)


def test_relocation_check_finds_a_brick_in_the_carriage_path():
    """A brick standing 2 m down the track where the home pose's tool passes: the travel
    0 → 4 m collides with it, 0 → 1 m does not (the brick is then > 0.9 m away)."""
    from pydrake.math import RigidTransform

    from drake_masonry.planner.relocation import check_relocation
    from drake_masonry.scene.diagram import Scene
    from drake_masonry.state import AsBuiltWall, PlacedBrick

    cell = _track_cell()
    wall = _long_wall(1, 1.0)
    scene = Scene(cell, wall)
    q = cell.robot.q_home
    scene.set_track(0.0)
    p_WT = scene.X_WT(q).translation()
    b = wall.bricks[0]
    as_built = AsBuiltWall()
    as_built.place(PlacedBrick(b.id, RigidTransform(p_WT + [2.0, 0.0, 0.0]), np.asarray(b.size)))
    scene.set_as_built(as_built, None)
    bad = check_relocation(scene, q, 0.0, 4.0, 0.005, 0.002, 0.05)
    assert not bad.ok and f"brick_{b.id}" in bad.pair and bad.min_clearance < 0.005
    assert scene.s_track == 4.0
    good = check_relocation(scene, q, 0.0, 1.0, 0.005, 0.002, 0.05)
    assert good.ok and good.min_clearance >= 0.005
    # conservative advancement: far from everything the samples are sparse
    assert 2 <= good.n_samples < 1.0 / 0.002


def test_a_brick_waits_for_its_lower_neighbours_not_only_its_supports():
    """Running bond, 2 courses: a course-1 brick rests on the two course-0 bricks under it and
    must also wait for their neighbours within 0.1 m (half a brick each side), so no course-0
    brick is ever laid under the overhang of a course-1 brick."""
    wall = _long_wall(2, 1.0)
    bricks = wall.in_build_order()
    sup, pre = mut.supports(wall), mut.predecessors(wall)
    for b, s, p in zip(bricks, sup, pre, strict=True):
        assert set(s) <= set(p)
        assert all(bricks[j].course == b.course - 1 for j in p)
        for j in set(p) - set(s):  # a neighbour, within 0.1 m of b's footprint, not under it
            gap = (mut.footprint_polygon(b.X_WOdesign, b.size)
                   .distance(mut.footprint_polygon(bricks[j].X_WOdesign, bricks[j].size)))
            assert 0.0 <= gap <= mut.BESIDE + 1e-9
    full = [p for b, s, p in zip(bricks, sup, pre, strict=True) if b.course == 1 and len(s) == 2]
    assert any(len(p) >= 3 for p in full)  # a full brick over a head joint waits for 3 or 4


def test_a_traverse_that_grazes_the_safety_zone_goes_by_way_of_home():
    """At the track position 4.3 m, the approach traverse from the end of a course-top scan
    (joint 1 at −0.89 rad) to above the pickup (+1.23 rad) passes link 5 4.88 mm from the
    operator's safety zone, under the 5 mm margin: the planner goes by way of home instead,
    both moves checked. Before, the brick failed, and so did every later brick of the station
    (each starts where the last good one ended: 48 of a 152-brick wall)."""
    from drake_masonry.planner.planner import Planner, _Attempt
    from drake_masonry.spec.wall import running_bond
    from drake_masonry.state import AsBuiltWall

    cell = _track_cell()
    wall = running_bond(4, 38, origin=(0.0, 0.0, cell.construction_platform.top_z))
    planner = Planner(wall, cell)
    planner.set_station(4.3)
    planner.scene.set_holding(None)
    planner.scene.set_as_built(AsBuiltWall([]), None)
    q0 = np.array([-0.8868971225154514, 0.9659068480924242, -0.45091996257153877, 0.0,
                   1.055809441274011, -2.4576934493103475])
    q1 = np.array([1.2253205329512133, -0.05209909250180633, 1.0163364072089136, 0.0,
                   0.6065590120877894, -0.34547579384368343])
    req = cell.motion.clearance_margin
    direct = planner.checker.check_polyline(np.vstack([q0, q1]), req)
    assert not direct.ok and direct.pair == ("link_5", "safety_zone")
    assert direct.min_clearance == pytest.approx(0.00488, abs=1e-4)
    att = _Attempt(branch=planner.arm.branch_of(q0), flip=False, q=q0.copy())
    planner._traverse(att, "approach", q1, req, None)
    assert [s.label for s in att.steps] == ["approach_via_home", "approach_traverse"]
    assert np.array_equal(att.steps[0].q_end, cell.robot.q_home)
    assert np.array_equal(att.q, q1) and all(s.check.ok for s in att.steps)
    assert min(s.check.min_clearance for s in att.steps) >= req
    # where home does not clear either, the direct move's failure stands and nothing is kept
    att = _Attempt(branch=planner.arm.branch_of(q0), flip=False, q=q0.copy())
    with pytest.raises(Exception, match="link_5 and safety_zone"):
        planner._traverse(att, "approach", q1, 0.009, None)  # link_2–link_4 8.7 mm on the way
    assert att.steps == [] and np.array_equal(att.q, q0)


def test_a_station_plans_the_same_whatever_was_planned_before_it():
    """The same joint move (a pre-place of the facade, met at the 7.2 m and 1.7 m stations)
    timed at 1.7 m after 7.2 m equals its timing by a fresh planner at 1.7 m, to the bit: the
    timings are kept per station (their TCP speeds are computed in W, whose last bits move
    with the base). Before, the second station reused the first's timing, and the facade's
    JSON changed with the number of worker processes."""
    from drake_masonry.planner.planner import Planner, _Attempt
    from drake_masonry.spec.wall import running_bond
    from drake_masonry.state import AsBuiltWall

    cell = _track_cell()
    wall = running_bond(2, 8, origin=(0.0, 0.0, cell.construction_platform.top_z))
    q0 = np.array([-0.17162278924665833, -0.005182071642678254, 0.7194719962414413, 0.0,
                   0.8565064021961339, -1.742419116041555])
    q1 = np.array([-0.15658280138542863, 0.15337672595561047, 0.6347201817685697, 0.0,
                   0.7826994190707166, -1.7273791281803252])

    def timed(planner, s):
        planner.set_station(s)
        planner.scene.set_holding(None)
        planner.scene.set_as_built(AsBuiltWall([]), None)
        att = _Attempt(branch=planner.arm.branch_of(q0), flip=False, q=q0.copy())
        move = planner.joint(att, "preplace", q1, cell.motion.clearance_margin)
        return move.timing.duration, move.timing.max_tcp_speed

    before = Planner(wall, cell)
    timed(before, 7.2)
    fresh = Planner(wall, cell)
    assert timed(before, 1.7) == timed(fresh, 1.7)
    assert timed(Planner(wall, cell), 7.2) != timed(fresh, 1.7)  # the bits do move


def test_stations_judged_and_written_in_the_workers_give_the_serial_file(tmp_path, monkeypatch):
    """``validate --jobs 2`` judges each station's bricks (export gate) and writes their JSON
    texts in the worker that planned it: the file is the one of ``--jobs 1`` byte for byte,
    the texts came from the workers, and a brick the gate refuses there is failed at
    ``export_check`` as in the serial run."""
    import drake_masonry.cli.commands.validate as validate_cmd
    import drake_masonry.export.gate as gate
    from drake_masonry.cli.main import main

    cell, wall = _track_cell(), _long_wall(1)
    cell.save(tmp_path / "cell.yaml")
    wall.save(tmp_path / "w.yaml")
    refused = mut.plan_stations(wall, cell)[1].bricks[2].id
    real = gate.task_problems
    monkeypatch.setattr(gate, "task_problems", lambda task, c, q: (
        ["refused by the test"] if task.brick_id == refused else real(task, c, q)))
    made = []
    real_validated = validate_cmd.validated_plan

    def spy(*args, **kwargs):
        plan = real_validated(*args, **kwargs)
        made.append(sum(t is not None for t in plan.station_results.values()))
        return plan

    monkeypatch.setattr(validate_cmd, "validated_plan", spy)
    base = ["validate", str(tmp_path / "w.yaml"), "--cell", str(tmp_path / "cell.yaml"),
            "--quiet", "--json"]
    for jobs in ("1", "2"):
        assert main([*base, str(tmp_path / f"p{jobs}.json"), "--jobs", jobs]) == 1
    assert made == [0, len(wall.bricks)]
    assert (tmp_path / "p1.json").read_bytes() == (tmp_path / "p2.json").read_bytes()
    doc = json.loads((tmp_path / "p2.json").read_text())
    assert doc["failed_bricks"] == [refused]
    (brick,) = [b for b in doc["bricks"] if b["id"] == refused]
    assert brick["failure"]["step"] == "export_check"
    assert "refused by the test" in brick["failure"]["reason"]


def test_stations_chosen_ahead_in_a_forked_process_are_the_same_and_errors_reach_the_caller():
    """``stations_ahead`` (the choice in a process forked while the scene is built) gives
    the stations of ``plan_stations``; an InputError of the choice is raised in the caller."""
    from drake_masonry.planner.build import stations_ahead

    cell, wall = _track_cell(), _long_wall(1)
    with stations_ahead(wall, cell, 2) as chosen:
        got = chosen()
    want = mut.plan_stations(wall, cell, wall.name)
    assert [(s.s, [b.id for b in s.bricks]) for s in got] == [
        (s.s, [b.id for b in s.bricks]) for s in want]
    assert len(want) >= 2
    short = cell.model_copy(update={"track": cell.track.model_copy(
        update={"travel": [-0.5, 1.0]})})
    with stations_ahead(_long_wall(1, 8.0), short, 2) as chosen:
        with pytest.raises(InputError, match=r"is out of reach \(no IK solution within the "
                                             r"joint limits\) from every station"):
            chosen()
