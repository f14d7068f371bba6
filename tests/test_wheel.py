"""A regular (non-editable) install works from any folder: the wheel carries the robot models
and the shipped inputs, and the CLI finds them."""

import os
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_installs_and_validates_from_a_temporary_folder(tmp_path):
    src = tmp_path / "src"  # build from a copy: pip builds in the source tree
    shutil.copytree(ROOT, src, ignore=shutil.ignore_patterns(
        ".venv", ".git", "build", "__pycache__", "*.egg-info", ".pytest_cache"))
    dist = tmp_path / "dist"
    subprocess.run([sys.executable, "-m", "pip", "wheel", "-q", "--no-deps", str(src),
                    "-w", str(dist)], check=True, cwd=tmp_path)
    wheel = next(dist.glob("drake_masonry-*.whl"))
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    py = venv / "bin" / "python"
    # The dependencies are this environment's (no download); the package is the wheel's.
    site = subprocess.run([str(py), "-c", "import sysconfig; print(sysconfig.get_paths()"
                           "['purelib'])"], capture_output=True, text=True, check=True)
    Path(site.stdout.strip(), "deps.pth").write_text(sysconfig.get_paths()["purelib"] + "\n")
    subprocess.run([str(py), "-m", "pip", "install", "-q", "--no-deps", str(wheel)],
                   check=True)
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    probe = subprocess.run(
        [str(py), "-c", "import drake_masonry as d; print(d.__file__); print(d.PLANNING_DIR)"],
        capture_output=True, text=True, check=True, cwd=work, env=env).stdout.split()
    assert str(venv) in probe[0]  # the installed package, not the checkout
    planning = Path(probe[1])
    assert str(venv) in str(planning) and (planning / "cells" / "ur10e_cell.yaml").is_file()
    wall = work / "wall.yaml"
    shutil.copy(planning / "walls" / "running_bond_21.yaml", wall)
    r = subprocess.run([str(venv / "bin" / "drake-masonry"), "validate", "wall.yaml"],
                       capture_output=True, text=True, cwd=work, env=env)
    assert r.returncode == 0, r.stderr
    assert "bricks buildable: 21 of 21" in r.stdout
