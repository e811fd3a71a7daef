"""Vendor hands as their vendors ship them: URDFs with collision meshes (found by relative,
`file://` and `package://` paths, reduced to convex pieces and cached), fixed links, undeclared
XML namespaces and full inertia tensors, each loaded unedited with an actuation file of this
project's (fixtures/hand/ for the two it ships, the Franka hand and the Allegro, whose URDFs are
these same files; tests/hands/vendor/ for the others). The vendor files come from PyPI packages, outside git: the tests
that need them skip with the command that fetches them."""

import base64
import json
import os
from pathlib import Path

import numpy as np
import pytest
import trimesh

import grasp6d
from grasp6d.simulation import ROBUST, simulate

HERE = Path(__file__).resolve().parent
JAW_DIR = HERE / "hands"
VENDOR_ACTUATION = JAW_DIR / "vendor"
ROOT = HERE.parent
SHIPPED_ACTUATION = ROOT / "fixtures" / "hand"
VENDOR_DIR = Path(os.environ.get("GRASP6D_HANDS", Path.home() / ".cache" / "grasp6d" / "hands"))
FETCH = "scripts/fetch-hands.sh"

#: Each vendor hand's URDF (under VENDOR_DIR) and actuation file (from the repository's root), the
#: table scripts/vendor-hands-figure.py reads too.
VENDOR_FILES = {
    name: entry for name, entry in json.loads((VENDOR_ACTUATION / "index.json").read_text()).items() if name[0] != "_"
}
#: Each vendor hand's fingers, and its links merged into others.
VENDOR = {
    "robotiq_2f85_airo": (
        ["left", "right", "left_knuckle", "right_knuckle"],
        {"left_outer_finger", "left_inner_finger_pad", "right_outer_finger", "right_inner_finger_pad"},
    ),
    "barrett_bhand_dexsuite": (["f1", "f2", "f3"], set()),
    "franka_hand": (["left", "right"], set()),
    "allegro_right_hand": (
        ["index", "middle", "ring", "thumb"],
        {"link_3.0_tip", "link_7.0_tip", "link_11.0_tip", "link_15.0_tip"},
    ),
}
#: Vendor hands whose collision geometry has no meshes (the Allegro's is boxes and spheres).
NO_MESHES = {"allegro_right_hand"}


def vendor_actuation(name: str) -> Path:
    """The project's actuation file for a vendor hand: the shipped one's, or its own."""
    return ROOT / VENDOR_FILES[name]["actuation"]


def vendor_urdf(name: str) -> Path:
    path = VENDOR_DIR / VENDOR_FILES[name]["urdf"]
    if not path.is_file():
        pytest.skip(f"the vendor hand {name} is not fetched: run {FETCH} (it writes {VENDOR_DIR})")
    return path


#: An OBJ of the test jaw's 1 x 2 x 5 cm pad box.
PAD_OBJ = (
    "".join(f"v {x} {y} {z}\n" for z in (-0.025, 0.025) for y in (-0.01, 0.01) for x in (-0.005, 0.005))
    + "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n"
)


@pytest.fixture
def meshed_jaw(tmp_path):
    """The test jaw with its pads as meshes: the left by a relative path, the right through
    package://jaw_description/ in a separate package folder."""
    pkg = tmp_path / "packages" / "jaw_description" / "meshes"
    pkg.mkdir(parents=True)
    (pkg / "pad.obj").write_text(PAD_OBJ)
    (tmp_path / "hand" / "meshes").mkdir(parents=True)
    (tmp_path / "hand" / "meshes" / "pad.obj").write_text(PAD_OBJ)
    box = '<geometry><box size="0.01 0.02 0.05"/></geometry>'
    urdf = (JAW_DIR / "my_jaw.urdf").read_text()
    assert urdf.count(box) == 2
    urdf = urdf.replace(box, '<geometry><mesh filename="meshes/pad.obj"/></geometry>', 1)
    urdf = urdf.replace(box, '<geometry><mesh filename="package://jaw_description/meshes/pad.obj"/></geometry>', 1)
    (tmp_path / "hand" / "my_jaw.urdf").write_text(urdf)
    (tmp_path / "hand" / "my_jaw.hand.json").write_text((JAW_DIR / "my_jaw.hand.json").read_text())
    return tmp_path


def test_a_hand_with_meshes_loads_from_its_folder_and_package_folders(meshed_jaw):
    urdf = meshed_jaw / "hand" / "my_jaw.urdf"
    with pytest.raises(ValueError, match='package "jaw_description" not found'):
        grasp6d.Hand.load(urdf)
    cache = meshed_jaw / "cache"
    hand = grasp6d.Hand.load(urdf, package_dirs=[meshed_jaw / "packages"], cache_dir=cache)
    meshes = hand.core.meshes
    assert [m["filename"] for m in meshes] == ["meshes/pad.obj", "package://jaw_description/meshes/pad.obj"]
    assert all(m["pieces"] == 1 and len(m["sha256"]) == 64 for m in meshes)
    assert meshes[0]["sha256"] == meshes[1]["sha256"] and meshes[0]["key"] == meshes[1]["key"]
    assert Path(meshes[1]["path"]).is_relative_to(meshed_jaw / "packages")
    assert (cache / f"{meshes[0]['key']}.json").is_file() or meshes[0]["source"] == "memory"
    kinds = [k for k, _, _ in hand.core.shape_kinds]
    assert kinds == ["box", "convex", "convex"]
    hulls = hand.core.shape_hulls
    assert hulls[0] is None and all(len(h[0]) == 8 and len(h[1]) == 12 for h in hulls[1:])
    # the pictures draw the pieces; the same jaw of boxes has the same bounds
    boxes = grasp6d.Hand.load(JAW_DIR / "my_jaw.urdf")
    np.testing.assert_allclose(hand.mesh().bounds, boxes.mesh().bounds, atol=1e-6)
    assert hand.sha256 != boxes.sha256


def test_a_mesh_that_cannot_be_read_is_refused_by_name(meshed_jaw):
    urdf = meshed_jaw / "hand" / "my_jaw.urdf"
    (meshed_jaw / "hand" / "meshes" / "pad.obj").write_text("v 0 0 0\nf 1 2 3\n")
    with pytest.raises(ValueError, match=r"link left: mesh \"meshes/pad.obj\""):
        grasp6d.Hand.load(urdf, package_dirs=[meshed_jaw / "packages"])


@pytest.mark.parametrize("name", sorted(VENDOR))
def test_a_vendor_urdf_loads_unedited(name):
    urdf = vendor_urdf(name)
    actuation = vendor_actuation(name)
    hand = grasp6d.Hand.load(urdf, actuation)
    fingers, merged = VENDOR[name]
    assert hand.name == name and hand.finger_names == fingers
    assert hand.core.urdf_text == urdf.read_text(), "the URDF as its vendor ships it"
    assert {m for m, _ in hand.core.merged_links} == merged
    meshes, kinds = hand.core.meshes, [k for k, _, _ in hand.core.shape_kinds]
    if name in NO_MESHES:
        assert not meshes and "convex" not in kinds and "sphere" in kinds
    else:
        assert meshes and all(m["pieces"] >= 1 and Path(m["path"]).is_file() for m in meshes)
        assert "convex" in kinds
    # every shape of the open and the closed hand lies within the hand's radius
    for q in (hand.state("open"), hand.state("closed")):
        poses, half, _ = hand.boxes(q)
        assert np.all(np.linalg.norm(poses[:, :3, 3], axis=1) + np.linalg.norm(half, axis=1) <= hand.core.radius + 1e-6)
    assert len(hand.mesh().vertices) > 8 * len(hand.core.shape_kinds) / 2


@pytest.mark.parametrize("name", sorted(VENDOR))
def test_the_command_line_accepts_each_vendor_hand(name, capsys):
    """`grasp6d hands --hand URDF --actuation FILE` validates the pair (the conventions checked:
    each pad in front of the palm, closing toward the axis, open at command 0) and reports it."""
    from grasp6d.cli import main

    urdf = vendor_urdf(name)
    args = ["hands", "--hand", str(urdf), "--actuation", str(vendor_actuation(name))]
    assert main([*args, "--no-test-grasp"]) == 0
    out = capsys.readouterr().out
    assert name in out and "open span" in out


def test_the_2f85_collada_meshes_are_its_obj_meshes(tmp_path):
    # the vendor ships both (the OBJs converted from the DAEs): the same pieces, whichever is read
    urdf = vendor_urdf("robotiq_2f85_airo")
    actuation = vendor_actuation("robotiq_2f85_airo")
    text = urdf.read_text()
    meshes = (urdf.parent / ".." / "meshes" / "collision").resolve()
    for part in ("inner_finger", "inner_knuckle", "outer_finger", "outer_knuckle"):
        name = f"robotiq_arg2f_85_{part}"
        assert f"../meshes/collision/{name}.obj" in text
        text = text.replace(f"../meshes/collision/{name}.obj", f"file://{meshes / name}.dae")
    text = text.replace("../meshes/collision/robotiq_arg2f_base_link.obj", f"{meshes}/robotiq_arg2f_base_link.stl")
    (tmp_path / "dae.urdf").write_text(text)
    dae, obj = grasp6d.Hand.load(tmp_path / "dae.urdf", actuation), grasp6d.Hand.load(urdf, actuation)
    assert sorted({m["filename"].rsplit(".", 1)[1] for m in dae.core.meshes}) == ["dae", "stl"]
    for q in (dae.state("open"), dae.state("closed")):
        (p1, h1, l1), (p2, h2, l2) = dae.boxes(q), obj.boxes(q)
        np.testing.assert_array_equal(l1, l2)
        np.testing.assert_allclose(p1, p2, atol=2e-6)
        np.testing.assert_allclose(h1, h2, atol=2e-6)


def test_the_vendor_barrett_holds_a_3cm_cube_at_its_grasp_centre():
    hand = grasp6d.Hand.load(vendor_urdf("barrett_bhand_dexsuite"), vendor_actuation("barrett_bhand_dexsuite"))
    cube = grasp6d.Object.from_trimesh(trimesh.creation.box(extents=[0.03, 0.03, 0.03]))
    pose = np.eye(4)
    pose[:3, 3] = -np.asarray(hand.core.grasp_center())
    result = simulate(hand, cube, pose[None])
    assert result.labels[0] == ROBUST, result.invalid_reason


def test_the_vendor_actuation_files_are_valid_json_naming_their_urdf():
    assert set(VENDOR_FILES) == set(VENDOR)
    for name, files in VENDOR_FILES.items():
        data = json.loads((vendor_actuation(name)).read_text())
        shipped = name in grasp6d.Hand.names()
        assert vendor_actuation(name).parent == (SHIPPED_ACTUATION if shipped else VENDOR_ACTUATION)
        assert data["name"] == name and data["urdf"] == (f"{name}.urdf" if shipped else Path(files["urdf"]).name)


@pytest.mark.parametrize("name", ["franka_hand", "allegro_right_hand"])
def test_the_shipped_vendor_hands_are_their_vendors_files_unedited(name):
    """The shipped Franka hand and Allegro are the downloaded package's URDF and collision meshes,
    byte for byte, and load from the download exactly as shipped."""
    urdf = vendor_urdf(name)
    shipped = grasp6d.Hand.shipped(name)
    assert shipped.core.urdf_text == urdf.read_text()
    loaded = grasp6d.Hand.load(urdf, vendor_actuation(name))
    assert loaded.mesh_bytes == shipped.mesh_bytes and loaded.same_as(shipped)


def test_the_pictures_draw_a_mesh_piece_as_itself(meshed_jaw):
    """A pad mesh that is not a box (an octahedron in the pad's box: 6 vertices, 8 faces) is
    drawn as its convex piece by Hand.mesh, the replay's pictures and the 3-D view, not as the
    piece's bounding box."""
    from grasp6d.viz import animation, view3d

    octahedron = "v 0.005 0 0\nv -0.005 0 0\nv 0 0.01 0\nv 0 -0.01 0\nv 0 0 0.025\nv 0 0 -0.025\n" + "".join(
        f"f {a} {b} {c}\n"
        for a, b, c in ((1, 3, 5), (3, 2, 5), (2, 4, 5), (4, 1, 5), (3, 1, 6), (2, 3, 6), (4, 2, 6), (1, 4, 6))
    )
    for path in (
        meshed_jaw / "hand" / "meshes" / "pad.obj",
        meshed_jaw / "packages" / "jaw_description" / "meshes" / "pad.obj",
    ):
        path.write_text(octahedron)
    hand = grasp6d.Hand.load(meshed_jaw / "hand" / "my_jaw.urdf", package_dirs=[meshed_jaw / "packages"])
    hulls = hand.core.shape_hulls
    assert [None if h is None else len(h[0]) for h in hulls] == [None, 6, 6]
    faces = 12 + 2 * 8  # the palm's box and the two pieces
    assert len(hand.mesh().faces) == faces
    assert sum(len(m.faces) for m in _link_meshes(animation, hand)) == faces  # the replay's shapes
    parts = view3d.hand_parts(hand, np.eye(4), "plan")
    assert sum(len(p.faces) for p in parts) == faces


def _link_meshes(animation, hand):
    """Each shape the replay's pictures and the 3-D view's replay draw, in its link's frame."""
    from grasp6d.geometry.hand import shape_mesh

    return [shape_mesh(kind, half, pose, hull) for _, pose, half, kind, hull in animation.link_shapes(hand)]


def test_a_hand_with_meshes_is_rebuilt_from_its_record_alone(meshed_jaw):
    """A dataset's record of a hand with meshes carries their bytes and decomposition settings:
    the hand comes back from it with no file left, and its digest covers the meshes."""
    import shutil

    urdf = meshed_jaw / "hand" / "my_jaw.urdf"
    hand = grasp6d.Hand.load(urdf, package_dirs=[meshed_jaw / "packages"])
    record = json.loads(json.dumps(hand.record()))  # as a manifest stores it
    assert sorted(record["meshes"]) == ["meshes/pad.obj", "package://jaw_description/meshes/pad.obj"]
    shutil.rmtree(meshed_jaw)
    again = grasp6d.Hand.from_record(record)
    assert again.sha256 == hand.sha256 and again.record() == record
    for a, b in zip(again.core.shape_hulls, hand.core.shape_hulls, strict=True):
        assert (a is None and b is None) or np.array_equal(np.asarray(a[0]), np.asarray(b[0]))
    # the digest covers the meshes' bytes: another pad is another hand, and an altered record is refused
    bigger = PAD_OBJ.replace("0.025", "0.03")
    altered = {**record, "meshes": {k: base64.b64encode(bigger.encode()).decode() for k in record["meshes"]}}
    with pytest.raises(ValueError, match="does not match its digest"):
        grasp6d.Hand.from_record(altered)
    other = grasp6d.Hand.from_record({k: v for k, v in altered.items() if k != "sha256"})
    assert other.sha256 != hand.sha256
    # the shipped hands have no meshes: their records and digests are the texts' as before
    assert "meshes" not in grasp6d.Hand.shipped("barrett_bh8_282").record()


def test_the_command_line_finds_package_meshes_in_package_dirs(meshed_jaw, capsys):
    from grasp6d.cli import main

    hand = ["hands", "--hand", str(meshed_jaw / "hand" / "my_jaw.urdf"), "--no-test-grasp"]
    assert main(hand) == 2
    assert 'package "jaw_description" not found' in capsys.readouterr().err
    assert main([*hand, "--package-dir", str(meshed_jaw / "packages")]) == 0
    assert "open span" in capsys.readouterr().out


#: The curves each vendor file wrote by hand before its followers took theirs from the URDF's
#: `<mimic>` ({"mimic": true}): finger type -> curves.
HAND_WRITTEN = {
    "robotiq_2f85_airo": {
        "driver": [{"g": [0, 255], "deg": [0.0, 45.8366]}, {"g": [0, 255], "deg": [0.0, -45.8366]}],
        "follower": [{"g": [0, 255], "deg": [0.0, 45.8366]}, {"g": [0, 255], "deg": [0.0, -45.8366]}],
        "knuckle": [{"g": [0, 255], "deg": [0.0, 45.8366]}],
    },
    "franka_hand": {"mimic_jaw": [{"g": [0, 255], "m": [0.04, 0.0]}]},
}


@pytest.mark.parametrize("name", sorted(HAND_WRITTEN))
def test_curves_seeded_from_the_urdf_mimic_are_the_hand_written_ones(name, tmp_path):
    urdf = vendor_urdf(name)
    actuation = json.loads((vendor_actuation(name)).read_text())
    types = {k: t for k, t in actuation["finger_types"].items() if k[0] != "_"}  # "_..." are comments
    assert any(c.get("mimic") for t in types.values() for c in t["coupling"])
    for finger_type, curves in HAND_WRITTEN[name].items():
        actuation["finger_types"][finger_type]["coupling"] = curves
    written = tmp_path / "written.hand.json"
    written.write_text(json.dumps(actuation))
    seeded, by_hand = grasp6d.Hand.load(urdf, vendor_actuation(name)), grasp6d.Hand.load(urdf, written)
    assert by_hand.core.mimic_mismatches == [], "the hand-written curves are what the <mimic>s say"
    for f in range(len(seeded.finger_names)):
        for g in np.linspace(0.0, seeded.core.command_max, 18):
            a, b = seeded.core.unobstructed_angles(g, f), by_hand.core.unobstructed_angles(g, f)
            np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
    for state in ("open", "closed"):
        np.testing.assert_array_equal(seeded.boxes(seeded.state(state))[0], by_hand.boxes(by_hand.state(state))[0])


def test_a_mimic_entry_the_urdf_cannot_seed_is_refused_with_what_to_do(tmp_path):
    urdf = vendor_urdf("franka_hand")
    actuation = vendor_actuation("franka_hand")
    text = urdf.read_text()
    mimic = '<mimic joint="panda_finger_joint1"/>'
    assert text.count(mimic) == 1
    cases = {
        "": r"joint panda_finger_joint2: its coupling curve \(finger type mimic_jaw, curve 0\) is \{\"mimic\": true\}, "
        r"but the URDF gives the joint no <mimic>: write its curve",
        '<mimic joint="panda_finger_joint1" multiplier="2"/>': r"reaches 0\.0800 m, outside its limits \[0\.0000, "
        r"0\.0400\] m: write its curve, or correct the <mimic> or the limits",
        '<mimic joint="panda_joint7"/>': r"that joint is not below the palm link \(not part of the hand\)",
    }
    for edit, want in cases.items():
        (tmp_path / "panda.urdf").write_text(text.replace(mimic, edit))
        with pytest.raises(ValueError, match=want):
            grasp6d.Hand.load(tmp_path / "panda.urdf", actuation, package_dirs=[VENDOR_DIR])
    # a written curve that contradicts the <mimic> loads, and is reported
    (tmp_path / "panda.urdf").write_text(text.replace(mimic, '<mimic joint="panda_finger_joint1" multiplier="0.5"/>'))
    written = json.loads(actuation.read_text())
    written["finger_types"]["mimic_jaw"]["coupling"] = HAND_WRITTEN["franka_hand"]["mimic_jaw"]
    (tmp_path / "written.hand.json").write_text(json.dumps(written))
    hand = grasp6d.Hand.load(tmp_path / "panda.urdf", tmp_path / "written.hand.json", package_dirs=[VENDOR_DIR])
    (report,) = hand.core.mimic_mismatches
    assert "finger right: joint panda_finger_joint2: its written curve differs by 0.0200 m at g = 0" in report
    from grasp6d.cli.hands import plausibility

    assert report in plausibility(hand, test_grasps=False)["warnings"], "grasp6d hands warns of it"


def test_hands_whose_files_are_unchanged_keep_their_digests():
    """Reading `<mimic>` changes no hand whose actuation file does not ask for it: the shipped
    hands' digests are those their shipped models recorded, and those hands rebuild from the
    records (the shipped files carry no `<mimic>`)."""
    fixtures = HERE.parent / "fixtures"
    for name in ("robotiq_2f85", "barrett_bh8_282"):
        record = json.loads((fixtures / f"model_{name}" / "model.json").read_text())["config"]["hand"]
        hand = grasp6d.Hand.shipped(name)
        assert hand.sha256 == record["sha256"] and grasp6d.Hand.from_record(record).sha256 == record["sha256"]
        assert "<mimic" not in hand.core.urdf_text and hand.core.mimic_mismatches == []
    assert grasp6d.Hand.shipped("robotiq_3f").sha256.startswith(ROBOTIQ_3F_DIGEST)


#: The shipped RobotiQ 3-finger's description digest (its shipped model records no hand: the default).
ROBOTIQ_3F_DIGEST = "a440cd36184791ec"
