"""The symmetric completion of the observed object (Bohg et al. 2011): from a tilted frame of a
symmetric object it is close to the true volume, much closer than the observed solid, a closed mesh
inside the solid with its convex parts set, in the solid's input coordinates; verified planning
simulates on it when asked, the planner's barrier can keep the hand out of it instead of the solid
(in the solid's frames), and a wrong estimate's name is refused before any work."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh

from grasp6d import _core
from grasp6d._internal.shipped import OBJECTS_DIR
from grasp6d.evaluation.observed_study import evaluate_observed, observed_text
from grasp6d.geometry.hand import core_hand
from grasp6d.geometry.queries import hand_distance
from grasp6d.objects.mesh import Object
from grasp6d.objects.sources import fixture_object
from grasp6d.observation import synthetic
from grasp6d.observation.completion import (
    column_mesh,
    estimate_object,
    symmetric_completion,
    without_pinches,
)
from grasp6d.observation.observed import MAX_PARTS, observe
from grasp6d.observation.segment import segment
from grasp6d.planning.frame import clear_starts, observed_planner, plan_from_frame
from grasp6d.poses import encode

#: The tilt that casts the longest shadow the synthetic study draws (degrees).
TILT = 30.0
SHAPES = {
    "box": lambda: trimesh.creation.box((0.06, 0.08, 0.05)),
    "cylinder": lambda: trimesh.creation.cylinder(0.03, 0.1, sections=64),
}


@pytest.fixture(scope="module", params=sorted(SHAPES))
def seen(request):
    """A tilted noisy frame of a symmetric object on the table, its observation and completion."""
    obj = Object.from_trimesh(SHAPES[request.param](), name=request.param)
    sf = synthetic.table_frame(obj, 3, 0, tilt_deg=(TILT, TILT), pose=0)
    obs = observe(sf.frame, segment(sf.frame))
    return obj, sf, obs, symmetric_completion(sf.frame, obs)


@pytest.fixture(scope="module")
def model():
    from grasp6d.model.files import default_model_path, load_model  # cost: torch, only here

    return load_model(default_model_path())


def in_observation(est: Object, obs) -> trimesh.Trimesh:
    """The estimate's mesh in the observation's object frame."""
    return trimesh.Trimesh(est.vertices - obs.obj.origin_in(est), est.faces)


def test_columns_make_a_closed_mesh_of_their_volume():
    """Two blocks of cells that touch at a corner lose one of the two cells there (an edge of four
    faces otherwise); the columns' mesh is closed and holds their volume."""
    cells = np.array([[1, 1, 0, 0], [1, 1, 0, 0], [0, 0, 1, 1], [0, 0, 1, 0]], bool)
    kept = without_pinches(cells)
    assert kept.sum() == cells.sum() - 1 and not kept[1, 1]
    _, vertices, faces = column_mesh(kept, np.full(cells.shape, 0.3), np.full(cells.shape, 0.1))
    cell = 0.01  # m: the grid's units as centimetres
    obj = Object.from_arrays(vertices * [cell, cell, 1.0], faces)
    assert obj.watertight and obj.solid
    assert obj.volume == pytest.approx(kept.sum() * cell**2 * 0.2)


def test_the_completion_of_a_symmetric_object_has_nearly_its_volume(seen):
    obj, _, obs, est = seen
    assert est.watertight and est.solid
    # the cells' grid and the sensor's noise: within a tenth, where the solid's shadow adds a quarter or more
    assert est.volume == pytest.approx(obj.volume, rel=0.1)
    assert abs(est.volume - obj.volume) < 0.3 * abs(obs.obj.volume - obj.volume)


def test_the_completion_lies_inside_the_solid_and_over_the_object(seen):
    obj, sf, obs, est = seen
    mesh = in_observation(est, obs)
    outside = trimesh.boolean.difference([mesh, obs.obj.mesh], engine="manifold")
    # what leaves the solid is the rim's half cell and the noise: 1 to 3 percent
    assert outside.volume < 0.04 * est.volume
    T = np.linalg.inv(obs.object_in_camera) @ sf.object_in_camera
    true = trimesh.Trimesh(obj.vertices, obj.faces).apply_transform(T)
    common = trimesh.boolean.intersection([mesh, true], engine="manifold").volume
    assert common / (est.volume + obj.volume - common) > 0.8, "intersection over union with the true object"


def test_the_completion_has_its_convex_parts(seen):
    est = seen[3]
    assert _core.sim_is_cached(est.shape)
    parts = _core.sim_convex_parts(est.shape)
    assert 1 < len(parts) <= MAX_PARTS
    lo, hi = est.bounds
    for p in parts:
        assert (p >= lo - 1e-9).all() and (p <= hi + 1e-9).all(), "the parts are in the estimate's own frame"


def test_the_solid_estimate_is_the_solid_and_a_wrong_name_is_refused(seen):
    _, sf, obs, _ = seen
    assert estimate_object(sf.frame, obs, "solid") is obs.obj
    np.testing.assert_array_equal(obs.obj.origin_in(obs.obj), np.zeros(3))
    with pytest.raises(ValueError, match="estimate must be one of"):
        estimate_object(sf.frame, obs, "mirror")
    with pytest.raises(ValueError, match="estimate must be one of"):
        plan_from_frame(sf.frame.depth, sf.frame.intrinsics, model=None, estimate="mirror")
    with pytest.raises(ValueError, match="estimate must be one of"):
        evaluate_observed(None, [], estimate="mirror")


def test_a_plan_from_a_frame_is_verified_on_the_completion(seen, model):
    _, sf, _, _ = seen
    fp = plan_from_frame(sf.frame.depth, sf.frame.intrinsics, model, starts=4, verify_k=2, estimate="symmetric")
    assert fp.verified is not None and len(fp.verified.labels) == len(fp.verified.tried)
    assert fp.to_dict()["estimate"] == "symmetric"


def test_a_barrier_on_the_completion_measures_it_in_its_own_frame_and_changes_nothing_else(seen, model):
    """The planner with the completion as its barrier: the same image and frames as the solid's
    planner, its distance the completion's (and the plane's) at the pose shifted into the
    completion's frame, with an exact gradient."""
    _, _, obs, est = seen
    pl, pc = observed_planner(model, obs), observed_planner(model, obs, barrier=est)
    assert pc.obj is obs.obj and pc.barrier_obj is est and pl.barrier_obj is obs.obj
    np.testing.assert_array_equal(pc.depth, pl.depth)
    np.testing.assert_array_equal(pc.object_in_camera, pl.object_in_camera)
    np.testing.assert_array_equal(pc.plane, pl.plane)
    shift = obs.obj.origin_in(est)
    assert np.linalg.norm(shift) > 1e-3, "the completion's centre of mass is not the solid's"
    hand = pc.hand
    poses = clear_starts(pl, 6, seed=1)
    G = encode(pl.object_in_camera @ poses)
    d_solid = [pl.distance(g)[0] for g in G]
    d = np.array([pc.distance(g)[0] for g in G])
    P = np.stack([pc.pose_object(g) for g in G])
    np.testing.assert_allclose(P, poses, atol=1e-9)  # poses stay in the solid's frame
    in_est = P.copy()
    in_est[:, :3, 3] += shift
    d_est = hand_distance(hand, est, in_est)[0]
    d_plane = _core.plane_distance(core_hand(hand), P, tuple(obs.plane[:3]), float(obs.plane[3]))["distance"]
    np.testing.assert_allclose(d, np.minimum(d_est, d_plane), atol=1e-6)
    assert not np.allclose(d, d_solid), "the barrier is not the solid's"
    g = G[int(np.argmax(d))]
    h = 1e-4
    fd = [(pc.distance(g + h * e)[0] - pc.distance(g - h * e)[0]) / (2 * h) for e in np.eye(6)]
    np.testing.assert_allclose(pc.distance(g)[1], fd, atol=3e-3)


def test_a_plan_from_a_frame_can_keep_out_of_the_completion(seen, model):
    _, sf, _, _ = seen
    fp = plan_from_frame(sf.frame.depth, sf.frame.intrinsics, model, starts=4, verify_k=2, barrier="symmetric")
    assert fp.planner.barrier_obj is not fp.observation.obj and fp.to_dict()["barrier"] == "symmetric"
    with pytest.raises(ValueError, match="estimate must be one of"):
        plan_from_frame(sf.frame.depth, sf.frame.intrinsics, model=None, barrier="mirror")


def test_the_observed_study_verifies_on_the_completion(model):
    res = evaluate_observed(
        model,
        [fixture_object("box")],
        problems=1,
        random_starts=2,
        verify_k=2,
        verify_shakes=2,
        progress=False,
        estimate="symmetric",
    )
    assert res["estimate"] == "symmetric" and res["verification"]["plans"] >= res["problems"] >= 1
    assert "verification on the estimate (symmetric)" in observed_text(res)
    for name in ("observed_bfgs_completion_barrier", "observed_verified_completion_barrier"):
        row = res[name]
        assert 0.0 <= row["robust_10"] <= row["robust_1"] <= 1.0 and len(row["robust_1_each"]) == res["problems"]
        assert 0.0 <= row["enters_table"] <= 1.0 and 0.0 <= row["enters_object"] <= 1.0
    assert "observed BFGS, completion" in observed_text(res)


def test_the_command_line_refuses_an_unknown_estimate_and_one_without_frames(capsys):
    """`evaluate planner --estimate` needs --observed, `plan --estimate` needs --frame."""
    from grasp6d.cli import main

    args = ["evaluate", "planner", "--objects", "fixtures:box", "--problems", "1", "--estimate", "symmetric"]
    assert main(args) == 2
    assert "--estimate is an option of --observed only" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["evaluate", "planner", "--observed", "--objects", "fixtures:box", "--estimate", "mirror"])
    assert "invalid choice: 'mirror'" in capsys.readouterr().err
    mesh = ["plan", "--object", str(OBJECTS_DIR / "box.ply"), "--out", "unused.json", "--estimate", "symmetric"]
    assert main(mesh) == 2
    assert "options of --frame only, not of --object: --estimate" in capsys.readouterr().err
