"""The shipped pretrained model (fixtures/model_robotiq_3f): it loads without executing code, is the paper's
network, reproduces the figures its card states on the fixture data (objects it never saw), and
planning with it turns failed starts into robust grasps more often than not."""

import json
import subprocess
import sys

import numpy as np
import pytest
from conftest import FIXTURE_DATA

import grasp6d
from grasp6d import Camera
from grasp6d._internal.shipped import OBJECTS_DIR, model_dir
from grasp6d.geometry.hand import DEFAULT_HAND
from grasp6d.model import default_model_path, load_model


@pytest.fixture(scope="module")
def model():
    return load_model(default_model_path())


def test_it_is_the_papers_network_with_the_quaternion_encoding_and_loads_as_weights_only(model):
    from safetensors import safe_open

    with safe_open(str(default_model_path()), framework="pt") as f:  # plain tensors + JSON metadata
        assert set(json.loads(f.metadata()["config"])) >= {"conv_channels", "fc_hidden", "encoding", "camera"}
    # the paper's layers; the pose enters as (x, y, z) and the unit quaternion (w >= 0)
    assert model.feature_dim == 1800 and model.fc_input_dim == 1807
    assert model.config.encoding == "quat" and Camera.from_dict(model.config.camera) == Camera()
    assert default_model_path().stat().st_size < 6e6  # float16: a few MB


def test_it_reproduces_its_card_on_the_fixture_data(model):
    from grasp6d.evaluation.model_card import fixture_check

    stated = model.info["fixture_check"]
    card = (model_dir(DEFAULT_HAND) / "model.md").read_text()
    assert f"{100 * stated['accuracy']:.1f} %" in card and f"{stated['roc_auc']:.3f}" in card
    got = fixture_check(model, FIXTURE_DATA)
    assert got["config_hash"] == stated["config_hash"] and got["pairs"] == stated["pairs"]
    # the same float16 weights on the same pairs: equal up to float rounding across thread counts
    assert got["accuracy"] == pytest.approx(stated["accuracy"], abs=0.005)
    assert got["roc_auc"] == pytest.approx(stated["roc_auc"], abs=0.005)
    print(
        f"fixture data: accuracy {got['accuracy']:.3f} (card {stated['accuracy']:.3f}), AUC {got['roc_auc']:.3f}, {got['pairs']} pairs"
    )
    assert got["roc_auc"] > 0.6  # better than chance on objects it never saw


def test_planning_from_a_failed_start_raises_the_score_and_ends_clear(model):
    from grasp6d import render_depth
    from grasp6d.planning import Planner
    from grasp6d.poses import encode
    from grasp6d.simulation import robust_after_shakes

    hand, obj = grasp6d.Hand.default(), grasp6d.objects.fixture_object("cylinder")
    P = grasp6d.sample_qualified(hand, obj, 40, seed=3)
    labels = robust_after_shakes(hand, obj, P, seed=0)["label"]
    failed = [p for p, lab in zip(P, labels, strict=True) if lab == "failed"][:3]
    assert failed, labels
    camera = Camera.from_dict(model.config.camera)
    pl = Planner(model, hand, obj, render_depth(obj, np.eye(3)[None], camera=camera)[0], camera)
    for start in failed:
        r = pl.plan(encode(pl.object_in_camera @ start))
        assert r.score > r.start_score, (r.start_score, r.score)
        assert r.distance >= -1e-4, r.distance


def test_planned_grasps_are_robust_more_often_than_their_starts(model):
    from grasp6d import render_depth
    from grasp6d.evaluation.planner_study import make_problems
    from grasp6d.planning import Planner
    from grasp6d.poses import encode
    from grasp6d.simulation import robust_after_shakes

    hand = grasp6d.Hand.default()
    objects = [grasp6d.objects.fixture_object(n) for n in ("bottle", "box", "cylinder", "cone")]
    problems = make_problems(hand, objects, 12, seed=0, candidates=120)
    camera = Camera.from_dict(model.config.camera)
    starts, planned = 0, 0
    for pr in problems:
        obj = objects[pr.object_index]
        depth = render_depth(obj, pr.rotation[None], camera=camera)[0]
        pl = Planner(model, hand, obj, depth, camera, rotation=pr.rotation)
        r = pl.plan(encode(pl.object_in_camera @ pr.start))
        assert r.distance >= -1e-4  # the barrier keeps the plan clear of the object
        sim = robust_after_shakes(hand, obj, np.stack([pr.start, r.pose_object]), seed=0)["robust_all"]
        starts += int(sim[0])
        planned += int(sim[1])
    print(f"{len(problems)} problems: {starts} starts robust, {planned} planned grasps robust")
    assert planned > starts, (starts, planned)


def test_demo_plans_with_the_shipped_model(tmp_path):
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "grasp6d.cli",
            "demo",
            "--out",
            str(tmp_path),
            "--starts",
            "2",
            "--objects",
            str(OBJECTS_DIR / "box.ply"),
            "--json",
            str(tmp_path / "demo.json"),
            "--no-frame",  # the frame example: tests/test_plan_frame.py
        ],
        capture_output=True,
        text=True,
        timeout=600,
        check=False,
    )
    assert r.returncode == 0, r.stderr
    rows = json.loads((tmp_path / "demo.json").read_text())
    assert rows[0]["object"] == "box" and rows[0]["planned_label"] in ("robust", "loose", "failed", "invalid")
    assert (tmp_path / "box-plan.png").read_bytes()[:4] == b"\x89PNG"
    assert "planned_label" in r.stdout and "pictures written to" in r.stdout


def test_verified_planning_returns_a_plan_that_held_in_its_own_simulation(model, tmp_path):
    from grasp6d import render_depth
    from grasp6d.cli import main
    from grasp6d.planning import Planner, verify
    from grasp6d.planning.verify import DISTINCT_TRANSLATION, distinct_best
    from grasp6d.poses import encode
    from grasp6d.simulation import simulate

    hand, obj = grasp6d.Hand.default(), grasp6d.objects.fixture_object("cylinder")
    camera = Camera.from_dict(model.config.camera)
    pl = Planner(model, hand, obj, render_depth(obj, np.eye(3)[None], camera=camera)[0], camera)
    results = pl.plan_many(encode(pl.object_in_camera @ grasp6d.sample_qualified(hand, obj, 12, seed=5)))
    tried = distinct_best(results, 4)
    assert 1 <= len(tried) <= 4 and [r.score for r in tried] == sorted((r.score for r in tried), reverse=True)
    for i, a in enumerate(tried):  # distinct: no two palms within 1 cm with the same orientation
        for b in tried[:i]:
            same_rot = np.allclose(a.pose_object[:3, :3], b.pose_object[:3, :3], atol=0.05)
            assert not (np.linalg.norm(a.pose_object[:3, 3] - b.pose_object[:3, 3]) < DISTINCT_TRANSLATION and same_rot)
    v = verify(pl, results, k=4, seed=1)
    assert all(a is b for a, b in zip(v.tried, tried, strict=True)) and v.result is tried[v.chosen]
    if v.held:  # the chosen plan is the best predicted of those its simulation labelled robust
        assert v.chosen == v.labels.index("robust")
    else:
        assert "robust" not in v.labels
    # the verification's own shakes: simulating the chosen plan again with them gives its label
    sim = simulate(
        hand,
        obj,
        np.stack([r.pose_object for r in tried]),
        shakes=20,
        seed=grasp6d._internal.seeds.item_seed(1, "verify"),
    )
    assert sim.names == v.labels
    with pytest.raises(ValueError, match="k must be"):
        verify(pl, results, k=0)
    out = tmp_path / "plan.json"
    cmd = ["plan", "--object", str(grasp6d.objects.sources.fixture_object_paths()[0]), "--starts", "4"]
    assert main([*cmd, "--verify", "2", "--out", str(out)]) == 0
    d = json.loads(out.read_text())
    assert d["verified"]["tried"] <= 2 and len(d["verified"]["labels"]) == d["verified"]["tried"]
