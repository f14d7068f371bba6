"""Every command x every input role x the hostile corpus, plus numeric options and output paths.

Each case runs in a child process (``hostile_runner.py``: forked, address space capped at
500 MB above the loaded package, a wall-clock alarm) and must: exit 2, print exactly one line
``error: ...`` to stderr with no control characters and no traceback, print nothing to stdout,
write no file, and finish within 5 s using under 500 MB [bytes].
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import hostile_corpus as corpus
import pytest
from PIL import Image

from drake_masonry import PLANNING_DIR

MAX_SECONDS = 5.0
MAX_MEMORY = 500 * 2**20  # [bytes]
RUNNER = Path(__file__).with_name("hostile_runner.py")
TOLERANCE = PLANNING_DIR / "tolerance" / "default.yaml"


def _valid_inputs(folder: Path) -> dict[str, Path]:
    """One valid file per input role (the other roles of a case use these)."""
    from drake_masonry.reports.coverage import CoverageConfig
    from drake_masonry.sensing.calibration import SyntheticSpec
    from drake_masonry.spec.io import model_to_yaml

    folder.mkdir()
    v = {"wall": corpus.WALL, "cell": corpus.CELL, "config": TOLERANCE,
         "data": corpus.CALIBRATION}
    v["spec"] = folder / "spec.yaml"
    v["spec"].write_text(model_to_yaml(SyntheticSpec()))
    v["coverage_config"] = folder / "coverage.yaml"
    v["coverage_config"].write_text(model_to_yaml(CoverageConfig()))
    v["images"] = folder / "images"
    v["images"].mkdir()
    v["image"] = v["images"] / "bed.png"
    Image.new("RGB", (32, 32), (200, 30, 30)).save(v["image"])
    v["mask"] = folder / "mask.png"
    Image.new("L", (32, 32), 255).save(v["mask"])
    v["labels"] = folder / "labels.csv"
    v["labels"].write_text("image,condition\nbed.png,dry\n")
    v["log"] = folder / "log.csv"
    v["log"].write_text("brick_id,event,start,end\nb0,traversal,0,10\nb0,adhesive,10,30\n")
    v["plan"] = folder / "plan.json"
    v["plan"].write_text(json.dumps({"bricks": [{"id": "b0", "breakdown": {
        "traversal": 10.0, "scanning": 0.0, "data_collection": 0.0, "adhesive": 20.0,
        "operator_wait": 0.0}}]}))
    return v


def _roles(v: dict[str, Path]) -> list[tuple[str, str, str, object]]:
    """(command, role, corpus type, argv builder taking the role's path)."""
    W, C = str(v["wall"]), str(v["cell"])
    roles = []
    for cmd, extra in (("show", ["--html", "out.html"]), ("validate", ["--json", "out.json"]),
                       ("export", ["--format", "urscript", "-o", "out"]),
                       ("tolerance", ["--trials", "1", "--json", "out.json",
                                      "--no-progress"])):
        roles.append((cmd, "WALL", "wall", lambda x, c=cmd, e=extra: [c, x, "--cell", C, *e]))
        roles.append((cmd, "--cell", "cell", lambda x, c=cmd, e=extra: [c, W, "--cell", x, *e]))
    roles += [
        ("tolerance", "--config", "yaml",
         lambda x: ["tolerance", W, "--config", x, "--trials", "1", "--no-progress"]),
        ("calibrate", "DATA", "yaml", lambda x: ["calibrate", x, "-o", "out.yaml"]),
        ("calibrate", "--spec", "yaml",
         lambda x: ["calibrate", "--make-synthetic", "out.yaml", "--spec", x]),
        ("coverage", "INPUT", "image_or_folder",
         lambda x: ["coverage", x, "--labels", str(v["labels"]), "-o", "out"]),
        ("coverage", "--config", "yaml",
         lambda x: ["coverage", str(v["image"]), "--config", x, "-o", "out"]),
        ("coverage", "--mask", "image",
         lambda x: ["coverage", str(v["image"]), "--mask", x, "-o", "out"]),
        ("coverage", "--labels", "text",
         lambda x: ["coverage", str(v["images"]), "--labels", x, "-o", "out"]),
        ("cycle", "LOG", "text", lambda x: ["cycle", x, "-o", "out"]),
        ("cycle", "--plan", "text", lambda x: ["cycle", str(v["log"]), "--plan", x, "-o", "out"]),
    ]
    return roles


NUMERIC = [  # (command line after the WALL/CELL-free prefix, option)
    *[(["tolerance", "{W}", "--max-adaptive-collision-rate", x]) for x in
      ("nan", "inf", "-0.1", "1.5", "abc")],
    *[(["tolerance", "{W}", "--seed", x]) for x in ("-1", "1e3", "nan", str(2**40))],
    *[(["tolerance", "{W}", "--trials", x]) for x in ("0", "-5", "nan", "1000000000")],
    *[(["calibrate", "{D}", "--bootstrap", x]) for x in ("-5", "nan", "1000000000", "2.5")],
    *[(["calibrate", "{D}", "--seed", x]) for x in ("-1", "inf")],
    *[(["export", "{W}", "--format", "csv", "-o", "out", "--rate", x])
      for x in ("0", "1e7", "nan", "inf", "-1")],
    *[(["coverage", "{I}", "--corners", x, "0", "10", "0", "10", "10", "0", "10", "-o", "out"])
      for x in ("nan", "inf", "1e300")],
]


def _output_cases(v: dict[str, Path]) -> list[tuple[str, list[str], dict[str, str | None]]]:
    """(id, argv, files to create in the case folder first: name -> text, None = folder)."""
    W, D = str(v["wall"]), str(v["data"])
    ro = {"ro.json": "{}\n"}
    return [
        ("validate-json-is-input", ["validate", W, "--json", W], {}),
        ("tolerance-json-is-input", ["tolerance", W, "--json", W, "--trials", "1"], {}),
        ("calibrate-out-is-input", ["calibrate", D, "-o", D], {}),
        ("synthetic-out-is-spec", ["calibrate", "--make-synthetic", str(v["spec"]), "--spec",
                                   str(v["spec"])], {}),
        ("show-html-is-input", ["show", W, "--html", W], {}),
        ("validate-json-is-folder", ["validate", W, "--json", "d"], {"d": None}),
        ("validate-html-is-folder", ["validate", W, "--html", "d"], {"d": None}),
        ("validate-figure-is-folder", ["validate", W, "--figure", "d"], {"d": None}),
        ("calibrate-out-is-folder", ["calibrate", D, "-o", "d"], {"d": None}),
        ("export-out-is-file", ["export", W, "--format", "csv", "-o", "f"], {"f": "x"}),
        ("cycle-out-is-file", ["cycle", str(v["log"]), "-o", "f"], {"f": "x"}),
        ("coverage-out-is-file", ["coverage", str(v["image"]), "-o", "f"], {"f": "x"}),
        ("tolerance-plots-is-file", ["tolerance", W, "--plots", "f", "--trials", "1"],
         {"f": "x"}),
        ("json-parent-is-file", ["validate", W, "--json", "f/plan.json"], {"f": "x"}),
        ("export-parent-is-file", ["export", W, "--format", "csv", "-o", "f/out"], {"f": "x"}),
        ("json-read-only", ["validate", W, "--json", "ro.json"], ro),
        ("two-outputs-one-path", ["validate", W, "--json", "o", "--html", "o"], {}),
        ("run-log-is-input", ["run", W, "--log", W], {}),
        ("run-state-is-folder", ["run", W, "--log", "r.csv"], {"r.state.json": None}),
        ("run-bricks-is-file", ["run", W, "--log", "r.csv"], {"r_bricks": "x"}),
        ("figure-suffix-unwritable", ["validate", W, "--figure", "f.txt"], {}),
        ("json-is-stdout", ["validate", W, "--json", "-"], {}),
        ("export-out-is-stdout", ["export", W, "--format", "csv", "-o", "-"], {}),
    ]


def _cases(corp: dict[str, Path], v: dict[str, Path], root: Path) -> list[dict]:
    cases = []
    for cmd, role, kind_type, argv in _roles(v):
        for kind in corpus.KINDS[kind_type]:
            cases.append({"id": f"{cmd}:{role}:{kind}", "argv": argv(str(corp[kind]))})
    subst = {"{W}": str(v["wall"]), "{D}": str(v["data"]), "{I}": str(v["image"])}
    for argv in NUMERIC:
        cases.append({"id": "numeric:" + " ".join(argv),
                      "argv": [subst.get(a, a) for a in argv]})
    for name, argv, setup in _output_cases(v):
        cases.append({"id": f"output:{name}", "argv": argv, "setup": setup})
    for i, c in enumerate(cases):
        c["cwd"] = str(root / f"case{i:03d}")
        os.mkdir(c["cwd"])
        for name, text in c.get("setup", {}).items():
            p = Path(c["cwd"]) / name
            p.mkdir() if text is None else p.write_text(text)
        if "ro.json" in c.get("setup", {}):
            os.chmod(Path(c["cwd"]) / "ro.json", 0o444)
    return cases


def _snapshot(folder: Path) -> dict[str, bytes | str]:
    """Every entry under ``folder``: a regular file's bytes, else its kind (never opens a FIFO)."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else
                                         "folder" if p.is_dir() else "other")
            for p in sorted(folder.rglob("*"))}


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    root = tmp_path_factory.mktemp("hostile")
    corp = corpus.build(root / "corpus")
    valid = _valid_inputs(root / "valid")
    cases = _cases(corp, valid, root)
    watched = [root / "corpus", root / "valid", corpus.WALL.parent, corpus.CALIBRATION.parent]
    before = {str(f): _snapshot(f) for f in watched}
    before_cases = {c["id"]: _snapshot(Path(c["cwd"])) for c in cases}
    (root / "cases.json").write_text(json.dumps(cases))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(Path(__file__).parents[2]), os.environ.get("PYTHONPATH", "")]))
    subprocess.run([sys.executable, str(RUNNER), str(root / "cases.json"),
                    str(root / "results.json")], check=True, env=env, timeout=1800)
    out = {r["id"]: r for r in json.loads((root / "results.json").read_text())}
    for c in cases:
        out[c["id"]]["written"] = _snapshot(Path(c["cwd"])) != before_cases[c["id"]]
    out["_inputs_changed"] = [str(f) for f in watched if _snapshot(f) != before[str(f)]]
    return out


def _ids():
    """Case ids, computed like the fixture does (without building files)."""
    fake = {k: Path(k) for k in ("wall", "cell", "data", "spec", "image", "images", "labels",
                                 "log", "mask")}
    ids = [f"{cmd}:{role}:{kind}" for cmd, role, t, _ in _roles(fake)
           for kind in corpus.KINDS[t]]
    ids += ["numeric:" + " ".join(a) for a in NUMERIC]
    ids += [f"output:{name}" for name, _, _ in _output_cases(fake)]
    return ids


@pytest.mark.parametrize("case", _ids())
def test_refused_cleanly(results, case):
    r = results[case]
    err = r["stderr"]
    assert r["rc"] == 2, (r["rc"], err[-2000:])
    assert "Traceback" not in err
    assert err.startswith("error: ") and err.count("\n") == 1, err
    assert not any(ord(ch) < 32 and ch != "\n" for ch in err), repr(err)
    assert r["stdout"] == ""
    assert not r["written"], "a file was written"
    assert r["seconds"] < MAX_SECONDS, r["seconds"]
    assert r["memory"] is not None and r["memory"] < MAX_MEMORY, r["memory"]


def test_inputs_untouched(results):
    assert results["_inputs_changed"] == []


@pytest.mark.parametrize("case, message", [
    ("show:--cell:tcp_speed_10", "field 'motion.tcp_speed_max': Input should be less than or "
                                 "equal to 0.25"),
    ("show:--cell:tcp_target_above_cap", "field 'motion.tcp_speed_target'"),
    ("show:--cell:pass_spacing_1um", "field 'tool.laser.pass_spacing'"),
    ("show:--cell:scan_speed_2", "field 'tool.laser.scan_speed'"),
    ("show:--cell:adhesive_1e308", "field 'process.adhesive_application'"),
    ("show:--cell:zone_shrunk", "field 'safety_zone': safety zone size"),
    ("show:--cell:zone_moved_away", "from the construction platform"),
    ("show:--cell:zone_removed", "field 'safety_zone': Field required"),
    ("show:WALL:yaw_1e308", "field 'bricks.0.X_WO.rpy_deg'"),
    ("show:WALL:tall_wall_193m", "a list of more than 10000 items"),
    ("validate:WALL:tall_wall_40m", "beyond the 1.364 m reach"),
    ("show:WALL:control_chars_id", "brick 'b\\x1b[2J\\r\\x00'"),
    ("show:WALL:billion_laughs", "more than 1000000 nodes after expanding aliases"),
    ("show:WALL:self_alias", "alias *a refers to itself"),
    ("show:WALL:deep_nesting", "nesting deeper than 64 levels"),
    ("show:WALL:dev_zero", "/dev/zero: not a regular file"),
    ("cycle:LOG:fifo", "fifo: not a regular file"),
    ("cycle:LOG:non_utf8", "latin1.txt:1: not UTF-8 text (byte 0xe9); save the file as UTF-8"),
    ("cycle:--plan:folder", "a_folder: is a folder, expected a file"),
    ("coverage:INPUT:png_bomb", "bomb.png: not a readable image"),
    ("coverage:INPUT:bomb_folder", "a.png: not a readable image"),
    ("numeric:tolerance {W} --max-adaptive-collision-rate nan", "'nan' is not in [0, 1]"),
    ("numeric:tolerance {W} --seed -1", "argument --seed: '-1' is not in"),
    ("numeric:export {W} --format csv -o out --rate 1e7",
     "argument --rate: '1e7' is not in [1, 1000]"),
    ("output:validate-json-is-input", "output would overwrite the input"),
    ("output:json-read-only", "ro.json: is read-only"),
    ("output:export-out-is-file", "f: exists and is not a folder"),
    ("output:json-parent-is-file", "is not a folder"),
])
def test_message_names_the_fault(results, case, message):
    assert message in results[case]["stderr"], results[case]["stderr"]
