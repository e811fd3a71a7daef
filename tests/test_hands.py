"""Any hand: the shipped three, a user's hand the project never saw (URDF + actuation file, no code
change), what datasets and models record of their hand, and the refusals when hands differ."""

import json
from pathlib import Path

import numpy as np
import pytest
from conftest import refined_step

import grasp6d
import grasp6d.cli
import grasp6d.cli.hands
import grasp6d.planning
from grasp6d.dataset import DatasetFolder
from grasp6d.dataset.generate import GenerateConfig
from grasp6d.geometry.hand import finger_commands

#: A parallel jaw on two prismatic joints (pads 1 x 2 x 5 cm, 6 cm off the axis, sliding 5 cm in),
#: the files the Rust tests use too.
ROOT = Path(__file__).resolve().parent.parent
JAW_DIR = ROOT / "tests" / "hands"
JAW_URDF = (JAW_DIR / "my_jaw.urdf").read_text()
JAW_ACTUATION = json.loads((JAW_DIR / "my_jaw.hand.json").read_text())


@pytest.fixture
def jaw_files(tmp_path):
    urdf = tmp_path / "my_jaw.urdf"
    urdf.write_text(JAW_URDF)
    (tmp_path / "my_jaw.hand.json").write_text(json.dumps(JAW_ACTUATION))
    return urdf


def test_five_hands_ship_and_are_listed(capsys):
    names = grasp6d.Hand.names()
    assert names == ["robotiq_3f", "robotiq_2f85", "barrett_bh8_282", "franka_hand", "allegro_right_hand"]
    for n in names:
        h = grasp6d.Hand.shipped(n)
        assert h.name == n and h.same_as(grasp6d.Hand.resolve(n))
    assert grasp6d.Hand.resolve(None).is_default and not grasp6d.Hand.shipped("robotiq_2f85").is_default
    assert grasp6d.cli.main(["hands"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 6 and all(any(line.startswith(n) for line in out) for n in names)


def test_a_hand_record_round_trips_and_its_digest_is_checked():
    h = grasp6d.Hand.shipped("barrett_bh8_282")
    rec = h.record()
    assert grasp6d.Hand.from_record(rec).same_as(h) and grasp6d.Hand.from_record(None).is_default
    with pytest.raises(ValueError, match="digest"):
        grasp6d.Hand.from_record({**rec, "sha256": "0" * 64})


def test_bad_hand_arguments_get_clear_errors(jaw_files, tmp_path):
    with pytest.raises(ValueError, match="unknown hand 'nope'"):
        grasp6d.Hand.resolve("nope")
    with pytest.raises(ValueError, match="actuation file goes with a URDF"):
        grasp6d.Hand.resolve(None, tmp_path / "x.json")
    with pytest.raises(ValueError, match="one command or 2"):
        finger_commands([1.0, 2.0, 3.0], 2)
    bad = dict(JAW_ACTUATION, fingers=[{"name": "left", "type": "jaw", "joints": ["elbow"]}])
    (tmp_path / "bad.json").write_text(json.dumps(bad))
    with pytest.raises(ValueError, match='no joint named "elbow"'):
        grasp6d.Hand.load(jaw_files, tmp_path / "bad.json")
    assert grasp6d.cli.main(["hands", "--hand", str(jaw_files), "--actuation", str(tmp_path / "bad.json")]) == 2


def test_a_hand_never_seen_gives_labels_with_no_code_change(jaw_files, tmp_path):
    """The user's jaw through `grasp6d generate --hand`: qualified grasps, physics labels, a
    dataset that records the hand, and a configuration hash of its own."""
    hand = grasp6d.Hand.resolve(str(jaw_files))
    assert hand.name == "my_jaw" and hand.num_fingers == 2
    out = tmp_path / "ds"
    args = ["--objects", "procedural:2:5", "--out", str(out), "--grasps-per-object", "16", "--images-per-object", "2"]
    assert grasp6d.cli.main(["generate", *args, "--hand", str(jaw_files), "--no-progress"]) == 0
    d = DatasetFolder(out)
    assert d.hand().same_as(hand) and d.manifest["config"]["hand"]["name"] == "my_jaw"
    labels = np.concatenate([d.labels(i) for i in range(len(d))])
    assert len(labels) == 32 and set(np.unique(labels)) <= {0, 1, 2, 3}
    angles = d.array(0, "grasps/finger_angles")
    assert angles.shape == (16, 2, 1) and np.all((angles >= -1e-3) & (angles <= 0.051)), (
        "slides within their limits (m)"
    )
    jaw_cfg = GenerateConfig(objects="procedural:2:5", hand=hand.record())
    assert jaw_cfg.hash() != GenerateConfig(objects="procedural:2:5").hash()
    # the paper's hand named explicitly is the default: the hash of every existing dataset stays
    explicit = GenerateConfig(objects="procedural:2:5", hand=grasp6d.Hand.default().record())
    assert explicit.hand is None and explicit.hash() == GenerateConfig(objects="procedural:2:5").hash()


def test_a_model_refuses_another_hands_planning():
    from grasp6d.model import load_model
    from grasp6d.model.files import default_model_path

    model = load_model(default_model_path())
    assert model.config.the_hand().is_default
    other = grasp6d.Hand.shipped("robotiq_2f85")
    with pytest.raises(ValueError, match=r"robotiq_3f.*robotiq_2f85"):
        model.config.check_hand(other, "planning")
    obj = grasp6d.objects.fixture_object("cylinder")
    depth = np.zeros((model.config.image_height, model.config.image_width), np.float32)
    with pytest.raises(ValueError, match="hand 'robotiq_2f85'"):
        grasp6d.planning.Planner(model, other, obj, depth, grasp6d.Camera())


def test_cylinder_and_sphere_links_are_measured_drawn_and_simulated(box_object):
    """A jaw whose pads are a cylinder and a sphere: the distance to a box is the analytic one,
    the picture has them round, and the physics labels its grasps."""
    urdf = JAW_URDF.replace(
        '<geometry><box size="0.01 0.02 0.05"/></geometry>',
        '<geometry><cylinder radius="0.008" length="0.05"/></geometry>',
        1,
    ).replace('<geometry><box size="0.01 0.02 0.05"/></geometry>', '<geometry><sphere radius="0.012"/></geometry>', 1)
    hand = grasp6d.Hand(grasp6d._core.Hand.from_text(urdf, json.dumps(JAW_ACTUATION)))
    assert [k for k, _, _ in hand.core.shape_kinds] == ["box", "cylinder", "sphere"]
    # the box object is 6 x 4 x 8 cm; the hand turned upside down 20 cm above its top face, the
    # cylinder pad (6 cm off the hand's axis, from 0.5 to 5.5 cm above the palm frame) over its
    # centre: its end is nearest, 20 - 5.5 = 14.5 cm away
    pose = np.eye(4)
    pose[:3, :3] = np.diag([1.0, -1.0, -1.0])
    pose[:3, 3] = [0.06, 0.0, 0.04 + 0.20]
    d, g = grasp6d.hand_distance(hand, box_object, pose[None])
    assert abs(d[0] - 0.145) < 2e-4 and np.allclose(g[0, :3], [0, 0, 1], atol=1e-3), (d, g)
    assert hand.mesh(command=128).is_volume
    poses = grasp6d.sample_qualified(hand, box_object, 12, seed=3)
    res = grasp6d.simulate(hand, box_object, poses, seed=3)
    assert len(res) == 12 and res.finger_angles.shape == (12, 2, 1)


@pytest.mark.parametrize("name", ["robotiq_2f85", "barrett_bh8_282", "franka_hand", "allegro_right_hand"])
def test_each_shipped_hand_has_its_model(name):
    from grasp6d.model import load_model
    from grasp6d.model.files import default_model_path

    path = default_model_path(name)
    model = load_model(path)
    assert model.config.the_hand().same_as(grasp6d.Hand.shipped(name))
    assert path.stat().st_size < 10e6 and (path.parent / "model.md").is_file()


def _edited(name: str, **changes) -> tuple[str, str]:
    """A shipped hand's URDF and actuation texts, the actuation file's top-level keys (and nested
    ones, `palm__approach=`) replaced."""
    core = grasp6d.Hand.shipped(name).core
    act = json.loads(core.actuation_text)
    for key, value in changes.items():
        *parents, last = key.split("__")
        node = act
        for p in parents:
            node = node[int(p)] if isinstance(node, list) else node[p]
        node[int(last) if isinstance(node, list) else last] = value
    return core.urdf_text, json.dumps(act)


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"command_max": 1e308}, "command_max = 1e308: must be in (0, 1e4]"),
        ({"palm__approach": [1e308, 0, 1]}, "palm.approach = [1e308, 0, 1]: must be a unit vector"),
        ({"block_torque_fraction": 0.0}, "block_torque_fraction = 0: must be in (0, 1]"),
        ({"contact__friction": 1e308}, "contact.friction = 1e308: must be in (0, 10]"),
        ({"grip_force_n__max": 1e5}, "grip_force_n.max = 1e5: must be in (0, 1e4] N"),
        ({"command_max": 2550.0}, "the free-closing time: must be in [0.01, 5] s"),
    ],
)
def test_values_outside_their_physical_bounds_are_refused_with_the_bound(changes, message):
    with pytest.raises(ValueError) as e:
        grasp6d._core.Hand.from_text(*_edited("robotiq_2f85", **changes))
    assert message in str(e.value)


def test_a_wrong_pad_a_flipped_axis_and_a_reversed_approach_are_refused_by_finger():
    urdf, act = _edited("robotiq_2f85", fingers__1__pad={"face": "-y"})
    with pytest.raises(ValueError, match=r"finger right: the pad's normal points away from the grasp \(cos = -1.00"):
        grasp6d._core.Hand.from_text(urdf, act)
    urdf, act = _edited("robotiq_2f85")
    flipped = urdf.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 0 -1"/>', 1)
    with pytest.raises(ValueError, match="finger left: closing moves its pad away from the grasp"):
        grasp6d._core.Hand.from_text(flipped, act)
    with pytest.raises(ValueError, match="finger left: its pad lies behind the palm along the approach"):
        grasp6d._core.Hand.from_text(*_edited("robotiq_2f85", palm__approach=[0, 0, -1]))
    # a pad named as the default face is the default pad: the same hand, the same levers
    named = grasp6d._core.Hand.from_text(*_edited("robotiq_2f85", fingers__0__pad={"box": 0, "face": "+y"}))
    assert named.plausibility() == grasp6d.Hand.shipped("robotiq_2f85").core.plausibility()


def test_the_plausibility_report_of_each_shipped_hand(capsys):
    """`grasp6d hands --hand NAME`: free close, open span, levers and pad forces, and test grasps
    of a box that fits the open hand, which hold (no warning)."""
    want = {
        "robotiq_3f": (1.0, 175.3),
        "robotiq_2f85": (0.567, 85.0),
        "barrett_bh8_282": (1.0, 262.3),
        "franka_hand": (0.797, 80.0),
    }
    for name, (close_s, span_mm) in want.items():
        assert grasp6d.cli.main(["hands", "--hand", name]) == 0
        out = capsys.readouterr().out
        assert f"free close: {close_s:.3g} s" in out and f"open span: {span_mm:.1f} mm" in out, out
        assert "test grasps of a" in out and "warning" not in out, out
    # the Allegro's thumb opposes by turning its pad across its normal (joint_12.0, joint_13.0), and
    # a box at its grasp centre, far in front of the palm, is reached by the fingertips alone: the
    # report says so (its power grasp of a ball is tests/test_real_hands.py)
    assert grasp6d.cli.main(["hands", "--hand", "allegro_right_hand"]) == 0
    out = capsys.readouterr().out
    assert "free close: 1 s" in out and "open span: 297.3 mm" in out, out
    assert "finger thumb: joint joint_12.0 presses its pad" in out, out
    report = grasp6d.cli.hands.plausibility(grasp6d.Hand.shipped("robotiq_2f85"), test_grasps=False)
    lever = report["fingers"][0]["joints"][0]
    assert lever["lever_m"] == pytest.approx(0.0751, abs=5e-4) and lever["limit"] == pytest.approx(
        60 * lever["lever_m"]
    )
    assert all(60.0 <= j["pad_force_n"] <= 120.0 for f in report["fingers"] for j in f["joints"])


def test_the_report_warns_when_the_test_grasps_fail(jaw_files, tmp_path):
    slippery = dict(JAW_ACTUATION, contact=dict(JAW_ACTUATION["contact"], friction=0.001))
    (tmp_path / "slippery.json").write_text(json.dumps(slippery))
    hand = grasp6d.Hand.load(jaw_files, tmp_path / "slippery.json")
    report = grasp6d.cli.hands.plausibility(hand)
    assert "robust" not in report["test_grasps"], report["test_grasps"]
    assert any("mostly not robust" in w for w in report["warnings"]), report["warnings"]
    assert grasp6d.cli.hands.plausibility(grasp6d.Hand.load(jaw_files))["warnings"] == []


def test_the_report_names_the_step_that_keeps_light_links_from_blowing_up():
    """Jaws of half a gram under a 100 N grip blow up the test grasps at the default step but not
    at 1/240 s x 4: the report says to write that, and once written, that the hand needs it."""
    light = '<mass value="0.0005"/><inertia ixx="1.2e-7" iyy="1.1e-7" izz="2e-8"/>'
    urdf = JAW_URDF.replace('<mass value="0.05"/><inertia ixx="1.2e-5" iyy="1.1e-5" izz="2e-6"/>', light)
    assert urdf.count(light) == 2
    act = dict(JAW_ACTUATION, grip_force_n={"default": 100.0, "min": 5.0, "max": 100.0})
    report = grasp6d.cli.hands.plausibility(grasp6d.Hand(grasp6d._core.Hand.from_text(urdf, json.dumps(act))))
    assert "invalid" in report["test_grasps"], report["test_grasps"]
    advice = [w for w in report["warnings"] if "they do not blow up" in w]
    section = '"simulation": {"dt": 0.00416666667, "solver_iterations": 4}'
    assert len(advice) == 1 and section in advice[0], report["warnings"]
    stated = dict(act, **json.loads("{" + section + "}"))
    hand = grasp6d.Hand(grasp6d._core.Hand.from_text(urdf, json.dumps(stated)))
    assert grasp6d.simulation.default_params(hand)["dt"] == pytest.approx(1 / 240)
    report = grasp6d.cli.hands.plausibility(hand)
    assert "invalid" not in report["test_grasps"], report
    assert not any("blow up" in w for w in report["warnings"]), report["warnings"]
    assert report["simulation_notes"] == [
        'the hand\'s step 1/240 s x 4 ("simulation": {"dt": 0.004166667, "solver_iterations": 4}); '
        "at the default 1/120 s x 3 the test grasps blow up: the hand needs its step"
    ]


def test_a_hands_stated_step_is_its_default_below_the_users_and_the_manifest_records_it(jaw_files):
    """The actuation file's `simulation` replaces the global defaults it names, an explicit
    parameter replaces it, and a dataset's configuration holds the values used."""
    stated = dict(JAW_ACTUATION, simulation={"dt": 1 / 240, "solver_iterations": 6})
    hand = grasp6d.Hand(grasp6d._core.Hand.from_text(JAW_URDF, json.dumps(stated)))
    plain = grasp6d.simulation.default_params(grasp6d.Hand.load(jaw_files))
    ours = grasp6d.simulation.default_params(hand)
    assert (plain["dt"], plain["solver_iterations"]) == (pytest.approx(1 / 120), 3)
    assert ours == {**plain, "dt": pytest.approx(1 / 240), "solver_iterations": 6}
    sim = GenerateConfig(objects="procedural:1", hand=hand.record()).to_dict()["simulation"]
    assert (sim["dt"], sim["solver_iterations"], sim["pgs_iterations"]) == (pytest.approx(1 / 240), 6, 2)
    mine = GenerateConfig(objects="procedural:1", hand=hand.record(), simulation={"dt": 1 / 120}).to_dict()
    assert (mine["simulation"]["dt"], mine["simulation"]["solver_iterations"]) == (1 / 120, 6)


def test_a_jaw_sliding_on_the_palm_never_turns(tmp_path, box_object):
    """A jaw on a prismatic joint from the palm cannot turn, whatever its inertia: here each jaw's
    mass is put at its base with a small inertia (as the Franka hand's URDF has its fingers), and
    the 70 N grip at its pad, 3 cm above, leaves it unturned through the close and the shakes."""
    from grasp6d.simulation import ROBUST, replay

    inertial = '<inertial><origin xyz="0 0 0.03"/><mass value="0.05"/><inertia ixx="1.2e-5" iyy="1.1e-5" izz="2e-6"/>'
    assert JAW_URDF.count(inertial) == 2
    urdf = tmp_path / "my_jaw.urdf"
    urdf.write_text(
        JAW_URDF.replace(inertial, '<inertial><mass value="0.015"/><inertia ixx="2e-6" iyy="2e-6" izz="7e-7"/>')
    )
    (tmp_path / "my_jaw.hand.json").write_text(json.dumps(JAW_ACTUATION))
    hand = grasp6d.Hand.load(urdf)
    pose = np.eye(4)
    pose[2, 3] = -0.045  # the box's lower face 5 mm above the palm
    run = replay(hand, box_object, pose, shakes=2, grip_force=70.0)
    assert run.outcome.labels[0] == ROBUST, run.outcome.invalid_reason
    links = np.asarray(run.links)
    for name in ("left", "right"):
        turns = np.linalg.inv(links[:, 0, :3, :3]) @ links[:, hand.link_names.index(name), :3, :3]
        np.testing.assert_allclose(turns, np.broadcast_to(np.eye(3), turns.shape), atol=1e-6)


def test_a_closed_grasp_is_drawn_as_the_simulation_left_it(jaw_files, tmp_path, box_object):
    """The picture of a closed grasp puts each finger's joints where the simulation left them
    (the jaws on the box's faces, 3 cm from the axis) and the rest of the hand as it is open."""
    from PIL import Image

    from grasp6d.simulation import simulate
    from grasp6d.viz.figures import closed_grasps_figure, closed_joint_angles

    hand = grasp6d.Hand.load(jaw_files)
    pose = np.eye(4)
    pose[2, 3] = -0.045
    result = simulate(hand, box_object, pose[None], shakes=0)
    q = closed_joint_angles(hand, result, 0)
    for f, joints in enumerate(hand.finger_joints):
        np.testing.assert_array_equal(q[joints], result.finger_angles[0, f, : len(joints)])
    np.testing.assert_allclose(q, 0.06 - 0.03 - 0.005, atol=2e-3)  # each pad's inner face on the box
    path = closed_grasps_figure([(hand, box_object, result, 0, "my_jaw", (20, -60))] * 2, tmp_path / "closed.png")
    assert Image.open(path).size == (800, 400)


def test_the_barretts_fingers_push_on_to_their_force_limit_when_a_fingertip_touches_first():
    """The Barrett's outer links meet a box first: with `stop` "force_limit" (the shipped
    description's) its fingers close on until their motors stall and hold it, with the default
    time step and refined; stopped at the touch (`stop` "distal_blocked", the format's default), the
    same fingers stop around the box with almost no grip, and it is lost (docs/hands.md, What
    stops a finger)."""
    import trimesh
    from scipy.spatial.transform import Rotation

    hand = grasp6d.Hand.shipped("barrett_bh8_282")
    box = grasp6d.Object.from_trimesh(trimesh.creation.box((0.05, 0.05, 0.08)))
    # the box on the approach axis, 6 and 7 cm above the palm's origin, turned 30 deg about x
    T = np.tile(np.eye(4), (2, 1, 1))
    T[:, :3, :3] = Rotation.from_euler("x", 30, degrees=True).as_matrix()
    T[:, 2, 3] = [0.06, 0.07]
    poses = np.linalg.inv(T)
    for kw in [{}, refined_step(hand)]:
        res = grasp6d.simulate(hand, box, poses, shakes=10, seed=0, **kw)
        assert res.labels.tolist() == [grasp6d.simulation.ROBUST] * 2, (kw, res.names)
        stops = {grasp6d.simulation.FINGER_STOP_NAMES[s] for s in res.finger_stop.ravel()}
        assert stops == {"force_limit"} and np.isnan(res.blocked_at[:, :, 1]).all(), stops
    at_touch = grasp6d.Hand(
        grasp6d._core.Hand.from_text(*_edited("barrett_bh8_282", finger_types__bh_finger__stop="distal_blocked"))
    )
    res = grasp6d.simulate(at_touch, box, poses, shakes=10, seed=0)
    stopped = grasp6d.simulation.FINGER_STOP_NAMES.index("distal_blocked")
    assert (res.labels != grasp6d.simulation.ROBUST).all() and (res.finger_stop == stopped).all(), res.names
    with pytest.raises(ValueError, match="distal_blocked"):
        grasp6d._core.Hand.from_text(*_edited("barrett_bh8_282", finger_types__bh_finger__stop="stall"))


def test_the_complete_example_of_the_docs_is_the_shipped_barretts_file():
    text = (ROOT / "docs" / "hands.md").read_text()
    block = text[text.index("### A complete example") :]
    block = block[block.index("```json\n") + 8 :]
    block = block[: block.index("```\n")]
    assert json.loads(block) == json.loads((ROOT / "fixtures" / "hand" / "barrett_bh8_282.hand.json").read_text())
