"""Meshcat pictures of the cell and of a plan, as standalone HTML files.

Frames: W world. Units: metres, seconds (animation time).

Drake's ``Meshcat`` serves on localhost only; ``Meshcat.StaticHtml()`` inlines the viewer, so
the written file opens in any browser without a server (≈ 2.3 MB).
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatParams

from drake_masonry.plan import BuildPlan, Grip, MotionStep, Release, Scan
from drake_masonry.spec.io import atomic_write_text


def new_meshcat() -> Meshcat:
    """A Meshcat on localhost (first free port from 7000), quiet in the log."""
    logging.getLogger("drake").setLevel(logging.WARNING)
    params = MeshcatParams()
    params.host = "localhost"
    return Meshcat(params)


def write_cell_html(scene, path: str | Path, q=None) -> Path:
    """Publish the scene at ``q`` (home if None) and write the standalone HTML to ``path``."""
    if scene.meshcat is None:
        raise ValueError("build the Scene with meshcat=new_meshcat() to draw it")
    scene.set_q(scene.cell.robot.q_home if q is None else q)
    scene.publish()
    atomic_write_text(path, scene.meshcat.StaticHtml())
    return Path(path)


def write_animation_html(scene, frames, path: str | Path, fps: float = 25.0) -> Path:
    """Record an animation and write it as standalone HTML.

    Args:
      frames: iterable of ``(t [s], q (6,), as_built, holding_size | None,
        pickup PlacedBrick | None)``
        in increasing time; each becomes one published frame of the recording.
    """
    if scene.meshcat is None:
        raise ValueError("build the Scene with meshcat=new_meshcat() to draw it")
    meshcat = scene.meshcat
    meshcat.StartRecording(frames_per_second=fps, set_visualizations_while_recording=False)
    last_state = None
    for t, q, as_built, holding, pickup in frames:
        state = (id(as_built), len(as_built.bricks), holding, id(pickup))
        if state != last_state:
            scene.set_holding(holding)
            scene.set_as_built(as_built, pickup)
            last_state = state
        scene.set_q(np.asarray(q, float))
        scene.context.SetTime(float(t))
        scene.publish()
    meshcat.StopRecording()
    meshcat.PublishRecording()
    atomic_write_text(path, meshcat.StaticHtml())
    return Path(path)


def animation_frames(plan: BuildPlan, wall, cell, fps: float = 5.0, hold: float = 1.0,
                     scan_speedup: float = 4.0):
    """Frames ``(t, q, as_built, holding, pickup)`` replaying the plan in Meshcat (``pickup``:
    the brick waiting on the pickup platform, at its own size).

    Motions play in real time from their timings, laser scans ``scan_speedup`` times faster;
    each non-motion step (grip, wait, ...) is shown as a ``hold`` [s] pause. Failed bricks
    appear in place without robot motion.
    """
    from drake_masonry.state import AsBuiltWall, PlacedBrick

    as_built = AsBuiltWall()
    t_now = 0.0
    q = np.asarray(plan.q_home if plan.q_home is not None else cell.robot.q_home, float)
    design = {b.id: b for b in wall.bricks}
    for task in plan.tasks:
        b = design[task.brick_id]
        size = tuple(b.size)
        holding = None
        pickup = PlacedBrick(b.id, task.X_WOpickup, np.asarray(b.size))
        if not task.ok:
            as_built = as_built.copy()
            as_built.place(PlacedBrick(b.id, task.X_WOtarget, np.asarray(b.size)))
            yield t_now, q, as_built, None, None
            t_now += hold
            continue
        for step in task.steps:
            moves = step.moves if isinstance(step, Scan) else (
                [step] if isinstance(step, MotionStep) else [])
            for m in moves:
                traj = m.timing.trajectory if m.timing is not None else None
                k = scan_speedup if m.category == "scanning" else 1.0
                n = max(2, int(np.ceil(m.duration / k * fps)) + 1)
                ts = np.linspace(0.0, m.duration, n)
                qs = traj.q(ts) if traj is not None else np.linspace(m.q_start, m.q_end, n)
                for ti, qi in zip(ts, qs):
                    yield t_now + ti / k, qi, as_built, holding, pickup
                t_now += m.duration / k
                q = qs[-1]
            if not moves:
                if isinstance(step, Grip):
                    holding, pickup = size, None
                elif isinstance(step, Release):
                    holding = None
                    as_built = as_built.copy()
                    as_built.place(PlacedBrick(b.id, task.X_WOtarget, np.asarray(b.size)))
                yield t_now + hold, q, as_built, holding, pickup
                t_now += hold


def write_plan_html(plan: BuildPlan, wall, cell, path: str | Path, fps: float = 5.0) -> Path:
    """Standalone Meshcat HTML animation of the whole build."""
    from drake_masonry.reports.meshcat import new_meshcat, write_animation_html
    from drake_masonry.scene.diagram import Scene

    scene = Scene(cell, wall, meshcat=new_meshcat())
    return write_animation_html(scene, animation_frames(plan, wall, cell, fps), path, fps)
