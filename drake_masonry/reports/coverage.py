"""Adhesive coverage metrics from a photo of the bed with the projected footprint.

Frames: none in 3D — everything is in the photo's pixel grid. Pixel ``(i, j)`` (column i,
row j) covers ``[i, i+1) × [j, j+1)``; polygon coordinates are continuous pixel coordinates
(x right, y down) and a pixel belongs to the target iff its centre ``(i + 0.5, j + 0.5)`` lies
inside the polygon, so an axis-aligned rectangle with integer corners contains exactly its
area in pixels. Units: pixels, fractions in [0, 1], application time in seconds [s].

Metrics (A adhesive pixels, T target pixels, both inside the image):
- region coverage = |A ∩ T| / |T|
- exposed adhesive = |A \\ T| / |A| (0 when there is no adhesive)
- largest missed patch = largest 4-connected component of T \\ A / |T|
"""

from __future__ import annotations

import csv
import dataclasses
import json
import math
import os
from pathlib import Path
from typing import Sequence

import numpy as np
import shapely
from matplotlib.path import Path as MplPath
from PIL import Image
from pydantic import Field, field_validator
from scipy import ndimage
from shapely.geometry import Polygon
from shapely.validation import explain_validity

from drake_masonry.spec.errors import InputError
from drake_masonry.spec.io import CsvRow, atomic_output, atomic_write_text, read_csv
from drake_masonry.spec.poses import Schema


class HsvRule(Schema):
    """Adhesive pixels: HSV inside a box (Pillow's HSV, each channel 0–255).

    Hue 0–255 covers the colour circle once (red ≈ 0 and 255, yellow ≈ 43, green ≈ 85,
    blue ≈ 170); ``h_min > h_max`` wraps through red. The default (any hue, saturation ≤ 70,
    value ≥ 150) picks light grey/white adhesive on red-brown brick.
    """

    h_min: int = Field(0, ge=0, le=255)
    h_max: int = Field(255, ge=0, le=255)
    s_min: int = Field(0, ge=0, le=255)
    s_max: int = Field(70, ge=0, le=255)
    v_min: int = Field(150, ge=0, le=255)
    v_max: int = Field(255, ge=0, le=255)

    def mask(self, rgb: np.ndarray) -> np.ndarray:
        """(h, w) bool adhesive mask of an (h, w, 3) uint8 RGB array."""
        hsv = np.asarray(Image.fromarray(rgb, "RGB").convert("HSV"))
        h, s, v = hsv[..., 0], hsv[..., 1], hsv[..., 2]
        if self.h_min <= self.h_max:
            hue = (h >= self.h_min) & (h <= self.h_max)
        else:
            hue = (h >= self.h_min) | (h <= self.h_max)
        return hue & (s >= self.s_min) & (s <= self.s_max) & (v >= self.v_min) & (v <= self.v_max)


class CoverageConfig(Schema):
    """``drake-masonry coverage --config CFG.yaml``.

    The target is ``polygon_px`` (≥ 3 vertices in order) or ``corners_px`` (4 marked corners
    in any order, sorted around their centroid); a per-image value in the labels CSV or on
    the command line overrides it.
    """

    adhesive: HsvRule = Field(default_factory=HsvRule, description="adhesive colour rule")
    polygon_px: list[list[float]] | None = Field(None, description="footprint polygon [px]")
    corners_px: list[list[float]] | None = Field(None, description="4 marked corners [px]")
    min_visible_fraction: float = Field(
        0.5, ge=0.0, le=1.0,
        description="error when less of the target polygon's area than this lies in the image")

    @field_validator("polygon_px", "corners_px")
    @classmethod
    def _xy(cls, v):
        if v is not None:
            for p in v:
                if len(p) != 2 or not all(math.isfinite(c) for c in p):
                    raise ValueError(f"each vertex must be 2 finite numbers [px], got {p}")
        return v

    def target_polygon(self) -> np.ndarray | None:
        """(n, 2) float target polygon [px] of the config, or None when it gives none."""
        if self.polygon_px is not None and self.corners_px is not None:
            raise InputError("config: give either polygon_px or corners_px, not both")
        if self.polygon_px is not None:
            return polygon_from_vertices(self.polygon_px)
        if self.corners_px is not None:
            return polygon_from_corners(self.corners_px)
        return None


def polygon_from_vertices(vertices) -> np.ndarray:
    """(n, 2) float polygon [px] from ≥ 3 ordered vertices; a zero-area or self-intersecting
    one is an error."""
    p = np.asarray(vertices, dtype=float)
    if p.ndim != 2 or p.shape[1] != 2 or len(p) < 3:
        raise InputError(f"target polygon: expected >= 3 (x, y) vertices, got shape {p.shape}")
    if not np.all(np.isfinite(p)):
        raise InputError("target polygon: contains NaN or infinite values")
    poly = Polygon(p)
    if poly.area < 1e-9:
        raise InputError("target polygon: zero area")
    if not poly.is_valid:
        raise InputError(f"target polygon: not a simple polygon ({explain_validity(poly)})")
    return p


def polygon_from_corners(corners) -> np.ndarray:
    """(4, 2) float quadrilateral from four marked corners [px] in any order."""
    p = np.asarray(corners, dtype=float)
    if p.shape != (4, 2):
        raise InputError(f"corners_px: expected 4 (x, y) corners, got shape {p.shape}")
    c = p.mean(axis=0)
    order = np.argsort(np.arctan2(p[:, 1] - c[1], p[:, 0] - c[0]))
    return polygon_from_vertices(p[order])


def rasterize_polygon(polygon_px, shape: tuple[int, int]) -> np.ndarray:
    """(h, w) bool: pixels whose centre is inside the polygon (clipped to the image)."""
    p = np.asarray(polygon_px, float)
    h, w = shape
    mask = np.zeros((h, w), bool)
    x0 = max(0, int(math.floor(p[:, 0].min())))
    x1 = min(w, int(math.ceil(p[:, 0].max())) + 1)
    y0 = max(0, int(math.floor(p[:, 1].min())))
    y1 = min(h, int(math.ceil(p[:, 1].max())) + 1)
    if x0 >= x1 or y0 >= y1:
        return mask
    jj, ii = np.mgrid[y0:y1, x0:x1]
    centres = np.column_stack([ii.ravel() + 0.5, jj.ravel() + 0.5])
    inside = MplPath(p).contains_points(centres, radius=0.0)
    mask[y0:y1, x0:x1] = inside.reshape(y1 - y0, x1 - x0)
    return mask


def visible_fraction(polygon_px: np.ndarray, shape: tuple[int, int]) -> float:
    """Share of the polygon's area (n, 2) [px] inside the image ``shape`` (h, w) [px]."""
    poly = Polygon(polygon_px)
    h, w = shape
    return poly.intersection(shapely.box(0.0, 0.0, float(w), float(h))).area / poly.area


@dataclasses.dataclass
class CoverageResult:
    """Metrics of one photo (pixel counts are inside the image)."""

    target_px: int
    adhesive_px: int
    adhesive_in_target_px: int
    adhesive_outside_px: int
    largest_missed_px: int
    region_coverage: float  #: |A ∩ T| / |T|
    exposed_adhesive: float  #: |A \ T| / |A|, 0 without adhesive
    largest_missed_patch: float  #: largest component of T \ A / |T|
    visible_fraction: float  #: share of the target polygon's area inside the image
    target_mask: np.ndarray = dataclasses.field(repr=False)  #: (h, w) bool
    adhesive_mask: np.ndarray = dataclasses.field(repr=False)  #: (h, w) bool
    missed_mask: np.ndarray = dataclasses.field(repr=False)  #: (h, w) bool largest patch

    def metrics(self) -> dict:
        """The scalar metrics and pixel counts by name (the JSON / CSV row of one image)."""
        return {k: getattr(self, k) for k in (
            "region_coverage", "exposed_adhesive", "largest_missed_patch", "target_px",
            "adhesive_px", "adhesive_in_target_px", "adhesive_outside_px",
            "largest_missed_px", "visible_fraction")}


def coverage_metrics(adhesive_mask: np.ndarray, polygon_px,
                     min_visible_fraction: float = 0.5) -> CoverageResult:
    """Coverage metrics of an (h, w) bool adhesive mask against a target polygon (n, 2) [px].

    A target partly outside the image is measured on its visible part (``visible_fraction``
    says how much); one with less than ``min_visible_fraction`` of its area visible, or no
    pixel centre inside the image, is an :class:`InputError`.
    """
    A = np.asarray(adhesive_mask, bool)
    if A.ndim != 2:
        raise InputError(f"adhesive mask: expected a 2D array, got shape {A.shape}")
    p = polygon_from_vertices(polygon_px)
    visible = visible_fraction(p, A.shape)
    T = rasterize_polygon(p, A.shape)
    n_T = int(T.sum())
    if n_T == 0 or visible <= 0.0:
        raise InputError("target polygon lies outside the image (no target pixel)")
    if visible < min_visible_fraction:
        raise InputError(f"target polygon: only {visible * 100:.1f} % of it lies inside the image "
                         f"(< {min_visible_fraction * 100:.0f} %)")
    n_A = int(A.sum())
    n_in = int((A & T).sum())
    missed = T & ~A
    labels, n_lab = ndimage.label(missed)
    if n_lab:
        sizes = np.bincount(labels.ravel())[1:]
        big = int(np.argmax(sizes)) + 1
        missed_big = labels == big
        n_missed = int(sizes[big - 1])
    else:
        missed_big = np.zeros_like(T)
        n_missed = 0
    return CoverageResult(
        target_px=n_T, adhesive_px=n_A, adhesive_in_target_px=n_in,
        adhesive_outside_px=n_A - n_in, largest_missed_px=n_missed,
        region_coverage=n_in / n_T, exposed_adhesive=(n_A - n_in) / n_A if n_A else 0.0,
        largest_missed_patch=n_missed / n_T, visible_fraction=float(min(1.0, visible)),
        target_mask=T, adhesive_mask=A, missed_mask=missed_big)


def load_rgb(path: str | os.PathLike) -> np.ndarray:
    """(h, w, 3) uint8 RGB of a PNG/JPEG; unreadable files are an :class:`InputError`."""
    try:
        with Image.open(path) as im:
            return np.asarray(im.convert("RGB"))
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: cannot read image ({e})") from None


def load_mask(path: str | os.PathLike, shape: tuple[int, int]) -> np.ndarray:
    """(h, w) bool mask image (non-zero = adhesive) that must match ``shape``."""
    m = load_rgb(path).max(axis=2) > 0
    if m.shape != tuple(shape):
        raise InputError(f"{path}: mask is {m.shape[1]} x {m.shape[0]} px, image is "
                         f"{shape[1]} x {shape[0]} px")
    return m


def measure_image(image_path, config: CoverageConfig, polygon_px=None,
                  mask_path=None) -> tuple[CoverageResult, np.ndarray]:
    """Metrics of one photo: (result, (h, w, 3) uint8 RGB image)."""
    rgb = load_rgb(image_path)
    poly = polygon_px if polygon_px is not None else config.target_polygon()
    if poly is None:
        raise InputError(f"{image_path}: no target polygon (give polygon_px/corners_px)")
    A = load_mask(mask_path, rgb.shape[:2]) if mask_path else config.adhesive.mask(rgb)
    try:
        return coverage_metrics(A, poly, config.min_visible_fraction), rgb
    except InputError as e:
        raise InputError(f"{image_path}: {e}") from None


def overlay(rgb: np.ndarray, result: CoverageResult) -> Image.Image:
    """Photo dimmed, adhesive tinted blue, target outline green, largest missed patch red."""
    out = rgb.astype(float) * 0.6
    out[result.adhesive_mask] = 0.5 * out[result.adhesive_mask] + 0.5 * np.array([40, 120, 255])
    out[result.missed_mask] = 0.4 * out[result.missed_mask] + 0.6 * np.array([255, 30, 30])
    edge = result.target_mask & ~ndimage.binary_erosion(result.target_mask, iterations=2,
                                                        border_value=0)
    out[edge] = (0, 255, 0)
    return Image.fromarray(np.clip(out, 0, 255).astype(np.uint8), "RGB")


def save_png(img: Image.Image, path) -> None:
    """Write ``img`` as PNG at ``path``, atomically."""
    with atomic_output(path, "wb") as f:
        img.save(f, format="PNG")


METRICS = ("region_coverage", "exposed_adhesive", "largest_missed_patch")


def _corners_cell(row: CsvRow) -> np.ndarray | None:
    """The ``corners_px`` cell (8 numbers ``x y x y ...`` [px]) as a polygon, or None."""
    text = row.cells.get("corners_px", "")
    if not text:
        return None
    try:
        vals = [float(x) for x in text.replace(",", " ").replace(";", " ").split()]
    except ValueError:
        raise row.error("corners_px", "must be 8 numbers 'x y x y ...' [px]") from None
    if len(vals) != 8:
        raise row.error("corners_px", f"must be 8 numbers, got {len(vals)}")
    try:
        return polygon_from_corners(np.array(vals).reshape(4, 2))
    except InputError as e:
        raise row.error("corners_px", str(e)) from None


def read_labels(csv_path) -> list[dict]:
    """Rows of the labels CSV: ``image``, ``condition``, optional ``application_time_s`` [s],
    ``corners_px`` (8 numbers [px]) and ``mask`` (file name in the folder)."""
    out = []
    for row in read_csv(csv_path, ("image", "condition")):
        t_s = row.optional_number("application_time_s")
        if t_s is not None and t_s < 0:
            raise row.error("application_time_s", f"must be >= 0, got {t_s:g}")
        if not row.cells["image"]:
            raise row.error("image", "empty image name")
        out.append({"image": row.cells["image"], "condition": row.cells["condition"],
                    "application_time_s": t_s, "polygon_px": _corners_cell(row),
                    "mask": row.cells.get("mask") or None})
    return out


def summarize(rows: Sequence[dict]) -> dict:
    """Mean ± std (population, ddof=0) per condition of each metric (and application time)."""
    conds: dict[str, list[dict]] = {}
    for r in rows:
        conds.setdefault(r["condition"], []).append(r)
    out = {}
    for c, rs in conds.items():
        entry = {"n": len(rs)}
        keys = list(METRICS)
        if any(r.get("application_time_s") is not None for r in rs):
            keys.append("application_time_s")
        for k in keys:
            vals = np.array([r[k] for r in rs if r.get(k) is not None], float)
            entry[k] = {"mean": float(vals.mean()), "std": float(vals.std())}
        out[c] = entry
    return out


def plot_by_condition(summary: dict, rows: Sequence[dict], path) -> None:
    """PNG at ``path``: per metric, bars of mean ± std per condition with each image's dot."""
    from matplotlib.figure import Figure

    keys = list(METRICS) + (["application_time_s"]
                            if any(r.get("application_time_s") is not None for r in rows) else [])
    conds = list(summary)
    fig = Figure(figsize=(3.6 * len(keys), 3.4))
    axes = fig.subplots(1, len(keys), squeeze=False)
    for ax, k in zip(axes[0], keys):
        means = [summary[c][k]["mean"] if k in summary[c] else np.nan for c in conds]
        stds = [summary[c][k]["std"] if k in summary[c] else 0.0 for c in conds]
        x = np.arange(len(conds))
        ax.bar(x, means, yerr=stds, capsize=4, color="0.75", edgecolor="0.3")
        for i, c in enumerate(conds):
            vals = [r[k] for r in rows if r["condition"] == c and r.get(k) is not None]
            ax.plot(np.full(len(vals), i), vals, "k.", alpha=0.6)
        ax.set_xticks(x, conds, rotation=30, ha="right")
        ax.set_title(k.replace("_", " ") + (" [s]" if k.endswith("_s") else " [fraction]"))
    fig.tight_layout()
    with atomic_output(path, "wb") as f:
        fig.savefig(f, format="png", dpi=110)


def run_batch(folder, labels_csv, config: CoverageConfig, out_dir) -> dict:
    """Measure every image listed in ``labels_csv`` (in ``folder``); write into ``out_dir``:
    ``coverage_images.csv`` (one row per image), ``coverage_summary.json``,
    ``coverage_by_condition.png`` and ``overlays/<image>.png``. Returns the summary dict."""
    folder, out_dir = Path(folder), Path(out_dir)
    if not folder.is_dir():
        raise InputError(f"{folder}: not a folder")
    labels = read_labels(labels_csv)
    rows = []
    results = []
    for lab in labels:
        img_path = folder / lab["image"]
        mask = folder / lab["mask"] if lab["mask"] else None
        res, rgb = measure_image(img_path, config, lab["polygon_px"], mask)
        results.append((lab, res, rgb))
    for lab, res, rgb in results:  # all measured before anything is written
        save_png(overlay(rgb, res), out_dir / "overlays" / (Path(lab["image"]).stem + ".png"))
        rows.append({"image": lab["image"], "condition": lab["condition"],
                     "application_time_s": lab["application_time_s"], **res.metrics()})
    summary = summarize(rows)
    fields = ["image", "condition", "application_time_s", *METRICS, "target_px", "adhesive_px",
              "adhesive_in_target_px", "adhesive_outside_px", "largest_missed_px",
              "visible_fraction"]
    with atomic_output(out_dir / "coverage_images.csv", "w") as f:
        w = csv.DictWriter(f, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: ("" if r[k] is None else r[k]) for k in fields})
    atomic_write_text(out_dir / "coverage_summary.json",
                      json.dumps({"by_condition": summary, "images": rows}, indent=2) + "\n")
    plot_by_condition(summary, rows, out_dir / "coverage_by_condition.png")
    return summary
