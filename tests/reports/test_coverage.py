import csv
import json

import numpy as np
import pytest
from PIL import Image

import drake_masonry.reports.coverage as mut
from drake_masonry.cli.main import main
from drake_masonry.spec.errors import InputError

H, W = 120, 160
BRICK = (150, 60, 40)  # red-brown: not adhesive under the default rule
GLUE = (225, 225, 220)  # light grey: adhesive
TARGET = [[20, 30], [120, 30], [120, 90], [20, 90]]  # 100 x 60 px = 6000 px


def photo(glue_boxes):
    a = np.zeros((H, W, 3), np.uint8)
    a[:] = BRICK
    for x0, y0, x1, y1 in glue_boxes:
        a[y0:y1, x0:x1] = GLUE
    return a


def test_rasterize_exact_area():
    assert mut.rasterize_polygon(TARGET, (H, W)).sum() == 6000
    # centre (i + 0.5, j + 0.5) inside iff i + j <= 9: 1 + 2 + ... + 10 pixels
    assert mut.rasterize_polygon([[0, 0], [10.2, 0], [0, 10.2]], (H, W)).sum() == 55


def test_metrics_exact_pixel_counts():
    # glue: 80 x 60 inside (4800 px), 10 x 20 outside (200 px); missed patches 20x60 + none
    rgb = photo([(20, 30, 100, 90), (130, 0, 140, 20)])
    A = mut.HsvRule().mask(rgb)
    assert A.sum() == 4800 + 200
    dut = mut.coverage_metrics(A, TARGET)
    assert dut.target_px == 6000 and dut.adhesive_in_target_px == 4800
    assert dut.region_coverage == 4800 / 6000
    assert dut.exposed_adhesive == 200 / 5000
    assert dut.largest_missed_px == 1200 and dut.largest_missed_patch == 1200 / 6000
    # two missed patches: the largest is picked
    rgb = photo([(20, 30, 120, 90)])
    rgb[30:90, 40:45] = BRICK  # 5 x 60 = 300 px
    rgb[30:40, 100:110] = BRICK  # 100 px
    dut = mut.coverage_metrics(mut.HsvRule().mask(rgb), TARGET)
    assert dut.largest_missed_px == 300 and dut.region_coverage == 5600 / 6000


def test_empty_and_outside_adhesive_defined():
    dut = mut.coverage_metrics(np.zeros((H, W), bool), TARGET)
    assert (dut.region_coverage, dut.exposed_adhesive, dut.largest_missed_patch) == (0.0, 0.0, 1.0)
    A = np.zeros((H, W), bool)
    A[100:110, 0:50] = True
    dut = mut.coverage_metrics(A, TARGET)
    assert (dut.region_coverage, dut.exposed_adhesive, dut.largest_missed_patch) == (0.0, 1.0, 1.0)


def test_target_partly_and_fully_outside():
    A = np.ones((H, W), bool)
    dut = mut.coverage_metrics(A, [[100, 10], [200, 10], [200, 50], [100, 50]])  # 60 of 100 px wide
    assert dut.target_px == 60 * 40 and dut.visible_fraction == pytest.approx(0.6)
    assert dut.region_coverage == 1.0
    with pytest.raises(InputError, match="only 20.0 % of it lies inside the image"):
        mut.coverage_metrics(A, [[140, 10], [240, 10], [240, 50], [140, 50]])
    with pytest.raises(InputError, match="outside the image"):
        mut.coverage_metrics(A, [[300, 10], [400, 10], [400, 50]])
    with pytest.raises(InputError, match="zero area"):
        mut.coverage_metrics(A, [[0, 0], [10, 10], [20, 20]])


def test_corners_any_order_and_hue_wrap():
    shuffled = [TARGET[2], TARGET[0], TARGET[3], TARGET[1]]
    assert mut.rasterize_polygon(mut.polygon_from_corners(shuffled), (H, W)).sum() == 6000
    red = mut.HsvRule(h_min=240, h_max=15, s_min=100, s_max=255, v_min=50, v_max=255)
    assert red.mask(photo([])).all() and not red.mask(photo([(0, 0, 10, 10)]))[:10, :10].any()


def test_cli_single_and_batch(tmp_path):
    imgs = tmp_path / "imgs"
    imgs.mkdir()
    Image.fromarray(photo([(20, 30, 100, 90)])).save(imgs / "a.png")
    Image.fromarray(photo([(20, 30, 120, 90)])).save(imgs / "b.png")
    Image.fromarray(photo([(20, 30, 70, 90)])).save(imgs / "c.jpg", quality=100)
    mask = np.zeros((H, W), np.uint8)
    mask[30:90, 20:60] = 255
    Image.fromarray(mask).save(imgs / "c_mask.png")
    cfg = tmp_path / "cfg.yaml"
    cfg.write_text("polygon_px: [[20, 30], [120, 30], [120, 90], [20, 90]]\n")
    with open(tmp_path / "labels.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["image", "condition", "application_time_s", "corners_px", "mask"])
        w.writerow(["a.png", "guided", "30", "", ""])
        w.writerow(["b.png", "guided", "34", "", ""])
        w.writerow(["c.jpg", "free", "20", "120 90 20 30 120 30 20 90", "c_mask.png"])
    out = tmp_path / "out"
    assert main(["coverage", str(imgs), "--labels", str(tmp_path / "labels.csv"),
                 "--config", str(cfg), "-o", str(out)]) == 0
    s = json.loads((out / "coverage_summary.json").read_text())["by_condition"]
    assert s["guided"]["region_coverage"] == {"mean": 0.9, "std": pytest.approx(0.1)}
    assert s["guided"]["application_time_s"] == {"mean": 32.0, "std": 2.0}
    assert s["free"]["region_coverage"]["mean"] == 2400 / 6000  # from the mask, not the JPEG
    assert (out / "overlays" / "a.png").exists() and (out / "coverage_by_condition.png").exists()
    assert main(["coverage", str(imgs / "a.png"), "--corners", "20", "30", "120", "30", "120",
                 "90", "20", "90", "-o", str(out)]) == 0
    assert json.loads((out / "a_coverage.json").read_text())["region_coverage"] == 0.8
    bad = tmp_path / "bad.csv"
    bad.write_text("image,condition\nmissing.png,x\n")
    assert main(["coverage", str(imgs), "--labels", str(bad), "--config", str(cfg),
                 "-o", str(tmp_path / "o2")]) == 2
    assert not (tmp_path / "o2").exists()


def test_visible_fraction_is_the_area_inside_the_image():
    # Triangle of 800 px² cut by the image's right edge (x = 160): 600 px² inside.
    tri = mut.polygon_from_vertices([[140, 10], [180, 10], [140, 50]])
    assert mut.visible_fraction(tri, (H, W)) == pytest.approx(0.75, rel=1e-12)
    # A concave L of 300 px², 200 px² inside.
    ell = mut.polygon_from_vertices([[150, 0], [170, 0], [170, 10], [160, 10], [160, 20],
                                     [150, 20]])
    assert mut.visible_fraction(ell, (H, W)) == pytest.approx(2 / 3, rel=1e-12)
    assert mut.visible_fraction(np.array(TARGET, float), (H, W)) == 1.0
    assert mut.visible_fraction(np.array([[200, 0], [210, 0], [210, 5]], float), (H, W)) == 0.0
    with pytest.raises(InputError, match="target polygon: not a simple polygon"):
        mut.polygon_from_vertices([[0, 0], [40, 20], [40, 0], [0, 30]])


@pytest.mark.parametrize("text, match", [
    ("image\na.png\n", r"labels.csv: missing column 'condition'"),
    ("image,condition,application_time_s\na.png,x,1\nb.png,x,-2\n",
     r"labels.csv:3: column 'application_time_s': must be >= 0, got -2"),
    ("image,condition,application_time_s\na.png,x,soon\n",
     r"labels.csv:2: column 'application_time_s': not a number 'soon'"),
    ("image,condition,corners_px\na.png,x,1 2 3 4 5 6\n",
     r"labels.csv:2: column 'corners_px': must be 8 numbers, got 6"),
    ("image,condition,corners_px\na.png,x,1 2 3 4 5 6 7 z\n",
     r"labels.csv:2: column 'corners_px': must be 8 numbers 'x y x y ...'"),
    ("image,condition,corners_px\na.png,x,0 0 1 1 2 2 3 3\n",
     r"labels.csv:2: column 'corners_px': target polygon: zero area"),
    ("image,condition\n,x\n", r"labels.csv:2: column 'image': empty image name"),
    ("image,condition\n", r"labels.csv: no rows after the header"),
])
def test_labels_csv_errors_name_line_and_column(tmp_path, text, match):
    p = tmp_path / "labels.csv"
    p.write_text(text)
    with pytest.raises(InputError, match=match):
        mut.read_labels(p)
