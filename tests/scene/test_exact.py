"""Certified cylinder distances (scene/exact.py): SceneGraph's GJK errs long on cylinders, the
separating-slab certificate and the cone program do not. Units: metres (mm in messages)."""

import numpy as np
import pytest
from conftest import shipped
from pydrake.geometry import (
    Box,
    Capsule,
    Cylinder,
    FramePoseVector,
    GeometryFrame,
    GeometryInstance,
    ProximityProperties,
    SceneGraph,
    Sphere,
)
from pydrake.math import RigidTransform, RollPitchYaw

from drake_masonry.scene.diagram import Scene
from drake_masonry.scene.exact import (
    CERT_TOL,
    certify,
    exact_distance,
    lower_bound,
    needs_certificate,
)
from drake_masonry.spec.cell import shipped_ur10e_cell
from drake_masonry.state import AsBuiltWall

LINK = Cylinder(0.045, 0.095)  # the UR10e's link_4 collision cylinder
BRICK = Box(0.215, 0.102, 0.057)


class _Pair:
    """Two free geometries in a bare SceneGraph, queried at given world poses."""

    def __init__(self, shape_A, shape_B):
        self.sg = sg = SceneGraph()
        self.src = sg.RegisterSource("test")
        self.frames = [sg.RegisterFrame(self.src, GeometryFrame(n)) for n in "AB"]
        self.ids = [sg.RegisterGeometry(self.src, f, GeometryInstance(RigidTransform(), s, n))
                    for f, s, n in zip(self.frames, (shape_A, shape_B), "AB", strict=True)]
        for g in self.ids:
            sg.AssignRole(self.src, g, ProximityProperties())
        self.ctx = sg.CreateDefaultContext()

    def query(self, X_WA, X_WB):
        poses = FramePoseVector()
        poses.set_value(self.frames[0], X_WA)
        poses.set_value(self.frames[1], X_WB)
        self.sg.get_source_pose_port(self.src).FixValue(self.ctx, poses)
        qo = self.sg.get_query_output_port().Eval(self.ctx)
        return qo, qo.ComputeSignedDistancePairClosestPoints(*self.ids)


def _pose(rpy, xyz):
    return RigidTransform(RollPitchYaw(rpy), xyz)


def test_exact_distance_closed_forms():
    # coaxial cylinders 20 mm apart along the axis
    d = exact_distance(LINK, _pose([0, 0, 0], [0, 0, 0]), Cylinder(0.09, 0.135),
                       _pose([0, 0, 0], [0, 0, 0.0475 + 0.0675 + 0.02]))[0]
    assert d == pytest.approx(0.02, abs=1e-9)
    # rim of a vertical cylinder (r 0.095, top z 0.045) to a crossing horizontal one (axis
    # along x at y 0.12, z 0.09, r 0.02): √(0.025² + 0.045²) − 0.02
    d = exact_distance(Cylinder(0.095, 0.09), RigidTransform(),
                       Cylinder(0.02, 1.0), _pose([0, np.pi / 2, 0], [0, 0.12, 0.09]))[0]
    assert d == pytest.approx(np.hypot(0.025, 0.045) - 0.02, abs=1e-9)
    # capsule end-cap to a box face, and overlapping shapes (distance 0)
    d = exact_distance(Capsule(0.03, 0.1), RigidTransform(), BRICK,
                       _pose([0, 0, 0], [0, 0, 0.05 + 0.03 + 0.0285 + 0.004]))[0]
    assert d == pytest.approx(0.004, abs=1e-9)
    assert exact_distance(LINK, RigidTransform(), BRICK, RigidTransform())[0] == 0.0


def test_lower_bound_holds_in_every_direction(rng):
    X_WA, X_WB = _pose([0.3, -0.2, 1.0], [0, 0, 0]), _pose([1.1, 0.4, -0.7], [0.21, 0.05, 0])
    d = exact_distance(LINK, X_WA, BRICK, X_WB)[0]
    n = rng.normal(size=(500, 3))
    bounds = [lower_bound(LINK, X_WA, BRICK, X_WB, v / np.linalg.norm(v)) for v in n]
    assert d > 0.05 and max(bounds) <= d + 1e-12
    assert max(bounds) > d - 5e-3  # some random direction is nearly the closest one


def test_needs_certificate():
    assert needs_certificate(LINK, BRICK) and needs_certificate(Capsule(1, 1), BRICK)
    assert needs_certificate(Capsule(1, 1), Capsule(1, 2)) and needs_certificate(LINK, LINK)
    assert not needs_certificate(BRICK, BRICK)
    assert not needs_certificate(LINK, Sphere(0.1))


def test_cylinder_box_drake_passes_what_is_too_close():
    # a link cylinder beside a brick where SceneGraph (FCL GJK) stops 1.15 mm long: at
    # required = 15 mm it would pass a pose whose true clearance is 14.549 mm
    X_WA = _pose([-2.70256791007969, -1.072285301948581, -1.9774220591781022],
                 [0.054462787447878414, -0.09170730052684592, -0.11820488826431036])
    X_WB = _pose([1.9744548737040977, -1.209405502967315, 0.7025880327590563], [0, 0, 0])
    pair = _Pair(LINK, BRICK)  # kept alive: the QueryObject refers to its context
    qo, raw = pair.query(X_WA, X_WB)
    assert raw.distance == pytest.approx(0.0157004, abs=1e-6)
    assert raw.distance >= 0.015
    fixed = certify(qo, raw)
    assert fixed.distance == pytest.approx(0.0145490, abs=1e-6)
    assert fixed.distance < 0.015
    assert fixed.distance == pytest.approx(exact_distance(LINK, X_WA, BRICK, X_WB)[0], abs=1e-9)
    p_WCa, p_WCb = X_WA @ fixed.p_ACa, X_WB @ fixed.p_BCb
    assert np.linalg.norm(p_WCa - p_WCb) == pytest.approx(fixed.distance, abs=1e-8)


@pytest.mark.parametrize("shape_A, shape_B", [(LINK, BRICK), (Cylinder(0.09, 0.135), LINK),
                                              (Capsule(0.045, 0.095), BRICK),
                                              (Capsule(0.03, 0.1), Capsule(0.045, 0.095))])
def test_certified_distance_never_long(rng, shape_A, shape_B):
    pair = _Pair(shape_A, shape_B)
    errors = []
    for _ in range(300):
        X_WA = _pose(rng.uniform(-np.pi, np.pi, 3), rng.uniform(-0.15, 0.15, 3))
        X_WB = _pose(rng.uniform(-np.pi, np.pi, 3), np.zeros(3))
        qo, raw = pair.query(X_WA, X_WB)
        if raw.distance > 0.0:  # the true distance lies in [low, high]
            low, p_WCa, p_WCb = exact_distance(shape_A, X_WA, shape_B, X_WB)
            high = np.linalg.norm(p_WCa - p_WCb)
            assert high - low <= 1e-6
            errors.append((certify(qo, raw).distance - high, certify(qo, raw).distance - low))
    errors = np.array(errors)
    assert len(errors) > 100
    assert errors[:, 0].max() <= 1e-9 and errors[:, 1].min() >= -CERT_TOL


@pytest.fixture(scope="module")
def ur_scene():
    return Scene(shipped_ur10e_cell())


def _raw_and_exact(scene, q_deg, name_A, name_B):
    """SceneGraph's distance and the exact one of two named robot geometries at ``q_deg``."""
    qo = scene.query_object(np.radians(q_deg))
    inspector = qo.inspector()
    ids = {inspector.GetName(g): g for g in scene.chain.level}
    a, b = ids[name_A], ids[name_B]
    exact = exact_distance(inspector.GetShape(a), qo.GetPoseInWorld(a),
                           inspector.GetShape(b), qo.GetPoseInWorld(b))[0]
    return qo.ComputeSignedDistancePairClosestPoints(a, b), exact, qo


def test_ur10e_self_pair_drake_errs_34_mm_long(ur_scene):
    # base_link and link_2: 20.012 mm at every configuration; SceneGraph returns 54.5 mm here
    raw, exact, qo = _raw_and_exact(ur_scene, [-65.22, 173.112, -79.518, -65.679, -122.525,
                                               -18.082], "ur10e::base_link_collision_0",
                                     "ur10e::link_2_collision_0")
    assert exact == pytest.approx(0.0200123, abs=1e-7)
    assert raw.distance - exact > 0.03
    assert certify(qo, raw).distance == pytest.approx(exact, abs=1e-9)


def test_ur10e_fixed_pairs_are_exact(ur_scene):
    # the one distance the scene reports for each fixed pair is certified: never above the
    # true one, within CERT_TOL of it
    inspector = ur_scene.scene_graph.model_inspector()
    qo = ur_scene.query_object(np.radians([10.0, -80.0, 70.0, -20.0, 35.0, 50.0]))
    assert len(ur_scene.fixed_pairs) >= 4
    for p in (p for p in ur_scene.fixed_pairs if p.joint is None):
        exact = exact_distance(inspector.GetShape(p.id_A), qo.GetPoseInWorld(p.id_A),
                               inspector.GetShape(p.id_B), qo.GetPoseInWorld(p.id_B))[0]
        assert exact - CERT_TOL <= p.distance <= exact + 1e-9


def test_scene_reports_certified_link_brick_distance():
    # nonstandard_28 with brick c4b1 alone: SceneGraph puts link_5's cylinder 49.052 mm from
    # it, 0.388 mm long; the scene's queries report the true 48.664 mm
    wall, cell = shipped("nonstandard_28", "ur10e_cell")
    scene = Scene(cell, wall)
    scene.set_as_built(AsBuiltWall([b for b in AsBuiltWall.from_design(wall).bricks
                                    if b.id == "c4b1"]))
    q = np.radians([-215.525, -118.128, -136.723, -15.149, 90.0, 54.475])
    qo, pairs = scene.distance_pairs(q, 0.05)
    (raw,) = [r for r in qo.ComputeSignedDistancePairwiseClosestPoints(0.05)
              if {scene.geometry_name(r.id_A), scene.geometry_name(r.id_B)}
              == {"link_5", "brick_c4b1"}]
    (got,) = [r for r in pairs if (r.id_A, r.id_B) == (raw.id_A, raw.id_B)]
    inspector = qo.inspector()
    exact = exact_distance(inspector.GetShape(raw.id_A), qo.GetPoseInWorld(raw.id_A),
                           inspector.GetShape(raw.id_B), qo.GetPoseInWorld(raw.id_B))[0]
    assert raw.distance == pytest.approx(0.0490517, abs=1e-6)
    assert exact == pytest.approx(0.0486642, abs=1e-6)
    assert got.distance == pytest.approx(exact, abs=1e-9)
    assert scene.clearance(q, 0.05).distance <= exact


def test_scene_certifies_a_reshaped_brick_at_its_new_size():
    # the scene keeps certify's shape cache across queries; a brick reshaped in place (same
    # GeometryId, new box) must be certified at its new size, not a cached one
    wall, cell = shipped("nonstandard_28", "ur10e_cell")
    scene = Scene(cell, wall)
    c4b1 = [b for b in AsBuiltWall.from_design(wall).bricks if b.id == "c4b1"]
    q = np.radians([-215.525, -118.128, -136.723, -15.149, 90.0, 54.475])
    dists = []
    for shrink in (0.02, 0.0):  # grown: a stale smaller box would certify too long
        b = c4b1[0]
        scene.set_as_built(AsBuiltWall([type(b)(b.id, b.X_WO, np.asarray(b.size) - shrink)]))
        qo, pairs = scene.distance_pairs(q, 0.06)
        got = [r for r in pairs if {scene.geometry_name(r.id_A), scene.geometry_name(r.id_B)}
               == {"link_5", "brick_c4b1"}]
        assert got
        inspector = qo.inspector()
        for r in got:
            exact = exact_distance(inspector.GetShape(r.id_A), qo.GetPoseInWorld(r.id_A),
                                   inspector.GetShape(r.id_B), qo.GetPoseInWorld(r.id_B))[0]
            assert exact - CERT_TOL <= r.distance <= exact + 1e-9
        dists.append(min(r.distance for r in got))
    assert dists[0] - dists[1] > 0.005  # the smaller brick is farther from the link
