"""The object as a frame shows it: the observed solid against the true object, the barrier's
distance against a peer (FCL) and its gradient against finite differences, and a plan from a
frame alone that keeps the hand out of the table and the object."""

from __future__ import annotations

import fcl
import numpy as np
import pytest
import trimesh

from grasp6d import _core
from grasp6d.evaluation.observed_study import ROWS, evaluate_observed, observed_text
from grasp6d.geometry.depth import Camera, render_depth
from grasp6d.geometry.hand import Hand, core_hand
from grasp6d.geometry.queries import hand_distance
from grasp6d.objects.mesh import Object
from grasp6d.objects.sources import fixture_object
from grasp6d.observation import synthetic
from grasp6d.observation.observed import observe
from grasp6d.observation.segment import segment
from grasp6d.planning import PlanConfig
from grasp6d.planning.frame import observed_planner, plan_from_frame

BOX = (0.06, 0.08, 0.05)


@pytest.fixture(scope="module")
def box():
    return Object.from_trimesh(trimesh.creation.box(BOX), name="box")


def scene(obj, tilt_deg, index=0, sensor=None):
    """A frame of `obj` on the table, resting on its first stable pose (a box: its largest face)."""
    return synthetic.table_frame(
        obj, 3, index, sensor=sensor or synthetic.SensorModel.none(), tilt_deg=(tilt_deg, tilt_deg), pose=0
    )


@pytest.fixture(scope="module")
def model():
    from grasp6d.model.files import default_model_path, load_model  # cost: torch, only here

    return load_model(default_model_path())


def test_the_solid_of_a_box_seen_from_above_is_the_box(box):
    sf = scene(box, 0.0)
    obs = observe(sf.frame, segment(sf.frame))
    assert obs.obj.watertight and obs.obj.solid
    # the silhouette's pixel centres lose up to one pixel (about 1 mm at these distances) at the rim
    assert obs.obj.volume == pytest.approx(np.prod(BOX), rel=0.08)
    true_in_obs = np.linalg.inv(obs.object_in_camera) @ sf.object_in_camera
    assert np.linalg.norm(true_in_obs[:3, 3]) < 2e-3, "the solid's centre of mass is the box's"
    # the support plane lies under the box's lowest face, in the observation's frame
    lowest = (true_in_obs[:3, :3] @ box.vertices.T + true_in_obs[:3, 3:]).T[:, 2].min()
    assert -obs.plane[3] == pytest.approx(lowest, abs=1.5e-3)
    # the model's view of the solid is the box's own top-down image, up to the pixel grid
    cam = Camera()
    view = obs.model_view(cam)
    truth = render_depth(box, true_in_obs[:3, :3][None], camera=cam)[0]
    both = (view < cam.background) & (truth < cam.background)
    assert both.sum() > 0.9 * (truth < cam.background).sum()
    assert np.median(np.abs(view[both] - truth[both])) < 1e-3


def test_a_tilted_view_adds_the_shadow_behind_the_object(box):
    straight = observe(*(lambda sf: (sf.frame, segment(sf.frame)))(scene(box, 0.0)))
    sf = scene(box, 30.0)
    tilted = observe(sf.frame, segment(sf.frame))
    assert tilted.obj.watertight
    assert tilted.obj.volume > 1.2 * straight.obj.volume, "the occluded space behind the box counts"
    # the true box lies inside the solid: what of it is outside is the rim's pixel, a few percent
    T = np.linalg.inv(tilted.object_in_camera) @ sf.object_in_camera
    true_box = trimesh.creation.box(BOX, transform=T)
    outside = trimesh.boolean.difference([true_box, tilted.obj.mesh], engine="manifold")
    assert outside.volume < 0.05 * np.prod(BOX)


def fcl_distance(hand, obj, P) -> float:
    """The open hand's boxes against the solid's mesh, by FCL."""
    m = fcl.BVHModel()
    m.beginModel(len(obj.vertices), len(obj.faces))
    m.addSubModel(obj.vertices, obj.faces)
    m.endModel()
    ob = fcl.CollisionObject(m, fcl.Transform())
    best = np.inf
    for pose, half in zip(*hand.boxes(pose=P)[:2], strict=True):
        b = fcl.CollisionObject(fcl.Box(*(2 * half)), fcl.Transform(pose[:3, :3], pose[:3, 3]))
        best = min(best, fcl.distance(b, ob, fcl.DistanceRequest(), fcl.DistanceResult()))
    return best


def test_the_distance_to_the_observed_solid_matches_fcl(box):
    sf = scene(box, 25.0, sensor=synthetic.SensorModel())
    obs = observe(sf.frame, segment(sf.frame))
    hand = Hand.default()
    P = np.tile(np.eye(4), (6, 1, 1))
    for k, (x, z) in enumerate([(0.0, 0.2), (0.05, 0.18), (-0.06, 0.15), (0.1, 0.12), (0.0, 0.25), (0.08, 0.22)]):
        a = 0.4 * k
        P[k, :3, :3] = trimesh.transformations.rotation_matrix(np.pi + 0.2 * k, [np.cos(a), np.sin(a), 0])[:3, :3]
        P[k, :3, 3] = [x, 0.02 * k, z]
    d, _ = hand_distance(hand, obs.obj, P)
    clear = d > 1e-3  # FCL's distance is for shapes apart
    assert clear.sum() >= 3
    d, P = d[clear], P[clear]
    ref = np.array([fcl_distance(hand, obs.obj, p) for p in P])
    np.testing.assert_allclose(d, ref, atol=2e-4)


def test_the_barrier_is_the_nearer_of_solid_and_table_with_an_exact_gradient(box, model):
    sf = scene(box, 20.0)
    obs = observe(sf.frame, segment(sf.frame))
    pl = observed_planner(model, obs, PlanConfig())
    hand = pl.hand
    # beside the box and low, turned: the table is the nearer obstacle
    g = np.array([0.12, 0.03, pl.camera.distance + obs.plane[3] - 0.09, 0.3, 1.4, 0.2])
    d, grad = pl.distance(g)
    P = pl.pose_object(g)
    d_solid = hand_distance(hand, obs.obj, P[None])[0][0]
    d_plane = _core.plane_distance(core_hand(hand), P[None], (0.0, 0.0, 1.0), float(obs.plane[3]))["distance"][0]
    assert d == pytest.approx(min(d_solid, d_plane), abs=1e-6)
    assert d_plane < d_solid
    h = 1e-4
    fd = [(pl.distance(g + h * e)[0] - pl.distance(g - h * e)[0]) / (2 * h) for e in np.eye(6)]
    np.testing.assert_allclose(grad, fd, atol=3e-3)


def test_a_plan_from_a_frame_keeps_out_of_the_table_and_the_object(model):
    obj = fixture_object("bottle")
    sf = synthetic.table_frame(obj, 0, 0)
    fp = plan_from_frame(
        sf.frame.depth, sf.frame.intrinsics, model, camera_pose=sf.frame.camera_pose, starts=6, verify_k=2
    )
    T = fp.pose_camera
    np.testing.assert_allclose(T[:3, :3] @ T[:3, :3].T, np.eye(3), atol=1e-9)
    assert 0.0 <= fp.probability <= 1.0
    np.testing.assert_allclose(fp.pose_world, sf.frame.camera_pose @ T, atol=1e-12)
    # in the true scene: the open hand above the table and clear of the true bottle
    in_table = np.linalg.inv(sf.table_in_camera) @ T
    assert _core.plane_distance(core_hand(fp.planner.hand), in_table[None], (0.0, 0.0, 1.0), 0.0)["distance"][0] > 0
    in_object = np.linalg.inv(sf.object_in_camera) @ T
    assert hand_distance(fp.planner.hand, obj, in_object[None])[0][0] > -1e-3
    again = plan_from_frame(sf.frame.depth, sf.frame.intrinsics, model, starts=6, verify_k=2)
    np.testing.assert_array_equal(again.pose_camera, fp.pose_camera)


def test_the_observed_study_reports_every_row_and_no_observed_plan_enters_the_table(model):
    objects = [fixture_object("box"), fixture_object("cylinder")]
    res = evaluate_observed(model, objects, problems=2, random_starts=4, verify_k=2, verify_shakes=2, progress=False)
    assert res["problems"] >= 1
    for name in ROWS:
        assert 0.0 <= res[name]["robust_1"] <= 1.0 and 0.0 <= res[name]["robust_10"] <= res[name]["robust_1"]
    for name in ("mesh_table_bfgs", "mesh_table_verified", "observed_bfgs", "observed_verified"):
        assert res[name]["enters_table"] == 0.0, name
    assert res["verification"]["plans"] >= res["problems"]
    assert "observed verified" in observed_text(res)


def test_the_observed_study_refuses_no_verification(capsys):
    from grasp6d.cli import main

    args = ["evaluate", "planner", "--observed", "--objects", "fixtures:box", "--problems", "1", "--verify", "0"]
    assert main(args) == 2
    assert "--verify K >= 1" in capsys.readouterr().err
