"""Throughput of the Rust geometry on a ~16k-triangle mesh (`grasp6d bench geometry`).

Prints, on 1 thread and on all cores: depth images per second (128x128 by default) side by side
with Open3D's Embree ``RaycastingScene`` on the same mesh and the same camera rays (when the
optional ``open3d-cpu`` is installed), with the largest depth difference between the two; hand-object
intersection tests, distance queries and qualified grasp poses per second. ``--json PATH`` writes
the figures. Run as ``grasp6d bench geometry`` or ``python -m benchmarks.bench_geometry``.

Open3D is timed generously: only its ``cast_rays`` calls count, with the rays of every image
already built in the object frame (moving the rays into the object frame is in our time, not in Open3D's).
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import trimesh

from grasp6d import _core
from grasp6d._internal.io import write_json
from grasp6d._internal.shipped import OBJECTS_DIR
from grasp6d.geometry.depth import Camera, camera_pose, random_rotations, render_depth
from grasp6d.geometry.hand import Hand, core_hand
from grasp6d.objects.mesh import Object

FIXTURE = OBJECTS_DIR / "knot16k.ply"


def knot_mesh(p: int = 2, q: int = 3, segments: int = 512, ring: int = 16, size: float = 0.2, tube: float = 0.45):
    """A deterministic, closed, non-convex (p, q) torus-knot tube of 2 * segments * ring triangles
    (16,384 by default), scaled so its largest extent is `size` m. `fixtures/objects/knot16k.ply`
    is this mesh; it is regenerated when that file is absent."""
    t = np.linspace(0, 2 * np.pi, segments, endpoint=False)

    def curve(t):
        r = np.cos(q * t) + 2.0
        return np.stack([r * np.cos(p * t), r * np.sin(p * t), -np.sin(q * t)], -1)

    c, h = curve(t), 1e-4
    tan = curve(t + h) - curve(t - h)
    tan /= np.linalg.norm(tan, axis=1, keepdims=True)
    acc = curve(t + h) - 2 * c + curve(t - h)
    nor = acc - (acc * tan).sum(1, keepdims=True) * tan  # Frenet frame: periodic on a closed knot
    nor /= np.linalg.norm(nor, axis=1, keepdims=True)
    bin_ = np.cross(tan, nor)
    a = np.linspace(0, 2 * np.pi, ring, endpoint=False)
    v = c[:, None] + tube * (np.cos(a)[None, :, None] * nor[:, None] + np.sin(a)[None, :, None] * bin_[:, None])
    i, j = np.arange(segments)[:, None], np.arange(ring)[None, :]
    v00, v01 = i * ring + j, i * ring + (j + 1) % ring
    v10, v11 = (i + 1) % segments * ring + j, (i + 1) % segments * ring + (j + 1) % ring
    f = np.concatenate([np.stack([v00, v10, v11], -1).reshape(-1, 3), np.stack([v00, v11, v01], -1).reshape(-1, 3)])
    m = trimesh.Trimesh(v.reshape(-1, 3), f, process=False)
    if m.volume < 0:
        m.invert()
    m.apply_scale(size / m.extents.max())
    return m


def load_fixture():
    """The benchmark object: the committed fixture when present, else the same mesh regenerated."""
    if FIXTURE.is_file():
        return Object.load(FIXTURE), str(FIXTURE)
    return Object.from_trimesh(knot_mesh(), name="knot16k"), "generated knot_mesh()"


def _rates(fns: dict, count: int, min_time: float) -> dict:
    """Items per second of each `fns[name]()` (each does `count` items). The calls alternate, after
    one untimed warm-up each, until every one has run for `min_time` s; the best repetition of
    each counts. Alternating keeps a side-by-side comparison fair on a machine whose load varies."""
    for fn in fns.values():
        fn()
    best = dict.fromkeys(fns, np.inf)
    spent = dict.fromkeys(fns, 0.0)
    while True:
        for k, fn in fns.items():
            t0 = time.perf_counter()
            fn()
            dt = time.perf_counter() - t0
            best[k], spent[k] = min(best[k], dt), spent[k] + dt
        if min(spent.values()) >= min_time:
            break
    return {k: count / best[k] for k in fns}


def _rate_sized(make, n_max: int, min_time: float) -> tuple[float, int]:
    """Items per second of `make(n)()` (n items), with n chosen so one call takes about a fifth
    of `min_time` (at most n_max): slow queries get small batches, fast ones large ones."""
    n = min(n_max, 16)
    t0 = time.perf_counter()
    make(n)()
    per_item = max(time.perf_counter() - t0, 1e-6) / n
    n = int(min(n_max, max(n, min_time / 5 / per_item)))
    return _rates({"x": make(n)}, n, min_time)["x"], n


def camera_rays(camera, rotations) -> np.ndarray:
    """Rays (k, H, W, 6) float32 (origin, direction) in the object frame, one through each pixel
    centre, directions scaled to camera-frame z = 1 so a hit distance is the z-depth; built from
    the documented camera convention independently of the Rust code."""
    H, W = camera.shape
    K = camera.intrinsics
    u, v = np.meshgrid(np.arange(W, dtype=np.float64), np.arange(H, dtype=np.float64))
    x, y = (u - K[0, 2]) / K[0, 0], (v - K[1, 2]) / K[1, 1]
    C = camera_pose(camera)
    if camera.projection == "perspective":
        o_c = np.zeros((H, W, 3))
        d_c = np.stack([x, y, np.ones_like(x)], -1)
    else:
        o_c = np.stack([x, y, np.zeros_like(x)], -1)
        d_c = np.broadcast_to([0.0, 0.0, 1.0], (H, W, 3))
    o_w = o_c @ C[:3, :3].T + C[:3, 3]
    d_w = d_c @ C[:3, :3].T
    R = np.asarray(rotations)
    # object frame: p_o = R^T p_w, i.e. row vectors times R
    o = np.einsum("hwi,kij->khwj", o_w, R)
    d = np.einsum("hwi,kij->khwj", d_w, R)
    return np.concatenate([o, d], -1).astype(np.float32)


def bench_depth(obj, camera, n_images: int, seed: int, min_time: float) -> dict:
    """Depth images per second, ours and Open3D's, on 1 thread and on all cores."""
    R = random_rotations(n_images, seed)
    out: dict[str, Any] = {"images": n_images, "image_size": list(camera.shape)}
    ours = render_depth(obj, R, camera)
    out["foreground_fraction"] = float((ours < camera.background).mean())
    T = np.ascontiguousarray(R)
    fns = {
        "ours_1_thread": lambda: render_depth(obj, R, camera, threads=1),
        # parry's own single-ray query per pixel, for reference (same images, no tiles)
        "parry_rays_1_thread": lambda: _core.render_depth(obj.shape, T, camera.to_dict(), threads=1, traversal="rays"),
        "ours_all_cores": lambda: render_depth(obj, R, camera),
    }
    try:
        import open3d as o3d
    except ImportError as e:  # optional dependency
        out["open3d"] = f"not available ({e}); pip install 'grasp6d[bench]' (Debian also needs libusb-1.0-0 libgomp1)"
        o3d = None
    if o3d is not None:
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(
            o3d.core.Tensor(np.asarray(obj.vertices, dtype=np.float32)),
            o3d.core.Tensor(np.asarray(obj.faces, dtype=np.uint32)),
        )
        chunk = max(1, min(n_images, 64))
        rays = [o3d.core.Tensor(camera_rays(camera, R[i : i + chunk])) for i in range(0, n_images, chunk)]

        def o3d_all(nthreads):
            return [scene.cast_rays(r, nthreads=nthreads)["t_hit"] for r in rays]

        theirs = np.concatenate([t.numpy() for t in o3d_all(0)])
        # Open3D reports inf where nothing is hit, and sees surfaces at any depth; ours, `far`.
        theirs = np.where(np.isfinite(theirs) & (theirs <= camera.far), theirs, camera.background)
        diff = np.abs(theirs - ours)
        out["open3d_version"] = o3d.__version__
        out["max_abs_difference_m"] = float(diff.max())
        out["pixels_differing_over_1e-4_m"] = int((diff > 1e-4).sum())
        out["median_abs_difference_over_object_m"] = float(np.median(diff[ours < camera.background]))
        fns["open3d_1_thread"] = lambda: o3d_all(1)
        fns["open3d_all_cores"] = lambda: o3d_all(0)
    # 1-thread figures side by side, then all-core figures side by side.
    for group in ("_1_thread", "_all_cores"):
        out.update(_rates({k: f for k, f in fns.items() if k.endswith(group)}, n_images, min_time))
    if o3d is not None:
        out["ratio_1_thread"] = out["ours_1_thread"] / out["open3d_1_thread"]
        out["ratio_all_cores"] = out["ours_all_cores"] / out["open3d_all_cores"]
    return out


def random_poses(obj, n: int, seed: int, reach: float) -> np.ndarray:
    """n hand poses (n, 4, 4): uniform orientations, positions uniform in a ball of radius
    obj.radius + reach about the centre of mass (a mix of touching and free poses)."""
    P = np.zeros((n, 4, 4))
    P[:, :3, :3] = random_rotations(n, seed)
    rng = np.random.Generator(np.random.PCG64(seed + 1))
    d = rng.normal(size=(n, 3))
    d *= ((obj.radius + reach) * rng.random(n) ** (1 / 3) / np.linalg.norm(d, axis=1))[:, None]
    P[:, :3, 3], P[:, 3, 3] = d, 1.0
    return P


def _qualified_rate(hand, shape, n: int, seed: int, threads, min_time: float) -> float:
    """Qualified poses found per second by `sample_qualified` asked for n: counted over every line
    it slid the hand along (it works in batches of lines, so it may find more than n)."""
    best, spent, k = 0.0, 0.0, 0
    while spent < min_time or k < 1:
        t0 = time.perf_counter()
        _, _, _, qualified = _core.sample_qualified(hand, shape, n, seed + k, threads=threads)
        dt = time.perf_counter() - t0
        best, spent, k = max(best, int(qualified.sum()) / dt), spent + dt, k + 1
    return best


def bench_queries(obj, n_poses: int, n_qualified: int, seed: int, min_time: float) -> dict:
    """Intersection tests, distance queries and qualified poses per second, 1 thread and all cores."""
    h = Hand.default()
    hand, shape = core_hand(h), obj.shape
    P = random_poses(obj, n_poses, seed, reach=h.radius)
    out: dict[str, Any] = {"poses": n_poses, "qualified": n_qualified}
    for label, threads in (("1_thread", 1), ("all_cores", None)):
        out[f"intersection_tests_per_s_{label}"], _ = _rate_sized(
            lambda n, threads=threads: lambda: _core.hand_intersects(hand, shape, P[:n], threads=threads),
            n_poses,
            min_time,
        )
        out[f"distance_queries_per_s_{label}"], _ = _rate_sized(
            lambda n, threads=threads: lambda: _core.hand_distance(hand, shape, P[:n], threads=threads),
            n_poses,
            min_time,
        )
        out[f"qualified_poses_per_s_{label}"] = _qualified_rate(hand, shape, n_qualified, seed, threads, min_time)
    out["intersecting_fraction"] = float(np.mean(_core.hand_intersects(hand, shape, P)))
    return out


def _print_report(r: dict) -> None:
    d, q = r["depth"], r["queries"]
    print(f"object: {r['object']} ({r['triangles']} triangles, radius {r['radius_m']:.3f} m); {r['cores']} cores")
    print(
        f"depth images {d['image_size'][1]}x{d['image_size'][0]} ({d['images']} rotations, "
        f"{100 * d['foreground_fraction']:.1f}% object pixels), images/s:"
    )
    has_o3d = "open3d_1_thread" in d
    print(f"  {'':12s}{'ours':>12s}" + (f"{'Open3D':>12s}{'ours/Open3D':>14s}" if has_o3d else ""))
    for label, key in (("1 thread", "1_thread"), ("all cores", "all_cores")):
        line = f"  {label:12s}{d['ours_' + key]:12.0f}"
        if has_o3d:
            line += f"{d['open3d_' + key]:12.0f}{d['ratio_' + key]:14.2f}"
        print(line)
    print(
        f"  ours: coherent tiles of rays through the mesh's parry BVH; parry's single-ray "
        f"TriMesh::cast_local_ray per pixel, 1 thread: {d['parry_rays_1_thread']:.0f} images/s"
    )
    if has_o3d:
        print(
            f"  Open3D {d['open3d_version']} (Embree), same rays, timed on cast_rays alone; |ours - Open3D|: "
            f"max {d['max_abs_difference_m']:.2e} m, median over object pixels {d['median_abs_difference_over_object_m']:.1e} m, "
            f"{d['pixels_differing_over_1e-4_m']} of {d['images'] * d['image_size'][0] * d['image_size'][1]} pixels "
            f"differ by > 1e-4 m (grazing rays at silhouettes)"
        )
    else:
        print(f"  Open3D: {d['open3d']}")
    print(
        f"hand queries ({q['poses']} random poses, {100 * q['intersecting_fraction']:.0f}% intersecting), per second:"
    )
    print(f"  {'':12s}{'intersection':>14s}{'distance':>12s}{'qualified':>12s}")
    for label, key in (("1 thread", "1_thread"), ("all cores", "all_cores")):
        print(
            f"  {label:12s}{q['intersection_tests_per_s_' + key]:14.0f}{q['distance_queries_per_s_' + key]:12.0f}"
            f"{q['qualified_poses_per_s_' + key]:12.0f}"
        )


def main(argv=None) -> int:
    """Runs the benchmark; returns the exit status."""
    ap = argparse.ArgumentParser(prog="grasp6d bench geometry", description=__doc__.split("\n\n")[0])
    ap.add_argument("--mesh", type=Path, help="mesh file to use instead of the 16k-triangle knot fixture")
    ap.add_argument("--scale", type=float, default=1.0, help="scale applied to --mesh (default 1)")
    ap.add_argument("--images", type=int, default=256, help="depth images per timed batch (default 256)")
    ap.add_argument("--size", type=int, default=None, help="image width = height in pixels (default: the camera's)")
    ap.add_argument("--orthographic", action="store_true", help="use the orthographic default camera")
    ap.add_argument(
        "--poses", type=int, default=20000, help="most hand poses per timed intersection/distance batch (default 20000)"
    )
    ap.add_argument(
        "--qualified",
        type=int,
        default=500,
        help="qualified poses asked of each timed sample_qualified call (default 500)",
    )
    ap.add_argument("--min-time", type=float, default=1.0, help="seconds each figure is measured for, at least")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, help="write the figures to this JSON file")
    a = ap.parse_args(argv)
    for name in ("images", "poses", "qualified"):
        if getattr(a, name) < 1:
            ap.error(f"--{name} must be at least 1")
    if a.mesh is not None:
        obj, source = Object.load(a.mesh, scale=a.scale), str(a.mesh)
    else:
        obj, source = load_fixture()
    camera = Camera.orthographic() if a.orthographic else Camera()
    if a.size is not None:
        camera = Camera(**{**camera.to_dict(), "width": a.size, "height": a.size})
    if not camera.fits(obj):
        print(f"warning: the object (radius {obj.radius:.3f} m) does not fit the camera whole", file=sys.stderr)
    report = {
        "benchmark": "geometry",
        "object": source,
        "triangles": len(obj.faces),
        "radius_m": float(obj.radius),
        "camera": camera.to_dict(),
        "cores": os.cpu_count(),
        "machine": platform.processor() or platform.machine(),
        "depth": bench_depth(obj, camera, a.images, a.seed, a.min_time),
        "queries": bench_queries(obj, a.poses, a.qualified, a.seed, a.min_time),
    }
    _print_report(report)
    if a.json is not None:
        write_json(a.json, report, indent=2)
        print(f"wrote {a.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
