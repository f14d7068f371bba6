"""The plan file's writer (orjson where exact) gives the bytes the json module gives."""

import json
import math
import struct

import numpy as np
import pytest
from conftest import shipped_plan

from drake_masonry.plan_steps import canonical_json, dumps, json_leaf


def json_dumps_reference(o, ind: int = 0) -> str:
    """The plan layout of :func:`dumps`, written with the json module only."""
    pad = " " * (ind + 1)
    if isinstance(o, dict) and o:
        items = [f"{pad}{json.dumps(k)}: {json_dumps_reference(v, ind + 1)}" for k, v in o.items()]
        return "{\n" + ",\n".join(items) + "\n" + " " * ind + "}"
    if isinstance(o, list) and o and all(isinstance(v, (dict, list)) for v in o):
        return ("[\n" + ",\n".join(pad + json_dumps_reference(v, ind + 1) for v in o) + "\n"
                + " " * ind + "]")
    return json.dumps(o, allow_nan=False)


def _random_finite_floats(n: int, seed: int) -> list[float]:
    """Floats of every exponent and sign: random 64-bit patterns, NaN and infinity dropped."""
    raw = np.random.default_rng(seed).bytes(8 * n)
    xs = struct.unpack(f"{n}d", raw)
    return [x for x in xs if math.isfinite(x)]


def test_every_float_is_written_as_json_writes_it():
    xs = _random_finite_floats(200_000, 0)
    rng = np.random.default_rng(1)
    for decade in range(-12, 17):  # every magnitude the plan holds, rounded as json_array does
        xs += (rng.normal(size=2000) * 10.0 ** decade).round(12).tolist()
    xs += [0.0, -0.0, 1e-4, -1e-4, 9.999999999999999e-05, 1e16, 1e-5, 5e-324, 2.0 ** -1074,
           1.7976931348623157e308, 0.1, 1 / 3, 1e-7, 123456789.123]
    tiny = sum(1 for x in xs if 0 < abs(x) < 1e-4)
    assert tiny > 10_000  # the floats orjson writes differently are in the sample
    assert json_leaf(xs) == json.dumps(xs, allow_nan=False)
    rows = [xs[i:i + 6] for i in range(0, 6000, 6)]
    assert dumps({"q": rows}, 1) == json_dumps_reference({"q": rows}, 1)
    for x in xs[:20_000]:
        assert json_leaf(x) == json.dumps(x), x


@pytest.mark.parametrize("value", [
    [1, 2, 3], [True, False], [None, 1.5], [], {}, "pregrasp", "pre-grasp 1e-5",
    "ümlaut ≥ 2 mm", "tab\there", ["a", "b,c"], [2 ** 70, 1], [[1e-5, 2.0], [3.0]],
    [[1.0, [2.0]], [3.0]], [[], [1.0]], np.float64(1.5e-7), 7, -0.0, True, False, None, 2 ** 70,
    -5, 1e-5, "",
])
def test_fallbacks_write_what_json_writes(value):
    assert json_leaf(value) == json.dumps(value, allow_nan=False)
    assert dumps({"k": value}) == json_dumps_reference({"k": value})


@pytest.mark.parametrize("value", [float("nan"), float("-inf"), [1.0, float("inf")],
                                   [[1.0], [float("-inf")]]])
def test_non_finite_numbers_are_refused_as_json_refuses_them(value):
    with pytest.raises(ValueError, match="Out of range float values are not JSON compliant"):
        dumps({"k": value})


def canonical_reference(data) -> str:
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


@pytest.mark.parametrize("data", [
    {"b": [1e-5, 2.5e-7, -3e-9, 0.00015], "a": "pre-grasp 1e-5 and 0.00001", "c": None},
    {"k": ["x.0000y", "e-", 1.0e-6, {"z": -7.5e-5, "y": [True, False]}]},
    {"ümlaut": 1.0}, {"tab\t": 1e-7}, {1: 2.0}, {"big": 2 ** 70}, [], {}, "s", 1e-5,
    {"q": _random_finite_floats(50_000, 2)},
])
def test_the_digest_text_is_what_json_writes(data):
    assert canonical_json(data) == canonical_reference(data)


def test_the_digest_text_of_a_non_finite_number_is_null():
    assert canonical_json({"x": float("nan")}) == '{"x":null}'  # json would refuse it
    with pytest.raises(ValueError):
        canonical_reference({"x": float("nan")})


@pytest.mark.parametrize("wall", ["running_bond_21", "nonstandard_28"])
def test_shipped_plans_are_byte_identical_to_the_json_module(wall):
    _, plan = shipped_plan(wall, "ur10e_cell")
    for trajectories in (False, True):
        doc = plan.to_json_dict(trajectories)
        text = plan.to_json(trajectories)
        assert text == json_dumps_reference(doc)
        body = {k: v for k, v in doc.items() if k != "digest"}
        assert canonical_json(body) == canonical_reference(body)
    assert text.count("e-") > 100  # tiny floats are in the file (rewritten by the writer)


@pytest.mark.parametrize("trajectories", [False, True])
def test_bricks_written_in_worker_processes_give_the_same_bytes(trajectories):
    """``to_json(jobs=2)`` (the bricks' texts and canonical texts made in two forked
    processes and joined) is the serial file byte for byte, digest included, and reads back;
    a brick id with an escape (json's own writer for that brick) changes nothing."""
    from drake_masonry.plan import BuildPlan

    _, plan = shipped_plan("nonstandard_28", "ur10e_cell")
    serial = plan.to_json(trajectories)
    assert plan.to_json(trajectories, jobs=2) == serial
    assert plan.to_json(trajectories, jobs=3) == serial
    back = BuildPlan.from_json(serial)
    assert [t.brick_id for t in back.tasks] == [t.brick_id for t in plan.tasks]
    old = plan.tasks[5].brick_id
    plan.tasks[5].brick_id = 'c1"é'
    try:
        serial = plan.to_json(trajectories)
        assert '"c1\\"\\u00e9"' in serial
        assert plan.to_json(trajectories, jobs=2) == serial
        assert BuildPlan.from_json(plan.to_json(trajectories, jobs=2)).tasks[5].brick_id == 'c1"é'
    finally:
        plan.tasks[5].brick_id = old
