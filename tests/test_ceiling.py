"""The label ceiling: its perturbations stay within their bounds, its figures are what they say on
hand-made labels, and the command runs end to end on the fixture data."""

import json

import numpy as np
import pytest
from conftest import FIXTURE_DATA

from grasp6d.evaluation.ceiling import ceiling_figures, majority_figures
from grasp6d.labels import FAILED, LOOSE, ROBUST
from grasp6d.simulation import perturbed


def test_perturbations_stay_within_their_bounds():
    rng = np.random.default_rng(0)
    P = np.tile(np.eye(4), (2000, 1, 1))
    P[:, :3, 3] = rng.normal(size=(2000, 3))
    Q = perturbed(P, rng, 5e-4, 0.5)
    moved = np.linalg.norm(Q[:, :3, 3] - P[:, :3, 3], axis=1)
    turned = np.degrees(
        np.arccos(
            np.clip((np.trace(np.transpose(P[:, :3, :3], (0, 2, 1)) @ Q[:, :3, :3], axis1=1, axis2=2) - 1) / 2, -1, 1)
        )
    )
    assert moved.max() <= 5e-4 + 1e-12 and moved.mean() > 3e-4  # uniform in the ball: mean 3/4 of the radius
    assert turned.max() <= 0.5 + 1e-6 and turned.mean() > 0.2
    assert np.allclose(Q[:, :3, :3] @ np.transpose(Q[:, :3, :3], (0, 2, 1)), np.eye(3), atol=1e-9)


def test_figures_of_hand_made_labels():
    stored = np.array([ROBUST, ROBUST, FAILED, FAILED, LOOSE])
    again = np.array(
        [
            [ROBUST, ROBUST, ROBUST, ROBUST],  # steady
            [FAILED, FAILED, FAILED, ROBUST],  # the single run was the odd one: the oracle says not robust
            [FAILED, FAILED, FAILED, FAILED],
            [ROBUST, FAILED, ROBUST, FAILED],  # a tie: the oracle agrees with the single run
            [LOOSE, LOOSE, LOOSE, LOOSE],
        ]
    )
    f = ceiling_figures(stored, again, 1.0)
    assert f["flip_rate"] == pytest.approx(5 / 20)
    assert f["robust_flip_rate"] == pytest.approx(5 / 20)
    assert f["marginal_fraction"] == pytest.approx(2 / 5)
    assert f["oracle_accuracy"] == pytest.approx(4 / 5)
    assert f["oracle_accuracy_robust_or_failed"] == pytest.approx(3 / 4)
    assert f["oracle_balanced"] == pytest.approx((1 / 2 + 1) / 2)
    assert f["robust_fraction_stored"] == pytest.approx(2 / 5)


def test_majority_figures_of_hand_made_predictions():
    p = np.array([0.9, 0.8, 0.1, 0.2, 0.7])  # predicted robust: the first two and the last
    stored = np.array([True, False, False, True, True])
    soft = np.array([1.0, 0.75, 0.0, 0.5, 0.25])  # the fourth ties: left out of the majority's figures
    f = majority_figures(p, stored, soft)
    assert f["roc_auc_single_run"] == pytest.approx(4 / 6) and f["roc_auc_majority"] == pytest.approx(1.0)
    assert f["accuracy_single_run"] == pytest.approx(3 / 5)
    assert f["ties"] == 1
    assert f["accuracy_majority"] == pytest.approx(3 / 4)  # right on 1, 2, 3; wrong on the fifth
    assert f["agreement_fresh_simulation"] == pytest.approx((1 + 0.75 + 1 + 0.5 + 0.25) / 5)
    assert f["oracle_single_run"] == pytest.approx(2 / 4)  # the majority disagrees with grasps 2 and 5
    assert f["robust_fraction_majority"] == pytest.approx(2 / 4)
    assert f["marginal_fraction"] == pytest.approx(3 / 5)


def test_the_command_scores_a_model_against_majority_labels(tmp_path):
    from grasp6d._internal.shipped import model_dir
    from grasp6d.cli import main

    out = tmp_path / "m.json"
    args = [
        "evaluate",
        "ceiling",
        "--data",
        str(FIXTURE_DATA),
        "--model",
        str(model_dir("robotiq_3f")),
        "--grasps",
        "8",
    ]
    assert main([*args, "--repeats", "2", "--json", str(out), "--no-progress"]) == 0
    d = json.loads(out.read_text())
    assert d["mode"].startswith("all objects unseen")  # the fixture data is not the model's training data
    unseen = d["parts"]["unseen"]
    assert unseen["n"] == 8 and d["parts"]["train"] == {"n": 0} and d["parts"]["unseen, all grasps"]["n"] == 8
    assert 0 <= unseen["accuracy_majority"] <= 1 and 0 <= unseen["agreement_fresh_simulation"] <= 1


def test_the_command_runs_on_the_fixture_data(tmp_path):
    from grasp6d.cli import main

    out = tmp_path / "c.json"
    assert (
        main(
            [
                "evaluate",
                "ceiling",
                "--data",
                str(FIXTURE_DATA),
                "--grasps",
                "6",
                "--repeats",
                "2",
                "--json",
                str(out),
                "--no-progress",
            ]
        )
        == 0
    )
    d = json.loads(out.read_text())
    assert d["grasps"] == 6 and np.array(d["repeats_labels"]).shape == (6, 2)
    assert 0 <= d["flip_rate"] <= 1 and 0 <= d["oracle_accuracy"] <= 1
    assert main(["evaluate", "ceiling", "--data", str(FIXTURE_DATA), "--grasps", "0"]) == 2
