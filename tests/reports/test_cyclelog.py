import json

import pytest

import drake_masonry.reports.cyclelog as mut
from drake_masonry.cli.main import main
from drake_masonry.spec.errors import InputError

LOG = """brick_id,event,start,end
b1,traversal,0,10
b1,scanning,10,14
b1,data_collection,12,13
b1,adhesive,15,45
b1,operator_wait,45,50
b2,traversal,50,62
b2,scanning,62,66
b2,data_collection,66,68
b2,adhesive,68,108
b2,operator_wait,108,111
"""


def write(tmp_path, text, name="log.csv"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_cycles_breakdown_and_idle(tmp_path):
    cycles = mut.brick_cycles(mut.read_log(write(tmp_path, LOG)))
    assert [c.brick_id for c in cycles] == ["b1", "b2"]
    b1, b2 = cycles
    assert b1.cycle_time == 50 and b2.cycle_time == 61
    assert b1.breakdown == {"traversal": 10, "scanning": 4, "data_collection": 1,
                            "adhesive": 30, "operator_wait": 5}
    assert b1.idle == 1.0 and b2.idle == 0.0  # 14..15 uncovered; data collection overlaps
    s = mut.summarize(cycles)
    assert s["cycle_time_s"] == {"mean": 55.5, "std": 5.5}
    assert s["categories"]["adhesive"]["time_s"] == {"mean": 35.0, "std": 5.0}
    assert s["categories"]["adhesive"]["share_of_total"] == pytest.approx(70 / 111)
    assert s["categories"]["adhesive"]["share"]["mean"] == pytest.approx((30 / 50 + 40 / 61) / 2)


def test_iso_timestamps(tmp_path):
    text = ("brick_id,event,start,end\n"
            "7,traversal,2024-05-02T10:00:00,2024-05-02T10:00:12.5\n"
            "7,adhesive,2024-05-02T10:00:12.5,2024-05-02T10:01:00\n")
    (c,) = mut.brick_cycles(mut.read_log(write(tmp_path, text)))
    assert c.brick_id == "7" and c.cycle_time == 60.0 and c.breakdown["traversal"] == 12.5


@pytest.mark.parametrize("text, match", [
    ("brick_id,event,start\nb1,traversal,0\n",
     r"log.csv: missing column 'end' \(the header needs brick_id, event, start, end\)"),
    ("brick_id,event,start,end\nb1,lunch,0,1\n",
     "log.csv:2: column 'event': unknown event 'lunch'"),
    ("brick_id,event,start,end\nb1,traversal,0,1\nb1,scanning,5,4\n",
     "log.csv:3: column 'end': end 4 before start 5"),
    ("brick_id,event,start,end\nb1,traversal,nan,1\n",
     "log.csv:2: column 'start': must be finite"),
    ("brick_id,event,start,end\nb1,traversal,noon,1\n",
     "log.csv:2: column 'start': 'noon' is neither seconds nor an ISO"),
    ("brick_id,event,start,end\n", "log.csv: no events after the header"),
    ("brick_id,event,start,end\n,traversal,0,1\n", "log.csv:2: column 'brick_id': empty"),
    ("brick_id,event,start,end\nb1,traversal,0,1\nb1,adhesive,2024-05-02T10:00:00,"
     "2024-05-02T10:00:01\n", "log.csv: mixes seconds and ISO timestamps"),
])
def test_bad_logs_named(tmp_path, text, match):
    with pytest.raises(InputError, match=match):
        mut.read_log(write(tmp_path, text))


def _plan_file(tmp_path) -> str:
    """A plan file (the plan schema) predicting b1 and b3: 9 s traversal (grip), 1 s data
    collection, 35 s adhesive, 5 s operator wait."""
    from drake_masonry.plan import BrickTask, BuildPlan, Grip, Scan, WaitForOperator

    def task(bid, k):
        return BrickTask(bid, 0, k, steps=[
            Scan(label="scan_brick", data_collection_time=1.0), Grip(label="grip", time=9.0),
            WaitForOperator(label="wait_operator", adhesive_time=35.0, confirmation_time=5.0)])

    plan = BuildPlan("w", "c", "ur10e", tasks=[task("b1", 0), task("b3", 1)])
    return write(tmp_path, plan.to_json(), "plan.json")


def test_compare_and_cli(tmp_path):
    pj = _plan_file(tmp_path)
    cmp = mut.compare(mut.brick_cycles(mut.read_log(write(tmp_path, LOG))), mut.read_plan(pj))
    assert cmp["bricks_compared"] == 1 and cmp["only_in_log"] == ["b2"]
    assert cmp["only_in_plan"] == ["b3"]
    assert cmp["mean_difference_s"]["traversal"]["mean"] == 1.0
    assert cmp["mean_difference_s"]["adhesive"]["mean"] == -5.0
    out = tmp_path / "out"
    assert main(["cycle", str(tmp_path / "log.csv"), "--plan", str(pj), "-o", str(out)]) == 0
    doc = json.loads((out / "cycle_summary.json").read_text())
    assert doc["summary"]["n_bricks"] == 2 and doc["comparison"]["bricks_compared"] == 1
    assert (out / "cycle_breakdown.png").stat().st_size > 1000
    lines = (out / "cycle_bricks.csv").read_text().splitlines()
    assert lines[1] == "b1,50,10,4,1,30,5,1"
    bad = write(tmp_path, json.dumps({"bricks": [{"id": 1, "breakdown": {"traversal": 1}}]}),
                "bad.json")
    with pytest.raises(InputError, match=r"bad.json: not a drake_masonry\.plan/2 plan"):
        mut.read_plan(bad)
    assert main(["cycle", str(tmp_path / "log.csv"), "--plan", str(bad),
                 "-o", str(tmp_path / "o2")]) == 2
