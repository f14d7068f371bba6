"""The safety limits and file rules one by one: speed ceiling, safety zone, field ranges,
bounded YAML, BOM, JSON without NaN, terminal escaping, temporaries, export locking.

Units: metres, seconds, bytes.
"""

from __future__ import annotations

import fcntl
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

import drake_masonry.export as export
import drake_masonry.spec.io as mut
from drake_masonry import PLANNING_DIR
from drake_masonry.cli.main import main, terminal_text
from drake_masonry.spec.cell import TCP_SPEED_CAP, MotionSpec, Workcell, shipped_ur10e_cell
from drake_masonry.spec.errors import InputError

CELL = PLANNING_DIR / "cells" / "ur10e_cell.yaml"
WALL = PLANNING_DIR / "walls" / "nonstandard_28.yaml"


@pytest.mark.parametrize("factor", [0.1, 1.0, 10.0])
def test_tcp_speed_cap_is_a_ceiling(factor, tmp_path):
    v = TCP_SPEED_CAP * factor
    text = CELL.read_text().replace("tcp_speed_max: 0.25, tcp_speed_target: 0.24",
                                    f"tcp_speed_max: {v}, tcp_speed_target: {v}")
    p = tmp_path / "c.yaml"
    p.write_text(text)
    if factor <= 1.0:
        assert Workcell.load(p).motion.tcp_speed_max == pytest.approx(v)
    else:
        with pytest.raises(InputError, match=r"field 'motion.tcp_speed_max': Input should be "
                                             r"less than or equal to 0.25"):
            Workcell.load(p)
    with pytest.raises(ValueError, match="tcp_speed_target"):
        MotionSpec(tcp_speed_max=0.2, tcp_speed_target=0.26)


def test_assignment_cannot_raise_the_cap():
    cell = shipped_ur10e_cell()
    with pytest.raises(ValueError, match="less than or equal to 0.25"):
        cell.motion.tcp_speed_max = 0.3
    with pytest.raises(ValueError, match="less than or equal to 0.25"):
        cell.tool.laser.scan_speed = 0.5


@pytest.mark.parametrize("size, ok", [([0.8, 0.8, 2.0], True), ([0.79, 0.8, 2.0], False),
                                      ([2.4, 1.5, 1.9], False)])
def test_safety_zone_has_a_minimum_size(size, ok):
    cell = shipped_ur10e_cell()
    data = cell.model_dump()
    data["safety_zone"]["size"] = size
    data["safety_zone"]["X_WC"]["xyz"] = [0.45, 0.7, size[2] / 2]
    if ok:
        Workcell.model_validate(data)
    else:
        with pytest.raises(ValueError, match="below the minimum"):
            Workcell.model_validate(data)


def test_safety_zone_stands_on_the_floor_next_to_the_wall():
    data = shipped_ur10e_cell().model_dump()
    data["safety_zone"]["X_WC"]["xyz"][2] = 1.5  # floating 0.5 m above the floor
    with pytest.raises(ValueError, match="must reach the floor"):
        Workcell.model_validate(data)
    data = shipped_ur10e_cell().model_dump()
    data["safety_zone"]["X_WC"]["xyz"][1] = 1.2 + 0.36  # gap 0.15 -> 0.51 m
    with pytest.raises(ValueError, match="0.510 m from the construction platform"):
        Workcell.model_validate(data)
    data["safety_zone"]["X_WC"]["xyz"][1] = 1.2 + 0.34  # gap 0.49 m: allowed
    Workcell.model_validate(data)


@pytest.mark.parametrize("field, value", [
    ("tool.laser.pass_spacing", 1e-6), ("tool.laser.rate_hz", 1e7),
    ("process.adhesive_application", 1e308), ("motion.max_sample_displacement", 1e-6),
    ("motion.clearance_margin", 5.0), ("tool.laser.dropout_prob", 0.99)])
def test_physical_ranges(field, value):
    data = shipped_ur10e_cell().model_dump()
    node = data
    *path, last = field.split(".")
    for k in path:
        node = node[k]
    node[last] = value
    with pytest.raises(InputError, match=rf"field '{field}'"):
        mut.validate_model(data, Workcell, "cell")


def test_laser_sample_spacing_is_bounded():
    data = shipped_ur10e_cell().model_dump()
    data["tool"]["laser"].update(scan_speed=0.001, rate_hz=100_000.0)  # 10 nm samples
    with pytest.raises(InputError, match="minimum sample spacing"):
        mut.validate_model(data, Workcell, "cell")


def test_yaml_limits(tmp_path, monkeypatch):
    p = tmp_path / "a.yaml"
    p.write_text("a: &a [1, 2]\nb: [*a, *a, *a]\n")
    assert mut.read_yaml(p) == {"a": [1, 2], "b": [[1, 2]] * 3}  # aliases still work
    with monkeypatch.context() as m:
        m.setattr(mut, "MAX_YAML_NODES", 9)  # 1 + 2 * 3 + 1 + 3 * 3 = 17 > 9
        with pytest.raises(InputError, match="more than 9 nodes after expanding aliases"):
            mut.read_yaml(p)
    p.write_text("a: " + "[" * 64 + "]" * 64 + "\n")  # 65 levels with the top mapping
    with pytest.raises(InputError, match="nesting deeper than 64 levels"):
        mut.read_yaml(p)
    p.write_text("a: " + "[" * 63 + "]" * 63 + "\n")
    assert mut.read_yaml(p)["a"] is not None
    p.write_text("a: &x {b: *x}\n")
    with pytest.raises(InputError, match=r"line 1, column 11: alias \*x refers to itself"):
        mut.read_yaml(p)
    monkeypatch.setattr(mut, "MAX_YAML_ITEMS", 3)
    p.write_text("a: [1, 2, 3]\n")
    assert mut.read_yaml(p) == {"a": [1, 2, 3]}
    p.write_text("a: [1, 2, 3, 4]\n")
    with pytest.raises(InputError, match="a list of more than 3 items"):
        mut.read_yaml(p)


def test_nan_scan_is_iterative():
    data: list = [1.0]
    for _ in range(50_000):  # far deeper than Python's recursion limit
        data = [data]
    mut._reject_nan(data, "x")
    data[0] = math.inf
    with pytest.raises(InputError, match="x: field '0': must be finite, got inf"):
        mut._reject_nan(data, "x")


def test_bom_and_encoding(tmp_path):
    p = tmp_path / "w.yaml"
    p.write_bytes(b"\xef\xbb\xbf" + WALL.read_bytes())
    assert mut.read_yaml(p)["name"] == "nonstandard_28"
    p.write_bytes("name: caf\xe9\n".encode("latin-1"))
    with pytest.raises(InputError,
                       match=r"w.yaml:1: not UTF-8 text \(byte 0xe9\); save the file as UTF-8"):
        mut.read_text(p)
    p.write_text("x" * 11)
    with pytest.raises(InputError, match="11 bytes, larger than the 10-byte limit"):
        mut.read_text(p, max_bytes=10)


def test_json_text_refuses_non_finite_numbers():
    assert json.loads(mut.json_text({"a": [1.0, 2]}, "out.json")) == {"a": [1.0, 2]}
    with pytest.raises(InputError, match=r"out.json: field 'a.1.b': must be finite, got nan"):
        mut.json_text({"a": [0.0, {"b": math.nan}]}, "out.json")


def test_cycle_never_writes_infinity(tmp_path, capsys):
    log = tmp_path / "log.csv"
    log.write_text("brick_id,event,start,end\nb1,adhesive,-1e308,1e308\n"
                   "b1,traversal,1e308,1e308\n")
    out = tmp_path / "out"
    assert main(["cycle", str(log), "-o", str(out)]) == 2
    assert "cycle_summary.json: field 'summary." in capsys.readouterr().err
    assert not out.exists()


def test_terminal_text_escapes_control_characters(tmp_path, capsys):
    assert terminal_text("a\x1b[2Jb\rc\x00d\u202ee\nf\tg") == \
        "a\\x1b[2Jb\\rc\\x00d\\u202ee\nf\tg"
    name = tmp_path / "w\x1b]0;pwned\x07.yaml"
    assert main(["show", str(name)]) == 2
    err = capsys.readouterr().err
    assert "w\\x1b]0;pwned\\x07.yaml: file not found" in err and "\x1b" not in err


def test_names_printed_to_stdout_are_escaped(tmp_path, capsys):
    data = yaml.safe_load(WALL.read_text())
    data["name"] = "evil\x1b[31m\r"
    p = tmp_path / "w.yaml"
    p.write_text(yaml.safe_dump(data))
    assert main(["show", str(p)]) == 0
    out = capsys.readouterr().out
    assert "wall   evil\\x1b[31m\\r: 28 bricks" in out and "\x1b" not in out


# ------------------------------------------------------------------------- temporaries
_WRITER = """
import sys, time
from drake_masonry.spec.io import atomic_output
with atomic_output(sys.argv[1]) as f:
    f.write("complete-looking content\\n")
    f.flush()
    print("ready", flush=True)
    time.sleep(60)
"""


def test_kill_9_during_a_write_leaves_only_a_hidden_temporary_the_next_write_removes(tmp_path):
    target = tmp_path / "plan.json"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2]))
    proc = subprocess.Popen([sys.executable, "-c", _WRITER, str(target)], env=env,
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline() == "ready\n"
    (tmp_dir_entry,) = os.listdir(tmp_path)
    assert mut._temporary_pattern(target).fullmatch(tmp_dir_entry)  # .plan.json.<random>.tmp
    assert mut.clean_stale_temporaries(target) == []  # its writer is alive: kept
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    proc.stdout.close()
    assert os.listdir(tmp_path) == [tmp_dir_entry] and not target.exists()
    mut.atomic_write_text(target, "{}\n")
    assert os.listdir(tmp_path) == ["plan.json"]


def test_stale_temporary_folder_of_an_export_is_removed(tmp_path):
    out = tmp_path / "exp"
    stale = tmp_path / ".exp.abcd1234.tmp"
    stale.mkdir()
    (stale / "dm_wall.script").write_text("complete-looking\n")
    user = tmp_path / ".exp.notours"  # not our pattern: left alone
    user.write_text("x")
    export._write_all({"a.txt": b"a", export.MANIFEST: b"{}"}, out)
    assert sorted(os.listdir(tmp_path)) == [".exp.notours", "exp"]


def _manifest(names):
    return json.dumps({"files": {n: {} for n in names}}).encode()


def test_files_of_an_earlier_export_not_in_the_new_manifest_are_removed(tmp_path):
    out = tmp_path / "exp"
    export._write_all({"dm_wall.script": b"s", "footprint_1.png": b"p",
                       export.MANIFEST: _manifest(["dm_wall.script", "footprint_1.png"])}, out)
    (out / "notes.txt").write_text("the user's own file")
    export._write_all({"trajectory.csv": b"c", export.MANIFEST: _manifest(["trajectory.csv"])},
                      out)
    assert sorted(os.listdir(out)) == [export.MANIFEST, "notes.txt", "trajectory.csv"]


def test_a_manifest_cannot_make_an_export_delete_outside_its_folder(tmp_path):
    out = tmp_path / "exp"
    out.mkdir()
    victim = tmp_path / "victim.txt"
    victim.write_text("keep")
    (out / export.MANIFEST).write_text(json.dumps({"files": {"../victim.txt": {},
                                                             str(victim): {}}}))
    export._write_all({"a": b"a", export.MANIFEST: _manifest(["a"])}, out)
    assert victim.read_text() == "keep"


_HOLDER = """
import sys, time
from pathlib import Path
import drake_masonry.export as export
with export._folder_lock(Path(sys.argv[1])):
    print("locked", flush=True)
    time.sleep(float(sys.argv[2]))
"""


def test_concurrent_exports_into_one_folder_wait_then_refuse(tmp_path):
    out = tmp_path / "exp"
    env = dict(os.environ, PYTHONPATH=str(Path(__file__).parents[2]))
    files = {"a": b"a", export.MANIFEST: _manifest(["a"])}
    proc = subprocess.Popen([sys.executable, "-c", _HOLDER, str(out), "60"], env=env,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline() == "locked\n"
        t0 = time.monotonic()
        with pytest.raises(InputError, match=r"exp: another export into this folder is still "
                                             r"running \(waited 0.3 s\)"):
            with export._folder_lock(out, wait_s=0.3):
                pass
        assert time.monotonic() - t0 >= 0.3
        assert not out.exists()
    finally:
        proc.kill()
        proc.wait()
        proc.stdout.close()
    # Released by the kill: the next export goes ahead.
    export._write_all(files, out)
    assert sorted(os.listdir(out)) == ["a", export.MANIFEST]


def test_lock_path_refuses_a_held_lock(tmp_path):
    p = tmp_path / "f"
    p.write_text("x")
    fd = mut.lock_path(p)
    try:
        with pytest.raises(BlockingIOError):
            mut.lock_path(p)
    finally:
        os.close(fd)
    fd = mut.lock_path(p)  # free again once the holder's fd is closed
    fcntl.flock(fd, fcntl.LOCK_UN)
    os.close(fd)
