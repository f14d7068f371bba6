"""Summary of a tolerance study: rates, course-height errors, tables and plots.

Units: m in code, mm in tables and figures.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np

from drake_masonry.spec.tolerance import MODES
from drake_masonry.spec.wall import WallDesign
from drake_masonry.tolerance.study import TrialResult


# ------------------------------------------------------------------------------- summary
def summarize(wall: WallDesign, results: dict[str, list[TrialResult]]) -> dict:
    """JSON-ready figures per mode (SI units: metres; rates are fractions of trials)."""
    return {mode: _summarize_mode(wall, trials) for mode, trials in results.items()}


def _summarize_mode(wall: WallDesign, trials: list[TrialResult]) -> dict:
    n = len(trials)
    mae, mx, dmae, face = _course_errors(wall, trials)
    first, types, collided_by, hits, reached = _failures(wall, trials)
    return {
        "trials": n,
        "collision_rate": sum(t.status == "collision" for t in trials) / n,
        "rejection_rate": sum(t.status == "rejected" for t in trials) / n,
        "completion_rate": sum(t.status == "completed" for t in trials) / n,
        "drop_rate": sum(bool(t.drops) for t in trials) / n,
        "first_failure_course": first,
        "first_failure_types": types,
        "collision_rate_by_course": [float(x / n) for x in collided_by],
        "course_height_mae_m": _stats(mae),
        "course_scan_mae_m": _stats(_course_scan(wall, trials)),
        "brick_scan_mae_m": _brick_scan(trials),
        "course_height_max_m": _stats(mx),
        "course_design_height_mae_m": _stats(dmae),
        "course_face_deviation_max_m": _stats(face),
        "brick_collision_probability": {b: hits[b] / n for b in hits},
        "brick_collision_probability_if_reached": {
            b: (hits[b] / reached[b] if reached[b] else None) for b in hits},
        "trials_detail": [{"trial": t.trial, "status": t.status, "message": t.message(),
                           "first_failure": t.first_failure.as_dict()
                           if t.first_failure else None,
                           "n_placed": len(t.placed), "n_drops": len(t.drops)}
                          for t in trials],
    }


def _course_errors(wall: WallDesign, trials: list[TrialResult]) -> tuple[np.ndarray, ...]:
    """Per trial and course ``(n, courses)`` [m], NaN where no brick was placed: mean and max
    |height error|, mean |design height error|, max |face deviation|."""
    course_of = {b.id: b.course for b in wall.bricks}
    out = tuple(np.full((len(trials), wall.n_courses), np.nan) for _ in range(4))
    mae, mx, dmae, face = out
    for i, tr in enumerate(trials):
        for c in range(wall.n_courses):
            ids = [b for b in tr.height_error if course_of[b] == c]
            if ids:
                e = np.abs([tr.height_error[b] for b in ids])
                mae[i, c] = e.mean()
                mx[i, c] = e.max()
                dmae[i, c] = np.mean(np.abs([tr.design_error[b] for b in ids]))
                face[i, c] = np.max(np.abs([tr.face_deviation[b] for b in ids]))
    return out


def _course_scan(wall: WallDesign, trials: list[TrialResult]) -> np.ndarray:
    """Per trial and course ``(n, courses)`` [m]: the scan metric's MAE, NaN where unbuilt."""
    out = np.full((len(trials), wall.n_courses), np.nan)
    for i, tr in enumerate(trials):
        for c, v in tr.scan_course_mae.items():
            out[i, c] = v
    return out


def _brick_scan(trials: list[TrialResult]) -> dict[str, float]:
    """Brick id → mean over the trials that built it of its scan-metric MAE [m]."""
    acc: dict[str, list[float]] = {}
    for tr in trials:
        for b, v in tr.scan_error.items():
            acc.setdefault(b, []).append(v)
    return {b: float(np.mean(v)) for b, v in acc.items()}


def _failures(wall: WallDesign, trials: list[TrialResult]):
    """First failures per course, their types, trials collided by each course, and per brick
    the collisions and the trials that reached it."""
    first = [0] * wall.n_courses
    types: dict[str, int] = {}
    hits = {b.id: 0 for b in wall.in_build_order()}
    reached = {b.id: 0 for b in wall.in_build_order()}
    collided_by = np.zeros(wall.n_courses)
    for tr in trials:
        for b in tr.height_error:
            reached[b] += 1
        for col in tr.collisions:
            hits[col.brick] += 1
            reached[col.brick] += col.brick not in tr.height_error
        if tr.first_failure:
            f = tr.first_failure
            first[f.course] += 1
            types[f.type] = types.get(f.type, 0) + 1
            collided_by[f.course:] += 1
    return first, types, collided_by, hits, reached


def _stats(a: np.ndarray) -> dict:
    """Mean, std and count of finite values per column (None where a column has none)."""
    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return {"mean": _nan_list(np.nanmean(a, axis=0)),
                "std": _nan_list(np.nanstd(a, axis=0)),
                "n": [int(x) for x in np.sum(np.isfinite(a), axis=0)]}


def _nan_list(a) -> list:
    return [None if not np.isfinite(x) else float(x) for x in np.asarray(a, float)]


def format_table(wall: WallDesign, summary: dict) -> str:
    """The text report (mm for lengths, % for rates)."""
    modes = [m for m in MODES if m in summary]
    lines = [f"wall {wall.name}: {wall.n_courses} courses, {len(wall.bricks)} bricks"]
    lines.append(f"{'':28s}" + "".join(f"{m:>22s}" for m in modes))
    for key, label in (("collision_rate", "collision rate [%]"),
                       ("rejection_rate", "rejected by re-check [%]"),
                       ("completion_rate", "completed [%]"),
                       ("drop_rate", "trials with a drop [%]")):
        lines.append(f"{label:28s}" + "".join(f"{summary[m][key] * 100:22.1f}" for m in modes))
    lines.append("first failure per course (trials):")
    for c in range(wall.n_courses):
        lines.append(f"  course {c:<19d}" + "".join(
            f"{summary[m]['first_failure_course'][c]:22d}" for m in modes))
    for key, title in (("course_height_mae_m", "course height |error| vs target (top centre "
                        "per brick)"),
                       ("course_scan_mae_m", "course-top scan |error| vs target (every "
                        "scanned top point, laser noise)")):
        lines.append(f"{title}, mean ± std over trials [mm] (n trials):")
        lines += _course_rows(wall, summary, modes, key)
    lines.append("per-brick collision probability [%]:")
    for b in wall.in_build_order():
        lines.append(f"  {b.id:26s}" + "".join(
            f"{summary[m]['brick_collision_probability'][b.id] * 100:22.1f}" for m in modes))
    return "\n".join(lines)


def _course_rows(wall: WallDesign, summary: dict, modes: list[str], key: str) -> list[str]:
    """One table row per course of the statistic ``key`` (mm)."""
    rows = []
    for c in range(wall.n_courses):
        cells = []
        for m in modes:
            s = summary[m][key]
            if s["mean"][c] is None:
                cells.append(f"{'-':>22s}")
            else:
                cells.append(f"{s['mean'][c] * 1e3:9.3f} ± {s['std'][c] * 1e3:6.3f} "
                             f"({s['n'][c]:3d})")
        rows.append(f"  course {c:<19d}" + "".join(f"{x:>22s}" for x in cells))
    return rows


def plot_summary(wall: WallDesign, summary: dict, directory: str | Path) -> list[Path]:
    """Height error vs course and collision rate vs course, one line per mode (PNG files)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    d = Path(directory)
    courses = np.arange(wall.n_courses)
    paths = []
    fig, ax = plt.subplots(figsize=(6, 4))
    for m in [x for x in MODES if x in summary]:
        s = summary[m]["course_height_mae_m"]
        mean = np.array([np.nan if v is None else v * 1e3 for v in s["mean"]])
        std = np.array([np.nan if v is None else v * 1e3 for v in s["std"]])
        ax.errorbar(courses, mean, yerr=std, marker="o", capsize=3, label=m)
    paths.append(_finish(fig, ax, "course height |error| vs target [mm]",
                         f"{wall.name}: height error by course (mean ± std over trials)",
                         d / "height_error_by_course.png"))
    fig, ax = plt.subplots(figsize=(6, 4))
    for m in [x for x in MODES if x in summary]:
        ax.plot(courses, np.asarray(summary[m]["collision_rate_by_course"]) * 100, marker="o",
                label=m)
    ax.set_ylim(-2, 102)
    paths.append(_finish(fig, ax, "trials collided by the end of the course [%]",
                         f"{wall.name}: collision rate", d / "collision_rate_by_course.png"))
    return paths


def _finish(fig, ax, ylabel: str, title: str, path: Path) -> Path:
    """Label a per-course figure, write it (PNG) and close it."""
    import matplotlib.pyplot as plt

    from drake_masonry.reports.figures import save_figure

    ax.set_xlabel("course")
    ax.set_ylabel(ylabel)
    ax.set_title(title)
    ax.grid(True, alpha=0.3)
    ax.legend()
    save_figure(fig, path)
    plt.close(fig)
    return path
