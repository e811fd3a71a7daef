"""`grasp6d plan --frame`: a grasp from one depth frame and no mesh, through the command line, its
picture and the demo's example; the package's top level exports it without importing torch."""

import json
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

import grasp6d
from grasp6d._internal.shipped import OBJECTS_DIR
from grasp6d.cli import main
from grasp6d.evaluation.demo import run_frame
from grasp6d.model.files import default_model_path
from grasp6d.observation import synthetic
from grasp6d.planning.frame import plan_from_frame

#: Few starts and verified plans: each plan takes a second or two.
FAST = ["--starts", "4", "--verify", "2"]


@pytest.fixture(scope="module")
def frame_files(tmp_path_factory):
    """A synthetic frame of the bottle on a table, written as a robot's files: the depth as a 16-bit
    PNG in millimetres (holes 0) and as a float .npy in metres, the intrinsics and camera pose as
    JSON and .npy, and the object's true mask as a PNG."""
    d = tmp_path_factory.mktemp("frame")
    sf = synthetic.table_frame(grasp6d.Object.load(OBJECTS_DIR / "bottle.ply"), seed=0, index=0)
    depth, K = sf.frame.depth, sf.frame.intrinsics
    mm = np.round(np.nan_to_num(depth, nan=0.0) * 1000).astype(np.uint16)
    Image.fromarray(mm).save(d / "depth.png")
    np.save(d / "depth.npy", depth)
    (d / "intrinsics.json").write_text(json.dumps({"fx": K.fx, "fy": K.fy, "cx": K.cx, "cy": K.cy}))
    (d / "camera.json").write_text(json.dumps({"camera_pose": sf.frame.camera_pose.tolist()}))
    np.save(d / "camera.npy", sf.frame.camera_pose)
    Image.fromarray(sf.true_mask.astype(np.uint8) * 255).save(d / "mask.png")
    numbers = [repr(K.fx), repr(K.fy), repr(K.cx), repr(K.cy)]
    return {"dir": d, "sf": sf, "numbers": numbers}


def assert_rigid(T):
    T = np.asarray(T)
    assert T.shape == (4, 4)
    assert np.allclose(T[:3, :3].T @ T[:3, :3], np.eye(3), atol=1e-6) and np.isclose(np.linalg.det(T[:3, :3]), 1.0)
    assert np.allclose(T[3], [0, 0, 0, 1])


@pytest.mark.parametrize("depth, intrinsics, pose", [("png", "json", "json"), ("npy", "numbers", "npy")])
def test_plan_from_a_frame_file(frame_files, tmp_path, capsys, depth, intrinsics, pose):
    d, sf = frame_files["dir"], frame_files["sf"]
    K = [str(d / "intrinsics.json")] if intrinsics == "json" else frame_files["numbers"]
    out, png = tmp_path / "plan.json", tmp_path / "plan.png"
    args = ["--frame", str(d / f"depth.{depth}"), "--intrinsics", *K, "--camera-pose", str(d / f"camera.{pose}")]
    assert main(["plan", *args, *FAST, "--out", str(out), "--picture", str(png)]) == 0
    r = json.loads(out.read_text())
    assert_rigid(r["pose_camera"])
    assert 0.0 <= r["probability"] <= 1.0
    assert len(r["verified"]["labels"]) == r["verified"]["tried"] <= 2
    # the frame was read in metres with its intrinsics: the hand is at the object, not metres off
    gap = np.linalg.norm(np.asarray(r["pose_camera"])[:3, 3] - sf.object_in_camera[:3, 3])
    assert gap < 0.2
    camera_pose = sf.frame.camera_pose
    assert np.allclose(r["pose_world"], camera_pose @ np.asarray(r["pose_camera"]), atol=1e-9)
    pixels = np.asarray(Image.open(png).convert("RGB"))
    assert pixels.std() > 10 and len(np.unique(pixels.reshape(-1, 3), axis=0)) > 50
    text = capsys.readouterr().out
    assert "P(robust)" in text and "mm in the camera frame" in text and "verified" in text


def test_a_mask_gives_the_object(frame_files, tmp_path):
    d, sf = frame_files["dir"], frame_files["sf"]
    out = tmp_path / "plan.json"
    args = ["--frame", str(d / "depth.npy"), "--intrinsics", *frame_files["numbers"], "--mask", str(d / "mask.png")]
    assert main(["plan", *args, "--starts", "4", "--verify", "0", "--out", str(out)]) == 0
    r = json.loads(out.read_text())
    assert r["object_pixels"] == int(np.count_nonzero(sf.true_mask & np.isfinite(sf.frame.depth)))
    assert r["pose_world"] is None and "verified" not in r


def refused(argv, capsys) -> str:
    """stderr of a `grasp6d plan` that must be refused with a message (argparse's or the command's)."""
    try:
        code = main(["plan", *argv])
    except SystemExit as e:
        code = e.code
    err = capsys.readouterr().err
    assert code == 2 and "Traceback" not in err
    return err


def test_exactly_one_of_object_and_frame(frame_files, tmp_path, capsys):
    d, out = frame_files["dir"], str(tmp_path / "x.json")
    both = ["--object", str(OBJECTS_DIR / "box.ply"), "--frame", str(d / "depth.png"), "--out", out]
    assert "not allowed with" in refused(both, capsys)
    assert "--object --frame" in refused(["--out", out], capsys)
    assert not (tmp_path / "x.json").exists()


def test_options_of_the_other_input_are_refused(frame_files, tmp_path, capsys):
    d, out = frame_files["dir"], str(tmp_path / "x.json")
    frame = ["--frame", str(d / "depth.png"), "--intrinsics", *frame_files["numbers"], "--out", out]
    assert "options of --object only, not of --frame: --simulate" in refused([*frame, "--simulate"], capsys)
    mesh = ["--object", str(OBJECTS_DIR / "box.ply"), "--mask", str(d / "mask.png"), "--out", out]
    assert "options of --frame only, not of --object: --mask" in refused(mesh, capsys)


def test_bad_frames_and_intrinsics_are_refused_clearly(frame_files, tmp_path, capsys):
    d, out = frame_files["dir"], str(tmp_path / "x.json")
    png = str(d / "depth.png")
    assert "needs the depth stream's --intrinsics" in refused(["--frame", png, "--out", out], capsys)
    assert "four numbers" in refused(["--frame", png, "--intrinsics", "600", "600", "320", "--out", out], capsys)
    wrong = tmp_path / "k.json"
    wrong.write_text(json.dumps({"fx": 600, "fy": 600, "cx": 320, "cy": 240, "width": 1280, "height": 720}))
    assert "at its resolution" in refused(["--frame", png, "--intrinsics", str(wrong), "--out", out], capsys)
    zeros = tmp_path / "zeros.png"
    Image.fromarray(np.zeros((480, 640), dtype=np.uint16)).save(zeros)
    err = refused(["--frame", str(zeros), "--intrinsics", *frame_files["numbers"], "--out", out], capsys)
    assert "all holes" in err and err.startswith("grasp6d plan:")
    assert not (tmp_path / "x.json").exists()


def test_the_demo_plans_from_a_frame(tmp_path):
    row = run_frame(tmp_path, OBJECTS_DIR / "bottle.ply", default_model_path(), starts=4)
    assert row["object"] == "bottle" and 0.0 <= row["probability"] <= 1.0 and row["verified_labels"]
    assert (tmp_path / "frame-bottle.png").read_bytes()[:4] == b"\x89PNG"
    assert_rigid(json.loads((tmp_path / "frame-bottle.json").read_text())["pose_camera"])


def test_the_top_level_exports_frame_planning_without_torch():
    code = (
        "import grasp6d, sys; print('torch' in sys.modules, grasp6d.Intrinsics.__name__, grasp6d.FrameError.__name__)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert r.stdout.split() == ["False", "Intrinsics", "FrameError"]
    assert grasp6d.plan_from_frame is plan_from_frame
    assert {"plan_from_frame", "Intrinsics", "FrameError"} <= set(grasp6d.__all__)
