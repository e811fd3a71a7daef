"""`grasp6d dataset info DIR`, `grasp6d dataset show DIR` and `grasp6d dataset relabel DIR`: a
dataset's summary, one training sample drawn as a person would check it, and soft labels."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .._internal.io import write_json
from ..dataset import soft
from ..dataset.reader import DatasetFolder
from ..dataset.splits import PARTS, make_splits
from ..training.samples import PairDataset
from ..viz.figures import sample_figure
from .options import add_repeat_options, default_of, fail, repeats_of


def info(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="grasp6d dataset info", description="Summarise a dataset folder.")
    ap.add_argument("root", type=Path)
    ap.add_argument("--json", type=Path, help="write the summary as JSON")
    a = ap.parse_args(argv)
    try:
        summary = DatasetFolder(a.root).info()
    except FileNotFoundError as e:
        return fail("dataset info", e)
    former = f"; formerly {', '.join(summary['former_hashes'])}" if summary["former_hashes"] else ""
    print(f"dataset {summary['root']} (config {summary['config_hash']}{former}, grasp6d {summary['code_version']})")
    print(
        f"  objects {summary['objects']} of {summary['units']} ({summary['skipped']} skipped), shards {summary['shards']}, {summary['bytes'] / 1e6:.1f} MB"
    )
    print(f"  grasps {summary['grasps']}, images {summary['images']}")
    for k, v in summary["labels"].items():
        print(f"  {k:<8} {v:>10}  {100 * summary['fractions'][k]:5.1f} %")
    if a.json:
        write_json(a.json, summary, indent=2)
    return 0


def show(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="grasp6d dataset show",
        description="Draw one sample: its depth image with the grasp on it, beside hand and object.",
    )
    ap.add_argument("root", type=Path)
    ap.add_argument("--sample", type=int, default=0, help="index into the part that --part picks (seed 0 splits)")
    ap.add_argument("--part", default="train", choices=sorted(PARTS))
    ap.add_argument(
        "--min-robust",
        type=int,
        default=default_of(make_splits, "min_robust"),
        help="objects need this many robust grasps (the paper: 10)",
    )
    ap.add_argument("--out", type=Path, default=Path("sample.png"))
    a = ap.parse_args(argv)
    try:
        data = DatasetFolder(a.root)
        ds = PairDataset(data, make_splits(data, min_robust=a.min_robust), a.part)
    except (ValueError, FileNotFoundError) as e:
        return fail("dataset show", e)
    if not 0 <= a.sample < len(ds):
        print(
            f"grasp6d dataset show: sample {a.sample} is outside the {a.part!r} part ({len(ds)} samples)",
            file=sys.stderr,
        )
        return 2
    i, image, grasp = ds.locate(a.sample)
    path = sample_figure(data, i, image, grasp, a.out)
    print(
        f"object {data.objects[i]['name']}, image {image}, grasp {grasp} ({data.label_names[data.labels(i)[grasp]]}) -> {path}"
    )
    return 0


def relabel(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="grasp6d dataset relabel",
        description=soft.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument("root", type=Path)
    add_repeat_options(ap, soft.SOFT_REPEATS)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    try:
        res = soft.make_soft_labels(DatasetFolder(a.root), repeats_of(a), a.seed, not a.no_progress)
    except (ValueError, FileNotFoundError) as e:
        return fail("dataset relabel", e)
    print(
        f"soft labels of {res['objects']} objects in {a.root / soft.SOFT_DIR}: {res['done_now']} made now "
        f"({res['grasps_now']} grasps x {a.repeats} simulations); train on them with `grasp6d train --target soft`"
    )
    return 0
