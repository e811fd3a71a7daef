"""The planner's objective: gradients against central finite differences (logit and barrier
parts separately), and the optimisation on an untrained network."""

import numpy as np
import pytest
import torch

import grasp6d
from grasp6d import Camera, render_depth
from grasp6d.model import MixinCNN, ModelConfig
from grasp6d.planning import PlanConfig, Planner
from grasp6d.poses import decode, encode, wrap


@pytest.fixture(scope="module")
def planner():
    torch.manual_seed(0)
    cam = Camera()
    model = MixinCNN(ModelConfig.from_camera(cam)).double()
    hand = grasp6d.Hand.default()
    obj = grasp6d.objects.fixture_object("bottle")
    R = grasp6d.random_rotations(1, seed=3)[0]
    depth = render_depth(obj, R[None], camera=cam)[0]
    return Planner(model, hand, obj, depth, cam, rotation=R)


def start_g(planner, seed=0):
    P = grasp6d.sample_qualified(planner.hand, planner.obj, 20, seed=seed)
    return [encode(planner.object_in_camera @ p) for p in P[::4]]


def central(f, g, eps):
    out = np.zeros(6)
    for i in range(6):
        e = np.zeros(6)
        e[i] = eps
        out[i] = (f(g + e) - f(g - e)) / (2 * eps)
    return out


def test_logit_gradient_matches_finite_differences(planner):
    for g in start_g(planner):
        _, grad = planner.logit(g)
        fd = central(lambda x: planner.logit(x, with_grad=False)[0], g, 1e-5)
        np.testing.assert_allclose(grad, fd, rtol=1e-4, atol=1e-6)


def test_distance_gradient_matches_finite_differences(planner):
    checked = 0
    for g in start_g(planner, seed=1):
        _, grad = planner.distance(g)
        fd = central(lambda x: planner.distance(x)[0], g, 2e-4)
        if np.linalg.norm(fd - grad) <= 1e-3 * np.linalg.norm(grad) + 2e-5:
            checked += 1
        else:  # a switch of the closest feature inside the stencil: the distance is not smooth there
            fd2 = central(lambda x: planner.distance(x)[0], g, 2e-5)
            assert np.linalg.norm(fd2 - grad) <= 5e-3 * np.linalg.norm(grad) + 2e-4, (g, fd, fd2, grad)
            checked += 1
    assert checked >= 4


def test_objective_combines_the_parts(planner):
    g = start_g(planner)[0]
    f, grad = planner.objective(g)
    (s,), (gs,) = planner.score_batch(g[None])
    d, gd = planner.distance(g)
    a, e = planner.config.alpha, planner.config.eps
    assert abs(-f - (s - a / (e + d))) < 1e-9
    np.testing.assert_allclose(-grad, gs + a / (e + d) ** 2 * gd, rtol=1e-9)
    assert abs(a / e - 200) < 1e-9  # the tuned penalty at distance 0 (the paper's: about 500)


@pytest.mark.parametrize("method", ["BFGS", "scipy-BFGS", "L-BFGS-B", "gradient"])
def test_optimisers_improve_the_objective(planner, method):
    planner.config = PlanConfig(method=method, max_iter=30)
    g = start_g(planner, seed=2)[0]
    f0 = -planner.objective(g)[0]
    r = planner.plan(g)
    assert r.objective >= f0 - 1e-9
    assert np.all((r.g[3:] >= 0) & (r.g[3:] < 2 * np.pi))
    np.testing.assert_allclose(r.pose_object, planner.pose_object(r.g), atol=1e-12)
    planner.config = PlanConfig()


def test_cached_first_layer_gives_the_network_logit(planner):
    for g in start_g(planner, seed=4):
        s_fast, grad_fast = planner.logit(g)
        s_full, grad_full = planner.logit(g, features=planner.features)
        assert abs(s_fast - s_full) < 1e-9
        np.testing.assert_allclose(grad_fast, grad_full, rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("activation", ["elu", "softplus"])
def test_the_cores_head_equals_the_torch_head_for_every_activation(planner, activation):
    torch.manual_seed(1)
    model = MixinCNN(ModelConfig.from_camera(planner.camera, activation=activation, dropout=0.2)).double()
    p = Planner(model, planner.hand, planner.obj, planner.depth[0, 0].numpy(), planner.camera)
    for g in start_g(p, seed=5):
        s, grad = p.logit(g)
        s_t, grad_t = p.logit(g, features=p.features)
        assert abs(s - s_t) < 1e-9
        np.testing.assert_allclose(grad, grad_t, rtol=1e-7, atol=1e-12)


def test_workspace_penalty_and_its_gradient(planner):
    g = start_g(planner)[0]
    assert planner.workspace(g)[0] == 0.0  # qualified starts are inside it
    far = g.copy()
    far[:3] += np.array([0.2, -0.1, 0.3])
    w, grad = planner.workspace(far)
    assert w > 0
    fd = central(lambda x: planner.workspace(x)[0], far, 1e-6)
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6)
    f, _ = planner.objective(far)
    s, d = planner.objective_score(far), planner.distance(far)[0]
    a, e = planner.config.alpha, planner.config.eps
    assert abs(-f - (s - a / (e + d) - w)) < 1e-9


def test_batched_objective_equals_the_single_one(planner):
    G = np.array([*start_g(planner, seed=6), start_g(planner)[0] + np.array([0.3, 0.1, -0.2, 0, 0, 0])])
    F, Gr, S, D = planner.objective_batch(G)
    for k, g in enumerate(G):
        f, grad = planner.objective(g)
        assert abs(F[k] - f) < 1e-6 * (1 + abs(f))
        np.testing.assert_allclose(Gr[k], grad, rtol=1e-6, atol=1e-9)
        assert abs(S[k] - planner.objective_score(g)) < 1e-9 and abs(D[k] - planner.distance(g)[0]) < 1e-7


def test_batched_bfgs_improves_every_start(planner):
    G = np.array(start_g(planner, seed=7))
    F0 = planner.objective_batch(G)[0]
    res = planner.plan_many(G)  # one batch
    assert len(res) == len(G)
    for r, f0, g in zip(res, F0, G, strict=True):
        assert r.objective >= -f0 - 1e-9 and r.iterations >= 1
        np.testing.assert_allclose(r.start, wrap(g), atol=1e-12)
        assert abs(r.objective + planner.objective(r.g)[0]) < 1e-6 * (1 + abs(r.objective))
        assert len(r.trajectory) == r.iterations + 1


def test_a_start_takes_the_same_steps_alone_as_in_a_batch(planner):
    planner.config = PlanConfig(max_iter=PlanConfig.batch_max_iter)
    G = np.array(start_g(planner, seed=8))
    batch, alone = planner.plan_many(G), [planner.plan(g) for g in G]
    planner.config = PlanConfig()
    for b, r in zip(batch, alone, strict=True):
        assert b.iterations == r.iterations and b.evaluations == r.evaluations
        np.testing.assert_array_equal(b.g, r.g)


def test_threads_do_not_change_plans(planner):
    G = np.array(start_g(planner, seed=9))
    runs = {}
    for threads in (1, None):
        planner.config = PlanConfig(threads=threads)
        runs[threads] = planner.plan_batch(G)
    planner.config = PlanConfig()
    for a, b in zip(runs[1], runs[None], strict=True):
        np.testing.assert_array_equal(a.g, b.g)
        assert a.objective == b.objective and a.evaluations == b.evaluations


def test_a_score_from_outside_enters_the_same_objective(planner):
    """The bench's whole-network planner hands its score to the core's objective: given the core
    head's own score, the objective is the same to the bit."""
    G = np.array(start_g(planner, seed=10))
    obj, settings = planner._objective, planner.settings()
    own = obj.evaluate(G, settings)
    given = obj.evaluate(G, settings, own.score, own.score_grad)
    for name in ("value", "grad", "score", "score_grad", "distance", "distance_grad", "workspace", "workspace_grad"):
        np.testing.assert_array_equal(getattr(own, name), getattr(given, name), err_msg=name)
    with pytest.raises(ValueError, match="together"):
        obj.evaluate(G, settings, own.score)


BFGS_FIELDS = (
    "max_iter",
    "gtol",
    "ftol",
    "max_step_translation",
    "max_step_rotation",
    "step_translation",
    "step_rotation",
)


def test_the_core_refuses_a_bad_head_and_bad_settings(planner):
    ok = np.zeros(3), np.zeros((3, 2)), np.zeros(2), np.ones(2)
    with pytest.raises(ValueError, match="w0"):
        grasp6d._core.PoseHead(np.zeros(3), np.zeros((2, 2)), np.zeros(2), np.ones(2), [])
    with pytest.raises(ValueError, match="one output"):
        grasp6d._core.PoseHead(*ok, [])
    with pytest.raises(ValueError, match="unknown layer"):
        grasp6d._core.PoseHead(*ok, [("tanh",), ("linear", np.zeros((1, 3)), np.zeros(1))])
    with pytest.raises(ValueError, match="finite"):
        grasp6d._core.PoseHead(*ok, [("linear", np.full((1, 3), np.nan), np.zeros(1))])
    g = np.array(start_g(planner)[:1])
    s = planner.settings()
    fields = {k: getattr(s, k) for k in ("alpha", "eps", "barrier", "workspace_weight", "log_prob")}
    fields |= {"margin_translation": s.margin_translation, "margin_rotation": s.margin_rotation}
    with pytest.raises(ValueError, match="settings"):
        grasp6d._core.PlanSettings(**(fields | {"eps": 0.0}))
    with pytest.raises(ValueError, match="shape"):
        planner._objective.evaluate(np.zeros((1, 5)), s)
    with pytest.raises(ValueError, match="BFGS settings"):
        grasp6d._core.BfgsSettings(
            **{k: getattr(planner.config.bfgs_settings(10), k) for k in BFGS_FIELDS} | {"max_step_translation": 0.0}
        )
    assert planner.run_bfgs(g, 3).g.shape == (1, 6)


def test_bad_starts_and_settings_are_refused(planner):
    with pytest.raises(ValueError, match="finite"):
        planner.plan_batch(np.full((2, 6), np.nan))
    with pytest.raises(ValueError, match="shape"):
        planner.plan_batch(np.zeros((2, 5)))
    for bad in ({"step_translation": 0.0}, {"workspace_weight": -1.0}, {"batch_max_iter": 0}, {"method": "Newton"}):
        with pytest.raises(ValueError):
            PlanConfig(**bad).validate()


def test_the_margin_score_is_the_mean_of_the_neighbours_and_its_gradient_is_exact(planner):
    import dataclasses

    cfg = dataclasses.replace(planner.config, score="x1", margin_translation=0.004, margin_rotation=0.05)
    pl = Planner(
        planner.model, planner.hand, planner.obj, planner.depth[0, 0].numpy(), planner.camera, planner.rotation, cfg
    )
    g = start_g(pl)[1]
    s, gs = pl.score_batch(g[None])
    step = np.diag([0.004] * 3 + [0.05] * 3)
    around = [pl.logit(g + o, with_grad=False)[0] for o in [np.zeros(6), *step, *-step]]
    assert s[0] == pytest.approx(np.mean(around), rel=1e-9)
    fd = central(lambda x: pl.score_batch(x[None])[0][0], g, 1e-6)
    np.testing.assert_allclose(gs[0], fd, rtol=1e-4, atol=1e-6)
    with pytest.raises(ValueError, match="margin"):
        dataclasses.replace(planner.config, margin_rotation=-1.0).validate()


@pytest.mark.parametrize("score", ["log_odds", "log_prob"])
def test_the_log_odds_and_log_probability_scores_are_the_networks_and_their_gradients_exact(planner, score):
    import dataclasses

    cfg = dataclasses.replace(planner.config, score=score)
    pl = Planner(
        planner.model, planner.hand, planner.obj, planner.depth[0, 0].numpy(), planner.camera, planner.rotation, cfg
    )
    for g in start_g(pl):
        s, gs = pl.score_batch(g[None])
        with torch.no_grad():  # the torch network's two logits for the same pose
            x = pl.model(pl.depth.double(), torch.from_numpy(encode(decode(wrap(g)), pl.encoding))[None])[0]
        log_odds = float(x[1] - x[0])
        want = log_odds if score == "log_odds" else float(torch.nn.functional.logsigmoid(x[1] - x[0]))
        assert s[0] == pytest.approx(want, rel=1e-9, abs=1e-12)
        fd = central(lambda y: pl.score_batch(y[None])[0][0], g, 1e-6)
        np.testing.assert_allclose(gs[0], fd, rtol=1e-4, atol=1e-7)
        assert pl.logit(g)[0] == pytest.approx(float(x[1]), rel=1e-9)  # logit() stays the network's x1
    with pytest.raises(ValueError, match="score"):
        dataclasses.replace(planner.config, score="x0").validate()


@pytest.mark.parametrize("encoding", ["6d", "quat"])
def test_a_6d_or_quaternion_network_is_planned_through_the_jacobian_of_its_features(planner, encoding):
    from grasp6d.poses import encode as encode_pose
    from grasp6d.poses import features_of_rpy

    # the features of g are its pose encoded, and their Jacobian is exact
    g = start_g(planner)[0]
    F, J = features_of_rpy(g[None], encoding)
    np.testing.assert_allclose(F[0], encode_pose(decode(g), encoding), atol=1e-12)
    for k in range(6):
        e = np.zeros(6)
        e[k] = 1e-6
        fd = (features_of_rpy((g + e)[None], encoding)[0][0] - features_of_rpy((g - e)[None], encoding)[0][0]) / 2e-6
        np.testing.assert_allclose(J[0, :, k], fd, atol=1e-8)
    torch.manual_seed(1)
    model = MixinCNN(ModelConfig.from_camera(planner.camera, encoding=encoding)).double()
    pl = Planner(model, planner.hand, planner.obj, planner.depth[0, 0].numpy(), planner.camera, planner.rotation)
    for g in start_g(pl):
        s, grad = pl.logit(g)
        fd = central(lambda x: pl.logit(x, with_grad=False)[0], g, 1e-6)  # a ReLU kink lies within 1e-5 of one start
        np.testing.assert_allclose(grad, fd, rtol=1e-4, atol=1e-6)
        s_torch, grad_torch = pl.logit(g, features=pl.features)  # the torch head on the same features
        assert s_torch == pytest.approx(s, rel=1e-9) and np.allclose(grad_torch, grad, rtol=1e-7, atol=1e-10)
    r = pl.plan(start_g(pl)[0])
    assert r.objective >= -pl.objective(start_g(pl)[0])[0] - 1e-9  # never worse than its start


def test_the_studys_intervals_are_wilsons():
    from scipy.stats import binomtest

    from grasp6d.evaluation.planner_study import wilson_interval

    for k, n in [(93, 100), (81, 100), (0, 60), (60, 60), (7, 13)]:
        ci = binomtest(k, n).proportion_ci(method="wilson")
        np.testing.assert_allclose(wilson_interval(k, n), [ci.low, ci.high], atol=1e-6)
    assert wilson_interval(0, 0) is None
    np.testing.assert_allclose(wilson_interval(93, 100), [0.8625, 0.9657], atol=1e-4)  # the textbook figures


def test_the_planner_refuses_what_would_silently_mislead_it(planner):
    model, hand, obj, cam = planner.model, planner.hand, planner.obj, planner.camera
    depth = planner.depth[0, 0].numpy()
    with pytest.raises(ValueError, match=r"another camera than the model's: distance 0\.8"):
        Planner(model, hand, obj, depth, Camera(distance=0.8))
    with pytest.raises(ValueError, match=r"\(128, 128\) image"):
        Planner(model, hand, obj, depth[:64], cam)
    holes = depth.copy()
    holes[3, :5] = np.nan
    with pytest.raises(ValueError, match="5 non-finite pixels"):
        Planner(model, hand, obj, holes, cam)
    with pytest.raises(TypeError, match=r"grasp6d\.Object"):
        Planner(model, hand, "bottle", depth, cam)
    g = start_g(planner)[0]
    with pytest.raises(ValueError, match="6 finite numbers"):
        planner.logit(np.stack([g, g]))  # one g, not a batch
    with pytest.raises(ValueError, match="6 finite numbers"):
        planner.distance(np.concatenate([g, g]))
    with pytest.raises(ValueError, match="shape"):
        planner.objective_batch(np.concatenate([g, g]))  # a flat 12 is not two poses
    scaled, skewed = decode(g), decode(g)
    scaled[:3, :3] *= 2
    skewed[3, 0] = 0.5
    for bad, match in ((scaled, "not a rotation"), (skewed, "bottom row")):
        with pytest.raises(ValueError, match=match):
            planner.plan(bad)
        with pytest.raises(ValueError, match=match):
            planner.plan_many(bad[None])
    with pytest.raises(ValueError, match="no results"):
        planner.best([])
    with pytest.raises(ValueError, match="threads"):
        PlanConfig(threads=-2).validate()
