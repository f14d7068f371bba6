"""Sweeps: one tolerance study per wall × cell × config × seed, on a Dask cluster, into Parquet.

Frames: W world, O brick (as in :mod:`drake_masonry.tolerance.study`). Units: SI in the table
(metres; rates are fractions of trials).

Each case is one task (:func:`run_case`: a whole :class:`~drake_masonry.tolerance.study.
Simulator` study, serial inside the task) sent to a ``distributed`` client (a
``LocalCluster`` or any scheduler), or run here when there is no client. The inputs are read
here and travel with the task, so remote workers need no access to the files. A finished case is
written at once to ``OUT/cases/<key>.parquet``; the key names the inputs and hashes their
contents, so a rerun skips every finished case and redoes a case whose inputs changed. At the
end the case files are joined, in the sweep's case order, into ``OUT/results.parquet`` (one
row per case and mode) with a figure ``OUT/collision_rate.png``. A case's numbers depend only
on its inputs and seed, so the table is the same for any cluster.
"""

from __future__ import annotations

import hashlib
import io
import itertools
from dataclasses import dataclass
from pathlib import Path

from drake_masonry.cli.inputs import load_inputs
from drake_masonry.spec.cell import Workcell, default_cell_path
from drake_masonry.spec.io import atomic_write_bytes
from drake_masonry.spec.tolerance import DEFAULT_CONFIG, SweepSpec, ToleranceConfig
from drake_masonry.spec.wall import WallDesign


@dataclass(frozen=True)
class SweepCase:
    """One study of a sweep, with its inputs loaded (a task needs no file of its own).

    Attributes:
      key: ``<wall>__<cell>__<config>__s<seed>__<hash>``: the file stems, the seed and a hash
        of the wall and cell files and of the complete config (overrides and measured sizes
        included); it names the case's output file.
      config_name: the tolerance config file's stem.
    """

    key: str
    wall: WallDesign
    cell: Workcell
    config_name: str
    cfg: ToleranceConfig


def sweep_cases(spec: SweepSpec) -> list[SweepCase]:
    """Every case of ``spec`` (walls outermost, then cells, configs, seeds), inputs loaded and
    cross-checked here (named :class:`~drake_masonry.spec.errors.InputError` before any work
    starts)."""
    cells = spec.cells or [str(default_cell_path("ur10e"))]
    configs = spec.configs or [str(DEFAULT_CONFIG)]
    update = {k: v for k, v in (("trials", spec.trials), ("modes", spec.modes)) if v is not None}
    out = []
    for w, c, f in itertools.product(spec.walls, cells, configs):
        wall, cell = load_inputs(w, c)
        base = ToleranceConfig.load(f).model_copy(update=update)
        digest = hashlib.sha256(Path(w).read_bytes() + Path(c).read_bytes())
        stems = "__".join(Path(x).stem for x in (w, c, f))
        for seed in spec.seeds or [base.seed]:
            cfg = base.model_copy(update={"seed": seed})
            h = digest.copy()
            h.update(cfg.model_dump_json().encode())
            out.append(SweepCase(f"{stems}__s{seed}__{h.hexdigest()[:12]}", wall, cell,
                                 Path(f).stem, cfg))
    return out


def run_case(case: SweepCase) -> list[dict]:
    """The table rows (one per mode) of one case: the study's figures (SI units)."""
    from drake_masonry.tolerance.study import Simulator
    from drake_masonry.tolerance.summary import summarize

    summary = summarize(case.wall, Simulator(case.wall, case.cell, case.cfg).run(workers=1))
    return [{"case": case.key, "wall": case.wall.name, "cell": case.cell.name,
             "config": case.config_name, "seed": case.cfg.seed, "trials": s["trials"],
             "mode": mode, "collision_rate": s["collision_rate"],
             "rejection_rate": s["rejection_rate"], "completion_rate": s["completion_rate"],
             "drop_rate": s["drop_rate"], "first_failure_course": s["first_failure_course"],
             "collision_rate_by_course": s["collision_rate_by_course"],
             "course_height_mae_mean_m": s["course_height_mae_m"]["mean"],
             "course_height_mae_std_m": s["course_height_mae_m"]["std"]}
            for mode, s in summary.items()]


def _parquet_bytes(rows: list[dict]) -> bytes:
    import pyarrow as pa
    import pyarrow.parquet as pq

    buf = io.BytesIO()
    pq.write_table(pa.Table.from_pylist(rows), buf)
    return buf.getvalue()


def _read_rows(path: Path) -> list[dict]:
    import pyarrow.parquet as pq

    return pq.read_table(path).to_pylist()


def case_file(out: Path, case: SweepCase) -> Path:
    """Where the rows of a finished ``case`` are kept under the output directory ``out``."""
    return Path(out) / "cases" / f"{case.key}.parquet"


def unfinished(cases: list[SweepCase], out: str | Path) -> list[SweepCase]:
    """The cases without a result under ``out`` yet (in case order)."""
    return [c for c in cases if not case_file(out, c).exists()]


@dataclass(frozen=True)
class SweepReport:
    """What a sweep did: cases computed now, cases found finished, the files written."""

    computed: int
    skipped: int
    table: Path
    figure: Path


def run_sweep(cases: list[SweepCase], out: str | Path, client=None,
              progress: bool = False) -> SweepReport:
    """Run the unfinished ``cases`` (on ``client``, a ``distributed.Client``, or here).

    Args:
      out: output directory (``cases/``, ``results.parquet``, ``collision_rate.png``).
      progress: show a progress bar of the cases.
    """
    out = Path(out)
    done = {c.key: case_file(out, c) for c in cases}
    todo = unfinished(cases, out)
    finished = _finish_here(todo) if client is None else _finish_on(client, todo)
    if progress:
        from tqdm import tqdm

        finished = tqdm(finished, total=len(todo), desc="sweep", unit="case")
    for case, rows in finished:
        atomic_write_bytes(done[case.key], _parquet_bytes(rows))
    rows = [r for c in cases for r in _read_rows(done[c.key])]
    table = out / "results.parquet"
    atomic_write_bytes(table, _parquet_bytes(rows))
    figure = out / "collision_rate.png"
    plot_sweep(rows, figure)
    return SweepReport(len(todo), len(cases) - len(todo), table, figure)


def _finish_here(cases: list[SweepCase]):
    for case in cases:
        yield case, run_case(case)


def _finish_on(client, cases: list[SweepCase]):
    """(case, rows) as the cluster finishes them."""
    from distributed import as_completed

    futures = {client.submit(run_case, c, key=f"sweep-case-{c.key}", pure=False): c
               for c in cases}
    for fut in as_completed(futures):
        yield futures[fut], fut.result()


def plot_sweep(rows: list[dict], path: Path) -> None:
    """Collision rate per case, one bar per mode (PNG)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt
    import numpy as np

    from drake_masonry.reports.figures import save_figure

    cases = list(dict.fromkeys(r["case"] for r in rows))
    modes = list(dict.fromkeys(r["mode"] for r in rows))
    rate = {(r["case"], r["mode"]): r["collision_rate"] for r in rows}
    fig, ax = plt.subplots(figsize=(max(6.0, 0.8 * len(cases) + 2), 4))
    x = np.arange(len(cases))
    for j, m in enumerate(modes):
        ax.bar(x + (j - (len(modes) - 1) / 2) * 0.8 / len(modes),
               [rate.get((c, m), np.nan) * 100 for c in cases], 0.8 / len(modes), label=m)
    ax.set_xticks(x, [c.rsplit("__", 1)[0] for c in cases], rotation=30, ha="right",
                  fontsize=7)
    ax.set_ylabel("collision rate [%]")
    ax.set_ylim(0, 102)
    ax.set_title("tolerance sweep: collision rate per case")
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend()
    save_figure(fig, path)
    plt.close(fig)
