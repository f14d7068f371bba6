"""The build animation of walls of several brick sizes: the waiting and the held brick are
drawn by the scene's display twin of each brick's own size, every brick appears at its
target at its release."""

import base64
import json
import re

import msgpack
import numpy as np
from conftest import shipped, shipped_plan

from drake_masonry.reports.animation import FPS, write_plan_html
from drake_masonry.scene.diagram import PARK_Z, Scene


def _positions(page: str) -> dict:
    """Meshcat path -> [(t [s], p_W (3,) [m])] of the page's recorded animation."""
    cmds = [msgpack.unpackb(base64.b64decode(b), ext_hook=lambda code, data: data,
                            strict_map_key=False)
            for b in re.findall(r"data:application/octet-binary;base64,([A-Za-z0-9+/=]+)", page)]
    (anim,) = [c for c in cmds if isinstance(c, dict) and c.get("type") == "set_animation"]
    out = {}
    for a in anim["animations"]:
        (track,) = [tr for tr in a["clip"]["tracks"] if tr["name"] == ".position"]
        out[a["path"]] = [(k["time"] / a["clip"]["fps"], np.asarray(k["value"]))
                          for k in track["keys"]]
    return out


def _step_starts(page: str, brick: str) -> dict:
    """Step label -> animation time [s] at which it starts for ``brick`` (the overlay data)."""
    segments = json.loads(re.search(r"const dmSeg = (\[.*?\]);\n", page).group(1))
    return {s[2]: s[0] for s in segments if s[1] == brick}


def test_mixed_size_wall_animates_each_brick_at_its_own_size(tmp_path):
    wall, cell = shipped("running_bond_halves", "ur10e_cell")
    _, plan = shipped_plan("running_bond_halves", "ur10e_cell")
    page = write_plan_html(plan, wall, cell, tmp_path / "anim.html").read_text()
    pos = _positions(page)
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
