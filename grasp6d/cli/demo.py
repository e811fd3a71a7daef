"""`grasp6d demo`: the project's main job on a fresh machine.

With the shipped pretrained model: on each fixture object, render its top-down depth image, plan
grasps from qualified starts by optimising the learned score (BFGS), simulate the start and the
planned grasp, print a table (object, start label, planned label, score, time) and write
before/after pictures; then plan from a synthetic depth frame of the bottle on a table, with no
mesh, as a robot's camera would see it (`frame-bottle.png`; --no-frame skips it). Without a
model: sample qualified grasps and draw them beside the depth image (the geometry half of the
pipeline).
"""

from __future__ import annotations

from pathlib import Path

from .._internal.io import write_json
from .._internal.shipped import OBJECTS_DIR
from ..evaluation.demo import run, run_frame, run_planning
from ..model.files import default_model_path
from ..objects.sources import fixture_object_paths
from .options import add_hand_options, default_of, fail, hand_of, parser

#: The object of the frame example: a shipped fixture, whatever --objects names.
FRAME_OBJECT = OBJECTS_DIR / "bottle.ply"


def print_table(rows: list[dict], cols: list[str]) -> None:
    widths = [max(len(c), *(len(str(r.get(c, ""))) for r in rows)) for c in cols]
    print("  ".join(c.ljust(w) for c, w in zip(cols, widths, strict=True)))
    for r in rows:
        print("  ".join(str(r.get(c, "")).ljust(w) for c, w in zip(cols, widths, strict=True)))


def main(argv=None) -> int:
    ap = parser("demo", __doc__)
    ap.add_argument(
        "--out", type=Path, default=Path("grasp6d-demo"), help="folder for the pictures (default: %(default)s)"
    )
    ap.add_argument("--objects", type=Path, nargs="*", help="mesh files (default: the fixture objects)")
    ap.add_argument(
        "--grasps",
        type=int,
        default=default_of(run, "grasps"),
        help="qualified grasps sampled per object (default: %(default)s)",
    )
    ap.add_argument(
        "--pictures",
        type=int,
        default=default_of(run, "pictures"),
        help="grasps drawn per object (default: %(default)s)",
    )
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, help="also write the summary as JSON here")
    ap.add_argument("--model", type=Path, help="model file (default: the shipped pretrained model, if any)")
    ap.add_argument(
        "--starts",
        type=int,
        default=default_of(run_planning, "starts"),
        help="planning starts per object (default: %(default)s)",
    )
    ap.add_argument(
        "--geometry-only", action="store_true", help="skip planning: qualified grasps and depth images only"
    )
    ap.add_argument("--no-frame", action="store_true", help="skip the example of planning from a depth frame (no mesh)")
    add_hand_options(ap)
    a = ap.parse_args(argv)
    objects = a.objects or fixture_object_paths()
    missing = [str(p) for p in objects if not Path(p).is_file()]
    if missing:  # before any work: a typo should not cost a run
        return fail("demo", FileNotFoundError(f"mesh file not found: {', '.join(missing)}"))
    try:
        hand = hand_of(a)
    except (ValueError, FileNotFoundError) as e:
        return fail("demo", e)
    model = a.model
    if model is None and not a.geometry_only:
        try:
            model = default_model_path(hand.name)
        except FileNotFoundError as e:
            print(f"{e}\nrunning the geometry demo instead")
    if model is not None and not a.geometry_only:
        try:
            rows = run_planning(a.out, objects, model, a.starts, a.seed, hand=hand)
            print_table(
                rows, ["object", "start_label", "planned_label", "start_score", "score", "distance_mm", "seconds"]
            )
            if not a.no_frame:
                f = run_frame(a.out, FRAME_OBJECT, model, a.starts, a.seed)
                print(
                    f"from a depth frame (no mesh): {f['object']}, P(robust) {f['probability']:.2f}, "
                    f"verified {', '.join(f['verified_labels']) or 'none'}, {f['seconds']:.1f} s"
                )
        except (ValueError, FileNotFoundError) as e:
            return fail("demo", e)
    else:
        rows = run(a.out, objects, a.grasps, a.pictures, a.seed, hand=hand)
        print_table(rows, ["object", "faces", "qualified", "lines", "qualified_per_line", "sample_seconds"])
    print(f"pictures written to {a.out.resolve()}/")
    if a.json:
        write_json(a.json, rows, indent=2)
    return 0
