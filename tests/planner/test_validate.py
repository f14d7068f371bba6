"""Pre-validation of wall designs: the whole build planned and checked brick by brick."""

import json
import math
from pathlib import Path

import numpy as np
import pytest
from conftest import CELLS, WALLS, shipped_plan
from pydrake.math import RigidTransform, RotationMatrix

import drake_masonry.planner.planner as mut
import drake_masonry.spec.wall as design
from drake_masonry.cli.main import main
from drake_masonry.kinematics.arm import arm_kinematics
from drake_masonry.plan import JointMove, LinearMove, Scan
from drake_masonry.planner.timing.verify import verify
from drake_masonry.spec.cell import shipped_ur10e_cell
from drake_masonry.spec.poses import PoseSpec


@pytest.mark.parametrize("cell", CELLS)
@pytest.mark.parametrize("wall", WALLS)
def test_shipped_walls_validate_on_shipped_cells(wall, cell):
    planner, plan = shipped_plan(wall, cell)
    assert plan.ok, [(t.brick_id, t.failure) for t in plan.failed()]
    assert len(plan.tasks) == {"running_bond_21": 21, "nonstandard_28": 28,
                               "running_bond_halves": 24}[wall]
    # Every brick has the typed steps of one cycle, in order.
    for task in plan.tasks:
        kinds = [s.kind for s in task.steps]
        for k in ("Scan", "Grip", "Project", "WaitForOperator", "Release"):
            assert k in kinds, (task.brick_id, k)
        assert kinds.index("Scan") < kinds.index("Grip") < kinds.index("Project") \
            < kinds.index("WaitForOperator") < kinds.index("Release")
        n_course_scans = sum(1 for s in task.steps if isinstance(s, Scan)
                             and s.target == "course")
        last = planner.wall.last_in_course(planner.wall.brick(task.brick_id))
        assert n_course_scans == (1 if last else 0)
        # Place descent: allowed closer than the margin, but never touching.
        place = next(m for m in task.motions() if m.label == "place")
        assert place.check.min_clearance >= planner.cell.motion.place_clearance
        # Every motion keeps its own check's required clearance; only the place descent and
        # the retreat are checked at less than the 5 mm margin.
        margin = planner.cell.motion.clearance_margin
        for m in task.motions():
            assert m.check.min_clearance >= m.check.required - 1e-12
            assert (m.check.required < margin) == (m.label in ("place", "retreat")), m.label
    assert plan.max_tcp_speed <= 0.25


@pytest.mark.parametrize("cell", CELLS)
def test_every_trajectory_respects_the_cap_at_1ms(cell):
    planner, plan = shipped_plan("nonstandard_28", cell)
    worst = 0.0
    n = 0
    for task in plan.tasks:
        for m in task.motions():
            rep = verify(m.timing, planner.limits, planner.tcp, v_tcp_max=0.25, dt=1e-3)
            assert rep.finite and rep.within_position_limits, (task.brick_id, m.label)
            assert rep.max_joint_speed_ratio <= 1.0 + 1e-9, (task.brick_id, m.label)
            worst = max(worst, rep.max_tcp_speed)
            n += 1
            # The recorded figure is the verified one.
            assert m.timing.max_tcp_speed == pytest.approx(rep.max_tcp_speed, abs=1e-9)
    assert n > 28 * 20
    assert worst <= 0.25
    assert worst >= 0.2  # the planner really uses the speed it is allowed


def test_plan_paths_are_the_controller_interpolation():
    planner, plan = shipped_plan("running_bond_21", "ur10e_cell")
    task = plan.tasks[3]
    for m in task.motions():
        if isinstance(m, JointMove):
            assert m.path_q.shape == (2, 6)
        elif isinstance(m, LinearMove):
            # Each IK sample's TCP lies on the straight segment start -> end (to 1e-6 m).
            p0, p1 = m.X_WT_start.translation(), m.X_WT_end.translation()
            d = p1 - p0
            for q in m.path_q:
                p = planner.tcp.X_WT(q).translation()
                f = 0.0 if d @ d == 0 else float((p - p0) @ d / (d @ d))
                assert np.linalg.norm(p - (p0 + f * d)) < 1e-6
            # One configuration branch along the line.
            branches = {planner.arm.branch_of(q) for q in m.path_q}
            assert len(branches) == 1
        # Consecutive motions join without a jump.
    motions = task.motions()
    for a, b in zip(motions, motions[1:]):
        assert np.allclose(a.q_end, b.q_start, atol=1e-9)


def test_grasp_and_release_poses_follow_the_frames():
    planner, plan = shipped_plan("nonstandard_28", "ur10e_cell")
    for task in plan.tasks[:6]:
        flip = task.branch.endswith("flipped-grasp")
        R = RotationMatrix.MakeZRotation(math.pi) if flip else RotationMatrix()
        X_OT = RigidTransform(R) @ planner.X_OT
        grasp = next(m for m in task.motions() if m.label == "grasp")
        place = next(m for m in task.motions() if m.label == "place")
        assert planner.tcp.X_WT(grasp.q_end).IsNearlyEqualTo(task.X_WOpickup @ X_OT, 1e-6)
        assert planner.tcp.X_WT(place.q_end).IsNearlyEqualTo(task.X_WOtarget @ X_OT, 1e-6)
        assert task.X_WOtarget.IsNearlyEqualTo(
            planner.wall.brick(task.brick_id).X_WOdesign, 1e-12)


@pytest.mark.parametrize("cell", CELLS)
def test_fk_ik_fk_round_trip_at_task_poses_every_branch(cell):
    planner, plan = shipped_plan("running_bond_21", cell)
    arm = arm_kinematics(planner.cell.robot.model)
    n = 0
    for task in plan.tasks:
        for label in ("grasp", "place"):
            m = next(m for m in task.motions() if m.label == label)
            X_WT = planner.tcp.X_WT(m.q_end)
            X_BF = planner.X_BW @ X_WT @ planner.X_TF
            sols = arm.ik_all(X_BF, q_ref=m.q_end)  # representatives nearest the plan's q
            assert sols
            for s in sols:
                X = planner.tcp.X_WT(s.q)
                dp = np.linalg.norm(X.translation() - X_WT.translation())
                dR = (X.rotation().inverse() @ X_WT.rotation()).ToAngleAxis().angle()
                assert dp < 1e-6 and dR < 1e-6
                n += 1
            # The planned configuration is one of the analytic solutions.
            assert min(np.max(np.abs(s.q - m.q_end)) for s in sols) < 1e-6
    assert n >= 2 * len(plan.tasks) * 2


def test_wall_out_of_reach_names_exactly_those_bricks():
    cell = shipped_ur10e_cell()
    cell.construction_platform.size = [6.0, 0.5, 0.4]
    cell.construction_platform.X_WC = PoseSpec(xyz=[2.0, 0.05, 0.2])
    cell.safety_zone.X_WC = PoseSpec(xyz=[2.0, 3.0, 1.0])
    wall = design.running_bond(1, 10, origin=(0.4, 0.0, 0.4))
    planner = mut.Planner(wall, cell)
    plan = planner.plan()
    arm = planner.arm
    # Independently, by analytic IK (any branch, either symmetric grasp): is the release pose
    # reachable, and the pre-place pose one brick height + the approach distance above it?
    rise = 0.057 + cell.motion.approach_distance

    def reachable(X_WT):
        return bool(arm.ik_all(planner._X_BF(X_WT)))

    release, preplace = {}, {}
    for b in wall.bricks:
        Xs = [planner.X_WTgrasp(b.X_WOdesign, f) for f in (False, True)]
        release[b.id] = any(reachable(X) for X in Xs)
        preplace[b.id] = any(reachable(RigidTransform(X.rotation(), X.translation()
                                                      + [0, 0, rise])) for X in Xs)
    expected = {i for i in release if not (release[i] and preplace[i])}
    assert expected and len(expected) < len(wall.bricks)
    assert {t.brick_id for t in plan.failed()} == expected
    for t in plan.failed():
        assert "unreachable" in t.failure.reason
        if release[t.brick_id]:  # only the approach above the target is out of reach
            assert t.failure.step == "preplace"
        else:  # the projection pose above the target is the first pose near it
            assert t.failure.step == "projection"


def test_fingers_hitting_a_rotated_neighbour_name_both_bodies():
    cell = shipped_ur10e_cell()
    cell.tool.gripper.finger_size = [0.21, 0.012, 0.12]  # 8 mm past each brick end > gap
    wall = design.rotated_bond(1, 3, max_yaw_deg=30.0)
    plan = mut.plan_build(wall, cell)
    assert plan.tasks[0].ok
    t = plan.tasks[1]
    assert not t.ok
    assert t.failure.step == "place"
    assert set(t.failure.bodies) & {"finger_left", "finger_right"}
    assert "brick_c0b0" in t.failure.bodies
    assert "collision" in t.failure.reason
    # The same wall with the shipped fingers is buildable.
    assert mut.plan_build(wall, shipped_ur10e_cell()).ok


def test_occluded_projection_pose_is_rejected():
    cell = shipped_ur10e_cell()
    # Projector tilted back under the tool: its light crosses the fingers.
    cell.tool.projector.X_TP = PoseSpec(xyz=[0.0, -0.12, -0.12], rpy_deg=[-30.0, 0.0, 0.0])
    plan = mut.plan_build(design.running_bond(1, 1), cell)
    t = plan.tasks[0]
    assert not t.ok and t.failure.step == "projection"
    assert "occluded by finger_left" in t.failure.reason


def test_two_runs_give_byte_identical_json():
    cell = shipped_ur10e_cell()
    wall = design.rotated_bond(2, 2)
    a = mut.plan_build(wall, cell).to_json()
    b = mut.plan_build(wall, cell).to_json()
    assert a == b
    data = json.loads(a)
    assert data["ok"] is True
    assert len(data["bricks"]) == 4
    assert 0.2 < data["max_tcp_speed"] <= 0.25
    motions = [m for s in data["bricks"][0]["steps"] for m in
               (s["moves"] if s["kind"] == "Scan" else [s]) if "q_start" in m]
    assert all(m["max_tcp_speed"] <= 0.25 for m in motions)


def test_cli_validate_writes_json_and_figure(tmp_path, capsys):
    wall = design.running_bond(1, 2)
    wp = tmp_path / "w.yaml"
    wall.save(wp)
    rc = main(["validate", str(wp), "--json", str(tmp_path / "p.json"),
               "--figure", str(tmp_path / "b.png"), "--quiet"])
    out = capsys.readouterr().out
    assert rc == 0
    assert "bricks buildable: 2 of 2" in out
    assert "kinematics: lowest manipulability" in out
    data = json.loads((tmp_path / "p.json").read_text())
    margins = [b["joint_limit_margin_min"] for b in data["bricks"]]
    assert all(0.0 < m < math.pi for m in margins)  # [rad], inside the limits
    assert [b["id"] for b in data["bricks"]] == ["c0b0", "c0b1"]
    assert (tmp_path / "b.png").stat().st_size > 10_000


def test_cli_validate_exit_1_names_failed_bricks(tmp_path, capsys):
    cell = shipped_ur10e_cell()
    cell.tool.projector.X_TP = PoseSpec(xyz=[0.0, -0.12, -0.12], rpy_deg=[-30.0, 0.0, 0.0])
    cp = tmp_path / "c.yaml"
    cell.save(cp)
    wp = tmp_path / "w.yaml"
    design.running_bond(1, 1).save(wp)
    rc = main(["validate", str(wp), "--cell", str(cp), "--quiet"])
    cap = capsys.readouterr()
    assert rc == 1
    assert "not buildable: c0b0" in cap.err


def test_cli_validate_bad_input_exit_2_one_line(tmp_path, capsys):
    wp = tmp_path / "w.yaml"
    wp.write_text("name: x\nplatform_z: .nan\n")
    rc = main(["validate", str(wp), "--json", str(tmp_path / "p.json")])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "field 'platform_z'" in err
    assert not (tmp_path / "p.json").exists()


def test_cell_joint_rate_overrides_slow_the_plan_down():
    """Joint velocity limits from the cell YAML replace the model's (and are respected)."""
    wall = design.running_bond(1, 1)
    fast = mut.Planner(wall, shipped_ur10e_cell())
    cell = shipped_ur10e_cell()
    cell.robot.velocity_limits_deg = [5.0] * 6
    slow = mut.Planner(wall, cell)
    np.testing.assert_allclose(slow.limits.velocity, np.deg2rad(5.0))
    plan_fast, plan_slow = fast.plan(), slow.plan()
    assert plan_fast.ok and plan_slow.ok
    t_fast = sum(m.duration for m in plan_fast.tasks[0].motions() if isinstance(m, JointMove))
    t_slow = sum(m.duration for m in plan_slow.tasks[0].motions() if isinstance(m, JointMove))
    assert t_slow > 1.2 * t_fast
    for m in plan_slow.tasks[0].motions():
        rep = verify(m.timing, slow.limits, slow.tcp, dt=1e-3)
        assert rep.max_joint_speed_ratio <= 1.0 + 1e-9


@pytest.mark.slow
def test_l_corner_validate_and_export_name_the_same_failed_bricks(tmp_path, monkeypatch,
                                                                  capsys):
    """On an L-corner wall (tests/fixtures/l_corner.yaml) the odd courses' corner bricks
    cannot be placed (the fingers hit the leg's last brick). ``validate`` and ``export`` name
    exactly those: a failed brick no longer sends the robot home by an unchecked jump, which
    the export gate refused for the brick after each failure."""
    import drake_masonry.cli.commands.export as export_cmd
    import drake_masonry.cli.commands.validate as validate_cmd
    from drake_masonry.cli.inputs import load_inputs
    from drake_masonry.export.program import ExportRefused, check_exportable
    from drake_masonry.plan import BuildPlan

    path = str(Path(__file__).parent.parent / "fixtures" / "l_corner.yaml")
    wall, cell = load_inputs(path)
    planned = mut.plan_build(wall, cell)
    assert [t.brick_id for t in planned.failed()] == ["c1b3", "c3b3"]
    assert all("finger_left" in t.failure.bodies for t in planned.failed())
    with pytest.raises(ExportRefused) as e:
        check_exportable(planned, cell)
    assert e.value.bricks == ["c1b3", "c3b3"]
    ms = [t.motions() for t in planned.tasks]
    assert np.allclose(ms[9][0].q_start, ms[7][-1].q_end)  # c1b4 starts where c1a2 ended
    verdict = BuildPlan.from_json(planned.to_json(trajectories=True))
    validate_cmd.apply_export_gate(verdict, cell)
    monkeypatch.setattr(validate_cmd, "validated_plan", lambda w, c, **kw: verdict)
    monkeypatch.setattr(export_cmd, "make_plan", lambda w, c: verdict)
    assert main(["validate", path, "--quiet"]) == 1
    assert "not buildable: c1b3, c3b3\n" in capsys.readouterr().err
    assert main(["export", path, "--format", "urscript", "-o", str(tmp_path / "o")]) == 1
    assert "not exported: c1b3, c3b3\n" in capsys.readouterr().err


def test_export_gate_in_worker_processes_gives_the_serial_verdicts():
    """``apply_export_gate(jobs=2)`` (the bricks judged in two forked processes, each from
    where the brick before it ended) marks failed exactly the bricks, with exactly the
    reasons, of the serial gate: here a brick that does not start where the one before it
    ended and a brick whose motions do not join."""
    import drake_masonry.cli.commands.validate as validate_cmd
    from conftest import shipped, shipped_plan
    from drake_masonry.plan import BuildPlan

    _, planned = shipped_plan("nonstandard_28", "ur10e_cell")
    _, cell = shipped("nonstandard_28", "ur10e_cell")
    text = planned.to_json(trajectories=True)
    plans = [BuildPlan.from_json(text) for _ in range(2)]
    for plan in plans:
        first = plan.tasks[3].motions()[0]
        first.q_start = np.asarray(first.q_start, float) + 0.01
        second = plan.tasks[17].motions()[1]
        second.q_start = np.asarray(second.q_start, float) + 0.01
    validate_cmd.apply_export_gate(plans[0], cell)
    validate_cmd.apply_export_gate(plans[1], cell, jobs=2)
    verdicts = [[(t.brick_id, t.failure.step, t.failure.reason) for t in p.failed()]
                for p in plans]
    assert verdicts[0] == verdicts[1]
    assert [v[0] for v in verdicts[0]] == [planned.tasks[3].brick_id, planned.tasks[17].brick_id]
    assert {v[1] for v in verdicts[0]} == {"export_check"}


def test_brick_scan_rasters_made_once_per_size_and_equal_a_fresh_raster():
    """running_bond_halves (full and half bricks): one brick-scan raster per brick size, each
    equal to brick_scan_raster of its pickup pose, size and sensor rotation (1e-12 m), and the
    scan passes of every brick are those of its size's raster."""
    from drake_masonry.sensing.raster import brick_scan_raster

    planner, plan = shipped_plan("running_bond_halves", "ur10e_cell")
    sizes = {tuple(b.size) for b in planner.wall.bricks}
    assert len(sizes) == 2 and len(planner._rasters) == 2
    for (pose, size, rot), passes in planner._rasters.items():
        X_WO = RigidTransform(np.frombuffer(pose).reshape(3, 4))
        R_WS = RotationMatrix(np.frombuffer(rot).reshape(3, 3))
        fresh = brick_scan_raster(X_WO, size, planner.laser, R_WS=R_WS)
        assert len(fresh) == len(passes) >= 2
        for (a, b), (c, d) in zip(passes, fresh, strict=True):
            assert np.allclose(a.GetAsMatrix4(), c.GetAsMatrix4(), rtol=0, atol=1e-12)
            assert np.allclose(b.GetAsMatrix4(), d.GetAsMatrix4(), rtol=0, atol=1e-12)
    X_ST = planner.X_TS.inverse()
    ends = {size: [b @ X_ST for _, b in passes]
            for (_, size, _), passes in planner._rasters.items()}
    for task in plan.tasks:
        scan = next(s for s in task.steps if isinstance(s, Scan) and s.target == "brick")
        got = [m.X_WT_end for m in scan.moves if m.laser_on]
        want = ends[tuple(planner.wall.brick(task.brick_id).size)]
        assert len(got) == len(want)
        for g, w in zip(got, want, strict=True):
            assert np.allclose(g.GetAsMatrix4(), w.GetAsMatrix4(), rtol=0, atol=1e-12)
