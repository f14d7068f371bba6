"""The build animation and the step views of walls of several brick sizes: the waiting and
the held brick are drawn (and checked) at each brick's own size, every brick appears at its
target at its release."""

import base64
import dataclasses
import json
import re

import msgpack
import numpy as np
import pytest
from conftest import shipped, shipped_plan

from drake_masonry.plan import Failure
from drake_masonry.reports.animation import FAIL_HOLD, FPS, write_plan_html
from drake_masonry.reports.meshcat import set_step_state
from drake_masonry.scene.diagram import PARK_Z, PICKUP_BRICK, Scene
from drake_masonry.state import AsBuiltWall, PlacedBrick


def _tracks(page: str) -> dict:
    """Meshcat path -> track (".position", ".visible", ...) -> [(t [s], value)] of the page's
    recorded animation."""
    cmds = [msgpack.unpackb(base64.b64decode(b), ext_hook=lambda code, data: data,
                            strict_map_key=False)
            for b in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)]
    (anim,) = [c for c in cmds if isinstance(c, dict) and c.get("type") == "set_animation"]
    out = {}
    for a in anim["animations"]:
        for track in a["clip"]["tracks"]:
            out.setdefault(a["path"], {})[track["name"]] = [
                (k["time"] / a["clip"]["fps"], np.asarray(k["value"])) for k in track["keys"]]
    return out


def _step_starts(page: str, brick: str) -> dict:
    """Step label -> animation time [s] at which it starts for ``brick`` (the overlay data)."""
    segments = json.loads(re.search(r"const dmSeg = (\[.*?\]);\n", page).group(1))
    return {s[2]: s[0] for s in segments if s[1] == brick}


def test_mixed_size_wall_animates_each_brick_at_its_own_size(tmp_path):
    wall, cell = shipped("running_bond_halves", "ur10e_cell")
    _, plan = shipped_plan("running_bond_halves", "ur10e_cell")
    page = write_plan_html(plan, wall, cell, tmp_path / "anim.html").read_text()
    pos = {path: tr[".position"] for path, tr in _tracks(page).items() if ".position" in tr}
    scene = Scene(cell, wall)
    inspector = scene.scene_graph.model_inspector()
    twins = {key: "/drake/cell/display/" + body.name()
             for key, body in scene.display_bodies.items()}
    assert len(scene.brick_sizes) == 2 and len(twins) == 4
    size_of = {b.id: tuple(b.size) for b in wall.bricks}
    seen = set()
    for task in plan.tasks:
        size = size_of[task.brick_id]
        starts = _step_starts(page, task.brick_id)
        t0, t_grip = starts[task.steps[0].label], starts["grip"]
        t_held = t_grip + next(s.duration for s in task.steps if s.label == "grip")
        t_release = starts["release"]
        for kind in ("pickup", "held"):
            body = scene.display_twin(kind, size)
            (gid,) = scene.plant.GetVisualGeometriesForBody(body)
            box = inspector.GetShape(gid)
            np.testing.assert_allclose([box.width(), box.depth(), box.height()], size,
                                       atol=1e-12)
        for (kind, twin_size), path in twins.items():
            mine = twin_size == size
            if kind == "pickup":  # on the platform from the cycle's start to the grip
                # (keyframes are on the 1/FPS grid, at or before the event's time)
                keys = [p for t, p in pos[path] if t0 - 1.0 / FPS + 1e-9 < t <= t_grip]
                want = task.X_WOpickup.translation()
            else:  # under the gripper from the grip to the release
                keys = [p for t, p in pos[path] if t_held + 1e-9 < t < t_release - 1e-9]
                want = None
            if mine:
                assert keys, (task.brick_id, path)
                seen.add(path)
                for p in keys:
                    if want is not None:
                        np.testing.assert_allclose(p, want, atol=1e-6)
                    else:
                        assert p[2] > 0.0
            else:
                assert all(p[2] == PARK_Z for p in keys), (task.brick_id, path)
        # the brick appears at its target at the release
        brick = pos[f"/drake/cell/bricks/brick_{task.brick_id}"]
        t_in = min(t for t, p in brick if p[2] > 0.0)
        assert t_release < t_in <= t_release + task.steps[
            [s.label for s in task.steps].index("release")].duration
        np.testing.assert_allclose(brick[-1][1], task.X_WOtarget.translation(), atol=1e-6)
    assert seen == set(twins.values())  # both sizes picked and held


def test_step_state_has_the_waiting_or_the_held_brick_at_its_own_size():
    wall, cell = shipped("running_bond_halves", "ur10e_cell")
    _, plan = shipped_plan("running_bond_halves", "ur10e_cell")
    half = next(b for b in wall.bricks if b.size[0] < 0.1)
    task = plan.task(half.id)
    scene = Scene(cell, wall)

    def extents(as_built, holding):
        set_step_state(scene, task, half.size, as_built, holding)
        return {n: m for n, m in scene.solid_meshes(plan.q_home)
                if n in (PICKUP_BRICK, "held_brick", f"brick_{half.id}")}

    # before the grip it waits on the pickup platform, at its pose and size
    (got,) = extents(AsBuiltWall(), False).items()
    assert got[0] == PICKUP_BRICK  # (the platform pose turns it about z by 90 degrees)
    np.testing.assert_allclose(sorted(got[1].extents), sorted(half.size), atol=1e-9)
    np.testing.assert_allclose(got[1].bounds.mean(axis=0)[:2], task.X_WOpickup.translation()[:2],
                               atol=1e-9)
    # in the gripper: only the held brick, its size
    (got,) = extents(AsBuiltWall(), True).items()
    assert got[0] == "held_brick"
    assert got[1].volume == pytest.approx(float(np.prod(half.size)), rel=1e-9)
    # released: in the wall, nothing waits
    placed = AsBuiltWall()
    placed.place(PlacedBrick(half.id, task.X_WOtarget, np.asarray(half.size)))
    assert list(extents(placed, False)) == [f"brick_{half.id}"]


def test_a_failure_before_the_grip_shows_the_waiting_brick_and_its_bodies(tmp_path):
    wall, cell = shipped("running_bond_halves", "ur10e_cell")
    _, plan = shipped_plan("running_bond_halves", "ur10e_cell")
    half = next(b for b in wall.bricks if b.size[0] < 0.1)
    task = plan.task(half.id)
    grasp = next(m for m in task.motions() if m.label == "grasp")
    failed = dataclasses.replace(task, steps=[], failure=Failure(
        "grasp", "test", ("finger_left", PICKUP_BRICK), grasp.q_end, False, False))
    plan = dataclasses.replace(plan, tasks=[failed if t is task else t for t in plan.tasks])
    page = write_plan_html(plan, wall, cell, tmp_path / "anim.html").read_text()
    tracks = _tracks(page)
    segments = json.loads(re.search(r"const dmSeg = (\[.*?\]);\n", page).group(1))
    (t_fail,) = [s[0] for s in segments if s[3]]
    scene = Scene(cell, wall)
    waiting = tracks["/drake/cell/display/" + scene.display_twin("pickup", half.size).name()]
    hold = [p for t, p in waiting[".position"] if t_fail < t <= t_fail + FAIL_HOLD]
    np.testing.assert_allclose(hold[0], task.X_WOpickup.translation(), atol=1e-6)
    assert hold[-1][2] == PARK_Z  # and gone when the hold ends
    # the failure's bodies in red while it is shown (paths /failure/<brick>/<k>_<body>)
    shown = {path.rsplit("/", 1)[-1].split("_", 1)[1] for path, tr in tracks.items()
             if path.startswith(f"/failure/{half.id}/") and any(v for _, v in tr[".visible"])}
    assert shown == {"finger_left", PICKUP_BRICK}
