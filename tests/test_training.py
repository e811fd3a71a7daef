"""Training: the epoch sampler, a short run that lowers the loss and beats chance on held-out samples,
exact resume after a real SIGKILL, and clear errors. Uses a small synthetic dataset in the
generate() layout (48x48 images, narrower layers) so that everything runs in seconds on 2 cores."""

import dataclasses
import itertools
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import torch

from grasp6d import Camera
from grasp6d.dataset import DatasetFolder, Splits, make_splits, write_synthetic_dataset
from grasp6d.model import load_model
from grasp6d.training import CHECKPOINT, EpochSampler, PairDataset, TrainConfig, learning_rate, load_checkpoint, train

SMALL_NET = {"conv_channels": [16, 16, 16, 16], "fc_hidden": [256, 64]}
ARGS = [
    "--conv-channels",
    "16,16,16,16",
    "--fc-hidden",
    "256,64",
    "--batch",
    "32",
    "--lr",
    "3e-3",
    "--eval-images",
    "8",
    "--eval-grasps",
    "16",
    "--threads",
    "1",
    "--no-progress",
    "--checkpoint-minutes",
    "0",
]


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    return write_synthetic_dataset(
        tmp_path_factory.mktemp("syn"),
        objects=10,
        grasps_per_object=150,
        images_per_object=12,
        camera=Camera(width=48, height=48),
        seed=0,
    )


def test_synthetic_dataset_reads_like_a_generated_one(data_dir):
    data = DatasetFolder(data_dir)
    assert len(data) == 10 and data.camera.width == 48
    s = make_splits(data)
    assert len(s.seen) == 9 and len(s.unseen) == 1
    ds = PairDataset(data, s, "train")
    depth, pose, label = ds[0]
    assert depth.shape == (1, 48, 48) and pose.shape == (6,) and label.dtype == torch.int64


def test_every_part_is_balanced_per_object(data_dir):
    data = DatasetFolder(data_dir)
    s = make_splits(data)
    robust = data.label_code("robust")
    for part in ("grasp_train", "grasp_test", "grasp_unseen"):
        for i, g in getattr(s, part).items():
            y = data.labels(i)[g] == robust
            assert len(g) > 0 and 2 * int(y.sum()) == len(g), (part, i)
    assert set(s.grasp_train[s.seen[0]]).isdisjoint(s.grasp_test[s.seen[0]])


def test_loose_negatives_leave_the_paper_splits_alone_and_stay_on_the_training_side(data_dir):
    data = DatasetFolder(data_dir)
    paper, s = make_splits(data), make_splits(data, loose=True)
    assert paper.grasp_train_loose == {}
    assert dataclasses.replace(s, grasp_train_loose={}) == paper
    robust, failed, loose = (data.label_code(n) for n in ("robust", "failed", "loose"))
    n_loose = 0
    for i in s.seen:
        labels, g = data.labels(i), np.asarray(s.grasp_train_loose[i])
        y = labels[g]
        assert 2 * int((y == robust).sum()) == len(g) > 0 and np.isin(y, (robust, failed, loose)).all()
        assert set(g).isdisjoint(s.grasp_test[i])  # no held-out grasp is learned
        assert set(g[y != loose]) <= set(s.grasp_train[i])
        n_loose += int((y == loose).sum())
    assert n_loose > 0
    assert Splits.from_json(s.to_json()) == s
    assert "grasp_train_loose" not in json.loads(paper.to_json())  # as splits.json was before the field
    assert Splits.from_json(paper.to_json()) == paper
    ds = PairDataset(data, dataclasses.replace(s, grasp_train=s.grasp_train_loose), "train")
    *_, labels = ds.batch(np.arange(len(ds)))
    assert labels.sum() * 2 == len(ds)  # loose grasps count as label 0


def test_epoch_sampler_is_a_pass_over_the_grasps_and_restarts_anywhere(data_dir):
    data = DatasetFolder(data_dir)
    ds = PairDataset(data, make_splits(data), "train")
    s = EpochSampler(ds, seed=3, epoch=0)
    order = s.order()
    assert len(order) == sum(len(g) for g in ds.grasps)
    pairs = [ds.locate(int(k)) for k in order]
    assert len({(o, g) for o, _, g in pairs}) == len(order)  # every grasp exactly once
    assert np.array_equal(order, EpochSampler(ds, seed=3, epoch=0).order())
    assert not np.array_equal(order, EpochSampler(ds, seed=3, epoch=1).order())
    assert list(EpochSampler(ds, seed=3, epoch=0, start=40)) == order[40:].tolist()
    longer = EpochSampler(ds, seed=3, epoch=0, length=int(2.5 * len(order))).order()
    assert len(longer) == int(2.5 * len(order)) and np.array_equal(longer[: len(order)], order)


def test_grouped_sampler_shares_images_and_batches_equal_the_expanded_ones(data_dir):
    from grasp6d.model import MixinCNN, ModelConfig
    from grasp6d.training import ImageBatches, as_batch, make_optimizer, train_step

    data = DatasetFolder(data_dir)
    ds = PairDataset(data, make_splits(data), "train")
    order = EpochSampler(ds, seed=3, epoch=0, group=8).order()
    pairs = np.array([ds.locate(int(k)) for k in order])
    assert len(order) == sum(len(g) for g in ds.grasps)
    assert len({(o, g) for o, _, g in pairs}) == len(order)  # every grasp exactly once
    images = {(o, i) for o, i, _ in pairs}
    assert len(images) <= sum(int(np.ceil(len(g) / 8)) for g in ds.grasps)  # one image per run of 8
    assert np.array_equal(order, EpochSampler(ds, seed=3, epoch=0, group=8).order())
    loader = torch.utils.data.DataLoader(
        ImageBatches(ds), batch_size=64, sampler=EpochSampler(ds, 3, 0, group=8), collate_fn=as_batch
    )
    depth, image, pose, label = next(iter(loader))
    assert depth.shape[0] <= 64 // 8 + 2 and image.shape == (64,) and pose.shape == (64, 6)
    d_ref, p_ref, y_ref = torch.utils.data.default_collate(ds.__getitems__(order[:64].tolist()))
    assert torch.equal(depth[image], d_ref) and torch.equal(pose, p_ref) and torch.equal(label, y_ref)
    # one conv pass per image: the same loss and the same gradients as the expanded batch (the
    # gradients, not the weights after the step: Adam's first step is lr * sign(g), which a
    # rounding difference flips where a component of g is near zero)
    torch.manual_seed(0)
    a = MixinCNN(ModelConfig.from_camera(data.camera, **SMALL_NET))
    b = MixinCNN(ModelConfig.from_camera(data.camera, **SMALL_NET))
    b.load_state_dict(a.state_dict())
    la, _ = train_step(a, make_optimizer(a), depth, pose, label, image=image)
    lb, _ = train_step(b, make_optimizer(b), d_ref, p_ref, y_ref)
    assert la == pytest.approx(lb, rel=1e-5)
    for (n, pa), pb in zip(a.named_parameters(), b.parameters(), strict=True):
        assert pa.grad is not None and pb.grad is not None and pb.grad.abs().max() > 0, n
        torch.testing.assert_close(pa.grad, pb.grad, rtol=1e-4, atol=1e-5 * float(pb.grad.abs().max()), msg=n)


def test_learning_rate_schedule():
    cfg = TrainConfig(data="", out="", lr=1e-3)
    lrs = [learning_rate(cfg, s, 1000) for s in range(1000)]
    assert lrs[0] < lrs[19] == pytest.approx(1e-3) and lrs[-1] == pytest.approx(2e-5)
    assert all(a >= b for a, b in itertools.pairwise(lrs[20:]))


@pytest.fixture(scope="module")
def trained_run(data_dir, tmp_path_factory):
    cfg = TrainConfig(
        data=str(data_dir),
        out=str(tmp_path_factory.mktemp("trained") / "run"),
        epochs=12,
        batch=32,
        lr=3e-3,
        eval_images=0,
        eval_grasps=0,
        threads=1,
        workers=0,
        checkpoint_minutes=0,
        **SMALL_NET,
    )
    return cfg, train(cfg, progress=False, log=lambda m: None)


def test_training_lowers_the_loss_and_beats_chance(data_dir, trained_run):
    cfg, res = trained_run
    h = res["history"]
    assert res["finished"] and len(h) == 12 and h[-1]["step"] == 12 * 17  # ~200 steps of 32
    assert h[-1]["train_loss"] < h[0]["train_loss"] - 0.1, [r["train_loss"] for r in h]
    # held out: images, grasps and an object the training never saw
    held = [h[-1][k] for k in ("image_test_grasp_test_accuracy", "image_train_grasp_test_accuracy", "unseen_accuracy")]
    assert np.mean(held) > 0.65, held
    run = Path(cfg.out)
    for name in (
        "model.safetensors",
        "model.json",
        "splits.json",
        "train_config.json",
        "metrics.csv",
        "metrics.jsonl",
        CHECKPOINT,
    ):
        assert (run / name).is_file(), name
    assert len((run / "metrics.jsonl").read_text().splitlines()) == 12
    assert (run / "metrics.csv").read_text().splitlines()[0].startswith("epoch,step,lr,train_loss")
    splits = Splits.from_json((run / "splits.json").read_text())
    assert splits.unseen == make_splits(DatasetFolder(data_dir)).unseen
    m = load_model(run)
    assert m.config.provenance["data_hash"] == DatasetFolder(data_dir).manifest["config_hash"]
    assert (m.config.provenance["data"], m.config.provenance["run"]) == (data_dir.name, "run")  # names, not paths
    assert m.info["epoch"] == 12
    state = load_checkpoint(run / CHECKPOINT)  # weights-only loading
    assert state["epoch"] == 12 and state["pos"] == 0
    again = train(cfg, progress=False, log=lambda m: None)  # finished: nothing to do
    assert again["finished"] and again["new_epochs"] == 0 and again["history"] == h


def weights(run: Path) -> dict:
    from safetensors.torch import load_file

    return load_file(str(run / "model.safetensors"))


def cli(data_dir, run, *extra):
    return [sys.executable, "-m", "grasp6d.cli", "train", "--data", str(data_dir), "--out", str(run), *ARGS, *extra]


def test_killed_and_resumed_run_ends_with_the_same_weights(data_dir, tmp_path):
    common = ["--epochs", "2", "--checkpoint-every", "4", "--dropout", "0.1", "--seed", "5", "--grasps-per-image", "4"]
    ref, run = tmp_path / "ref", tmp_path / "run"
    subprocess.run(cli(data_dir, ref, *common, "--workers", "0"), check=True, capture_output=True, timeout=300)
    # the same run, killed with SIGKILL after a checkpoint within the 2nd (last) epoch, then resumed (with a
    # loader worker this time: the batches must not depend on it)
    p = subprocess.Popen(
        cli(data_dir, run, *common, "--workers", "0"), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    t0, killed_at = time.monotonic(), None
    while time.monotonic() - t0 < 300 and p.poll() is None:
        if (run / CHECKPOINT).exists():
            try:
                st = torch.load(run / CHECKPOINT, weights_only=True)
            except Exception:  # being replaced
                st = None
            if st is not None and st["epoch"] == 1 and st["pos"] >= 4:
                time.sleep(0.3)
                p.send_signal(signal.SIGKILL)
                killed_at = (st["epoch"], st["pos"])
                break
        time.sleep(0.05)
    p.wait(timeout=60)
    assert killed_at is not None, "the run ended before it could be killed"
    assert p.returncode == -signal.SIGKILL
    r = subprocess.run(
        cli(data_dir, run, *common, "--workers", "1"), capture_output=True, text=True, timeout=300, check=False
    )
    assert r.returncode == 0, r.stderr
    assert "resuming" in r.stderr
    a, b = weights(ref), weights(run)
    assert sorted(a) == sorted(b)
    for k in a:
        assert torch.equal(a[k], b[k]), k
    la = [json.loads(x) for x in (ref / "metrics.jsonl").read_text().splitlines()]
    lb = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines()]
    assert [x["train_loss"] for x in la] == [x["train_loss"] for x in lb]
    assert [x["unseen_accuracy"] for x in la] == [x["unseen_accuracy"] for x in lb]
    # the measured part "train" has a name of its own: the epoch's running train_* figures stay
    assert {"train_loss", "train_accuracy", "image_train_grasp_train_accuracy"} <= set(la[-1])


def test_stop_at_max_steps_then_resume_in_process(data_dir, tmp_path):
    base = dict(
        data=str(data_dir),
        epochs=2,
        batch=32,
        lr=3e-3,
        eval_images=4,
        eval_grasps=8,
        threads=1,
        workers=0,
        checkpoint_minutes=0,
        **SMALL_NET,
    )
    full = train(TrainConfig(out=str(tmp_path / "a"), **base), progress=False, log=lambda m: None)
    part = train(TrainConfig(out=str(tmp_path / "b"), max_steps=7, **base), progress=False, log=lambda m: None)
    assert not part["finished"] and part["step"] == 7
    rest = train(TrainConfig(out=str(tmp_path / "b"), **base), progress=False, log=lambda m: None)
    assert rest["finished"] and rest["step"] == full["step"]
    a, b = weights(tmp_path / "a"), weights(tmp_path / "b")
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_init_starts_from_a_models_weights_and_refuses_what_would_not_fit(data_dir, trained_run, tmp_path):
    from grasp6d.model.files import weights_digest

    cfg, _ = trained_run
    quiet = lambda m: None  # noqa: E731
    base = dict(
        data=str(data_dir),
        epochs=1,
        batch=32,
        lr=1e-12,  # too small to move the weights: a run ends where it began
        schedule="constant",
        weight_decay=0.0,
        eval_images=2,
        eval_grasps=4,
        threads=1,
        workers=0,
        checkpoint_minutes=0,
        **SMALL_NET,
    )
    train(TrainConfig(out=str(tmp_path / "ft"), init=cfg.out, **base), progress=False, log=quiet)
    train(TrainConfig(out=str(tmp_path / "fresh"), **base), progress=False, log=quiet)
    start, ft, fresh = weights(Path(cfg.out)), weights(tmp_path / "ft"), weights(tmp_path / "fresh")
    assert all(torch.allclose(ft[k], start[k], rtol=0, atol=1e-9) for k in start)
    assert not all(torch.allclose(fresh[k], start[k], rtol=0, atol=1e-3) for k in start)
    init = load_model(tmp_path / "ft").config.provenance["init"]
    assert init["digest"] == weights_digest(cfg.out) and init["provenance"]["split_seed"] == cfg.split_seed
    with pytest.raises(ValueError, match="another network"):
        train(TrainConfig(out=str(tmp_path / "r1"), init=cfg.out, **{**base, "fc_hidden": [128, 64]}), progress=False)
    with pytest.raises(ValueError, match="test parts"):
        train(TrainConfig(out=str(tmp_path / "r2"), init=cfg.out, split_seed=1, **base), progress=False, log=quiet)
    with pytest.raises(FileNotFoundError):
        train(TrainConfig(out=str(tmp_path / "r3"), init=str(tmp_path / "none"), **base), progress=False, log=quiet)
    assert not any((tmp_path / r).exists() for r in ("r1", "r2", "r3"))  # refused before anything was written
    # a resume keeps its starting weights: none, or others, are refused before anything is written
    before = (tmp_path / "ft" / "train_config.json").read_text()
    with pytest.raises(ValueError, match="same --init"):
        train(TrainConfig(out=str(tmp_path / "ft"), **base), progress=False, log=quiet)
    assert (tmp_path / "ft" / "train_config.json").read_text() == before


def test_the_same_configuration_with_other_objects_is_other_data(data_dir, trained_run, tmp_path):
    import shutil

    from grasp6d.evaluation.classifier import classifier_splits

    cfg, _ = trained_run
    part = tmp_path / "part"  # the generation not finished: its last object missing
    shutil.copytree(data_dir, part)
    m = json.loads((part / "manifest.json").read_text())
    (part / m["objects"].pop()["shard"]).unlink()
    m["done"] -= 1
    (part / "manifest.json").write_text(json.dumps(m))
    data, whole, model = DatasetFolder(part), DatasetFolder(data_dir), load_model(cfg.out)
    prov = model.config.provenance
    assert data.is_named(prov["data_hash"]) and not data.holds(prov) and whole.holds(prov)
    before = {k: v for k, v in prov.items() if k != "data_objects"}  # a model from before the digest was kept
    assert whole.holds(before) and not data.holds(before)
    with pytest.raises(ValueError, match="other objects"):
        classifier_splits(cfg.out, model, data)  # its splits would index other objects
    base = {"epochs": 1, "batch": 32, "eval_images": 2, "eval_grasps": 4, "threads": 1, "workers": 0}
    base |= {"checkpoint_minutes": 0}
    with pytest.raises(ValueError, match="other objects"):
        train(TrainConfig(data=str(part), out=str(tmp_path / "ft"), init=cfg.out, **base, **SMALL_NET), progress=False)
    run = tmp_path / "run"
    train(TrainConfig(data=str(data_dir), out=str(run), max_steps=2, **base, **SMALL_NET), progress=False)
    with pytest.raises(ValueError, match="other objects"):
        train(TrainConfig(data=str(part), out=str(run), **base, **SMALL_NET), progress=False)


def test_the_model_cards_command_names_no_folder_of_this_machine():
    from grasp6d.evaluation.model_card import _init_line, _train_command

    tc = {"argv": ["grasp6d", "train", "--data", "/d/x", "--out", "/r/y", "--init", "/m/z", "--epochs", "6"]}
    assert _train_command({**tc, "data": "/d/x", "out": "/r/y"}) == (
        "grasp6d train --data DATA --out RUN --init INIT --epochs 6"
    )
    line = _init_line({"file": "run/model.safetensors", "digest": "ab", "provenance": {"run": "r", "data_hash": "h"}})
    assert line and "`run/model.safetensors`" in line[0] and "`h`" in line[0] and not _init_line(None)


def test_a_run_with_loose_negatives_learns_its_own_part_and_measures_the_papers(data_dir, tmp_path):
    cfg = TrainConfig(
        data=str(data_dir),
        out=str(tmp_path / "run"),
        epochs=1,
        negatives="failed+loose",
        eval_images=2,
        eval_grasps=4,
        threads=1,
        workers=0,
        checkpoint_minutes=0,
        **SMALL_NET,
    )
    res = train(cfg, progress=False, log=lambda m: None)
    splits = Splits.from_json((tmp_path / "run" / "splits.json").read_text())
    assert splits == make_splits(DatasetFolder(data_dir), loose=True)
    # an epoch is one pass over the loose-negative training grasps (as many as the paper's: both
    # are twice the robust ones, but not the same grasps)
    assert res["history"][-1]["samples"] == sum(len(g) for g in splits.grasp_train_loose.values())
    assert splits.grasp_train_loose != splits.grasp_train and "unseen_accuracy" in res["history"][-1]


def test_clear_errors(data_dir, tmp_path):
    def quiet(m):
        return None

    with pytest.raises(FileNotFoundError, match="not a grasp6d dataset"):
        train(TrainConfig(data=str(tmp_path / "nothing"), out=str(tmp_path / "r0")), progress=False, log=quiet)
    empty = tmp_path / "empty"
    empty.mkdir()
    m = json.loads((Path(data_dir) / "manifest.json").read_text())
    (empty / "manifest.json").write_text(json.dumps({**m, "objects": [], "labels": {}}))
    with pytest.raises(ValueError, match="has no objects"):
        train(TrainConfig(data=str(empty), out=str(tmp_path / "r1")), progress=False, log=quiet)
    with pytest.raises(ValueError, match="no training samples"):
        train(TrainConfig(data=str(data_dir), out=str(tmp_path / "r2"), min_robust=10_000), progress=False, log=quiet)
    base = dict(
        data=str(data_dir),
        out=str(tmp_path / "r3"),
        epochs=1,
        eval_images=2,
        eval_grasps=4,
        threads=1,
        workers=0,
        max_steps=1,
        **SMALL_NET,
    )
    train(TrainConfig(**base), progress=False, log=quiet)
    with pytest.raises(ValueError, match="other settings"):
        train(TrainConfig(**{**base, "lr": 0.1}), progress=False, log=quiet)
    with pytest.raises(ValueError, match="batch must be a positive integer"):
        train(TrainConfig(**{**base, "batch": 0}), progress=False, log=quiet)
    with pytest.raises(ValueError, match=r"other settings.*negatives"):
        train(TrainConfig(**{**base, "negatives": "failed+loose"}), progress=False, log=quiet)
    with pytest.raises(ValueError, match="soft labels cover robust and failed grasps only"):
        train(TrainConfig(**{**base, "negatives": "failed+loose", "target": "soft"}), progress=False, log=quiet)
    if not torch.cuda.is_available():
        with pytest.raises(RuntimeError, match="no CUDA GPU"):
            train(TrainConfig(**{**base, "device": "cuda"}), progress=False, log=quiet)
    r = subprocess.run(
        [
            sys.executable,
            "-m",
            "grasp6d.cli",
            "train",
            "--data",
            str(tmp_path / "nothing"),
            "--out",
            str(tmp_path / "r4"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert r.returncode == 2 and "not a grasp6d dataset" in r.stderr


# --- classifier evaluation (Table I) of the trained run ---------------------------------------


def test_metrics_against_brute_force():
    from grasp6d.model.measure import binary_metrics, calibration_bins, per_object, roc_auc

    rng = np.random.default_rng(0)
    y = rng.integers(0, 2, 300)
    p = np.clip(0.5 * y + 0.5 * rng.random(300) - 0.1, 0, 1).round(2)  # ties on purpose
    pos, neg = p[y == 1], p[y == 0]
    brute = np.mean([(a > b) + 0.5 * (a == b) for a in pos for b in neg])
    assert roc_auc(p, y) == pytest.approx(brute)
    m = binary_metrics(p, y)
    pred = p >= 0.5
    assert m["accuracy"] == pytest.approx(np.mean(pred == y))
    assert m["precision"] == pytest.approx((pred & (y == 1)).sum() / pred.sum())
    assert m["recall"] == pytest.approx((pred & (y == 1)).sum() / (y == 1).sum())
    lo, hi = m["accuracy_ci95"]
    assert lo <= m["accuracy"] <= hi
    objects = rng.integers(0, 3, 300)
    by = per_object(p, y, objects, ["a", "b", "c"])
    for k, name in enumerate("abc"):
        s, yk = objects == k, y[objects == k] == 1
        assert by[name]["pairs"] == s.sum() and by[name]["accuracy"] == pytest.approx(np.mean(pred[s] == yk))
        assert by[name]["recall"] == pytest.approx(pred[s][yk].mean())
        assert by[name]["specificity"] == pytest.approx((~pred[s][~yk]).mean())
    q = rng.random(20000)
    assert calibration_bins(q, rng.random(20000) < q)["ece"] < 0.02  # calibrated by construction
    assert calibration_bins(np.full(100, 0.9), np.zeros(100))["ece"] == pytest.approx(0.9)


def test_evaluate_classifier_table_json_and_figure(data_dir, trained_run, tmp_path, capsys):
    from grasp6d.cli.evaluate import classifier as classifier_main
    from grasp6d.evaluation.paper import TABLE_I as PAPER_CLASSIFIER

    cfg, _ = trained_run
    out = tmp_path / "eval.json"
    assert (
        classifier_main(
            [
                "--model",
                cfg.out,
                "--data",
                str(data_dir),
                "--json",
                str(out),
                "--images",
                "0",
                "--grasps-per-image",
                "0",
                "--no-progress",
                "--threads",
                "1",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "Table I" in text and "(88.9)" in text and "(88.7)" in text and "paper 83.3 %" in text
    res = json.loads(out.read_text())
    assert res["mode"] == "training splits" and res["paper"] == PAPER_CLASSIFIER
    swap = res["parts"]["unseen"]["image_swap"]  # the unseen objects' images swapped between them
    assert swap["pairs"] == 0 or (0.0 <= swap["mean_abs_dp"] <= 1.0 and 0.0 <= swap["accuracy_swapped"] <= 1.0)
    assert (out.parent / res["figure"]).read_bytes()[:4] == b"\x89PNG"  # relative to the JSON's folder
    # no path of this machine: the run's folder and file, the dataset's folder name
    assert res["model"] == f"{Path(cfg.out).name}/model.safetensors" and res["data"] == data_dir.name
    assert not any(Path(res[k]).is_absolute() for k in ("model", "data", "figure"))
    data = DatasetFolder(data_dir)
    splits = Splits.from_json((Path(cfg.out) / "splits.json").read_text())
    held = []
    for part, m in res["parts"].items():
        ds = PairDataset(data, splits, part)
        assert m["n"] == len(ds), part  # --images 0 --grasps-per-image 0: every pair of the part
        for k in ("precision", "recall", "roc_auc", "ece", "accuracy_ci95"):
            assert k in m
        if part != "train":
            held.append(m["accuracy"])
    assert min(held) > 0.6, held
    # the same figure through the training loader's path (PairDataset -> model.forward)
    from grasp6d.training import predict

    model = load_model(cfg.out)
    ds = PairDataset(data, splits, "unseen")
    p, y = predict(model, torch.utils.data.DataLoader(ds, batch_size=256), "cpu")
    assert res["parts"]["unseen"]["accuracy"] == pytest.approx(float(((p >= 0.5) == (y == 1)).mean()), abs=1e-9)
    # the unseen objects one by one: every unseen object named, their pairs adding up to the part's
    by = res["parts"]["unseen"]["by_object"]
    assert sorted(by) == sorted(data.key(i) for i in splits.unseen)
    assert sum(m["pairs"] for m in by.values()) == res["parts"]["unseen"]["n"]
    weighted = sum(m["pairs"] * m["accuracy"] for m in by.values()) / res["parts"]["unseen"]["n"]
    assert weighted == pytest.approx(res["parts"]["unseen"]["accuracy"], abs=1e-12)
    assert f"hardest unseen objects (of {len(by)})" in text
    # the labels' mix, loose included: every robust, loose and failed grasp of the unseen objects with 5
    # images each (the default)
    mix = res["label_mix"]
    labels = {n: data.label_code(n) for n in ("robust", "loose", "failed")}
    n_grasps = {n: sum(int((data.labels(i) == c).sum()) for i in splits.unseen) for n, c in labels.items()}
    assert {n: m["pairs"] for n, m in mix["labels"].items()} == {n: 5 * k for n, k in n_grasps.items()}
    assert mix["labels"]["loose"]["pairs"] > 0 and "loose" in text and "the top 1 / 5 / 20 %" in text
    for t in mix["top"].values():
        assert sum(t.values()) == pytest.approx(1.0)
    assert mix["labels"]["robust"]["mean_p"] > mix["labels"]["failed"]["mean_p"]
    from grasp6d.model.measure import label_mix

    few = label_mix(model, data, splits.seen, images=2, max_objects=3)
    assert few["objects"] == 3 and few == label_mix(model, data, splits.seen, images=2, max_objects=3)
    # shipping it: float16 weights + model card; the shipped file reproduces the card's figures
    from grasp6d.evaluation.classifier import classifier_splits, evaluate_classifier
    from grasp6d.evaluation.model_card import export_model

    check = write_synthetic_dataset(
        tmp_path / "check",
        objects=3,
        grasps_per_object=150,
        images_per_object=6,
        camera=Camera(width=48, height=48),
        seed=9,
    )
    paths = export_model(
        cfg.out, data_dir, out, tmp_path / "ship", name="m", check_data=check, notes="trained on a toy set"
    )
    card = Path(paths["card"]).read_text()
    assert "On the fixture data" in card and "trained on a toy set" in card
    assert "grasp6d train" in card and "| image train |" in card and "(88.9)" in card and "Unseen objects:" in card
    shipped = load_model(paths["model"])
    sp, mode = classifier_splits(paths["model"], shipped, data)
    assert mode.startswith("training splits")  # provenance kept: recomputed from the split seed
    again = evaluate_classifier(shipped, data, sp, images=0, grasps_per_image=0)
    for part, m in again.items():
        assert abs(m["accuracy"] - res["parts"][part]["accuracy"]) < 0.01, part  # float16 weights: within 1 point
    from grasp6d.evaluation.model_card import fixture_check

    fc = shipped.info["fixture_check"]
    assert fc["pairs"] > 0 and fc["objects"] == 3
    assert fixture_check(shipped, check)["accuracy"] == pytest.approx(fc["accuracy"], abs=1e-9)


def test_evaluate_on_other_data_counts_every_object_unseen(trained_run, tmp_path, capsys):
    from grasp6d.cli.evaluate import classifier as classifier_main

    cfg, _ = trained_run
    other = write_synthetic_dataset(
        tmp_path / "other",
        objects=3,
        grasps_per_object=150,
        images_per_object=6,
        camera=Camera(width=48, height=48),
        seed=42,
    )
    out = tmp_path / "o.json"
    assert (
        classifier_main(
            ["--model", cfg.out + "/model.safetensors", "--data", str(other), "--json", str(out), "--no-progress"]
        )
        == 0
    )
    res = json.loads(out.read_text())
    assert res["mode"].startswith("all objects unseen")
    assert all(res["parts"][p]["n"] == 0 for p in res["parts"] if p != "unseen")
    assert res["parts"]["unseen"]["objects"] == 3
    assert "n/a" in capsys.readouterr().out
    big = write_synthetic_dataset(tmp_path / "big", objects=1, grasps_per_object=20, images_per_object=2, seed=1)
    assert classifier_main(["--model", cfg.out, "--data", str(big), "--no-progress"]) == 2
    assert "takes 48x48 images" in capsys.readouterr().err
    assert classifier_main(["--model", str(tmp_path / "none"), "--data", str(other), "--no-progress"]) == 2
    assert "no model at" in capsys.readouterr().err
