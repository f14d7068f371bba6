"""``drake-masonry sweep SWEEP.yaml``: tolerance studies over walls × cells × configs × seeds.

Frames: W world, O brick. Units: SI in the Parquet table (metres; rates are fractions of
trials). One Dask task per case on a ``LocalCluster`` of ``--workers`` processes (default one
per core) or on the scheduler at ``--scheduler ADDRESS``; ``--serial`` runs here without Dask.
Finished cases are kept in ``OUT/cases/`` and skipped on a rerun. See ``docs/tolerance.md``.

Exit codes: 0 ok; 2 bad input.
"""

from __future__ import annotations

import contextlib
import sys
from pathlib import Path

from drake_masonry.cli.inputs import InputFile, number
from drake_masonry.cli.outputs import OutputFolder, check_output_folder


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep", help="tolerance studies over walls x cells x configs (Dask, Parquet)",
        description=__doc__.splitlines()[0])
    p.add_argument("sweep", metavar="SWEEP", type=InputFile,
                   help="sweep YAML (walls, cells, configs, seeds)")
    p.add_argument("--out", default=None, metavar="DIR", type=OutputFolder,
                   help="output directory (default: SWEEP without .yaml + '_results')")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="address of a running Dask scheduler (default: a LocalCluster)")
    p.add_argument("--workers", type=number(1, 256, integer=True), default=None, metavar="N",
                   help="LocalCluster worker processes (default: one per core)")
    p.add_argument("--serial", action="store_true", help="run the cases here, without Dask")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


@contextlib.contextmanager
def _client(args, needed: bool):
    """The Dask client the options ask for (None for --serial or when nothing is ``needed``)."""
    if args.serial or not needed:
        yield None
        return
    from distributed import Client, LocalCluster

    if args.scheduler:
        with Client(args.scheduler) as client:
            yield client
        return
    from drake_masonry.parallel import default_workers

    with LocalCluster(n_workers=args.workers or default_workers(), threads_per_worker=1,
                      processes=True, host="127.0.0.1", dashboard_address=None) as cluster, \
            Client(cluster) as client:
        yield client


def run(args) -> int:
    from drake_masonry.spec.tolerance import SweepSpec
    from drake_masonry.tolerance.sweep import run_sweep, sweep_cases, unfinished

    path = Path(args.sweep)
    out = Path(args.out) if args.out else path.with_name(path.stem + "_results")
    if not args.out:  # the default folder, checked like --out before any work
        check_output_folder(out)
    cases = sweep_cases(SweepSpec.load(args.sweep))
    with _client(args, needed=bool(unfinished(cases, out))) as client:
        report = run_sweep(cases, out, client,
                           progress=not args.no_progress and sys.stderr.isatty())
    print(f"{len(cases)} cases: {report.computed} computed, {report.skipped} already finished")
    print(f"wrote {report.table}")
    print(f"wrote {report.figure}")
    return 0
