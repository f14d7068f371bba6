"""Matplotlib figures of a plan (time breakdown, clearances) and the one figure writer.

Units: s, mm.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from drake_masonry.plan import TIME_CATEGORIES, BuildPlan
from drake_masonry.reports.table import CATEGORY_LABELS, allowed_closer


def plot_breakdown(plan: BuildPlan, path: str | Path | None = None):
    """Stacked bars of each brick's cycle time by category; returns the figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    ids = [t.brick_id for t in plan.tasks]
    data = np.array([[t.breakdown()[k] for k in TIME_CATEGORIES] for t in plan.tasks])
    fig, ax = plt.subplots(figsize=(max(6.0, 0.32 * len(ids) + 2), 4.0))
    bottom = np.zeros(len(ids))
    for j, k in enumerate(TIME_CATEGORIES):
        ax.bar(ids, data[:, j], bottom=bottom, label=CATEGORY_LABELS[k])
        bottom += data[:, j]
    ax.set_ylabel("cycle time [s]")
    ax.set_title(f"{plan.wall} in {plan.cell}: {plan.total_time:.0f} s total")
    ax.tick_params(axis="x", rotation=90, labelsize=7)
    ax.legend(fontsize=7, ncol=3, loc="upper left")
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig


def plot_clearance(plan: BuildPlan, path: str | Path | None = None):
    """Minimum clearance per motion category and brick (transit vs place/retreat)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7.0, 3.5))
    ids = [t.brick_id for t in plan.tasks if t.ok]
    margin_m = plan.settings["clearance_margin"]
    for label, pick in (("place / retreat (allowed closer)",
                         lambda m: allowed_closer(m, margin_m)),
                        ("transit and scans", lambda m: not allowed_closer(m, margin_m))):
        vals = []
        for t in plan.tasks:
            if not t.ok:
                continue
            ds = [m.check.min_clearance for m in t.motions() if m.check and pick(m)]
            vals.append(min(ds) * 1e3 if ds else np.nan)
        ax.plot(ids, vals, "o-", label=label)
    margin = plan.settings.get("clearance_margin", 0.005) * 1e3
    ax.axhline(margin, color="k", lw=0.8, ls="--", label=f"margin {margin:.1f} mm")
    ax.set_ylabel("min clearance [mm]")
    ax.tick_params(axis="x", rotation=90, labelsize=7)
    ax.legend(fontsize=7)
    fig.tight_layout()
    if path is not None:
        save_figure(fig, path)
    return fig


def save_figure(fig, path, dpi: int = 120) -> None:
    """Write a matplotlib figure atomically (format from the suffix, tight bounding box)."""
    import io

    from drake_masonry.spec.io import atomic_write_bytes

    buf = io.BytesIO()
    fig.savefig(buf, format=Path(path).suffix.lstrip(".") or "png", dpi=dpi, bbox_inches="tight")
    atomic_write_bytes(path, buf.getvalue())


def show_figure(fig, dpi: int = 90) -> None:
    """Display a matplotlib figure as a PNG in a notebook (works under the Agg backend)."""
    import io

    from IPython.display import Image, display

    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi, bbox_inches="tight")
    display(Image(buf.getvalue()))
