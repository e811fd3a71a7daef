"""grasp6d.simulate: the physics labels (robust / loose / failed / invalid), the Python API around
the Rust simulation, determinism, replays and the decomposition cache. The physical-truth tests
of the core (coupling table, cylinder wrap, edge brush, knock-away, shake sweep, 500 grasps) are
in rust/core/src/sim/tests.rs; the ones here check the same behaviour through Python."""

import numpy as np
import pytest
import trimesh
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import grasp6d
from grasp6d import _core
from grasp6d.simulation import (
    FAILED,
    INVALID,
    LABEL_NAMES,
    LOOSE,
    ROBUST,
    decomposition_defaults,
    default_params,
    replay,
    simulate,
)
from grasp6d.viz.animation import save_gif, save_strip


@pytest.fixture(scope="module")
def cylinder():
    """A 5 cm diameter cylinder, 14 cm long, along its z."""
    return grasp6d.Object.from_trimesh(
        trimesh.creation.cylinder(radius=0.025, height=0.14, sections=32), name="cylinder"
    )


def wrap_pose(z=0.085):
    """Hand pose (object frame) with the cylinder across the fingers, z above the palm origin."""
    obj_in_hand = trimesh.transformations.rotation_matrix(np.pi / 2, [1, 0, 0])
    obj_in_hand[2, 3] = z
    return np.linalg.inv(obj_in_hand)


@pytest.fixture(scope="module")
def qualified(hand, box_object):
    return grasp6d.sample_qualified(hand, box_object, 12, seed=4)


def test_labels_and_names():
    assert LABEL_NAMES == ("failed", "robust", "loose", "invalid")
    assert (FAILED, ROBUST, LOOSE, INVALID) == (0, 1, 2, 3)


def test_cylinder_wrap_is_robust_with_every_finger_in_contact(hand, cylinder):
    r = simulate(hand, cylinder, wrap_pose(), shakes=10, seed=0)
    assert r.names == ["robust"] and r.shakes_survived[0] == 10
    touching = dict(zip(r.link_names, r.touching[0], strict=True))
    for f in ("finger_1", "finger_2", "thumb"):
        assert any(v for k, v in touching.items() if k.startswith(f)), f
    # a proximal blocked while closing, and the medial flexed after it (the finger wrapped)
    prox_blocked = ~np.isnan(r.blocked_at[0, :, 0])
    assert prox_blocked.any()
    assert (np.degrees(r.finger_angles[0, prox_blocked, 1]) > 10).any()
    assert np.linalg.norm(r.displacement[0]) < 0.01
    assert r.max_penetration[0] < 0.003


def test_result_arrays_have_their_shapes(hand, box_object, qualified):
    r = simulate(hand, box_object, qualified, shakes=2, seed=1)
    n, L = len(qualified), len(hand.link_names)
    assert len(r) == n
    assert r.labels.shape == (n,) and r.labels.dtype == np.int8
    assert set(np.unique(r.labels)) <= {0, 1, 2, 3}
    assert r.object_final.shape == (n, 4, 4) and r.touching.shape == (n, L)
    assert r.finger_angles.shape == (n, 3, 3) and r.blocked_at.shape == (n, 3, 3)
    assert r.cpu_seconds.shape == (n, 3) and (r.cpu_seconds >= 0).all()
    assert r.refinements.shape == (n,) and ((r.refinements >= 0) & (r.refinements <= 2)).all()
    assert (r.penetration_after_closing[r.labels != INVALID] <= 1e-3).all()
    assert ((r.shakes_survived >= 0) & (r.shakes_survived <= 2)).all()
    assert (r.shakes_survived[r.labels == ROBUST] == 2).all()
    assert (r.shakes_survived[r.labels == FAILED] == 0).all()
    assert sum(r.counts().values()) == n
    # what datasets store: numeric arrays only, the label under "label"
    a = r.arrays()
    assert "label" in a and "labels" not in a
    assert all(v.dtype.kind in "biuf" and len(v) == n for v in a.values())
    # closing holds an object still or knocks it away; invalid ones say why
    for i in range(n):
        assert (r.labels[i] == INVALID) == bool(r.invalid_reason[i])
        assert np.isfinite(r.object_final[i]).all()


def test_core_objects_are_accepted_and_results_do_not_depend_on_threads(hand, box_object, qualified):
    a = simulate(hand, box_object, qualified, shakes=3, seed=5, threads=1)
    b = simulate(hand.core, box_object.shape, qualified, shakes=3, seed=5, threads=2)
    np.testing.assert_array_equal(a.labels, b.labels)
    np.testing.assert_array_equal(a.shakes_survived, b.shakes_survived)
    assert a.object_final.tobytes() == b.object_final.tobytes()  # bit-identical
    assert a.finger_angles.tobytes() == b.finger_angles.tobytes()


def test_replay_reproduces_the_batch_and_draws(hand, box_object, qualified, tmp_path):
    r = simulate(hand, box_object, qualified, shakes=2, seed=9)
    i = int(np.argmax(r.steps))
    rep = replay(hand, box_object, qualified[i], shakes=2, seed=9, index=i, record_every=8)
    assert rep.outcome.labels[0] == r.labels[i]
    assert rep.outcome.object_final.tobytes() == r.object_final[i : i + 1].tobytes()
    T, L = len(rep), len(hand.link_names)
    assert rep.links.shape == (T, L, 4, 4) and rep.object.shape == (T, 4, 4)
    assert np.allclose(rep.links[0, 0], qualified[i], atol=1e-5)  # palm at the grasp pose
    assert np.allclose(rep.object[0], np.eye(4), atol=1e-5)  # object at its origin
    assert np.all(np.diff(rep.times) > 0) and rep.times[-1] == pytest.approx(r.sim_time[i], abs=1e-4)
    gif = save_gif(rep, hand, box_object, tmp_path / "g.gif", frames=4)
    png = save_strip(rep, hand, box_object, tmp_path / "s.png", frames=4)
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames == 4
    with Image.open(png) as im:
        assert im.size[0] > 100


def test_decomposition_is_cached_and_saved(hand, tmp_path):
    torus = grasp6d.Object.from_trimesh(trimesh.creation.torus(0.04, 0.015, major_sections=32, minor_sections=16))
    assert not _core.sim_is_cached(torus.shape)
    parts = _core.sim_convex_parts(torus.shape)
    assert len(parts) > 1 and all(p.shape[1] == 3 for p in parts)
    assert _core.sim_is_cached(torus.shape)
    pose = wrap_pose(0.09)
    a = simulate(hand, torus, pose, shakes=1, seed=0, cache_dir=tmp_path)
    saved = list(tmp_path.glob("convex-*.npz"))
    assert len(saved) == 1
    # a fresh object of the same mesh reads the saved parts: same shapes, same outcome
    again = grasp6d.Object.from_arrays(torus.vertices, torus.faces)
    assert not _core.sim_is_cached(again.shape)
    b = simulate(hand, again, pose, shakes=1, seed=0, cache_dir=tmp_path)
    assert _core.sim_is_cached(again.shape)
    assert a.object_final.tobytes() == b.object_final.tobytes()
    assert set(decomposition_defaults()) == {"resolution", "concavity", "max_hulls", "convex_tolerance"}


def test_parameters(hand, cylinder):
    d = default_params()
    assert d["dt"] == pytest.approx(1 / 120) and d["grip_force"] == 30.0 and d["friction"] == 1.0 and d["shakes"] == 10
    assert d["simplified_friction"] is False and d["contact_stiffness"] == 2e6
    assert d["block_torque_fraction"] == pytest.approx(0.02) and d["block_window"] == pytest.approx(1 / 60)
    assert d["penetration_tolerance"] == pytest.approx(1e-3) and d["max_refinements"] == 2
    r = simulate(hand, cylinder, wrap_pose(), shakes=0, grip_force=60.0, object_density=800.0)
    assert r.names == ["robust"] and r.shakes_survived[0] == 0
    assert r.params["grip_force"] == 60.0
    assert 0 <= r.penetration_after_closing[0] <= 1e-3
    # a finer step with rapier's simplified friction and softer contacts still runs and wraps
    r = simulate(
        hand,
        cylinder,
        wrap_pose(),
        shakes=2,
        dt=1 / 240,
        solver_iterations=4,
        contact_stiffness=2e5,
        simplified_friction=True,
    )
    assert r.names == ["robust"] and r.params["simplified_friction"] is True


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"grip_force": 100.0}, "grip_force"),
        ({"dt": 0.0}, "dt"),
        ({"no_such_knob": 1.0}, "unknown simulation parameter"),
        ({"shake_amplitude": float("nan")}, "shake_amplitude"),
        ({"friction": True}, "friction"),
        ({"simplified_friction": 1}, "True or False"),
        ({"solver_iterations": 100}, "once refined"),
        ({"max_refinements": 9}, "max_refinements"),
        ({"friction": 1e30}, r"friction = 1e30: must be in \(0, 10\]"),
        ({"object_density": 0.5}, r"object_density = 0.5: must be in \(1, 3e4\] kg/m\^3"),
        ({"block_torque_fraction": 0.0}, r"block_torque_fraction = 0: must be in \(0, 1\]"),
        ({"closing_speed": 100.0}, r"closing_time = 1.25: must be at least the free-closing time .* = 2.55 s"),
        ({"contact_stiffness": 1e12}, r"contact_stiffness = 1e12: must be in \[1000, 1e9\] N/m"),
    ],
)
def test_bad_parameters_are_refused(hand, cylinder, kwargs, match):
    with pytest.raises(ValueError, match=match):
        simulate(hand, cylinder, wrap_pose(), **kwargs)


def test_bad_inputs_are_refused(hand, cylinder):
    with pytest.raises(ValueError, match="shape"):
        simulate(hand, cylinder, np.eye(3))
    bad = wrap_pose()
    bad[0, 3] = np.nan
    with pytest.raises(ValueError, match="non-finite"):
        simulate(hand, cylinder, bad)
    with pytest.raises(ValueError, match="rotation"):
        simulate(hand, cylinder, np.diag([2.0, 1.0, 1.0, 1.0]))
    with pytest.raises(ValueError, match="shakes"):
        simulate(hand, cylinder, wrap_pose(), shakes=-1)
    with pytest.raises(TypeError):
        simulate("hand", cylinder, wrap_pose())
    with pytest.raises(TypeError):
        simulate(hand, "object", wrap_pose())
    assert len(simulate(hand, cylinder, np.zeros((0, 4, 4)))) == 0


def test_open_hand_intersecting_the_object_is_invalid(hand, cylinder):
    r = simulate(hand, cylinder, np.eye(4))
    assert r.names == ["invalid"] and "intersects" in r.invalid_reason[0]


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(
    st.floats(-0.04, 0.04), st.floats(-0.04, 0.04), st.floats(0.06, 0.2), st.floats(0, 2 * np.pi), st.floats(0, np.pi)
)
def test_arbitrary_placements_never_blow_up(hand, cylinder, x, y, z, yaw, tilt):
    obj_in_hand = trimesh.transformations.euler_matrix(tilt, 0, yaw)
    obj_in_hand[:3, 3] = (x, y, z)
    r = simulate(hand, cylinder, np.linalg.inv(obj_in_hand), shakes=1, seed=1)
    assert np.isfinite(r.object_final).all()
    if r.labels[0] == INVALID:
        assert r.invalid_reason[0]
    else:
        assert r.max_penetration[0] <= default_params()["max_penetration"]
