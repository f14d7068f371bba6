"""The one-file validation report, the failure view and the build animation, checked in a real
headless Chromium (Debian's ``chromium``; skipped with the reason only when it is absent)."""

import base64
import functools
import io
import re
import shutil
import subprocess

import numpy as np
import pytest
from conftest import shipped, shipped_plan
from PIL import Image

import drake_masonry.spec.wall as design
from drake_masonry.cli.main import main
from drake_masonry.plan import load_plan
from drake_masonry.spec.cell import shipped_ur10e_cell

CHROMIUM = shutil.which("chromium") or shutil.which("chromium-browser")
needs_chromium = pytest.mark.skipif(
    CHROMIUM is None, reason="chromium not found (apt-get install -y chromium)")


def _chromium(url: str, *args: str) -> subprocess.CompletedProcess:
    """Headless Chromium, offline (every host name fails to resolve), software WebGL."""
    return subprocess.run([CHROMIUM, "--headless", "--no-sandbox", "--use-angle=swiftshader",
                           "--enable-unsafe-swiftshader", "--host-resolver-rules=MAP * ~NOTFOUND",
                           "--virtual-time-budget=10000", *args, url],
                          capture_output=True, text=True, timeout=180)


@functools.lru_cache(maxsize=None)
def _validated(root: str):
    """Fingers 8 mm past the brick ends: c0b1 of a 30° rotated bond hits c0b0 (exit 1)."""
    from pathlib import Path

    cell = shipped_ur10e_cell()
    cell.tool.gripper.finger_size = [0.21, 0.012, 0.12]
    c, w = Path(root) / "c.yaml", Path(root) / "w.yaml"
    cell.save(c)
    design.rotated_bond(1, 3, max_yaw_deg=30.0).save(w)
    report, plan = Path(root) / "build" / "report.html", Path(root) / "p.json"
    rc = main(["validate", str(w), "--cell", str(c), "--json", str(plan), "--report",
               str(report), "--quiet"])
    assert rc == 1
    return str(w), str(c), str(plan), report


@pytest.fixture(scope="module")
def validated(tmp_path_factory):
    return _validated(str(tmp_path_factory.mktemp("report")))


def test_report_is_self_contained_with_table_failures_and_figures(validated):
    _, _, plan_path, report = validated
    text = report.read_text()
    assert not re.search(r"""(src|href)\s*=\s*["']?https?:""", text)  # nothing to fetch
    plan = load_plan(plan_path)
    failed = [t.brick_id for t in plan.failed()]
    assert "c0b1" in failed and plan.tasks[0].ok
    assert text.count('<tr class="failed">') == len(failed)
    assert text.count('<tr class="ok">') == len(plan.tasks) - len(failed)
    assert "<title>Validation of nonstandard_3 in ur10e_cell (ur10e)</title>" in text
    pngs = re.findall(r'src="data:image/png;base64,([A-Za-z0-9+/=]+)"', text)
    assert len(pngs) == len(failed) + 2  # a picture per failure, breakdown, clearances
    for data in pngs:
        img = np.asarray(Image.open(io.BytesIO(base64.b64decode(data))).convert("L"), float)
        assert img.shape[0] > 200 and img.shape[1] > 400 and img.std() > 10
    assert '<iframe id="view3d" title="build animation" srcdoc="&lt;!DOCTYPE html&gt;' in text


@needs_chromium
def test_report_in_chromium_sorts_and_renders_the_3d_view(validated):
    _, _, plan_path, report = validated
    plan = load_plan(plan_path)
    # opened sorted by cycle time (column 10, ascending; failed bricks have none: last)
    dom = _chromium(f"file://{report}#sort=10", "--dump-dom").stdout
    ids = re.findall(r"<tr class=\"(?:ok|failed)\"><td>([^<]+)</td>", dom)
    times = {t.brick_id: (t.cycle_time if t.ok else float("inf")) for t in plan.tasks}
    assert sorted(ids) == sorted(times) and ids == sorted(ids, key=lambda b: times[b])
    assert dom.count("<img") == len(plan.failed()) + 2 and 'id="view3d"' in dom
    shot = report.parent / "shot.png"
    _chromium(f"file://{report}", "--window-size=1200,1100", f"--screenshot={shot}")
    img = np.asarray(Image.open(shot).convert("RGB"), float)[500:850]  # inside the 3D view
    colours = len(np.unique(img.reshape(-1, 3).round(-1), axis=0))
    assert img.std() > 15 and colours > 50, (img.std(), colours)


def test_show_a_failing_brick_names_and_highlights_its_bodies(validated, tmp_path, capsys):
    wall, cell, plan_path, _ = validated
    out = tmp_path / "fail.html"
    assert main(["show", wall, "--cell", cell, "--plan", plan_path, "--brick", "c0b1",
                 "--html", str(out)]) == 0
    text = capsys.readouterr().out
    assert "brick c0b1 FAILED at step 'place'" in text and "brick_c0b0" in text
    page = out.read_text()
    assert "<title>nonstandard_3 in ur10e_cell: brick c0b1</title>" in page
    assert "Drake MeshCat" not in page
    # the moment shown: c0b0 in the wall, the brick in the gripper, the failure's q
    from drake_masonry.cli.inputs import load_inputs
    from drake_masonry.reports.meshcat import highlight_bodies, new_meshcat, step_state
    from drake_masonry.scene.diagram import Scene

    w, c = load_inputs(wall, cell)
    plan = load_plan(plan_path)
    task = plan.task("c0b1")
    q, as_built, holding, bodies, _ = step_state(plan, task, w, None)
    assert [b.id for b in as_built.bricks] == ["c0b0"] and holding
    np.testing.assert_allclose(q, task.failure.q, atol=0)
    scene = Scene(c, w, meshcat=new_meshcat())
    scene.set_holding(tuple(w.bricks[1].size))
    scene.set_as_built(as_built)
    paths = highlight_bodies(scene, bodies, q)
    assert {p.rsplit("_", 1)[-1] for p in paths} >= {"c0b0"} and len(paths) >= 2
    # any step: after the release the brick itself is in the wall
    q, as_built, holding, bodies, _ = step_state(plan, plan.task("c0b0"), w, "retreat")
    retreat = next(m for m in plan.task("c0b0").motions() if m.label == "retreat")
    assert [b.id for b in as_built.bricks] == ["c0b0"] and not holding
    assert bodies == set(retreat.check.pair) and np.array_equal(q, retreat.q_end)
    assert main(["show", wall, "--cell", cell, "--plan", plan_path, "--brick", "c0b0",
                 "--html", str(out)]) == 2
    assert "brick 'c0b0' did not fail: name a step with --step" in capsys.readouterr().err


def test_animation_of_nonstandard_28_is_small_and_labelled(tmp_path):
    from drake_masonry.reports.animation import write_plan_html

    wall, cell = shipped("nonstandard_28", "ur10e_cell")
    _, plan = shipped_plan("nonstandard_28", "ur10e_cell")
    out = write_plan_html(plan, wall, cell, tmp_path / "anim.html")
    size = out.stat().st_size
    print(f"animation of nonstandard_28: {size / 1e6:.2f} MB")
    assert size <= 5_000_000
    page = out.read_text()
    assert "<title>nonstandard_28 in ur10e_cell: build animation</title>" in page
    seg = re.search(r"const dmSeg = (\[.*?\]);\n", page).group(1)
    import json

    segments = json.loads(seg)
    assert [s[1] for s in segments if s[2] == "release"] == [t.brick_id for t in plan.tasks]
    # timing kept: each brick's first step starts at the sum of the cycle times before it
    starts = {}
    for s in segments:
        assert s[4] == s[0]  # no failure shown: animation time is plan time
        starts.setdefault(s[1], s[0])
    t = 0.0
    for task in plan.tasks:
        assert starts[task.brick_id] == pytest.approx(t, abs=1e-6)
        t += task.cycle_time
