"""``drake-masonry tolerance WALL``: Monte Carlo of open-loop vs adaptive execution.

Frames: W world, O brick (top-face centre). Units: the config and the JSON are SI (metres,
rates as fractions of trials); the printed table uses mm and %. Trials run in parallel, one
worker process per core unless ``--workers`` says otherwise; the results do not depend on the
number of workers. See :mod:`drake_masonry.tolerance.study` and ``docs/tolerance.md``.

Exit codes: 0 ok; 1 ``--max-adaptive-collision-rate`` exceeded; 2 bad input.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

from drake_masonry.cli.inputs import InputFile, add_wall_cell_arguments, load_inputs, number
from drake_masonry.cli.outputs import OutputFolder, StdoutOrFile
from drake_masonry.spec.errors import InputError

if TYPE_CHECKING:
    from drake_masonry.spec.tolerance import ToleranceConfig


def register(subparsers) -> None:
    p = subparsers.add_parser(
        "tolerance", help="Monte Carlo of brick tolerances: open-loop vs adaptive",
        description=__doc__.splitlines()[0])
    add_wall_cell_arguments(p)
    p.add_argument("--config", default=None, type=InputFile,
                   help="tolerance study YAML (default planning/tolerance/default.yaml)")
    p.add_argument("--trials", type=number(1, 100_000, integer=True), default=None,
                   help="trials, 1..100000 (default: the config's)")
    p.add_argument("--seed", type=number(0, 2**32 - 1, integer=True), default=None,
                   help="seed, 0..2^32-1 (default: the config's)")
    p.add_argument("--modes", default=None,
                   help="comma-separated modes: open-loop,adaptive (default: the config's)")
    p.add_argument("--sensor", choices=["model", "raycast"], default=None,
                   help="measurement simulation (default: the config's)")
    p.add_argument("--recheck", choices=["descent", "full", "none"], default=None,
                   help="re-check of corrected cycles (full = validator, ~0.7 s per brick)")
    p.add_argument("--json", nargs="?", const=StdoutOrFile("-"), default=None, metavar="PATH",
                   type=StdoutOrFile,
                   help="write the summary JSON to PATH (stdout without PATH)")
    p.add_argument("--plots", default=None, metavar="DIR", type=OutputFolder,
                   help="write PNG plots into DIR")
    p.add_argument("--max-adaptive-collision-rate", type=number(0.0, 1.0), default=None,
                   metavar="RATE",
                   help="exit 1 if the adaptive collision rate exceeds RATE (fraction, 0..1)")
    p.add_argument("--workers", type=number(1, 256, integer=True), default=None, metavar="N",
                   help="worker processes (default: one per core; 1 = in this process)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    from drake_masonry.cli import sensitivity

    sensitivity.add_arguments(p)
    p.set_defaults(func=run)


def _config(args) -> ToleranceConfig:
    """The study config with the command line's overrides (named errors for bad values)."""
    from drake_masonry.spec.tolerance import MODES, load_config

    cfg = load_config(args.config)
    update = {}
    if args.trials is not None:
        if args.trials < 1:
            raise InputError(f"--trials must be >= 1, got {args.trials}")
        update["trials"] = args.trials
    if args.seed is not None:
        update["seed"] = args.seed
    if args.modes is not None:
        modes = [m.strip() for m in args.modes.split(",") if m.strip()]
        bad = [m for m in modes if m not in MODES]
        if bad or not modes:
            raise InputError(f"--modes: unknown mode {bad[0] if bad else '(none)'!r}; "
                             f"choose from {', '.join(MODES)}")
        update["modes"] = modes
    if args.sensor is not None:
        update["sensor"] = args.sensor
    if args.recheck is not None:
        update["recheck"] = args.recheck
    return cfg.model_copy(update=update)


def run(args) -> int:
    from drake_masonry.cli import sensitivity

    sensitivity.check_options(args)
    from drake_masonry.spec.io import atomic_write_text, json_text
    from drake_masonry.tolerance.study import Simulator
    from drake_masonry.tolerance.summary import format_table, plot_summary, summarize

    wall, cell = load_inputs(args.wall, args.cell)
    cfg = _config(args)
    if args.sensitivity:
        return sensitivity.run(wall, cell, cfg, args)
    results = Simulator(wall, cell, cfg).run(
        progress=not args.no_progress and sys.stderr.isatty(), workers=args.workers)
    summary = summarize(wall, results)
    doc = dict(summary)
    doc["study"] = {"wall": wall.name, "cell": cell.name, "config": cfg.model_dump(mode="json"),
                    "units": "metres; rates are fractions of trials"}
    to_stdout = args.json == "-"
    out = sys.stderr if to_stdout else sys.stdout
    print(format_table(wall, summary), file=out)
    if args.plots:
        for p in plot_summary(wall, summary, args.plots):
            print(f"wrote {p}", file=out)
    text = json_text(doc, "the summary JSON")
    if to_stdout:
        sys.stdout.write(text)
    elif args.json:
        atomic_write_text(args.json, text)
        print(f"wrote {args.json}", file=out)
    rate = summary.get("adaptive", {}).get("collision_rate")
    limit = args.max_adaptive_collision_rate
    if limit is not None and rate is not None and rate > limit:
        print(f"adaptive collision rate {rate:.3f} exceeds {limit}", file=sys.stderr)
        return 1
    return 0
