"""The `grasp6d` command line, the one place that parses arguments: each command is a module of
this package with a `main(argv) -> int` (or a named function of one) that turns its options into
typed calls of the library, imported when its command runs (most import torch, which takes
seconds). Commands that measure something take `--json PATH`.

The benchmarks live outside the package, in the source checkout's `benchmarks/` folder;
`grasp6d bench NAME` finds them there (`bench`).
"""

from __future__ import annotations

import importlib
import sys

from .bench import run_benchmark

#: command -> ("module:function", help), the module under grasp6d.cli (function default `main`).
COMMANDS = {
    "demo": ("demo", "the main job: plan grasps with the shipped model on the fixture objects, simulate and draw them"),
    "generate": ("generate", "make (or resume) a dataset: grasps, simulated labels, depth images"),
    "train": ("train", "train the mix-in CNN on a dataset (resumable)"),
    "export": ("export", "ship a trained run: float16 weights and a model card with its figures"),
    "plan": ("plan", "plan a grasp for an object by optimising the learned score"),
    "toy": ("toy", "the paper's toy problem (Fig. 7)"),
    "hands": ("hands", "the shipped hands, or a check of your own (URDF + actuation file)"),
    "view": ("view", "an interactive 3-D view in the browser of a plan or a dataset, or its export (.glb, .html)"),
}
DATASET = {
    "info": ("dataset:info", "a dataset's summary"),
    "show": ("dataset:show", "one training sample drawn: dataset show DIR --sample I --out FILE.png"),
    "relabel": ("dataset:relabel", "soft labels: each grasp re-simulated, its robust fraction (resumable)"),
}
EVALUATIONS = {
    "classifier": ("evaluate:classifier", "the paper's Table I: accuracy on seen and unseen objects"),
    "planner": ("evaluate:planner", "the paper's planning study: robust after 1 and 10 shakes"),
    "ceiling": ("evaluate:ceiling", "the label ceiling: how often a dataset's labels flip when re-simulated"),
    "frames": ("evaluate:frames", "what planning from a depth frame costs the classifier, one effect at a time"),
}
#: benchmark -> (module of benchmarks/, help)
BENCHES = {
    "geometry": ("bench_geometry", "depth images, intersection, distance and sampling rates (vs Open3D)"),
    "sim": ("bench_sim", "labelled grasps per core-second and the label distribution"),
    "convergence": ("bench_convergence", "labels as the step is refined; cheaper settings against them"),
    "datagen": ("bench_datagen", "end-to-end generation rates and the dataset's random-read rate"),
    "train": ("bench_train", "training samples/s beside a plain PyTorch loop"),
    "plan": ("bench_plan", "one BFGS run and 64 starts, cached features vs the whole network per step"),
    "frame": ("bench_frame", "planning from a 640 x 480 frame: each stage, and the observed barrier vs the mesh's"),
    "spacing": ("bench_spacing", "label balance and alike neighbours with and without spaced sampling lines"),
}
#: command -> its sub-commands
GROUPS = {"dataset": DATASET, "evaluate": EVALUATIONS, "bench": BENCHES}


def _usage() -> str:
    rows = [(k, h) for k, (_, h) in COMMANDS.items()]
    rows += [(f"{group} {k}", h) for group, table in GROUPS.items() for k, (_, h) in table.items()]
    width = max(len(k) for k, _ in rows)
    lines = ["usage: grasp6d <command> [options]", "", "commands:", *(f"  {k:<{width}}  {h}" for k, h in rows)]
    lines += ["", "`grasp6d <command> --help` describes a command's options."]
    return "\n".join(lines)


def _call(target: str, argv: list[str]) -> int:
    module, _, func = target.partition(":")
    return int(getattr(importlib.import_module(f"grasp6d.cli.{module}"), func or "main")(argv) or 0)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    if cmd in COMMANDS:
        return _call(COMMANDS[cmd][0], rest)
    if cmd not in GROUPS:
        print(f"grasp6d: unknown command {cmd!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    table = GROUPS[cmd]
    if not rest or rest[0] not in table:
        print(f"usage: grasp6d {cmd} {{{','.join(table)}}} [options]", file=sys.stderr)
        return 2
    if cmd == "bench":
        return run_benchmark(table[rest[0]][0], rest[1:])
    return _call(table[rest[0]][0], rest[1:])
