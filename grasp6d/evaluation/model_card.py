"""Shipping a trained run: float16 weights and a model card (the data's generation, the training
command and settings, Table I beside the paper's, and the figures on data it never saw)."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import torch

from ..dataset.reader import DatasetFolder
from ..geometry.depth import Camera
from ..geometry.hand import Hand
from ..geometry.sampling import sampling_defaults
from ..model.files import load_model, save_model
from ..model.network import MixinCNN
from ..objects.sources import portable_source
from ..simulation import default_params
from ..training.config import TrainConfig
from ..training.loop import TRAIN_CONFIG
from .classifier import classifier_splits, evaluate_classifier


def fixture_check(model: MixinCNN, data: str | Path, threads: int | None = 1) -> dict:
    """The model's figures on a dataset it never saw (every pair of every object, all unseen):
    what a shipped model's card states about the fixture data and what a test recomputes."""
    d = DatasetFolder(data)
    splits, mode = classifier_splits(None, model, d)
    if threads:
        torch.set_num_threads(threads)
    m = evaluate_classifier(model, d, splits, images=0, grasps_per_image=0, progress=False)["unseen"]
    return {
        "data": Path(data).name,
        "config_hash": d.manifest["config_hash"],
        "objects": m.get("objects"),
        "pairs": m["n"],
        "accuracy": m["accuracy"],
        "roc_auc": m["roc_auc"],
        "precision": m["precision"],
        "recall": m["recall"],
        "mode": mode,
    }


def _train_command(tc: dict) -> str:
    """The training command of a run's train_config.json, its folders as placeholders: the
    command is what matters, not this machine's paths."""
    argv = list(tc.get("argv", [])[1:])
    if argv[:1] == ["train"]:  # run through the `grasp6d` dispatcher
        argv = argv[1:]
    places = {str(tc.get("data")): "DATA", str(tc.get("out")): "RUN"}
    argv = ["INIT" if before == "--init" else places.get(a, a) for before, a in zip(["", *argv], argv, strict=False)]
    return " ".join(["grasp6d", "train", *argv])


def _generate_command(cfg: dict) -> str:
    """The command that makes the dataset again: every option that differs from the defaults,
    the object source with folders by their names."""
    gen = [
        "grasp6d generate",
        f"--objects {portable_source(cfg['objects'])}",
        "--out DATA",
        f"--grasps-per-object {cfg.get('grasps_per_object')}",
        f"--images-per-object {cfg.get('images_per_object')}",
        f"--seed {cfg.get('seed')}",
        f"--shakes {cfg.get('shakes')}",
    ]
    if cfg.get("compression"):
        gen.append(f"--compression {cfg['compression']}")
    camera = Camera().to_dict()
    for key, value in cfg.get("camera", {}).items():
        if value != camera.get(key):
            gen.append(f"--camera {key}={value}")
    if cfg.get("scale") is not None:
        gen.append(f"--scale {cfg['scale']}")
    hand = Hand.from_record(cfg.get("hand"))
    if not hand.is_default:
        shipped = hand.name in Hand.names() and hand.same_as(Hand.shipped(hand.name))
        gen.append(f"--hand {hand.name}" if shipped else f"--hand {hand.name}.urdf --actuation {hand.name}.hand.json")
    sampling, sim = sampling_defaults(hand), default_params(hand)
    for key, value in cfg.get("sampling", {}).items():
        if key in sampling and value != sampling[key] and not (key == "closing" and tuple(value) == sampling[key]):
            gen.append(f"--sampling {key}={value}")
    for key, value in cfg.get("simulation", {}).items():
        if key in sim and value != sim[key]:
            gen.append(f"--sim {key}={value}")
    return " ".join(gen)


def export_model(
    run: str | Path,
    data: str | Path,
    evaluation: str | Path,
    dest: str | Path,
    name: str = "mixin_cnn",
    check_data: str | Path | None = None,
    notes: str = "",
) -> dict:
    """Writes ``dest/<name>.safetensors`` (float16 weights, config and provenance inside),
    ``dest/<name>.json`` and ``dest/<name>.md``, the model card, with the Table I figures of
    `evaluation` (the JSON of `grasp6d evaluate classifier`) beside the paper's. Returns the paths."""
    run, dest = Path(run), Path(dest)
    model = load_model(run)
    d = DatasetFolder(data)
    if not d.check_holds(model.config.provenance, str(run)):
        raise ValueError(
            f"{run} was not trained on {data} (data hash {model.config.provenance.get('data_hash')} vs {d.manifest['config_hash']})"
        )
    ev = json.loads(Path(evaluation).read_text())
    tc = json.loads((run / TRAIN_CONFIG).read_text())
    history = [json.loads(x) for x in (run / "metrics.jsonl").read_text().splitlines() if x.strip()]
    dest.mkdir(parents=True, exist_ok=True)
    info = {
        "epochs": len(history),
        "train_command": _train_command(tc),
        "data_manifest_hash": d.manifest["config_hash"],
        **({"init": model.config.provenance["init"]} if "init" in model.config.provenance else {}),
        "evaluation": {
            p: {k: m.get(k) for k in ("accuracy", "accuracy_ci95", "precision", "recall", "roc_auc", "ece", "n")}
            for p, m in ev["parts"].items()
        },
    }
    if check_data is not None:  # measured on the weights as shipped: rounded to float16 (load_model casts back)
        shipped = copy.deepcopy(model)
        shipped.load_state_dict({k: v.half().float() for k, v in model.state_dict().items()})
        info["fixture_check"] = fixture_check(shipped, check_data)
    path = save_model(model, dest / f"{name}.safetensors", metadata=info, dtype=torch.float16)
    card = model_card(name, path.name, d, ev, tc, history, info, notes)
    (dest / f"{name}.md").write_text(card)
    return {"model": str(path), "config": str(path.with_suffix(".json")), "card": str(dest / f"{name}.md")}


def model_card(
    name: str, weights: str, d: DatasetFolder, ev: dict, tc: dict, history: list, info: dict, notes: str = ""
) -> str:
    """The model card's Markdown."""
    lines = [
        f"# Model card: {name}",
        "",
        "The paper's mix-in CNN (Zhou & Hauser IV.A) trained by this project's pipeline on data it generated.",
        f"Weights: `{weights}` (safetensors, float16; `grasp6d.model.load_model` loads it without executing code).",
        "",
        *_data_section(d),
        "",
        *_training_section(info, tc, history),
        "",
        *_table_section(ev),
    ]
    fc = info.get("fixture_check")
    if fc:
        lines += [
            "",
            "## On the fixture data (objects it never saw)",
            "",
            f"`{fc['data']}` (config `{fc['config_hash']}`): {fc['objects']} objects, {fc['pairs']} balanced pairs: accuracy "
            f"{100 * fc['accuracy']:.1f} %, ROC AUC {fc['roc_auc']:.3f}, precision {100 * fc['precision']:.1f} %, recall "
            f"{100 * fc['recall']:.1f} % (float16 weights as shipped; `tests/test_shipped_model.py` recomputes these).",
        ]
    if notes:
        lines += ["", "## Notes", "", notes.strip()]
    return "\n".join(lines) + "\n"


def _data_section(d: DatasetFolder) -> list[str]:
    info_d, cfg = d.info(), d.manifest["config"]
    return [
        "## Data",
        "",
        f"- generation: `{_generate_command(cfg)}` (manifest hash `{d.manifest['config_hash']}`, grasp6d {d.manifest.get('code_version')})",
        f"- full generation config: `{json.dumps(_portable_config(cfg), sort_keys=True)}`",
        f"- hand: {_hand_line(cfg)}",
        f"- objects: {info_d['objects']} ({_mix(d.manifest, cfg)}); grasps {info_d['grasps']}, images {info_d['images']}",
        "- labels: "
        + ", ".join(f"{k} {v} ({100 * info_d['fractions'][k]:.1f} %)" for k, v in info_d["labels"].items()),
    ]


def _portable_config(cfg: dict) -> dict:
    """The generation config as a card shows it: the source portable, the hand by name and digest."""
    out = cfg | {"objects": portable_source(cfg["objects"])}
    if cfg.get("hand"):
        out["hand"] = {k: cfg["hand"][k] for k in ("name", "sha256")}
    return out


def _hand_line(cfg: dict) -> str:
    hand = Hand.from_record(cfg.get("hand"))
    return f"`{hand.name}` (description digest `{hand.sha256[:16]}`; `grasp6d hands`, docs/hands.md)"


def _grasps_per_image(cap: int) -> str:
    return f"at most {cap} grasps per image" if cap else "every grasp of the part with each image"


def _mix(manifest: dict, cfg: dict) -> str:
    """The object sources and how many objects each gave."""
    mix = manifest.get("sources")
    if not mix:
        return portable_source(cfg["objects"])
    return " + ".join(f"{m['source']}: {m['objects']} ({', '.join(m['kinds'])})" for m in mix)


def _training_section(info: dict, tc: dict, history: list) -> list[str]:
    last = history[-1] if history else {}
    return [
        "## Training",
        "",
        f"- command: `{info['train_command']}`",
        f"- settings: `{json.dumps({k: tc[k] for k in TrainConfig.RESULT_FIELDS if k in tc}, sort_keys=True)}`",
        f"- epochs: {len(history)}, steps {last.get('step')}, last train loss {last.get('train_loss', float('nan')):.4f}",
        *_init_line(info.get("init")),
    ]


def _init_line(init: dict | None) -> list[str]:
    """Where the weights started, for a run made with `--init` (INIT in the command)."""
    if not init:
        return []
    prov = init.get("provenance", {})
    return [
        f"- INIT: the weights `{init['file']}` (digest `{init['digest']}`) of the run `{prov.get('run')}` on data "
        f"`{prov.get('data_hash')}`; the epochs above are this run's alone"
    ]


def _table_section(ev: dict) -> list[str]:
    P = ev["paper"]

    def acc(p):
        return f"{100 * ev['parts'][p]['accuracy']:.1f}" if ev["parts"][p].get("n") else "n/a"

    lines = [
        "## Table I (accuracy %, paper in brackets)",
        "",
        f"Evaluation: `grasp6d evaluate classifier` ({ev['mode']}; {ev['images_per_part']} images per part, "
        f"{_grasps_per_image(ev['grasps_per_image'])}, seed {ev['seed']}).",
        "",
        "| | grasp train | grasp test |",
        "|---|---|---|",
        f"| image train | {acc('train')} ({P['train']}) | {acc('image_train/grasp_test')} ({P['image_train/grasp_test']}) |",
        f"| image test | {acc('image_test/grasp_train')} ({P['image_test/grasp_train']}) | {acc('image_test/grasp_test')} ({P['image_test/grasp_test']}) |",
        "",
        f"Unseen objects: {acc('unseen')} % (paper {P['unseen']} %).",
        "",
        "| part | pairs | accuracy | 95 % CI | precision | recall | ROC AUC | ECE |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for p, m in ev["parts"].items():
        if m.get("n"):
            ci = m.get("accuracy_ci95_objects") or m["accuracy_ci95"]
            lines.append(
                f"| {p} | {m['n']} | {100 * m['accuracy']:.1f} | {100 * ci[0]:.1f}-{100 * ci[1]:.1f} | {100 * m['precision']:.1f} | "
                f"{100 * m['recall']:.1f} | {m['roc_auc']:.3f} | {m['ece']:.3f} |"
            )
    return lines
