"""The console script's exit (``drake_masonry.cli.main.entry``): the command's code, its output
flushed and the ``atexit`` handlers run before the process ends without the interpreter's
teardown; with another thread still running, the normal exit that waits for it."""

import os
import subprocess
import sys


def _entry(tmp_path, body: str) -> subprocess.CompletedProcess:
    """Runs ``entry()`` in a fresh interpreter with ``main`` replaced by ``body``'s ``fake``."""
    code = (f"import atexit, sys, threading, time\nfrom pathlib import Path\n"
            f"from drake_masonry.cli import main as m\nOUT = Path({str(tmp_path)!r})\n"
            f"{body}\nm.main = fake\nm.entry()\n")
    # block-buffered streams as on a user's machine (this one may set PYTHONUNBUFFERED)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=60, env=env)


def test_entry_flushes_the_output_and_keeps_the_exit_code(tmp_path):
    r = _entry(tmp_path, "def fake():\n    print('x' * 100_000)\n"
                         "    print('the last line')\n"
                         "    print('no newline', end='', file=sys.stderr)\n    return 3\n")
    assert r.returncode == 3
    lines = r.stdout.splitlines()
    assert len(lines) == 2 and len(lines[0]) == 100_000 and lines[1] == "the last line"
    assert r.stderr == "no newline"  # stderr is line-buffered: this one is not flushed yet


def test_entry_runs_the_atexit_handlers(tmp_path):
    r = _entry(tmp_path, "def fake():\n    atexit.register(lambda: (OUT / 'ran').write_text("
                         "'handler'))\n    return 0\n")
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "ran").read_text() == "handler"


def test_entry_waits_for_a_thread_still_running(tmp_path):
    """os._exit would kill the thread before it writes its file."""
    r = _entry(tmp_path, "def work():\n    time.sleep(0.5)\n    (OUT / 'done').write_text('ok')\n"
                         "def fake():\n    threading.Thread(target=work).start()\n    return 1\n")
    assert r.returncode == 1, r.stderr
    assert (tmp_path / "done").read_text() == "ok"


def test_entry_runs_a_real_command(tmp_path):
    """``python -m drake_masonry.cli`` goes through ``entry``: a bad input's code and line."""
    r = subprocess.run([sys.executable, "-m", "drake_masonry.cli", "validate",
                        str(tmp_path / "none.yaml")], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert r.stderr == f"error: {tmp_path / 'none.yaml'}: file not found\n"


def _shell(tmp_path, redirect: str, *argv: str) -> subprocess.CompletedProcess:
    """``python -m drake_masonry.cli ARGV`` started by a shell with ``redirect`` applied."""
    cmd = " ".join([sys.executable, "-m", "drake_masonry.cli", *argv, redirect])
    return subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=60,
                          cwd=tmp_path)


def test_a_closed_standard_output_is_refused_before_any_work(tmp_path):
    from drake_masonry import PLANNING_DIR

    wall = PLANNING_DIR / "walls" / "nonstandard_28.yaml"
    r = _shell(tmp_path, ">&-", "validate", str(wall), "--json", "plan.json")
    assert r.returncode == 2
    assert r.stderr == ("error: standard output is closed; redirect it instead "
                        "(e.g. >/dev/null)\n")
    assert list(tmp_path.iterdir()) == []


def test_a_closed_standard_error_keeps_the_exit_code(tmp_path):
    r = _shell(tmp_path, "2>&-", "validate", "none.yaml")
    assert r.returncode == 2
    assert r.stdout == ""  # the error line is lost, not written to standard output
