"""`grasp6d generate`: dataset generation (paper III). For every object, qualified grasps, their
simulated labels and depth images at random object orientations, one HDF5 shard per object and a
manifest. Each object is a deterministic work unit (the same shard whatever the workers or the
executor); kill the run at any moment and rerun the same command to resume it."""

from __future__ import annotations

from pathlib import Path

from ..dataset.generate import GenerateConfig, generate
from .options import add_hand_options, fail, hand_of, parse_overrides, parser


def summary_line(m: dict, out: Path) -> str:
    total = max(sum(m["labels"].values()), 1)
    fr = ", ".join(f"{k} {v} ({100 * v / total:.1f} %)" for k, v in m["labels"].items())
    return f"{m['done']}/{m['units']} objects ({len(m['skipped'])} skipped), {m['grasps']} grasps: {fr}; {m['images']} images -> {out}"


def main(argv=None) -> int:
    ap = parser("generate", __doc__)
    ap.add_argument(
        "--objects",
        required=True,
        help="procedural:N[:SEED], fixtures, a mesh file, or a folder (PSB, URDF objects, meshes)",
    )
    ap.add_argument(
        "--out", required=True, type=Path, help="dataset folder (created; rerun the same command to resume)"
    )
    ap.add_argument("--grasps-per-object", type=int, default=GenerateConfig.grasps_per_object)
    ap.add_argument(
        "--images-per-object",
        type=int,
        default=GenerateConfig.images_per_object,
        help="depth images per object (paper: 1000; default %(default)s)",
    )
    ap.add_argument("--seed", type=int, default=GenerateConfig.seed)
    ap.add_argument("--shakes", type=int, default=GenerateConfig.shakes)
    ap.add_argument("--scale", type=float, help="object scale (default 0.3 for a PSB folder, else 1)")
    ap.add_argument("--workers", type=int, help="worker processes (default: all cores)")
    ap.add_argument("--executor", choices=("local", "ray"), default="local")
    ap.add_argument("--ray-address", help="ray.init(address=...) (default: start Ray locally)")
    ap.add_argument("--compression", choices=("lzf", "gzip"), help="compress images and poses")
    ap.add_argument(
        "--sim",
        action="append",
        metavar="NAME=VALUE",
        help="a simulation parameter override (repeatable), e.g. dt=0.0041667 simplified_friction=false; see grasp6d.simulation.default_params()",
    )
    ap.add_argument(
        "--sampling",
        action="append",
        metavar="NAME=VALUE",
        help="a sampling option (repeatable), e.g. spacing=0.02 (m between kept positions of a line); see grasp6d.geometry.sampling.sampling_defaults()",
    )
    ap.add_argument(
        "--camera",
        action="append",
        metavar="NAME=VALUE",
        help="a camera setting (repeatable), e.g. fov=0.288 for objects a third the size; see grasp6d.Camera",
    )
    add_hand_options(ap)
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    try:
        hand = hand_of(a)
        cfg = GenerateConfig(
            hand=None if hand.is_default else hand.record(),
            objects=a.objects,
            scale=a.scale,
            grasps_per_object=a.grasps_per_object,
            images_per_object=a.images_per_object,
            seed=a.seed,
            shakes=a.shakes,
            compression=a.compression,
            sampling=parse_overrides(a.sampling, "sampling option"),
            camera=parse_overrides(a.camera, "camera setting"),
            simulation=parse_overrides(a.sim),
        )
        m = generate(
            cfg, a.out, workers=a.workers, executor=a.executor, progress=not a.no_progress, ray_address=a.ray_address
        )
    except (ValueError, FileNotFoundError) as e:
        return fail("generate", e)
    print(summary_line(m, a.out))
    return 0
