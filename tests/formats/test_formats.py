"""CSV, COMPAS, Rhino .3dm and glTF: round trips on every shipped wall, build order kept,
what cannot be read named."""

import math

import numpy as np
import pytest

import drake_masonry.formats.cad as cad
from drake_masonry import PLANNING_DIR
from drake_masonry.formats.boxes import box_corners, brick_from_corners, courses_by_height
from drake_masonry.formats.compas_walls import read_compas_wall, write_compas_wall
from drake_masonry.formats.csv_walls import read_csv_wall, wall_to_csv, write_csv_wall
from drake_masonry.spec.errors import InputError
from drake_masonry.spec.poses import yaw_transform
from drake_masonry.spec.wall import WallDesign

WALLS = ("running_bond_21", "nonstandard_28", "corner_l", "window")


def load(name):
    return WallDesign.load(PLANNING_DIR / "walls" / f"{name}.yaml")


def fields(w):
    return dict(gap=w.gap, adhesive=w.adhesive, platform_z=w.platform_z)


def assert_same_wall(a: WallDesign, b: WallDesign, tol=1e-9):
    assert sorted(x.id for x in a.bricks) == sorted(x.id for x in b.bricks)
    for x in a.bricks:
        y = b.brick(x.id)
        assert (y.course, y.order) == (x.course, x.order), x.id
        assert x.X_WOdesign.IsNearlyEqualTo(y.X_WOdesign, tol), x.id
        np.testing.assert_allclose(y.size, x.size, atol=tol)


def test_brick_from_corners_recovers_pose_and_size():
    X = yaw_transform(math.radians(30), (0.3, -0.2, 0.55))
    size = (0.21, 0.1, 0.065)
    X_back, size_back = brick_from_corners(box_corners(X, size)[::-1], "b")
    assert X_back.IsNearlyEqualTo(X, 1e-12)
    np.testing.assert_allclose(size_back, size, atol=1e-12)
    # the yaw is canonical: a brick turned by 180° reads as the same brick
    X_flip, _ = brick_from_corners(box_corners(yaw_transform(math.radians(210), (0.3, -0.2, 0.55)),
                                               size), "b")
    assert X_flip.IsNearlyEqualTo(X, 1e-12)


def test_a_tilted_box_is_refused():
    p = box_corners(yaw_transform(0.0), (0.2, 0.1, 0.05))
    p[0, 2] += 0.001
    with pytest.raises(InputError, match="not laid flat"):
        brick_from_corners(p, "b7")


def test_courses_from_heights():
    assert courses_by_height(np.array([0.4, 0.5, 0.40002, 0.6, 0.5])).tolist() == [0, 1, 0, 2, 1]


@pytest.mark.parametrize("name", WALLS)
def test_csv_round_trip(name, tmp_path):
    w = load(name)
    write_csv_wall(w, tmp_path / "w.csv")
    assert_same_wall(w, read_csv_wall(tmp_path / "w.csv", w.name, **fields(w)))
    write_csv_wall(w, tmp_path / "w_m.csv", unit="m")
    assert_same_wall(w, read_csv_wall(tmp_path / "w_m.csv", w.name, **fields(w)))


def test_csv_without_course_and_order_is_ordered_by_course(tmp_path):
    w = load("running_bond_21")
    lines = wall_to_csv(w).splitlines()
    text = "\n".join(",".join(row.split(",")[:-2]) for row in [lines[0]] + lines[1:][::-1])
    (tmp_path / "w.csv").write_text(text + "\n")
    back = read_csv_wall(tmp_path / "w.csv", **fields(w))
    assert [b.course for b in back.in_build_order()] == sorted(b.course for b in w.bricks)


@pytest.mark.parametrize("text, match", [
    ("id,x,y,z,yaw_deg,length,width,height\nb,1,2,3,0,1,1,1\n", "must all end in _mm or _m"),
    ("id,x_mm,y_mm,z_mm,yaw_deg,length_mm,width_mm\nb,1,2,3,0,1,1\n",
     r"missing column\(s\) height_mm"),
    ("id,x_mm,y_mm,z_mm,yaw_deg,length_mm,width_mm,height_mm\n", "no bricks after the header"),
    ("id,x_mm,y_mm,z_mm,yaw_deg,length_mm,width_mm,height_mm\nb,1,2,x,0,1,1,1\n",
     r"w.csv:2: column 'z_mm': not a number 'x'"),
    ("id,x_mm,y_mm,z_mm,yaw_deg,length_mm,width_mm,height_mm\nb,1,2,3,nan,1,1,1\n",
     r"w.csv:2: column 'yaw_deg': must be finite"),
    ("id,x_mm,y_mm,z_mm,yaw_deg,length_mm,width_mm,height_mm\nb,1,2,3,0,-1,1,1\n",
     "size must be > 0"),
])
def test_csv_errors_name_file_line_and_column(text, match, tmp_path):
    (tmp_path / "w.csv").write_text(text)
    with pytest.raises(InputError, match=match):
        read_csv_wall(tmp_path / "w.csv")


@pytest.mark.parametrize("name", WALLS)
def test_compas_round_trip(name, tmp_path):
    w = load(name)
    write_compas_wall(w, tmp_path / "w.json")
    back, skipped = read_compas_wall(tmp_path / "w.json", w.name, **fields(w))
    assert skipped == []
    assert_same_wall(w, back)


def test_compas_list_of_boxes_and_skipped_items(tmp_path):
    import compas
    from compas.geometry import Box, Frame, Point

    boxes = [Box(0.194, 0.092, 0.057, frame=Frame([0.097 + i * 0.197, 0.046, 0.4293],
                                                   [1, 0, 0], [0, 1, 0])) for i in range(3)]
    compas.json_dump(boxes + [Point(0, 0, 0)], str(tmp_path / "boxes.json"))
    wall, skipped = read_compas_wall(tmp_path / "boxes.json")
    assert len(wall.bricks) == 3 and skipped == ["item3: not a box"]
    b = wall.in_build_order()[1]
    np.testing.assert_allclose(b.X_WOdesign.translation(), [0.294, 0.046, 0.4578], atol=1e-12)
    assert wall.platform_z == pytest.approx(0.4)


@pytest.mark.parametrize("name", WALLS)
def test_3dm_round_trip_layers_and_failures(name, tmp_path):
    import rhino3dm

    w = load(name)
    bricks = cad.cad_bricks(w)
    failing = bricks[1].id
    bricks[1] = cad.CadBrick(**{**bricks[1].__dict__, "failed": True})
    cad.write_3dm(tmp_path / "w.3dm", bricks, np.array([[0.1, 0.2, 0.9]]))
    back, skipped = cad.read_3dm_wall(tmp_path / "w.3dm", w.name, **fields(w))
    assert skipped == []
    assert_same_wall(w, back)
    model = rhino3dm.File3dm.Read(str(tmp_path / "w.3dm"))
    layers = {model.Layers[o.Attributes.LayerIndex].Name for o in model.Objects}
    assert layers == {f"course_{c:02d}" for c in range(w.n_courses)} | {"failed", "tcp_targets"}
    failed = [o for o in model.Objects if model.Layers[o.Attributes.LayerIndex].Name == "failed"]
    assert [o.Attributes.Name for o in failed] == [failing]
    assert model.Layers[failed[0].Attributes.LayerIndex].Color[:3] == cad.FAILED_COLOUR


def test_3dm_layer_that_is_not_in_the_file_is_named(tmp_path):
    w = load(WALLS[0])
    cad.write_3dm(tmp_path / "w.3dm", cad.cad_bricks(w), np.zeros((0, 3)))
    with pytest.raises(InputError) as e:
        cad.read_3dm_wall(tmp_path / "w.3dm", layer="bricks")
    layers = ", ".join(f"'course_{c:02d}'" for c in range(w.n_courses))
    assert str(e.value) == f"{tmp_path / 'w.3dm'}: no layer 'bricks' (its layers: {layers})"
    back, _ = cad.read_3dm_wall(tmp_path / "w.3dm", layer="course_00", **fields(w))
    assert sorted(b.id for b in back.bricks) == sorted(b.id for b in w.bricks if b.course == 0)


def test_3dm_block_instances_and_what_is_skipped(tmp_path):
    import rhino3dm as r

    model = r.File3dm()
    unit = r.Brep.CreateFromBox(r.Box(r.BoundingBox(-0.097, -0.046, -0.057, 0.097, 0.046, 0)))
    index = model.InstanceDefinitions.Add("brick", "", "", "", r.Point3d(0, 0, 0), (unit,),
                                          (r.ObjectAttributes(),))
    idef_id = model.InstanceDefinitions.FindIndex(index).Id
    for i in range(3):
        xf = r.Transform.Translation(0.097 + 0.197 * i, 0.046, 0.4578)
        a = r.ObjectAttributes()
        a.Name = f"b{i}"
        model.Objects.AddInstanceObject(r.InstanceReference(idef_id, xf), a)
    a = r.ObjectAttributes()
    a.Name = "note"
    model.Objects.AddPoint(r.Point3d(0, 0, 0), a)
    model.Write(str(tmp_path / "blocks.3dm"), 7)
    wall, skipped = cad.read_3dm_wall(tmp_path / "blocks.3dm")
    assert [b.id for b in wall.in_build_order()] == ["b0", "b1", "b2"]
    np.testing.assert_allclose(wall.brick("b2").X_WOdesign.translation(),
                               [0.491, 0.046, 0.4578], atol=1e-9)
    assert len(skipped) == 1 and skipped[0].startswith("note on layer") and \
        skipped[0].endswith("Point is not a box")


@pytest.mark.parametrize("name", WALLS)
def test_gltf_round_trip_to_float32(name, tmp_path):
    w = load(name)
    cad.write_gltf(tmp_path / "w.glb", cad.cad_bricks(w), np.array([[0.0, 0.0, 1.0]]))
    back = {b.id: b for b in cad.read_gltf_bricks(tmp_path / "w.glb")}
    assert sorted(back) == sorted(b.id for b in w.bricks)
    for b in w.bricks:  # glTF stores float32: 1e-6 m; a square bat has no preferred yaw
        corners = np.sort(box_corners(back[b.id].X_WO, back[b.id].size).round(6), axis=0)
        np.testing.assert_allclose(corners, np.sort(box_corners(b.X_WOdesign, b.size).round(6),
                                                    axis=0), atol=2e-6)


def test_plan_export_has_failures_and_targets(tmp_path):
    from conftest import shipped_plan

    _, plan = shipped_plan("running_bond_21", "ur10e_cell")
    w = load("running_bond_21")
    targets = cad.tcp_targets(plan)
    assert len(targets) == sum(len(t.motions()) for t in plan.tasks)
    bricks = cad.cad_bricks(w, plan)
    assert not any(b.failed for b in bricks)
    for b, t in zip(bricks, plan.tasks, strict=True):
        assert b.X_WO.IsNearlyEqualTo(t.X_WOtarget, 1e-12)
