"""``drake-masonry run WALL [--cell CELL] --backend sim|ur-rtde|abb-rws [--log CSV] [--seed N]``.

Builds the wall on line, brick by brick: scan → estimate → correct → re-check → generate → send
(pick, project, wait, place) → course-top scan (:mod:`drake_masonry.run`). The state is saved
after every brick next to the log (``LOG.state.json``); running the same command again resumes
from the next brick (``--restart`` starts afresh). Exit 0 when the wall is complete, 1 when a
brick failed its re-check or could not be placed (named; that brick was never sent), 2 for bad
input, 130 on Ctrl-C (state saved). Units: SI; the log's times are seconds.
"""

from __future__ import annotations

import sys
from pathlib import Path

from drake_masonry.cli.inputs import InputFile, add_wall_cell_arguments, load_inputs
from drake_masonry.cli.outputs import OutputFile
from drake_masonry.run.files import bricks_dir, state_path
from drake_masonry.spec.errors import InputError

BACKENDS = ("sim", "ur-rtde", "abb-rws")


class RunLog(OutputFile):
    """The run's event log; beside it the state file and the bricks' folder
    (:mod:`drake_masonry.run.files`)."""

    def siblings(self) -> tuple[tuple[Path, bool], ...]:
        return (state_path(self), False), (bricks_dir(self), True)


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="build the wall on line (simulated cell or robot)",
                              description=__doc__.splitlines()[0])
    add_wall_cell_arguments(p)
    p.add_argument("--backend", choices=BACKENDS, default="sim",
                   help="the cell: sim (default), ur-rtde or abb-rws (optional extras)")
    p.add_argument("--log", default=RunLog("build/run.csv"), metavar="CSV", type=RunLog,
                   help="event log (default build/run.csv); state in <log>.state.json")
    p.add_argument("--seed", type=int, default=None,
                   help="seed of the simulated true world and measurements (default: the cell's)")
    p.add_argument("--tolerance", default=None, metavar="YAML", type=InputFile,
                   help="sim: tolerance model of the true world (default planning/tolerance)")
    p.add_argument("--host", default=None, help="ur-rtde / abb-rws: the controller's address")
    p.add_argument("--restart", action="store_true", help="discard a saved state, start afresh")
    p.set_defaults(func=run)


def make_backend(args, wall, cell, seed: int):
    """The backend named by ``--backend`` (hardware ones need ``--host`` and their extra)."""
    if args.backend == "sim":
        from drake_masonry.run.backend import SimBackend
        from drake_masonry.spec.tolerance import load_config

        return SimBackend(wall, cell, load_config(args.tolerance), seed)
    if not args.host:
        raise InputError(f"--backend {args.backend}: --host (the controller's address) is "
                         "required")
    from drake_masonry.run import hardware

    return hardware.connect(args.backend, args.host, cell)


def run(args) -> int:
    from drake_masonry.run.loop import OnlineRun

    wall, cell = load_inputs(args.wall, args.cell)
    cell.require_fixed_base("the online run")
    seed = cell.seed if args.seed is None else args.seed
    log = Path(args.log)
    state = state_path(log)
    if args.restart and state.exists():
        state.unlink()
    backend = make_backend(args, wall, cell, seed)
    try:
        result = OnlineRun(wall, cell, backend, log, seed).run()
    finally:
        backend.close()
    if result.exit_code == 1:
        print(f"error: stopped after {result.laid} bricks: {result.reason}", file=sys.stderr)
    elif result.exit_code == 130:
        print(f"interrupted after {result.laid} bricks; state saved in {state} (run again to "
              "resume)", file=sys.stderr)
    else:
        print(f"{result.laid} bricks laid ({args.backend}); log {log}, state {state}")
    return result.exit_code
