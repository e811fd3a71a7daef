"""`grasp6d view TARGET`: an interactive 3-D view in the browser (viser: `pip install grasp6d[view]`).

TARGET is a result of `grasp6d plan --object` (the object, the hand at its start and at its plan,
the path coloured by score, and the planned grasp simulated, with a time slider), or a dataset
folder (one object's qualified grasps coloured by label, the hand at one of them and its replay).
It prints the address to open and serves until Ctrl-C. --export writes the scene to share instead:
a .glb (any glTF viewer) or a self-contained .html (opens offline, the replay played back).

Example: grasp6d plan --object mug.ply --out plan.json && grasp6d view plan.json
"""

from __future__ import annotations

from pathlib import Path

from .options import fail, parser


def main(argv=None) -> int:
    ap = parser("view", __doc__)
    ap.add_argument("target", type=Path, help="a plan result JSON, or a dataset folder")
    ap.add_argument(
        "--host", default="127.0.0.1", help="address to serve on (default %(default)s; 0.0.0.0: the network)"
    )
    ap.add_argument("--port", type=int, default=8080, help="port (default %(default)s; the next free one if taken)")
    ap.add_argument(
        "--export", type=Path, nargs="+", metavar="FILE", help="write FILE.glb and/or FILE.html and exit (no server)"
    )
    ap.add_argument("--no-replay", action="store_true", help="do not simulate the grasp (no replay)")
    ap.add_argument(
        "--no-environment",
        action="store_true",
        help="light the scene with plain lights, not an HDR environment (quicker in a browser without a GPU)",
    )
    ap.add_argument("--shakes", type=int, default=10, help="shakes of the replay (default %(default)s)")
    data = ap.add_argument_group("with a dataset folder")
    data.add_argument("--object", default="0", help="the object: its index or name (default the first)")
    data.add_argument("--grasp", type=int, help="the grasp the hand sits at and is replayed (default the first robust)")
    a = ap.parse_args(argv)
    from ..viz import view3d  # cost: the simulation and the hand's meshes, only when a view is asked for

    bad = [p for p in a.export or [] if p.suffix.lower() not in (".glb", ".html")]
    if bad:
        return fail("view", ValueError(f"--export writes .glb or .html files, got {', '.join(map(str, bad))}"))
    try:
        scene = load_scene(a, view3d)
    except (ValueError, FileNotFoundError, KeyError) as e:
        return fail("view", e)
    try:
        for p in a.export or []:
            if p.suffix.lower() == ".glb":
                written = view3d.save_glb(scene, p)
            else:
                written = view3d.save_html(scene, p, environment=not a.no_environment)
            print(f"wrote {written}")
        if not a.export:
            view3d.serve(scene, a.host, a.port, environment=not a.no_environment)
    except ImportError as e:
        return fail("view", e)
    return 0


def load_scene(a, view3d):
    """The scene of the target: a plan result, or one object of a dataset folder."""
    replay = not a.no_replay
    if a.target.is_dir():
        from ..dataset.reader import DatasetFolder  # cost: h5py, only for a dataset target

        data = DatasetFolder(a.target)
        names = [o["name"] for o in data.objects]
        i = int(a.object) if a.object.isdigit() else names.index(a.object) if a.object in names else -1
        if not 0 <= i < len(names):
            raise ValueError(f"no object {a.object!r} in {a.target}: give an index below {len(names)} or a name")
        return view3d.dataset_scene(data, i, grasp=a.grasp, replay=replay, shakes=a.shakes)
    if not a.target.is_file():
        raise FileNotFoundError(f"no plan result or dataset folder at {a.target}")
    return view3d.plan_scene(a.target, replay=replay, shakes=a.shakes)
