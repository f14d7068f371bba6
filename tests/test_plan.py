"""The plan file: loss-free read-back, provenance, digest, and the documented keys."""

import json
import re
from pathlib import Path

import pytest
from conftest import CELLS, WALLS, shipped, shipped_plan

import drake_masonry.plan as mut
from drake_masonry.spec.errors import InputError

DOCS = Path(__file__).resolve().parents[1] / "docs"


@pytest.mark.parametrize("cell", CELLS)
@pytest.mark.parametrize("wall", WALLS)
def test_json_plan_json_is_byte_identical(wall, cell):
    _, plan = shipped_plan(wall, cell)
    for trajectories in (False, True):
        text = plan.to_json(trajectories)
        back = mut.BuildPlan.from_json(text)
        assert back.to_json(trajectories) == text
        assert [t.brick_id for t in back.tasks] == [t.brick_id for t in plan.tasks]
        assert back.total_time == pytest.approx(plan.total_time, abs=1e-9)
    X0 = plan.tasks[3].motions()[2].X_WT_end
    X1 = mut.BuildPlan.from_json(plan.to_json()).tasks[3].motions()[2].X_WT_end
    assert X0.IsNearlyEqualTo(X1, 1e-11)


def test_provenance_names_the_inputs_and_the_digest_covers_the_file():
    w, c = shipped("running_bond_21", "ur10e_cell")
    _, plan = shipped_plan("running_bond_21", "ur10e_cell")
    prov = plan.provenance
    assert prov.wall_sha256 == mut.content_sha256(w) and prov.cell_sha256 == mut.content_sha256(c)
    assert re.fullmatch(r"[0-9a-f]{64}", prov.wall_sha256)
    assert prov.package_version == __import__("drake_masonry").__version__
    doc = json.loads(plan.to_json())
    assert doc["schema"] == "drake_masonry.plan/2"
    assert doc["digest"] == mut.canonical_sha256({k: v for k, v in doc.items() if k != "digest"})
    # a change of the content without a new digest is refused, naming the file
    text = plan.to_json()
    edited = text.replace('"tcp_speed": 0.', '"tcp_speed": 1.', 1)
    assert edited != text
    with pytest.raises(InputError, match=r"^p\.json: digest mismatch: the plan was edited"):
        mut.BuildPlan.from_json(edited, "p.json")
    with pytest.raises(InputError, match=r"^p\.json: not a drake_masonry\.plan/2 plan"):
        mut.BuildPlan.from_json(text.replace("plan/2", "plan/1"), "p.json")
    with pytest.raises(InputError, match=r"^p\.json: malformed JSON at line 1"):
        mut.BuildPlan.from_json("{", "p.json")
    bad = dict(doc)
    del bad["bricks"][0]["steps"][0]["label"]
    bad.pop("digest")
    bad["digest"] = mut.canonical_sha256(bad)
    with pytest.raises(InputError, match=r"p\.json: brick 'c0b0': missing key 'label'"):
        mut.BuildPlan.from_json(json.dumps(bad), "p.json")


def test_default_plan_file_is_smaller_than_with_trajectories():
    _, plan = shipped_plan("nonstandard_28", "ur10e_cell")
    small, full = plan.to_json(), plan.to_json(trajectories=True)
    assert len(small) < 2_000_000 < len(full)
    back = mut.BuildPlan.from_json(small)
    assert not back.trajectories and all(m.path_q is None and not m.timing.has_samples
                                         for t in back.tasks for m in t.motions())
    assert mut.BuildPlan.from_json(full).trajectories


def _documented_keys(section: str) -> set[str]:
    text = (DOCS / "plan_json.md").read_text()
    block = text.split(f"<!-- keys:{section} -->")[1].split("<!-- /keys -->")[0]
    return set(re.findall(r"`([a-zA-Z_0-9]+)`", block))


def test_documented_keys_exist():
    _, plan = shipped_plan("running_bond_21", "ur10e_cell")
    doc = json.loads(plan.to_json(trajectories=True))
    brick = doc["bricks"][0]
    steps = {s["kind"]: s for s in brick["steps"]}
    move = next(s for s in brick["steps"] if s["kind"] == "Scan")["moves"][0]
    steps.setdefault("LinearMove", move)
    assert _documented_keys("top") == set(doc)
    assert _documented_keys("provenance") == set(doc["provenance"])
    assert _documented_keys("brick") == set(brick)
    assert _documented_keys("failure") == set(mut.Failure("s", "r").to_json())
    for kind, step in steps.items():
        assert _documented_keys(kind) - {kind} == set(step), kind  # the block names its kind
    assert _documented_keys("timing") == set(move["timing"])
    assert _documented_keys("check") == set(move["check"])
