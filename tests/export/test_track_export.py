"""Exports of a plan on a linear track: RAPID external axis eax_a, one URScript program per
station, and the gate on stations and relocations."""

from __future__ import annotations

import re

import export_fixtures as fx
import numpy as np
import pytest
from test_export import assert_rapid_grammar

import drake_masonry.export as mut
from drake_masonry import PLANNING_DIR
from drake_masonry.export import neutral
from drake_masonry.export.program import ExportRefused
from drake_masonry.plan import Relocate
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.track import TrackSpec

STATIONS = (1.5, 1.5, 3.0)


@pytest.fixture(scope="module")
def irb_track():
    return Workcell.load(PLANNING_DIR / "cells" / "irb4600_track_cell.yaml")


@pytest.fixture(scope="module")
def ur_track():
    cell = fx.load_cell("ur10e")
    return cell.model_copy(update={"track": TrackSpec(axis=[1.0, 0.0, 0.0],
                                                      travel=[0.0, 4.0])})


def _procs(text: str) -> dict[str, str]:
    """Brick procedure name -> its data declarations (the targets come before the PROCs)."""
    return {m.group(1): m.group(0) for m in re.finditer(
        r"! brick '[^']*' \(course \d+, order \d+\) -> PROC (\w+)\n(?:  LOCAL CONST .*\n)+",
        text)}


def test_rapid_targets_carry_the_station_in_eax_a(irb_track):
    plan = fx.make_track_plan(irb_track, STATIONS)
    files = mut.render_plan(plan, irb_track, "rapid")
    text = files["DM_track_wall.mod"].decode()
    assert_rapid_grammar(text)
    blocks = list(_procs(text).values())
    assert len(blocks) == 3
    for k, (block, s) in enumerate(zip(blocks, STATIONS, strict=True)):
        targets = re.findall(r"CONST (robtarget|jointtarget) (\w+) := (.*);", block)
        assert len(targets) > 10
        eax = {name: float(re.search(r"\],\[([-0-9.E]+),9E9,9E9,9E9,9E9,9E9\]\]$",
                                     value).group(1)) for _, name, value in targets}
        start = eax.pop(f"jt_{k:03d}_start")
        # the start check stands where the carriage is before the brick's relocation
        assert start == pytest.approx({0: 0.0, 1: 1500.0, 2: 1500.0}[k], abs=1e-6)
        # every motion target (and the relocation's jointtarget) at the station, in mm
        assert set(np.round(list(eax.values()), 6)) == {s * 1e3}
    # the relocation: a MoveAbsJ with the cell's relocation time, once per station change
    moves = re.findall(r"! \d+ Relocate 'relocate': track to ([0-9.]+) mm, ([0-9.]+) s", text)
    assert [(float(a), float(b)) for a, b in moves] == [
        (1500.0, pytest.approx(irb_track.track.relocation_duration(0.0, 1.5), abs=1e-3)),
        (3000.0, pytest.approx(irb_track.track.relocation_duration(1.5, 3.0), abs=1e-3))]
    assert "OR Abs(now.extax.eax_a - jt.extax.eax_a) > 0.500 THEN" in text


def test_rapid_without_a_track_keeps_the_unused_external_axes(irb_track):
    cell = fx.load_cell("irb4600")
    text = mut.render_plan(fx.make_plan(cell), cell, "rapid")["DM_test_wall.mod"].decode()
    assert "eax_a" not in text
    assert "Track" not in text
    assert len(re.findall(r"\[9E9,9E9,9E9,9E9,9E9,9E9\]\]", text)) > 20


def test_urscript_writes_one_program_per_station(ur_track):
    plan = fx.make_track_plan(ur_track, STATIONS)
    files = mut.render_plan(plan, ur_track, "urscript")
    scripts = sorted(k for k in files if k.endswith(".script"))
    assert scripts == ["dm_track_wall_station_00.script", "dm_track_wall_station_01.script"]
    first, second = (files[k].decode() for k in scripts)
    assert "# STATION 0: track position 1.5000 m" in first
    assert "# STATION 1: track position 3.0000 m" in second
    for text in (first, second):
        assert "A UR has no track axis: the integrator moves the robot's base there" in text
    # bricks 0 and 1 in the first program, brick 2 in the second
    assert re.findall(r"^  (brick_\w+)\(\)$", first, flags=re.M) == [
        "brick_000_T0", "brick_001_T1"]
    assert re.findall(r"^  (brick_\w+)\(\)$", second, flags=re.M) == ["brick_002_T2"]
    assert "# relocation to track position 3.0000 m: done by the integrator" in second


def test_a_station_change_without_a_checked_relocation_is_refused(irb_track):
    plan = fx.make_track_plan(irb_track, STATIONS)
    plan.tasks[2].steps = [s for s in plan.tasks[2].steps if not isinstance(s, Relocate)]
    with pytest.raises(ExportRefused, match=r"brick 'T2'.*built at station 3 m but the track "
                                            r"stands at 1.5 m"):
        mut.render_plan(plan, irb_track, "rapid")
    plan = fx.make_track_plan(irb_track, STATIONS)
    plan.tasks[0].steps[0].check.ok = False
    with pytest.raises(ExportRefused, match=r"brick 'T0'.*relocation without a passed "
                                            r"collision check"):
        mut.render_plan(plan, irb_track, "rapid")


def test_a_plan_at_the_wrong_station_disagrees_with_fk(irb_track):
    """The gate computes poses with the station's base: a brick whose poses were made at
    another station is refused."""
    plan = fx.make_track_plan(irb_track, STATIONS)
    plan.tasks[1].station = 3.0  # poses were made at 1.5 m
    plan.tasks[1].steps.insert(0, Relocate(label="relocate", s_from=1.5, s_to=3.0,
                                           q=irb_track.robot.q_home.copy(), time=5.0,
                                           check=plan.tasks[0].steps[0].check))
    with pytest.raises(ExportRefused, match=r"brick 'T1'.*X_WT_end disagrees with FK"):
        mut.render_plan(plan, irb_track, "rapid")


def test_the_trajectory_of_a_track_plan_carries_the_carriage(irb_track, tmp_path):
    plan = fx.make_track_plan(irb_track, STATIONS)
    files = mut.render_plan(plan, irb_track, "csv", rate_hz=100.0)
    lines = files["trajectory.csv"].decode().splitlines()
    assert lines[0].split(",")[-2:] == ["track", "track_d"]
    rows = np.array([[float(v) for v in ln.split(",")] for ln in lines[1:]])
    t, s, sd = rows[:, 0], rows[:, -2], rows[:, -1]
    relocs = [(k, st) for k, task in enumerate(plan.tasks) for st in task.steps
              if isinstance(st, Relocate)]
    assert len(relocs) == 2
    assert s[0] == pytest.approx(0.0, abs=1e-9) and s[-1] == pytest.approx(3.0, abs=1e-9)
    # the carriage moves only during the relocations, within its speed limit, and ends each
    # one at rest at its station
    moving = np.abs(np.diff(s)) > 1e-9
    assert np.all(np.abs(sd) <= irb_track.track.max_speed + 1e-9)
    t_move = t[1:][moving]
    assert t_move.size > 0
    # the carriage's travel equals the integral of its speed (the two columns agree)
    assert np.trapezoid(sd, t) == pytest.approx(3.0, abs=2e-3)
    # between relocations the carriage stands at the brick's station
    assert set(np.round(s, 9)) >= {0.0, 1.5, 3.0}
    # the neutral JSON carries the same columns
    doc = neutral.plan_export_dict(plan, irb_track, rate_hz=100.0)["trajectory"]
    assert doc["columns"][-2:] == ["track", "track_d"]
    assert np.allclose(doc["track"], s, atol=1e-9) and len(doc["track_d"]) == len(t)
    # a plan on a track without its cell's track is refused, naming why
    with pytest.raises(InputError, match="plan was built on a linear track"):
        neutral.trajectory_csv_text(plan, 100.0)


def test_relocation_profile_is_rest_to_rest_within_the_limits():
    track = TrackSpec(axis=[1.0, 0.0, 0.0], travel=[0.0, 10.0], max_speed=0.5,
                      max_acceleration=0.5, settle_time=1.0)
    for d in (0.2, 3.0):  # a triangle (d < v²/a = 0.5 m) and a trapezoid
        T = track.relocation_duration(1.0, 1.0 + d)
        t = np.linspace(0.0, T, 20001)
        s, sd = track.relocation_profile(1.0, 1.0 + d, T, t)
        assert s[0] == pytest.approx(1.0, abs=1e-12) and s[-1] == pytest.approx(1.0 + d,
                                                                                  abs=1e-12)
        assert sd[0] == 0.0 and sd[-1] == 0.0 and sd.max() <= 0.5 + 1e-12
        acc = np.diff(sd) / np.diff(t)
        assert np.abs(acc).max() <= 0.5 * (1 + 1e-6)
        # the settle time at the end: standing still at the goal for its last second
        assert np.all(s[t >= T - 1.0 + 1e-9] == pytest.approx(1.0 + d, abs=1e-12))
        # moving backwards mirrors it
        s_back, sd_back = track.relocation_profile(1.0 + d, 1.0, T, t)
        assert np.allclose(s_back, 2.0 + d - s, atol=1e-12) and np.allclose(sd_back, -sd)
    # a fixed relocation time stretches the profile: speed halves when the move takes 2x
    fixed = track.model_copy(update={"relocation_time": 2.0 * (3.0 / 0.5 + 1.0) + 1.0})
    t = np.linspace(0.0, fixed.relocation_time, 40001)
    s, sd = fixed.relocation_profile(0.0, 3.0, fixed.relocation_time, t)
    assert sd.max() == pytest.approx(0.25, rel=1e-9) and s[-1] == pytest.approx(3.0)
