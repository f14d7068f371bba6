"""The outer loop of a build: station by station, brick by brick, in the order they are laid;
the stations on several cores.

Frames: W world, B robot base (at the current station), O brick. Units: metres, radians,
seconds.

A cell without a track has one station (0) laying every brick in the design's build order;
with a track the stations and the bricks laid at each come from
:func:`drake_masonry.planner.stations.plan_stations`. The first brick of a station starts with
the checked :class:`~drake_masonry.plan.Relocate` of the carriage from the previous station
(:mod:`drake_masonry.planner.relocation`; a relocation that collides fails that brick), and
after its last brick the robot returns home (a checked transit, appended to the station's last
good brick; a station without a good brick leaves the robot where it arrived). A course-top
scan follows the last brick of a course laid at a station and covers the bricks of that course
laid there (without a track: the whole course, after its last brick).

**A station is planned from its arrival state alone**: the as-built wall of every brick of the
earlier stations (a failed brick counts as laid by other means, so this does not depend on the
verdicts), the arm where the previous station left it, and a fresh planner state at the
previous station's track position (path checker, line cache; no preferred IK branch). So the
stations can be planned in parallel (:func:`build`, ``jobs`` > 1): worker processes, forked
with the planner, plan each station assuming the arm arrives at home, and a station whose
predecessor did not end at home (its return home failed) is planned again, in order, from
where the arm stood. The result is the serial plan exactly (the same JSON; the motions of
a station planned by a worker carry no trajectory object, their samples stand in).
"""

from __future__ import annotations

import multiprocessing
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from functools import partial

import numpy as np

from drake_masonry.parallel import can_fork, default_workers, pool_map
from drake_masonry.plan import BrickTask, BuildPlan, Failure, Provenance, Relocate
from drake_masonry.planner.relocation import relocate_step
from drake_masonry.planner.stations import Station, plan_stations
from drake_masonry.state import AsBuiltWall, PlacedBrick

#: bricks from which a wall is planned on every core by default (fewer: one process)
PARALLEL_MIN_BRICKS = 100


@dataclass
class StationRun:
    """The planned bricks of one station and where the arm ends: ``q_end`` (6,) [rad], home
    when the return home passed (or nothing moved the arm from home)."""

    tasks: list[BrickTask]
    q_end: np.ndarray
    extra: list | None = None  # the build's station hook's result for each task (build)


def course_sections(station: Station) -> dict[int, list]:
    """Brick order → the bricks of its course laid at ``station``, for the last of them."""
    by_course: dict[int, list] = {}
    for b in station.bricks:
        by_course.setdefault(b.course, []).append(b)
    return {section[-1].order: section for section in by_course.values()}


def relocation_failure(step: Relocate) -> Failure | None:
    """The failure of a relocation whose travel is not clear (None if it is)."""
    if step.check.ok:
        return None
    c = step.check
    return Failure("relocate", f"collision during the relocation from {step.s_from:g} m to "
                   f"{step.s_to:g} m: clearance {c.min_clearance * 1e3:.1f} mm < "
                   f"{c.required * 1e3:.1f} mm between {c.pair[0]} and {c.pair[1]}",
                   c.pair, step.q)


def relocate(planner, q: np.ndarray, as_built: AsBuiltWall, s_to: float) -> Relocate:
    """The checked :class:`Relocate` of the carriage from the planner's station to ``s_to``
    [m] with the arm at ``q`` [rad]; the planner is left at ``s_to``."""
    planner.scene.set_holding(None)
    planner.scene.set_as_built(as_built, None)
    with planner.stopwatch("collision"):
        step = relocate_step(planner.cell, planner.scene, q, planner.station, s_to,
                             planner.far)
    planner.set_station(s_to)
    return step


def drop_timing_objects(tasks: list[BrickTask], samples: bool) -> list[BrickTask]:
    """``tasks`` with each motion's evaluable trajectory object dropped and, if ``samples``,
    its timed samples ``t, q, qd`` too (what the JSON, the export gate and the table read
    stays: the verified figures and the checked path): bounds the plan's memory, and lets the
    tasks cross process boundaries (a trajectory object cannot; the samples stand in for it,
    as in a plan read from JSON)."""
    for task in tasks:
        for m in task.motions():
            if m.timing is not None:
                m.timing.trajectory = None
                if samples:
                    m.timing.t = m.timing.q = m.timing.qd = None
    return tasks


def build_station(planner, stations: list[Station], k: int, q: np.ndarray,
                  keep_samples: bool = True, bar=None) -> StationRun:
    """Plan station ``stations[k]`` of ``planner``'s wall, the arm arriving at ``q`` [rad]
    from the previous station (module docstring); without ``keep_samples`` each task loses
    its timing objects as soon as it is planned (:func:`drop_timing_objects`); ``bar`` a
    progress bar or None."""
    cell = planner.cell
    station = stations[k]
    as_built = AsBuiltWall([PlacedBrick(b.id, b.X_WOdesign, np.asarray(b.size))
                            for s in stations[:k] for b in s.bricks])
    relocation = None
    if cell.track is not None:
        planner.set_station(stations[k - 1].s if k else 0.0)
        if station.s != planner.station:
            relocation = relocate(planner, q, as_built, station.s)
    sections = course_sections(station)
    tasks, prefer = [], None
    for brick in station.bricks:
        task = planner.plan_brick(brick, as_built, q,
                                  cell.pickup_pose(brick.size[2], planner.station, brick.size[0]),
                                  brick.X_WOdesign, sections.get(brick.order), prefer)
        if relocation is not None:
            task.steps.insert(0, relocation)
            task.failure = relocation_failure(relocation) or task.failure
            relocation = None
        if cell.track is not None:
            task.station = planner.station
        if task.ok:
            q = task.motions()[-1].q_end
            prefer = task.combo
        # A failed brick is assumed laid by other means; the robot has not moved, so the
        # next brick starts where the last good one ended (no unchecked jump home).
        tasks.append(task if keep_samples else drop_timing_objects([task], True)[0])
        as_built.place(PlacedBrick(brick.id, brick.X_WOdesign, np.asarray(brick.size)))
        if bar is not None:
            bar.update(1)
    q_end = planner.return_home(tasks, q, as_built)
    return StationRun(tasks if keep_samples else drop_timing_objects(tasks, True), q_end)


def default_jobs(n_bricks: int) -> int:
    """Worker processes for a wall of ``n_bricks``: every core available to this process
    from :data:`PARALLEL_MIN_BRICKS` bricks on, else 1."""
    return default_workers() if n_bricks >= PARALLEL_MIN_BRICKS else 1


@contextmanager
def stations_ahead(wall, cell, jobs: int) -> Iterator[Callable[[], list[Station]]]:
    """A function that returns :func:`~drake_masonry.planner.stations.plan_stations` of
    ``wall`` in ``cell``: for a track cell and ``jobs`` > 1 (forked processes on this
    platform), computed in a process forked now, so that what the caller does meanwhile —
    registering the wall in the planner's scene, one core — overlaps the station choice
    (the function waits for it, and raises what the choice raised); else computed when
    called."""
    if jobs <= 1 or cell.track is None or not can_fork():
        yield partial(plan_stations, wall, cell, wall.name)
        return
    ctx = multiprocessing.get_context("fork")
    recv, send = ctx.Pipe(duplex=False)
    proc = ctx.Process(target=_stations_child, args=(send, wall, cell), daemon=False)
    proc.start()
    send.close()
    try:
        yield partial(_stations_received, recv)
    finally:
        recv.close()
        proc.join(timeout=5.0)
        if proc.is_alive():
            proc.terminate()
            proc.join()


def _stations_child(send, wall, cell) -> None:
    """The forked process of :func:`stations_ahead`: the stations, or what was raised."""
    try:
        out = ("stations", plan_stations(wall, cell, wall.name))
    except Exception as e:  # sent to the caller, raised there
        out = ("error", e)
    send.send(out)
    send.close()


def _stations_received(recv) -> list[Station]:
    try:
        kind, value = recv.recv()
    except EOFError:
        raise RuntimeError("the station choice's process ended without an answer") from None
    if kind == "error":
        raise value
    return value


def build(planner, progress: bool = False, jobs: int | None = None,
          keep_samples: bool = True, hook=None,
          stations: list[Station] | None = None) -> BuildPlan:
    """The build plan of ``planner``'s wall in its cell (a
    :class:`~drake_masonry.planner.planner.Planner`); ``progress`` shows a bar; ``jobs``
    worker processes (None: :func:`default_jobs`; 1, one station or no ``fork`` on this
    platform: this process only); ``keep_samples``: keep each motion's timed samples (for
    the JSON's trajectories, the export and the animation; not needed for the verdicts) and,
    in this process, its trajectory object (a plan from the workers has none:
    :func:`drop_timing_objects`). ``hook``: ``(tasks, q_arrival [rad]) -> list`` run in
    the worker process that planned a station, on its tasks as they are sent back (the work
    that follows each station, done while the other stations are planned); the items are
    kept in :attr:`BuildPlan.station_results` by task index (none for a station planned in
    this process). ``stations``: the wall's stations if chosen already
    (:func:`stations_ahead`)."""
    cell, wall = planner.cell, planner.wall
    plan = BuildPlan(wall=wall.name, cell=cell.name, robot=cell.robot.model,
                     q_home=cell.robot.q_home, settings=planner.settings(),
                     provenance=Provenance.of(wall, cell))
    stations = plan_stations(wall, cell, wall.name) if stations is None else stations
    jobs = default_jobs(len(wall.bricks)) if jobs is None else jobs
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(wall.bricks), desc=f"validate {wall.name}", unit="brick",
                   leave=False)
    if jobs > 1 and len(stations) > 1 and can_fork():
        runs = parallel_runs(planner, stations, min(jobs, len(stations)), keep_samples, bar,
                             hook)
    else:
        runs, q = [], cell.robot.q_home.copy()
        for k in range(len(stations)):
            runs.append(build_station(planner, stations, k, q, keep_samples, bar))
            q = runs[-1].q_end
    for run in runs:
        if run.extra is not None:
            plan.station_results.update(enumerate(run.extra, start=len(plan.tasks)))
        plan.tasks.extend(run.tasks)
    return plan


def _station_worker(planner, stations: list[Station], keep_samples: bool, hook, k: int
                    ) -> StationRun:
    """Station ``k`` planned in a worker process, the arm arriving at home; then ``hook``."""
    home = planner.cell.robot.q_home
    run = build_station(planner, stations, k, home.copy(), keep_samples)
    drop_timing_objects(run.tasks, not keep_samples)  # a trajectory object cannot be sent
    if hook is not None:
        run.extra = hook(run.tasks, home)
    return run


def parallel_runs(planner, stations: list[Station], jobs: int, keep_samples: bool = True,
                  bar=None, hook=None) -> list[StationRun]:
    """Every station planned in ``jobs`` forked worker processes
    (:func:`~drake_masonry.parallel.pool_map`), the largest first, each assuming the arm
    arrives at home; a station whose predecessor ended elsewhere is planned again here from
    there (module docstring). Runs in station order."""
    home = planner.cell.robot.q_home
    order = sorted(range(len(stations)), key=lambda k: -len(stations[k].bricks))
    worker = partial(_station_worker, planner, stations, keep_samples, hook)
    done = {}
    for k, run in zip(order, pool_map(worker, order, workers=jobs, chunksize=1), strict=True):
        done[k] = run
        if bar is not None:
            bar.update(len(stations[k].bricks))
    runs = []
    for k in range(len(stations)):
        run = done[k]
        if k and not np.array_equal(runs[-1].q_end, home):
            run = build_station(planner, stations, k, runs[-1].q_end, keep_samples)
        runs.append(run)
    return runs
