"""Robot programs of exactly the checked motions: ABB RAPID, URScript, neutral JSON/CSV.

Frames: W world, B robot base, F flange, T TCP, P projector. Units: SI in the API; each
backend converts to its controller's units (RAPID mm/deg, URScript m/rad).

Public API:

- :func:`export_plan` ``(plan, cell, fmt, out_dir) -> list[Path]`` — validate the whole plan
  (:func:`~drake_masonry.export.gate.check_exportable`; raises
  :class:`~drake_masonry.export.gate.ExportRefused` naming the failing bricks), render every
  file in memory, then write them all at once (a fresh folder is filled under a temporary name
  and renamed; into an existing folder each file is written atomically, the manifest last;
  one export per folder at a time, and the files of an earlier export that the new manifest
  does not list are removed).
- :func:`load_exportable_plan` ``(path, cell=None, wall=None) -> (plan, cell)`` — a plan file
  (``validate --json P --trajectories``) read back for export without planning: refused
  (:class:`~drake_masonry.spec.errors.InputError`, one line) if it failed validation, was
  edited after validation (digest), lacks the checked paths and timed samples, or was made
  from another wall or cell than the ones given.
- :func:`export_brick_task` ``(task, cell, fmt, ...) -> str`` — the text of one brick cycle for
  an online executor (the adaptive run re-plans each brick after its scan): a self-contained
  RAPID module or URScript program, or the brick's JSON.
- :func:`~drake_masonry.export.neutral.write_plan_json`,
  :func:`~drake_masonry.export.neutral.write_trajectory_csv`.

Formats and files (``docs/export.md``): ``rapid`` → ``<DM_wall>.mod`` and the signals'
``<DM_wall>_EIO.cfg``; ``urscript`` → ``<dm_wall>.script`` (a track cell:
``<dm_wall>_station_<k>.script``, one per station); ``json`` → ``plan.json``; ``csv`` →
``trajectory.csv``; the program
formats and JSON also get every projector image (``footprint_*.png``) the program names, and
all get ``export_manifest.json`` (files, sizes, SHA-256), written last.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import tempfile
import time
from pathlib import Path
from typing import Iterator

from drake_masonry.export import names, neutral, rapid, urscript
from drake_masonry.export.neutral import (
    plan_export_dict,
    timed_trajectory,
    write_plan_json,
    write_trajectory_csv,
)
from drake_masonry.export.gate import ExportRefused, check_exportable, task_problems
from drake_masonry.export.program import BrickProgram, brick_program, build_programs
from drake_masonry.plan import BrickTask, BuildPlan, content_sha256, load_plan
from drake_masonry.sensing.projector import Projector
from drake_masonry.spec.cell import Workcell
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.export_formats import FORMATS, Format
from drake_masonry.spec.io import (
    atomic_write_bytes,
    clean_stale_temporaries,
    lock_path,
    temporary_name_args,
)

__all__ = ["FORMATS", "ExportRefused", "check_exportable", "check_format", "export_brick_task",
           "export_plan", "load_exportable_plan", "plan_export_dict", "render_brick_images",
           "render_plan", "timed_trajectory", "write_plan_json", "write_trajectory_csv"]

#: Which arms each controller language drives: URScript every UR e-Series/UR20/UR30 model,
#: RAPID the ABB arm (the KUKA and generic OPW arms get the neutral JSON/CSV only).
ROBOTS_OF = {"rapid": ("irb4600",), "urscript": ("ur3e", "ur5e", "ur10e", "ur16e", "ur20", "ur30")}
MANIFEST = "export_manifest.json"
LOCK_WAIT_S = 60.0
"""How long an export waits for another export into the same folder to finish [s]."""


def check_format(fmt: str, cell: Workcell) -> None:
    """``fmt`` must be known, match the cell's robot and find the signals it needs
    (InputError naming the field)."""
    if fmt not in FORMATS:
        raise InputError(f"unknown export format {names.comment_text(fmt)!r}; "
                         f"known: {', '.join(FORMATS)}")
    robots = ROBOTS_OF.get(fmt)
    if robots is not None and cell.robot.model not in robots:
        lang = "ABB RAPID" if fmt == "rapid" else "URScript"
        raise InputError(f"cell field 'robot.model': format '{fmt}' ({lang}) needs a "
                         f"{' / '.join(robots)} cell, this cell has '{cell.robot.model}'")
    if fmt in ("rapid", "urscript"):
        (rapid if fmt == "rapid" else urscript).check_signals(cell)


def _image_bytes(programs: list[BrickProgram], cell: Workcell) -> dict[str, bytes]:
    from drake_masonry.sensing.footprint_image import render_footprint

    projector = Projector.from_spec(cell.tool.projector)
    out = {}
    for prog in programs:
        for fname, step in prog.images.items():
            img = render_footprint(projector, step.footprint_W, step.X_WP,
                                   names.comment_text(prog.brick_id, 40))
            buf = io.BytesIO()
            img.save(buf, format="PNG")
            out[fname] = buf.getvalue()
    return out


def render_plan(plan: BuildPlan, cell: Workcell, fmt: Format, rate_hz: float | None = None
                ) -> dict[str, bytes]:
    """Every file of an export, in memory: ``{file name: content}`` (validates first)."""
    check_format(fmt, cell)
    programs = build_programs(plan, cell)
    title = plan.wall or "wall"
    files: dict[str, bytes] = {}
    if fmt == "rapid":
        files[f"{rapid.module_name(title)}.mod"] = rapid.render_module(
            programs, cell, title).encode()
        files[rapid.eio_name(title)] = rapid.render_eio(cell).encode()
    elif fmt == "urscript" and cell.track is not None:  # one program per station
        files.update({k: v.encode() for k, v in urscript.render_station_programs(
            programs, cell, title).items()})
    elif fmt == "urscript":
        files[f"{urscript.program_name(title)}.script"] = urscript.render_program(
            programs, cell, title).encode()
    elif fmt == "json":
        files["plan.json"] = neutral.plan_json_text(
            plan, cell, programs, rate_hz=rate_hz or 50.0).encode()
    else:
        files["trajectory.csv"] = neutral.trajectory_csv_text(plan, rate_hz or 250.0,
                                                                cell).encode()
    if fmt != "csv":
        files.update(_image_bytes(programs, cell))
    manifest = {"schema": "drake_masonry.export_manifest/1", "format": fmt, "wall": plan.wall,
                "cell": cell.name, "robot": cell.robot.model,
                "bricks": [p.brick_id for p in programs],
                "files": {k: {"bytes": len(v), "sha256": hashlib.sha256(v).hexdigest()}
                          for k, v in sorted(files.items())}}
    files[MANIFEST] = (json.dumps(manifest, indent=1) + "\n").encode()
    return files


@contextlib.contextmanager
def _folder_lock(out_dir: Path, wait_s: float = LOCK_WAIT_S) -> Iterator[None]:
    """Hold an flock on the folder that holds ``out_dir``: one export there at a time.

    (Locking the parent leaves no lock file behind and also covers a folder not yet made.)
    Waits up to ``wait_s`` [s] for another export to finish, then refuses (InputError).
    """
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(out_dir.parent, os.O_RDONLY)
    try:
        deadline = time.monotonic() + wait_s
        while True:
            try:
                lock_path(out_dir.parent, fd)
                break
            except BlockingIOError:
                if time.monotonic() > deadline:
                    raise InputError(f"{out_dir}: another export into this folder is still "
                                     f"running (waited {wait_s:g} s)") from None
                time.sleep(0.05)
        yield
    finally:
        os.close(fd)


def _previous_files(out_dir: Path) -> set[str]:
    """File names the folder's existing manifest lists (plain names only; {} if none)."""
    try:
        listed = json.loads((out_dir / MANIFEST).read_text())["files"]
    except (OSError, ValueError, KeyError, TypeError):
        return set()
    return {k for k in listed if isinstance(k, str) and k == Path(k).name
            and k not in (".", "..")} if isinstance(listed, dict) else set()


def _fill_new_folder(files: dict[str, bytes], order: list[str], out_dir: Path) -> None:
    """All or nothing: fill a locked hidden temporary folder, then rename it to ``out_dir``."""
    tmp = Path(tempfile.mkdtemp(**temporary_name_args(out_dir)))
    fd = lock_path(tmp)
    try:
        for k in order:
            (tmp / k).write_bytes(files[k])
        os.replace(tmp, out_dir)  # replaces an empty folder atomically on POSIX
    except BaseException:
        with contextlib.suppress(OSError):
            shutil.rmtree(tmp)
        raise
    finally:
        os.close(fd)


def _update_folder(files: dict[str, bytes], order: list[str], out_dir: Path) -> None:
    """Into an existing folder: drop the manifest, then the files of the earlier export that
    the new one does not have, write each file atomically, the manifest last."""
    stale = _previous_files(out_dir) - set(files)
    with contextlib.suppress(FileNotFoundError):
        (out_dir / MANIFEST).unlink()  # no manifest until every file is in place
    for k in sorted(stale):
        with contextlib.suppress(FileNotFoundError, IsADirectoryError):
            (out_dir / k).unlink()
    for k in order:
        atomic_write_bytes(out_dir / k, files[k])


def _write_all(files: dict[str, bytes], out_dir: Path) -> list[Path]:
    """Write ``files`` into ``out_dir`` under the folder's lock; see :func:`export_plan`."""
    out_dir = Path(out_dir)
    order = [k for k in files if k != MANIFEST] + [MANIFEST]
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"{out_dir}: exists and is not a folder")
    with _folder_lock(out_dir):
        clean_stale_temporaries(out_dir)
        if not out_dir.exists() or not any(out_dir.iterdir()):
            _fill_new_folder(files, order, out_dir)
        else:
            _update_folder(files, order, out_dir)
    return [out_dir / k for k in order]


def export_plan(plan: BuildPlan, cell: Workcell, fmt: Format, out_dir: str | os.PathLike,
                rate_hz: float | None = None) -> list[Path]:
    """Validate ``plan`` and write its ``fmt`` export into ``out_dir``; returns the files.

    One export into a folder at a time (a lock beside it; a second waits up to
    ``LOCK_WAIT_S``). Temporaries of an interrupted earlier export are removed, and so are
    the files an earlier export's manifest lists that this export does not write.

    ``rate_hz`` [Hz]: sampling of the trajectory (CSV default 250, JSON default 50).
    Raises :class:`ExportRefused` (nothing written) if any brick did not validate.
    """
    files = render_plan(plan, cell, fmt, rate_hz)
    return _write_all(files, Path(out_dir))


def load_exportable_plan(path: str | os.PathLike, cell: Workcell | None = None,
                         wall=None) -> tuple[BuildPlan, Workcell]:
    """The plan in ``path`` and the cell to export it for (the plan's own recorded cell
    unless ``cell`` is given, which must then be the recorded one; so must ``wall``)."""
    from drake_masonry.spec.io import validate_model

    plan = load_plan(path)
    if not plan.ok:
        raise InputError(f"{path}: plan failed validation (bricks "
                         f"{', '.join(t.brick_id for t in plan.failed())}): not exported")
    if not plan.trajectories:
        raise InputError(f"{path}: written without --trajectories: it has no checked paths "
                         "and timed samples to export")
    prov = plan.provenance
    if prov is None:
        raise InputError(f"{path}: no provenance: cannot tell which wall and cell it is for")
    for what, given, recorded in (("cell", cell, prov.cell_sha256),
                                  ("wall", wall, prov.wall_sha256)):
        if given is not None and content_sha256(given) != recorded:
            raise InputError(f"{path}: the plan was made for another {what} "
                             f"(recorded sha256 {recorded[:12]}, --{what} '{given.name}' has "
                             f"{content_sha256(given)[:12]})")
    if cell is None:
        cell = validate_model(prov.cell, Workcell, f"{path}: provenance.cell")
    return plan, cell


def export_brick_task(task: BrickTask, cell: Workcell, fmt: Format, index: int = 0,
                      wall: str = "wall", q_prev=None) -> str:
    """The text of one brick cycle, for an online executor.

    ``rapid``: a self-contained module (data and helpers LOCAL, the cycle as global
    ``PROC brick_<index>_<id>``); ``urscript``: a self-contained ``def`` program;
    ``json``: the brick's instructions and plan steps. ``q_prev`` [rad], if given, is where the
    robot stands (the previous cycle's end): the cycle must start there. The projector image
    the cycle names is ``render_brick_images(...)``'s. Raises :class:`ExportRefused` if the
    task did not validate.
    """
    if fmt == "csv":
        raise InputError("export_brick_task: format 'csv' has no per-brick text; use "
                         "write_trajectory_csv")
    check_format(fmt, cell)
    probs = task_problems(task, cell, q_prev)
    if probs:
        raise ExportRefused({task.brick_id: probs})
    prog = brick_program(task, cell, index)
    if fmt == "rapid":
        return rapid.render_brick_module(prog, cell, wall)
    if fmt == "urscript":
        return urscript.render_brick_program(prog, cell, wall)
    from drake_masonry.export.program import instruction_to_json

    doc = {"schema": "drake_masonry.export.brick/1", "brick_id": prog.brick_id,
           "ident": prog.ident, "q_start": [float(v) for v in prog.q_start],
           "images": sorted(prog.images),
           "instructions": [instruction_to_json(i) for i in prog.instructions],
           "task": task.to_json()}
    return json.dumps(doc, indent=1, allow_nan=False) + "\n"


def render_brick_images(task: BrickTask, cell: Workcell, index: int = 0) -> dict[str, bytes]:
    """The PNG images ``{file name: bytes}`` one brick cycle names (see export_brick_task)."""
    return _image_bytes([brick_program(task, cell, index, motions=False)], cell)
