"""Dataset generation and reading: determinism over workers, resume after a kill, broken meshes,
sample poses, and the paper's splits."""

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import trimesh
from conftest import FIXTURE_DATA, installed

import grasp6d
from grasp6d.dataset import PARTS, DatasetFolder, GenerateConfig, generate, make_splits, sample_pose
from grasp6d.dataset.schema import config_hash, digest
from grasp6d.objects.sources import portable_source
from grasp6d.training import PairDataset

SMALL = {"grasps_per_object": 16, "images_per_object": 4, "shakes": 2, "seed": 7}


def shard_contents(root: Path) -> dict:
    """Every dataset and attribute of every shard (timings excluded): what "same dataset" means."""
    import h5py

    out = {}
    for p in sorted((root / "shards").glob("*.h5")):
        with h5py.File(p, "r") as f:
            items = {}
            f.visititems(lambda k, v, items=items: items.__setitem__(k, v[()]) if isinstance(v, h5py.Dataset) else None)
            attrs = {k: v for k, v in f.attrs.items() if k != "seconds"}
            out[p.name] = (items, attrs)
    return out


def assert_same(a: dict, b: dict) -> None:
    assert sorted(a) == sorted(b)
    for name in a:
        (ia, aa), (ib, ab) = a[name], b[name]
        assert sorted(ia) == sorted(ib), name
        for k in ia:
            np.testing.assert_array_equal(ia[k], ib[k], err_msg=f"{name}:{k}")
        assert {k: str(v) for k, v in aa.items()} == {k: str(v) for k, v in ab.items()}


@pytest.fixture(scope="module")
def small_dataset(tmp_path_factory):
    out = tmp_path_factory.mktemp("ds1")
    generate(GenerateConfig(objects="procedural:3", **SMALL), out, workers=1, progress=False)
    return out


def test_manifest_and_info(small_dataset):
    m = json.loads((small_dataset / "manifest.json").read_text())
    assert m["units"] == m["done"] == 3 and len(m["objects"]) == 3
    assert m["grasps"] == 3 * SMALL["grasps_per_object"] and m["images"] == 3 * SMALL["images_per_object"]
    info = DatasetFolder(small_dataset).info()
    assert sum(info["labels"].values()) == info["grasps"]
    assert abs(sum(info["fractions"].values()) - 1) < 1e-9


def test_objects_of_the_same_name_keep_keys_of_their_own(small_dataset, tmp_path):
    m = json.loads((small_dataset / "manifest.json").read_text())
    m["objects"] = [{**o, "name": "same"} for o in m["objects"]]  # joined sources repeat names
    (tmp_path / "manifest.json").write_text(json.dumps(m))
    d = DatasetFolder(tmp_path)
    keys = [d.key(i) for i in range(len(d))]
    assert len(set(keys)) == len(d) and keys == [Path(o["shard"]).stem for o in d.objects]


def test_two_workers_give_the_same_dataset(small_dataset, tmp_path):
    generate(GenerateConfig(objects="procedural:3", **SMALL), tmp_path, workers=2, progress=False)
    assert_same(shard_contents(small_dataset), shard_contents(tmp_path))


def test_rerun_is_a_no_op_and_other_configs_are_refused(small_dataset):
    before = shard_contents(small_dataset)
    generate(GenerateConfig(objects="procedural:3", **SMALL), small_dataset, workers=1, progress=False)
    assert_same(before, shard_contents(small_dataset))
    with pytest.raises(ValueError, match="another configuration"):
        generate(GenerateConfig(objects="procedural:3", **{**SMALL, "seed": 8}), small_dataset, progress=False)


def test_a_renamed_parameter_keeps_the_datasets_name():
    """`posture` was `scissor`: the former name still works (with a warning), means the same, and
    a dataset's name (its configuration's digest) did not change with the rename."""
    with pytest.warns(DeprecationWarning, match="posture"):
        old = GenerateConfig(objects="procedural:3", **SMALL, simulation={"scissor": 0.1})
    new = GenerateConfig(objects="procedural:3", **SMALL, simulation={"posture": 0.1})
    assert old.to_dict() == new.to_dict() and old.hash() == new.hash()
    assert "scissor" not in new.to_dict()["simulation"]
    # the digest takes the parameter under its name when the format was made
    d = new.to_dict()
    d["simulation"] = {("scissor" if k == "posture" else k): v for k, v in d["simulation"].items()}
    assert new.hash() == digest({**d, "objects": portable_source(d["objects"])})
    shipped = json.loads((FIXTURE_DATA / "manifest.json").read_text())
    assert config_hash(shipped["config"]) == shipped["config_hash"]


def test_simulation_settings_are_recorded_and_checked(small_dataset, tmp_path, capsys):
    from grasp6d.cli.generate import main

    # the manifest records every simulation parameter, so other settings are another dataset
    m = json.loads((small_dataset / "manifest.json").read_text())
    assert (
        m["config"]["simulation"]["dt"] == pytest.approx(1 / 120)
        and m["config"]["simulation"]["simplified_friction"] is False
    )
    with pytest.raises(ValueError, match="another configuration"):
        generate(
            GenerateConfig(objects="procedural:3", **SMALL, simulation={"simplified_friction": True}),
            small_dataset,
            progress=False,
        )
    # bad overrides are refused before anything is written
    for bad, why in [
        (["dt=0.5"], "dt"),
        (["no_such=1"], "unknown"),
        (["shakes=3"], "shakes"),
        (["dt=abc"], "not a number"),
    ]:
        with pytest.raises(ValueError, match=why):
            from grasp6d.cli.options import parse_overrides
            from grasp6d.simulation import check_overrides

            check_overrides(parse_overrides(bad))
        assert (
            main(["--objects", "procedural:1", "--out", str(tmp_path / "bad"), "--sim", bad[0], "--no-progress"]) == 2
        )
        assert not (tmp_path / "bad").exists()
    # sampling and camera overrides are named as what they are
    for flag, what in (("--sampling", "sampling option"), ("--camera", "camera setting")):
        args = ["--objects", "procedural:1", "--out", str(tmp_path / "bad"), flag, "width", "--no-progress"]
        assert main(args) == 2 and what in capsys.readouterr().err
        assert not (tmp_path / "bad").exists()
    out = tmp_path / "old"
    assert (
        main(
            [
                "--objects",
                "procedural:1",
                "--out",
                str(out),
                "--grasps-per-object",
                "4",
                "--images-per-object",
                "1",
                "--shakes",
                "1",
                "--sim",
                "dt=0.0041666667",
                "--sim",
                "simplified_friction=false",
                "--no-progress",
            ]
        )
        == 0
    )
    sim = json.loads((out / "manifest.json").read_text())["config"]["simulation"]
    assert sim["dt"] == pytest.approx(1 / 240) and sim["simplified_friction"] is False


def test_killed_run_resumes_to_the_same_dataset(small_dataset, tmp_path):
    cmd = [
        sys.executable,
        "-m",
        "grasp6d.cli",
        "generate",
        "--objects",
        "procedural:3",
        "--out",
        str(tmp_path),
        "--workers",
        "1",
        "--no-progress",
    ]
    cmd += [
        "--grasps-per-object",
        str(SMALL["grasps_per_object"]),
        "--images-per-object",
        str(SMALL["images_per_object"]),
    ]
    cmd += ["--shakes", str(SMALL["shakes"]), "--seed", str(SMALL["seed"])]
    rng = np.random.default_rng(int(time.time()))
    for attempt in range(3):  # kill at random moments, twice, then let it finish
        p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        if attempt < 2:
            time.sleep(float(rng.uniform(1.5, 5.0)))
            p.send_signal(signal.SIGKILL)
        assert p.wait(timeout=600) in (0, -signal.SIGKILL)
    assert not list((tmp_path / "shards").glob("*.partial"))
    assert_same(shard_contents(small_dataset), shard_contents(tmp_path))


def _children(pid: int) -> list[int]:
    out = []
    for status in Path("/proc").glob("[0-9]*/status"):
        try:
            fields = dict(line.split(":\t", 1) for line in status.read_text().splitlines() if ":\t" in line)
        except OSError:
            continue
        if fields.get("PPid", "").strip() == str(pid):
            out.append(int(status.parent.name))
    return out


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text()
    except OSError:
        return ""


def _running(pid: int) -> bool:
    """Whether process `pid` exists and is not a zombie (a killed orphan waits there for a reaper)."""
    try:
        state = next(l for l in Path(f"/proc/{pid}/status").read_text().splitlines() if l.startswith("State:"))
    except (OSError, StopIteration):
        return False
    return "Z" not in state.split()[1]


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG and /proc are Linux's")
def test_a_killed_generator_leaves_no_worker_running(tmp_path):
    """SIGKILL gives the generator no clean-up: its worker processes end with it, not simulating on."""
    cmd = [sys.executable, "-m", "grasp6d.cli", "generate", "--objects", "procedural:6", "--out", str(tmp_path)]
    cmd += ["--workers", "2", "--grasps-per-object", "200", "--images-per-object", "4", "--no-progress"]
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        deadline = time.time() + 120
        workers: list[int] = []
        while len(workers) < 2 and time.time() < deadline and p.poll() is None:
            time.sleep(0.5)
            workers = [c for c in _children(p.pid) if "spawn_main" in _cmdline(c)]
        assert len(workers) >= 2, "the generator started no workers"
        time.sleep(2.0)  # into their first unit
        p.send_signal(signal.SIGKILL)
        p.wait(timeout=30)
        deadline = time.time() + 20
        while any(_running(w) for w in workers) and time.time() < deadline:
            time.sleep(0.2)
        assert not [w for w in workers if _running(w)], "workers outlived the killed generator"
    finally:
        if p.poll() is None:
            p.kill()


def test_half_written_or_corrupt_shards_are_redone(small_dataset, tmp_path):
    import shutil

    shutil.copytree(small_dataset, tmp_path / "ds")
    shards = sorted((tmp_path / "ds" / "shards").glob("*.h5"))
    shards[0].write_bytes(shards[0].read_bytes()[:1000])  # truncated
    (shards[1].parent / (shards[1].name + ".partial")).write_bytes(b"junk")
    generate(GenerateConfig(objects="procedural:3", **SMALL), tmp_path / "ds", workers=1, progress=False)
    assert_same(shard_contents(small_dataset), shard_contents(tmp_path / "ds"))


def test_broken_meshes_are_skipped(tmp_path):
    src = tmp_path / "meshes"
    src.mkdir()
    trimesh.creation.box((0.05, 0.04, 0.06)).export(src / "good.stl")
    (src / "empty.obj").write_text("")
    bad = trimesh.creation.box((0.05, 0.05, 0.05))
    bad.vertices[0, 0] = np.nan
    (src / "nan.obj").write_text(
        "".join(f"v {a} {b} {c}\n" for a, b, c in bad.vertices)
        + "".join(f"f {a + 1} {b + 1} {c + 1}\n" for a, b, c in bad.faces)
    )
    m = generate(GenerateConfig(objects=str(src), **SMALL), tmp_path / "out", workers=1, progress=False)
    assert [o["name"] for o in m["objects"]] == ["good"]
    reasons = {s["name"]: s["reason"] for s in m["skipped"]}
    assert set(reasons) == {"empty", "nan"} and "empty" in reasons["empty"] and "not finite" in reasons["nan"]
    assert reasons["empty"].startswith("ValueError: empty.obj") and str(tmp_path) not in json.dumps(m["skipped"])


def test_shards_record_locations_without_this_machines_paths(tmp_path):
    import h5py

    from grasp6d.objects import discover

    src = tmp_path / "meshes"
    (src / "sub").mkdir(parents=True)
    trimesh.creation.box((0.05, 0.04, 0.06)).export(src / "sub" / "good.stl")
    cfg = GenerateConfig(objects=str(src), **{**SMALL, "grasps_per_object": 4, "images_per_object": 1, "shakes": 1})
    out = tmp_path / "out"
    generate(cfg, out, workers=1, progress=False)
    (shard,) = (out / "shards").glob("*.h5")
    with h5py.File(shard, "r") as f:
        assert f.attrs["location"] == "sub/good.stl"  # relative to the source the manifest names
    before = (shard.stat().st_mtime_ns, shard.read_bytes())
    generate(cfg, out, workers=1, progress=False)  # the same command resumes: the whole shard is kept
    assert (shard.stat().st_mtime_ns, shard.read_bytes()) == before
    # a single-file source records the file's name; fixture objects live inside the package
    (ref,) = discover(src / "sub" / "good.stl")
    assert ref.portable_location(src / "sub" / "good.stl") == "good.stl"
    refs = discover("fixtures")
    assert refs and all(r.location.startswith("fixtures:objects/") for r in refs)
    assert all(r.portable_location("fixtures") == r.location for r in refs)
    assert refs[0].load().name == refs[0].name


def test_sample_pose_is_the_grasp_seen_from_the_camera(small_dataset):
    data = DatasetFolder(small_dataset)
    cam = data.camera
    hand = grasp6d.Hand.default()
    for i in range(len(data)):
        obj = data.mesh(i)
        for image in range(len(data.rotations(i))):
            for grasp in range(0, len(data.poses(i)), 5):
                f = sample_pose(data, i, image, grasp)
                T_cam = grasp6d.poses.decode(f)
                R = np.eye(4)
                R[:3, :3] = data.rotations(i)[image]
                back = np.linalg.inv(R) @ grasp6d.geometry.depth.camera_pose(cam) @ T_cam
                np.testing.assert_allclose(back, data.poses(i)[grasp], atol=1e-9)
                # the object point nearest the hand projects onto the object in the image
                _, _, _, po = grasp6d.hand_distance(hand, obj, data.poses(i)[grasp], return_points=True)
                u, v = np.round(grasp6d.geometry.depth.project(cam, R[:3, :3] @ po[0])).astype(int)
                patch = data.depth(i, image)[max(v - 1, 0) : v + 2, max(u - 1, 0) : u + 2]
                assert (patch < cam.background).any(), (i, image, grasp)


def test_splits_do_not_leak(small_dataset):
    data = DatasetFolder(small_dataset)
    s = make_splits(data, seed=3, min_robust=0)
    assert not set(s.seen) & set(s.unseen)
    assert sorted(s.seen + s.unseen) == list(range(len(data)))
    robust, failed = data.label_code("robust"), data.label_code("failed")
    for i in s.seen:
        assert not set(s.image_train[i]) & set(s.image_test[i])
        assert not set(s.grasp_train[i]) & set(s.grasp_test[i])
        for part in (s.grasp_train[i], s.grasp_test[i]):
            lab = data.labels(i)[part]
            assert set(lab) <= {robust, failed}
            assert (lab == failed).sum() <= (lab == robust).sum()
    assert make_splits(data, seed=3, min_robust=0).to_json() == s.to_json()
    for part in PARTS:
        ds = PairDataset(data, s, part)
        if len(ds):
            depth, pose, label = ds[len(ds) - 1]
            assert tuple(depth.shape) == (1, *cam_shape(data)) and pose.shape == (6,) and int(label) in (0, 1)


def cam_shape(data):
    return data.camera.shape


def test_ray_executor_gives_the_same_dataset(small_dataset, tmp_path):
    if not installed("ray"):
        pytest.skip("the Ray executor is the optional extra grasp6d[ray], not installed here")
    generate(GenerateConfig(objects="procedural:3", **SMALL), tmp_path, executor="ray", progress=False)
    assert_same(shard_contents(small_dataset), shard_contents(tmp_path))


def test_compressed_shards_read_the_same(small_dataset, tmp_path):
    generate(GenerateConfig(objects="procedural:3", **SMALL, compression="lzf"), tmp_path, workers=1, progress=False)
    a, b = DatasetFolder(small_dataset), DatasetFolder(tmp_path)
    for i in range(len(a)):
        k = len(a.rotations(i))
        order = np.arange(k)[::-1]
        np.testing.assert_array_equal(a.depths(i, order), b.depths(i, order))
        np.testing.assert_array_equal(a.depths(i, order)[0], a.depth(i, k - 1))
        np.testing.assert_array_equal(a.poses(i), b.poses(i))


def test_dataset_commands(small_dataset, tmp_path, capsys):
    from grasp6d import cli

    out = tmp_path / "not" / "made" / "info.json"  # --json makes its folder
    assert cli.main(["dataset", "info", str(small_dataset), "--json", str(out)]) == 0
    info = json.loads(out.read_text())
    assert info["objects"] == 3 and info["grasps"] == 3 * SMALL["grasps_per_object"]
    png = tmp_path / "sample.png"
    assert (
        cli.main(["dataset", "show", str(small_dataset), "--sample", "0", "--out", str(png), "--min-robust", "0"]) == 0
    )
    assert png.stat().st_size > 10_000
    assert (
        cli.main(
            ["dataset", "show", str(small_dataset), "--sample", "10000000", "--min-robust", "0", "--out", str(png)]
        )
        == 2
    )
    assert cli.main(["dataset", "show", str(tmp_path)]) == 2
    assert "not a grasp6d dataset" in capsys.readouterr().err


def test_sampling_options_are_recorded_and_checked(small_dataset, tmp_path):
    from grasp6d.cli.generate import main

    m = json.loads((small_dataset / "manifest.json").read_text())
    assert m["config"]["sampling"]["spacing"] == 0.0 and m["config"]["sampling"]["step"] == pytest.approx(0.005)
    with pytest.raises(ValueError, match="another configuration"):
        generate(
            GenerateConfig(objects="procedural:3", **SMALL, sampling={"spacing": 0.02}), small_dataset, progress=False
        )
    assert (
        main(["--objects", "procedural:1", "--out", str(tmp_path / "bad"), "--sampling", "gap=1", "--no-progress"]) == 2
    )
    assert not (tmp_path / "bad").exists()
    out = tmp_path / "spaced"
    args = ["--objects", "procedural:1", "--out", str(out), "--grasps-per-object", "6", "--images-per-object", "1"]
    assert main([*args, "--shakes", "1", "--sampling", "spacing=0.02", "--no-progress"]) == 0
    assert json.loads((out / "manifest.json").read_text())["config"]["sampling"]["spacing"] == pytest.approx(0.02)


def test_sources_joined_by_plus_are_one_dataset_with_their_mix_recorded(tmp_path):
    from grasp6d.objects import discover

    refs = discover("procedural:2:5+fixtures")
    assert [r.kind for r in refs] == ["procedural"] * 2 + ["mesh"] * len(discover("fixtures"))
    with pytest.raises(ValueError, match="empty source"):
        discover("procedural:2+")
    m = generate(
        GenerateConfig(objects="procedural:2:5+fixtures", **{**SMALL, "grasps_per_object": 4}), tmp_path, progress=False
    )
    assert m["sources"] == [
        {"source": "procedural:2:5", "objects": 2, "kinds": ["procedural"]},
        {"source": "fixtures", "objects": len(refs) - 2, "kinds": ["mesh"]},
    ]
    assert m["done"] == len(refs)


def test_a_dataset_is_named_alike_wherever_its_sources_lie_and_old_names_are_kept(tmp_path, monkeypatch):
    import importlib
    import shutil

    import h5py

    from grasp6d.dataset.schema import path_config_hash

    gen = importlib.import_module("grasp6d.dataset.generate")  # the module (the package exports its function)

    tiny = {**SMALL, "grasps_per_object": 4, "images_per_object": 1, "shakes": 1}
    here, there = tmp_path / "a" / "meshes", tmp_path / "b" / "c" / "meshes"
    here.mkdir(parents=True)
    trimesh.creation.box((0.05, 0.04, 0.06)).export(here / "good.stl")
    (here / "empty.obj").write_text("")
    shutil.copytree(here, there)
    cfg = GenerateConfig(objects=str(here), **tiny)
    m1 = generate(cfg, tmp_path / "out1", workers=1, progress=False)
    m2 = generate(GenerateConfig(objects=str(there), **tiny), tmp_path / "out2", workers=1, progress=False)
    assert m1["config_hash"] == m2["config_hash"] != path_config_hash(cfg.to_dict())
    assert_same(shard_contents(tmp_path / "out1"), shard_contents(tmp_path / "out2"))
    # a dataset named by grasp6d 0.1.0, with the source's path: a resume renames it, simulating nothing
    out, old = tmp_path / "out1", path_config_hash(cfg.to_dict())
    (shard,) = (out / "shards").glob("*.h5")
    with h5py.File(shard, "r+") as f:
        f.attrs["config_hash"] = old
    (skip,) = (out / "shards").glob("*.skip.json")
    skip.write_text(json.dumps({**json.loads(skip.read_text()), "config_hash": old}))
    manifest = out / "manifest.json"
    manifest.write_text(json.dumps({**json.loads(manifest.read_text()), "config_hash": old}))
    monkeypatch.setattr(gen, "run_unit", lambda *a: pytest.fail("a kept shard was made again"))
    m3 = generate(cfg, out, workers=1, progress=False)
    assert m3["config_hash"] == m1["config_hash"] and m3["former_hashes"] == [old]
    assert (m3["done"], m3["grasps"], m3["labels"]) == (m1["done"], m1["grasps"], m1["labels"])
    assert_same(shard_contents(out), shard_contents(tmp_path / "out2"))
    data = DatasetFolder(out)
    assert data.is_named(old) and data.is_named(m1["config_hash"]) and not data.is_named("0" * 16)
    assert data.info()["former_hashes"] == [old] and DatasetFolder(tmp_path / "out2").info()["former_hashes"] == []
    assert generate(cfg, out, workers=1, progress=False)["former_hashes"] == [old]  # and keeps it
    with pytest.raises(ValueError, match="another configuration"):
        generate(GenerateConfig(objects=str(here), **{**tiny, "seed": 8}), out, workers=1, progress=False)


def test_the_manifest_kept_up_to_date_is_the_one_a_scan_writes(tmp_path, monkeypatch):
    import importlib

    gen = importlib.import_module("grasp6d.dataset.generate")
    src = tmp_path / "meshes"
    src.mkdir()
    trimesh.creation.box((0.05, 0.04, 0.06)).export(src / "good.stl")
    (src / "empty.obj").write_text("")  # a skip record among the shards
    out, kept, scanned = tmp_path / "out", [], []
    tiny = {**SMALL, "grasps_per_object": 4, "images_per_object": 1, "shakes": 1}
    cfg = GenerateConfig(objects=f"procedural:2+{src}", **tiny)
    update = gen._Progress.__call__

    def update_then_scan(self, summary):
        update(self, summary)
        kept.append((out / "manifest.json").read_text())
        gen.build_manifest(self.out, cfg, self.refs, self.mix, self.former)
        scanned.append((out / "manifest.json").read_text())

    monkeypatch.setattr(gen._Progress, "__call__", update_then_scan)
    generate(cfg, out, workers=1, progress=False)
    assert len(kept) == 4 and kept == scanned
    assert [json.loads(k)["done"] for k in kept] == [1, 2, 3, 4] and json.loads(kept[-1])["skipped"]


def test_a_run_without_a_bar_logs_where_it_stands(tmp_path, monkeypatch, capsys):
    import importlib

    gen = importlib.import_module("grasp6d.dataset.generate")
    monkeypatch.setattr(gen._Progress, "LOG_MINUTES", 0.0)
    tiny = {**SMALL, "grasps_per_object": 4, "images_per_object": 1, "shakes": 1}
    generate(GenerateConfig(objects="procedural:2", **tiny), tmp_path, workers=1, progress=False)
    lines = [x for x in capsys.readouterr().err.splitlines() if " generate: " in x]
    assert [x.split(" generate: ")[1].split(",")[0] for x in lines] == ["1/2 objects", "2/2 objects"]
    assert lines[0].endswith("h left") and "objects/h" in lines[0]


def test_the_model_card_names_sources_without_machine_paths():
    from grasp6d.evaluation.model_card import _generate_command, _mix

    cfg = GenerateConfig(
        objects="procedural:3:5+/some/where/random_urdfs",
        seed=2,
        sampling={"spacing": 0.02},
        simulation={"dt": 1 / 240},
    ).to_dict()
    cmd = _generate_command(cfg)
    assert "--objects procedural:3:5+random_urdfs" in cmd and "/some/where" not in cmd
    assert "--sampling spacing=0.02" in cmd and "--sim dt=" in cmd and "--sampling step" not in cmd
    mix = [
        {"source": "procedural:3:5", "objects": 3, "kinds": ["procedural"]},
        {"source": "random_urdfs", "objects": 7, "kinds": ["urdf"]},
    ]
    assert _mix({"sources": mix}, cfg) == "procedural:3:5: 3 (procedural) + random_urdfs: 7 (urdf)"
