"""``drake-masonry tolerance WALL --sensitivity``: the options, their checks and the run.

Frames: none. Units: scale factors [-]; the table in % and mm, the CSV SI (see
:mod:`drake_masonry.reports.sensitivity`). The analysis itself is
:mod:`drake_masonry.tolerance.sensitivity`; ``docs/tolerance.md`` describes both.
"""

from __future__ import annotations

import argparse

from drake_masonry.cli.inputs import number
from drake_masonry.cli.outputs import FigureFile, OutputFile
from drake_masonry.spec.errors import InputError

#: Options that only a sensitivity run uses, and those that only a study uses (dest names).
SENSITIVITY_ONLY = ("method", "samples", "trials_per_eval", "factors", "scale_range", "figure",
                    "csv")
STUDY_ONLY = ("trials", "json", "plots", "max_adaptive_collision_rate")


def scale_range(text: str) -> tuple[float, float]:
    """An argparse ``type``: ``LO,HI`` → ``(LO, HI)`` (two finite numbers)."""
    try:
        lo, hi = (float(x) for x in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not LO,HI (two numbers)") from None
    if not all(abs(x) < float("inf") for x in (lo, hi)):
        raise argparse.ArgumentTypeError(f"{text!r}: LO and HI must be finite")
    return lo, hi


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The ``--sensitivity`` option group of the ``tolerance`` command."""
    g = p.add_argument_group("sensitivity analysis (--sensitivity; docs/tolerance.md)")
    g.add_argument("--sensitivity", action="store_true",
                   help="rank the error sources by their effect on collision probability and "
                        "course-top scan MAE (SALib) instead of one study")
    g.add_argument("--method", choices=["morris", "sobol"], default=None,
                   help="morris (default; r (k+1) evaluations) or sobol (N (k+2))")
    g.add_argument("--samples", type=number(2, 65536, integer=True), default=None,
                   help="morris trajectories r (default 10) or sobol base points N, a power "
                        "of 2 (default 32)")
    g.add_argument("--trials-per-eval", type=number(1, 100_000, integer=True), default=None,
                   metavar="M", help="Monte Carlo trials per evaluation and mode (default 20)")
    g.add_argument("--factors", default=None,
                   help="comma-separated error sources (default: all; see docs/tolerance.md)")
    g.add_argument("--scale-range", type=scale_range, default=None, metavar="LO,HI",
                   help="range of every factor on its sources' sigma (default 0,2)")
    g.add_argument("--figure", default=None, metavar="PNG", type=FigureFile,
                   help="write the bar figure (.png, .pdf or .svg)")
    g.add_argument("--csv", default=None, metavar="CSV", type=OutputFile,
                   help="write the ranked indices (SI units)")


def check_options(args: argparse.Namespace) -> None:
    """Options of the other kind of run are errors (one line), not silently ignored."""
    used = STUDY_ONLY if args.sensitivity else SENSITIVITY_ONLY
    bad = next((o for o in used if getattr(args, o) is not None), None)
    if bad is not None:
        hint = " (use --trials-per-eval)" if bad == "trials" and args.sensitivity else ""
        raise InputError(f"--{bad.replace('_', '-')} does not apply "
                         f"{'with' if args.sensitivity else 'without'} --sensitivity{hint}")


def run(wall, cell, cfg, args: argparse.Namespace) -> int:
    """Print the ranked table; write the figure and the CSV if asked for (exit code 0)."""
    from drake_masonry.reports.sensitivity import format_table, plot_sensitivity, write_csv
    from drake_masonry.tolerance.sensitivity import SCALE_RANGE, study_sensitivity

    method = args.method or "morris"
    names = None if args.factors is None else [
        f.strip() for f in args.factors.split(",") if f.strip()]
    res = study_sensitivity(
        wall, cell, cfg, names, method, args.samples or (10 if method == "morris" else 32),
        args.trials_per_eval or 20, args.scale_range or SCALE_RANGE, args.workers)
    print(format_table(res))
    print(f"CPU {res.settings['cpu_s']:.1f} s ({res.settings['evaluations']} evaluations)")
    if args.figure:
        plot_sensitivity(res, args.figure)
        print(f"wrote {args.figure}")
    if args.csv:
        write_csv(res, args.csv)
        print(f"wrote {args.csv}")
    return 0
