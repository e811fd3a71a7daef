"""The golden reference of tests/test_bit_identity.py: hashes of what each stage makes from fixed
seeds, stage by stage (sampling, labels, images, objects, model outputs, planning, evaluation).

    python tests/golden/make_golden.py          # rewrites tests/golden/golden.json

Run it when an output changes on purpose (a new simulation default changes the labels, for
instance), and commit the new golden.json with the change that caused it; the test's failure
names the stage that changed. Arrays are hashed (dtype, shape and bytes), not the HDF5 files,
whose bytes also hold timings. The golden holds the platform it was made on (machine, numpy,
torch, scipy, trimesh): float results can differ in the last bit elsewhere, so the test skips,
saying why, on another platform.
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
import tempfile
from importlib import metadata
from pathlib import Path

import numpy as np

GOLDEN = Path(__file__).resolve().parent / "golden.json"


def array_hash(a) -> str:
    """dtype, shape and a digest of the bytes of an array."""
    a = np.ascontiguousarray(np.asarray(a))
    return f"{a.dtype.str}{list(a.shape)}:" + hashlib.sha256(a.tobytes()).hexdigest()[:20]


def json_hash(obj) -> str:
    return hashlib.sha256(json.dumps(obj, sort_keys=True, default=str).encode()).hexdigest()[:20]


def fingerprint() -> dict:
    """What float results depend on beyond the code: the machine, the CPU model (torch's kernels
    differ in the last bit between CPU models with the same instruction sets) and the numerical
    libraries."""
    flags, cpu = "", platform.processor()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        text = cpuinfo.read_text()
        words = set(text.split())
        flags = ",".join(f for f in ("avx2", "fma", "avx512f") if f in words)
        first_cpu = (line.partition(":") for line in text.split("\n\n")[0].splitlines())
        fields = {k.strip(): v.strip() for k, _, v in first_cpu}
        cpu = " ".join(fields.get(k, "?") for k in ("vendor_id", "cpu family", "model", "model name"))
    versions = {d: metadata.version(d) for d in ("numpy", "torch", "scipy", "trimesh", "manifold3d")}
    return {"machine": platform.machine(), "system": platform.system(), "cpu_flags": flags, "cpu": cpu, **versions}


def shard_hashes(root: Path) -> dict:
    """Per shard, the hashes of its arrays by stage, and of its attributes (timings excepted)."""
    import h5py

    stage_of = {"grasps/poses": "sampling", "grasps/line": "sampling"}
    out: dict = {}
    for path in sorted((root / "shards").glob("*.h5")):
        stages: dict[str, dict[str, str]] = {"sampling": {}, "labels": {}, "images": {}, "object": {}}
        with h5py.File(path, "r") as f:

            def visit(name, obj, stages=stages):
                if isinstance(obj, h5py.Dataset):
                    stage = stage_of.get(name) or {"grasps": "labels", "images": "images"}.get(
                        name.split("/")[0], "object"
                    )
                    stages[stage][name] = array_hash(obj[()])

            f.visititems(visit)
            attrs = {k: np.asarray(v).tolist() for k, v in f.attrs.items() if k not in ("seconds", "code_version")}
            stages["object"]["attrs"] = json_hash({k: np.asarray(v).tolist() for k, v in f["object"].attrs.items()})
        out[path.name] = {**stages, "attrs": json_hash(attrs)}
    manifest = json.loads((root / "manifest.json").read_text())
    manifest.pop("code_version")
    for o in manifest["objects"]:
        o.pop("seconds")
    out["manifest"] = json_hash(manifest)
    return out


def dataset(work: Path) -> dict:
    """`grasp6d generate` on three procedural objects."""
    from grasp6d import cli

    root = work / "ds"
    argv = ["generate", "--objects", "procedural:3:5", "--out", str(root), "--grasps-per-object", "40"]
    argv += ["--images-per-object", "4", "--seed", "3", "--workers", "1", "--no-progress"]
    assert cli.main(argv) == 0
    return shard_hashes(root)


def geometry() -> dict:
    """Qualified sampling, simulation, procedural meshes and depth images, through the API."""
    import grasp6d
    from grasp6d.geometry.depth import object_in_camera
    from grasp6d.objects import fixture_object
    from grasp6d.objects.procedural import make_mesh

    hand, box, bottle = grasp6d.Hand.default(), fixture_object("box"), fixture_object("bottle")
    poses = grasp6d.sample_qualified(hand, box, 30, seed=1)
    res = grasp6d.simulate(hand, box, poses, seed=2)
    sim = {k: array_hash(v) for k, v in sorted(res.arrays().items()) if k != "cpu_seconds"}
    sim["invalid_reason"] = json_hash(list(res.invalid_reason))
    R = grasp6d.random_rotations(3, seed=7)
    return {
        "sampling": array_hash(poses),
        "labels": sim,
        "procedural": {str(i): array_hash(make_mesh(5, i)[1].vertices) for i in range(12)},
        "images": {
            "random_rotations": array_hash(R),
            "render_depth": array_hash(grasp6d.render_depth(bottle, R)),
            "object_in_camera": array_hash(object_in_camera(R, grasp6d.Camera())),
        },
    }


def fixed_poses() -> np.ndarray:
    """Three pose inputs (x, y, z, roll, pitch, yaw) near the camera's view of the object."""
    rng = np.random.default_rng(0)
    return np.concatenate([rng.uniform(-0.1, 0.1, (3, 3)) + np.array([0, 0, 0.5]), rng.uniform(0, 6.28, (3, 3))], 1)


def model_and_planning(work: Path) -> dict:
    """The shipped model's outputs on fixed inputs, plans from fixed starts, the classifier
    evaluation on the fixture data, planning problems, and two tiny training runs."""
    import torch

    import grasp6d
    from grasp6d.dataset import DatasetFolder, make_splits
    from grasp6d.evaluation.classifier import classifier_splits, evaluate_classifier
    from grasp6d.evaluation.planner_study import make_problems
    from grasp6d.model import default_model_path, load_model
    from grasp6d.objects import fixture_object
    from grasp6d.planning import PlanConfig, Planner
    from grasp6d.poses import decode, encode
    from grasp6d.simulation import robust_after_shakes

    out: dict = {}
    hand, bottle = grasp6d.Hand.default(), fixture_object("bottle")
    model = load_model(default_model_path())
    camera = grasp6d.Camera.from_dict(model.config.camera)
    depth = grasp6d.render_depth(bottle, grasp6d.random_rotations(3, seed=7), camera=camera)
    with torch.no_grad():
        poses = encode(decode(fixed_poses()), model.config.encoding)  # in the shipped model's encoding
        logits = model(torch.from_numpy(depth)[:, None], torch.from_numpy(poses).float())
    out["shipped_model_logits"] = array_hash(logits.numpy())

    image = grasp6d.render_depth(bottle, np.eye(3)[None], camera=camera)[0]
    planner = Planner(model, hand, bottle, image, camera)
    starts = encode(planner.object_in_camera @ grasp6d.sample_qualified(hand, bottle, 4, seed=0))
    plans = {"BFGS": [planner.plan(starts[0])], "batch": planner.plan_batch(starts)}
    for k, method in ((1, "gradient"), (2, "L-BFGS-B"), (3, "scipy-BFGS")):
        config = PlanConfig(method=method, max_iter=10)
        plans[method] = [Planner(model, hand, bottle, image, camera, config=config).plan(starts[k])]
    out["plans"] = {
        name: [[array_hash(r.g), r.score, r.distance, r.iterations, r.evaluations] for r in rs]
        for name, rs in plans.items()
    }
    sim = robust_after_shakes(hand, bottle, [r.pose_object for r in plans["batch"]], seed=0)
    out["robust_after_shakes"] = json_hash({k: np.asarray(v).tolist() for k, v in sim.items()})
    objects = [fixture_object(n) for n in ("bottle", "box")]
    problems = make_problems(hand, objects, 3, seed=0, candidates=60)
    out["planning_problems"] = [[p.object_index, array_hash(p.start), array_hash(p.rotation)] for p in problems]

    data = DatasetFolder(Path(__file__).resolve().parents[2] / "fixtures" / "data")
    splits, _ = classifier_splits(None, model, data)
    out["classifier_splits"] = json_hash(json.loads(splits.to_json()))
    out["table_i"] = json_hash(evaluate_classifier(model, data, splits, images=6, grasps_per_image=10))
    ds = DatasetFolder(work / "ds")
    out["dataset_splits"] = json_hash(json.loads(make_splits(ds, seed=0, min_robust=1).to_json()))
    out["training"] = training(work)
    return out


def training(work: Path) -> dict:
    """Two epochs of a small network on a small synthetic dataset, one image per sample and four
    grasps per image: the weights, the metrics (timings excepted) and outputs on fixed inputs."""
    import torch

    from grasp6d import Camera
    from grasp6d.dataset import DatasetFolder, make_splits, write_synthetic_dataset
    from grasp6d.model import load_model
    from grasp6d.training import TrainConfig, train

    root = write_synthetic_dataset(
        work / "syn", objects=5, grasps_per_object=60, images_per_object=6, camera=Camera(width=48, height=48)
    )
    data = DatasetFolder(root)
    out: dict = {"splits": json_hash(json.loads(make_splits(data).to_json()))}
    depth = torch.from_numpy(np.stack([data.depth(0, j) for j in range(3)]))
    for group in (1, 4):
        run = work / f"run{group}"
        cfg = TrainConfig(
            data=str(root),
            out=str(run),
            epochs=2,
            batch=16,
            lr=3e-3,
            eval_images=4,
            eval_grasps=8,
            threads=1,
            workers=0,
            checkpoint_minutes=0,
            grasps_per_image=group,
            conv_channels=[8, 8, 8, 8],
            fc_hidden=[32, 16],
        )
        history = train(cfg, progress=False, log=lambda m: None)["history"]
        model = load_model(run)
        with torch.no_grad():
            logits = model(depth, torch.from_numpy(fixed_poses()).float())
        out[f"grasps_per_image_{group}"] = {
            "weights": {k: array_hash(v.numpy()) for k, v in sorted(model.state_dict().items())},
            "metrics": json_hash([{k: v for k, v in r.items() if "second" not in k} for r in history]),
            "logits": array_hash(logits.numpy()),
        }
    return out


def toy() -> dict:
    """Fifteen training steps of the toy problem's network."""
    from grasp6d.evaluation.toy import ToyConfig, train_toy

    net, _ = train_toy(ToyConfig(steps=15))
    return {k: array_hash(v.detach().numpy()) for k, v in sorted(net.state_dict().items())}


def compute(work: Path) -> dict:
    """Every stage's hashes (about 20 s on one core)."""
    import torch

    torch.set_num_threads(1)
    return {
        "dataset": dataset(work),
        "api": geometry(),
        "model": model_and_planning(work),
        "toy": toy(),
    }


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        golden = {"platform": fingerprint(), **compute(Path(tmp))}
    GOLDEN.write_text(json.dumps(golden, indent=1, sort_keys=True) + "\n")
    print(f"wrote {GOLDEN}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
