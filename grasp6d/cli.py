"""The `grasp6d` command line. Each subcommand lives in the module of its stage; this file only
dispatches. Commands that measure something take `--json PATH`."""

from __future__ import annotations

import importlib
import sys

#: command -> ("module" or "module:function", help); the function (default `main`) takes argv.
#: `evaluate` and `bench` have their own sub-commands.
COMMANDS = {
    "demo": ("grasp6d.demo", "the main job: qualified grasps and pictures on the fixture objects"),
    "generate": ("grasp6d.generate", "make (or resume) a dataset: grasps, simulated labels, depth images"),
    "dataset": ("grasp6d.dataset", "dataset info DIR | dataset show DIR --sample I --out FILE.png"),
    "train": ("grasp6d.training", "train the mix-in CNN on a dataset (resumable)"),
    "export": ("grasp6d.training:export_main", "ship a trained run: float16 weights and a model card with its figures"),
    "plan": ("grasp6d.planning", "plan a grasp for an object by optimising the learned score"),
    "toy": ("grasp6d.toy", "the paper's toy problem (Fig. 7)"),
}
EVALUATIONS = {
    "classifier": ("grasp6d.evaluation", "classifier_main", "the paper's Table I: accuracy on seen and unseen objects"),
    "planner": ("grasp6d.evaluation_planner", "main", "the paper's planning study: robust after 1 and 10 shakes"),
}
BENCHES = {
    "geometry": ("grasp6d.bench_geometry", "depth images, intersection, distance and sampling rates (vs Open3D)"),
    "sim": ("grasp6d.bench_sim", "labelled grasps per core-second and the label distribution"),
    "convergence": ("grasp6d.bench_convergence", "labels as the step is refined; cheaper settings against them"),
    "datagen": ("grasp6d.bench_datagen", "end-to-end generation rates and the dataset's random-read rate"),
    "train": ("grasp6d.bench_train", "training samples/s beside a plain PyTorch loop"),
    "plan": ("grasp6d.bench_plan", "one BFGS run and 64 starts, cached features vs the whole network per step"),
}


def _usage() -> str:
    lines = ["usage: grasp6d <command> [options]", "", "commands:"]
    lines += [f"  {k:<16} {h}" for k, (_, h) in COMMANDS.items()]
    lines += [f"  evaluate {k:<7} {h}" for k, (_, _, h) in EVALUATIONS.items()]
    lines += [f"  bench {k:<10} {h}" for k, (_, h) in BENCHES.items()]
    lines += ["", "`grasp6d <command> --help` describes a command's options."]
    return "\n".join(lines)


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if not argv or argv[0] in ("-h", "--help"):
        print(_usage())
        return 0 if argv else 2
    cmd, rest = argv[0], argv[1:]
    if cmd == "evaluate":
        if not rest or rest[0] not in EVALUATIONS:
            print("usage: grasp6d evaluate {" + ",".join(EVALUATIONS) + "} [options]", file=sys.stderr)
            return 2
        module, func, _ = EVALUATIONS[rest[0]]
        return int(getattr(importlib.import_module(module), func)(rest[1:]) or 0)
    if cmd == "bench":
        if not rest or rest[0] not in BENCHES:
            print("usage: grasp6d bench {" + ",".join(BENCHES) + "} [options]", file=sys.stderr)
            return 2
        module, rest = BENCHES[rest[0]][0], rest[1:]
    elif cmd in COMMANDS:
        module, _, func = COMMANDS[cmd][0].partition(":")
        return int(getattr(importlib.import_module(module), func or "main")(rest) or 0)
    else:
        print(f"grasp6d: unknown command {cmd!r}\n\n{_usage()}", file=sys.stderr)
        return 2
    return int(importlib.import_module(module).main(rest) or 0)


if __name__ == "__main__":
    sys.exit(main())
