"""``drake-masonry validate WALL [--cell CELL] [--json FILE [--trajectories]] [--html FILE]
[--figure FILE] [--report FILE] [--jobs N] [--tolerance CONFIG [--trials N] [--risk P] ...]``.

Plans the whole build as the robot would run it and says, brick by brick, whether it can be
built, with what clearance and in how long. The verdict is the one ``export`` applies: a
brick the planner built but the export gate would refuse (see
:func:`drake_masonry.export.gate.task_problems`) is reported failed at step
``export_check``. With ``--tolerance`` a Monte Carlo of the tolerance study adds, per brick,
the probability of collision of its corrected cycle and its 5th-percentile descent clearance
(:mod:`drake_masonry.tolerance.brick_risk`), bricks above ``--risk`` highlighted. Exit codes:
0 every brick buildable, 1 some are not (named in the table and on stderr) or, with
``--fail-on-risk``, some are at risk; 2 bad input.
"""

from __future__ import annotations

import gc
import sys
from functools import partial
from typing import TYPE_CHECKING

from drake_masonry.cli.inputs import add_wall_cell_arguments, load_inputs, number
from drake_masonry.cli.outputs import FigureFile, OutputFile

if TYPE_CHECKING:
    from drake_masonry.plan import BuildPlan


def register(subparsers) -> None:
    p = subparsers.add_parser("validate", help="plan and check a whole build (the main job)",
                              description=__doc__)
    add_wall_cell_arguments(p)
    p.add_argument("--json", metavar="FILE", type=OutputFile,
                   help="write the full plan and results as JSON")
    p.add_argument("--trajectories", action="store_true",
                   help="include every motion's checked path and timed samples (t, q, qd) in "
                        "the JSON (needed by export PLAN.json)")
    p.add_argument("--html", metavar="FILE", type=OutputFile,
                   help="write a Meshcat animation of the build")
    p.add_argument("--figure", metavar="FILE", type=FigureFile,
                   help="write the per-brick time breakdown (PNG)")
    p.add_argument("--report", metavar="FILE", type=OutputFile,
                   help="write one self-contained HTML report (table, failures, figures, 3D)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--jobs", type=number(1, 256, integer=True), default=None, metavar="N",
                   help="worker processes planning the stations of a track cell in parallel "
                        "and writing the --json file's bricks (1: one process; default: "
                        "every core for a wall of 100 bricks or more); the plan and the file "
                        "are the same for any N")
    from drake_masonry.cli.risk import add_risk_arguments

    add_risk_arguments(p)
    p.set_defaults(func=run)


def apply_export_gate(plan: BuildPlan, cell, jobs: int = 1, judged=()) -> None:
    """Mark failed every brick the export gate refuses although the planner built it, so
    ``validate`` and ``export`` name the same bricks (the one verdict). Each brick is judged
    from where the previous one's last motion ended, which the gate does not change; so with
    ``jobs`` > 1 (forked processes on this platform) the bricks are judged in that many
    worker processes, the verdicts the same. ``judged``: indices of tasks judged already
    (:func:`station_verdicts`)."""
    from drake_masonry.parallel import can_fork, pool_map

    starts = _starts(plan.tasks, None)
    todo = [i for i, task in enumerate(plan.tasks) if task.ok and i not in judged]
    judge = partial(_gate_problems, plan, cell, starts)
    if jobs > 1 and len(todo) >= 2 * jobs and can_fork():
        spans = [todo[k::jobs * 4] for k in range(jobs * 4)]
        found = dict(kv for part in pool_map(judge, spans, workers=jobs, chunksize=1)
                     for kv in part)
    else:
        found = dict(judge(todo))
    for i in todo:
        _gate_verdict(plan.tasks[i], found[i])


def _starts(tasks: list, q_first) -> list:
    """Where each task starts [rad]: where the last motion before it ended (``q_first``
    before any), as the export gate judges it."""
    q_prev, starts = q_first, []
    for task in tasks:
        starts.append(q_prev)
        motions = task.motions()
        q_prev = motions[-1].q_end if motions else q_prev
    return starts


def _gate_verdict(task, problems: list) -> None:
    from drake_masonry.plan import Failure

    if problems:
        task.failure = Failure("export_check", "; ".join(problems))


def station_verdicts(cell, texts: bool | None, tasks: list, q_arrival) -> list:
    """The export gate's verdict on a station's ``tasks`` (each from where the one before it
    ended, the first from ``q_arrival`` [rad]) and then, unless ``texts`` is None, each
    task's JSON texts (:func:`~drake_masonry.plan.brick_texts`, ``trajectories=texts``):
    ``[texts or None]`` per task, the work that follows a station done where it is planned
    (the hook of :func:`~drake_masonry.planner.build.build`)."""
    from drake_masonry.export.gate import task_problems
    from drake_masonry.plan import brick_texts

    for task, q_start in zip(tasks, _starts(tasks, q_arrival), strict=True):
        if task.ok:
            _gate_verdict(task, task_problems(task, cell, q_start))
    if texts is None:
        return [None] * len(tasks)
    return list(zip(*brick_texts(tasks, texts), strict=True))


def _gate_problems(plan: BuildPlan, cell, starts: list, indices: list[int]) -> list[tuple]:
    """``(index, problems)`` of the export gate for the bricks ``indices`` of ``plan``, each
    from its start ``starts[index]`` [rad] (:func:`apply_export_gate`)."""
    from drake_masonry.export.gate import task_problems

    return [(i, task_problems(plan.tasks[i], cell, starts[i])) for i in indices]


def validated_plan(wall, cell, progress: bool = False, jobs: int | None = None,
                   keep_samples: bool = True, texts: bool | None = None) -> BuildPlan:
    """The plan of ``wall`` in ``cell`` with its one verdict (planner + export gate);
    ``jobs`` worker processes, ``keep_samples`` each motion's timed samples
    (:func:`~drake_masonry.planner.build.build`). A station planned in a worker is judged
    there, and with ``texts`` (not None: with or without trajectories) its bricks' JSON texts
    are made there too, kept in :attr:`BuildPlan.station_results` for
    :meth:`BuildPlan.to_json`."""
    from drake_masonry.planner.build import build, default_jobs, stations_ahead
    from drake_masonry.planner.planner import Planner

    workers = default_jobs(len(wall.bricks)) if jobs is None else jobs
    gc.freeze()  # while planning, the collector's full passes skip what is alive now (modules)
    try:
        with stations_ahead(wall, cell, workers) as stations:  # while the scene is built
            planner = Planner(wall, cell)
            chosen = stations()
        plan = build(planner, progress=progress, jobs=jobs, keep_samples=keep_samples,
                     hook=partial(station_verdicts, cell, texts), stations=chosen)
        apply_export_gate(plan, cell, workers, judged=plan.station_results)
    finally:
        gc.unfreeze()  # collectable again: nothing is kept beyond the call
    return plan


def run(args) -> int:
    from drake_masonry.cli.risk import risk_config, risk_document, run_risk
    from drake_masonry.reports.figures import plot_breakdown
    from drake_masonry.reports.table import format_table
    from drake_masonry.spec.io import atomic_write_text, json_text

    wall, cell = load_inputs(args.wall, args.cell)
    cfg = risk_config(args)  # a bad config stops here, before any work
    if cfg is not None:
        cell.require_fixed_base("validate --tolerance")
    progress = not args.quiet and sys.stderr.isatty()
    # the timed samples serve the JSON's trajectories and the animation only
    samples = bool(args.json and args.trajectories) or bool(args.html or args.report)
    plan = validated_plan(wall, cell, progress=progress, jobs=args.jobs, keep_samples=samples,
                          texts=args.trajectories if args.json else None)
    risk = None if cfg is None else run_risk(args, wall, cell, cfg, progress)
    print(format_table(plan, risk))
    if risk is not None and args.risk_json:
        atomic_write_text(args.risk_json, json_text(
            risk_document(risk, wall, cell, cfg, args.tolerance), str(args.risk_json)))
        print(f"wrote {args.risk_json}")
    if args.json:
        from drake_masonry.planner.build import default_jobs

        jobs = args.jobs if args.jobs is not None else default_jobs(len(plan.tasks))
        made = {i: t for i, t in plan.station_results.items() if t is not None}
        atomic_write_text(args.json, plan.to_json(trajectories=args.trajectories, jobs=jobs,
                                                  texts=made) + "\n")
        print(f"wrote {args.json}")
    if args.figure:
        plot_breakdown(plan, args.figure)
        print(f"wrote {args.figure}")
    if args.html:
        from drake_masonry.reports.animation import write_plan_html

        write_plan_html(plan, wall, cell, args.html)
        print(f"wrote {args.html}")
    if args.report:
        from drake_masonry.reports.html_report import write_report

        write_report(plan, wall, cell, args.report, risk)
        print(f"wrote {args.report}")
    if not plan.ok:
        names = ", ".join(t.brick_id for t in plan.failed())
        print(f"not buildable: {names}", file=sys.stderr)
        return 1
    if args.fail_on_risk and risk.at_risk():
        names = ", ".join(r.brick for r in risk.at_risk())
        print(f"at risk (P(coll.) > {risk.threshold:g}): {names}", file=sys.stderr)
        return 1
    return 0
