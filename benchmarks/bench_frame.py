"""`grasp6d bench frame`: planning from a 640 x 480 depth frame with no mesh, stage by stage
(segmentation, the observed solid, the model's view), and the cost of one BFGS run with the
observed barrier (solid and table) beside the mesh barrier on the same object's true mesh, the
peer the issue names (target: no higher than the mesh barrier's on knot16k). Also 64 starts as
one batch, and the whole `plan_from_frame` with verification."""

from __future__ import annotations

import argparse
import time
from pathlib import Path
from typing import Any

import numpy as np

from grasp6d._internal.io import write_json
from grasp6d.geometry.depth import Camera, render_depth
from grasp6d.geometry.sampling import sample_qualified
from grasp6d.model import default_model_path, load_model
from grasp6d.objects import fixture_object
from grasp6d.observation import synthetic
from grasp6d.observation.observed import observe
from grasp6d.observation.segment import segment
from grasp6d.planning import Planner
from grasp6d.planning.frame import clear_starts, observed_planner, plan_from_frame
from grasp6d.poses import encode


def timed(fn, repeats: int = 3):
    """The result of fn() and its median seconds over `repeats` calls."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return out, float(np.median(times))


def bfgs_costs(planner: Planner, starts: np.ndarray) -> dict:
    """Median ms of one BFGS run from each start and of one evaluation of the objective in it (a
    run's cost depends on its path: its line searches' evaluations), and seconds of all as one batch."""
    planner.plan(starts[0])  # warm-up
    runs = [planner.plan(g) for g in starts]
    t0 = time.perf_counter()
    planner.plan_batch(starts)
    return {
        "one_run_ms": 1000 * float(np.median([r.seconds for r in runs])),
        "iterations_median": float(np.median([r.iterations for r in runs])),
        "evaluations_median": float(np.median([r.evaluations for r in runs])),
        "evaluation_us": 1e6 * float(np.median([r.seconds / r.evaluations for r in runs])),
        "batch_s": time.perf_counter() - t0,
    }


def measure(model, name: str, n: int, seed: int) -> dict[str, Any]:
    """Every figure for one fixture object's frame."""
    obj = fixture_object(name)
    sf = synthetic.table_frame(obj, seed, 0)
    seg, t_seg = timed(lambda: segment(sf.frame, seed=seed))
    obs, t_solid = timed(lambda: observe(sf.frame, seg))
    pl, t_view = timed(lambda: observed_planner(model, obs))
    observed = bfgs_costs(pl, encode(pl.object_in_camera @ clear_starts(pl, n, seed)))
    camera = Camera.from_dict(model.config.camera)
    R = (np.linalg.inv(obs.object_in_camera) @ sf.object_in_camera)[:3, :3]  # the same view of the true mesh
    mesh_pl = Planner(model, pl.hand, obj, render_depth(obj, R[None], camera=camera)[0], camera, rotation=R)
    mesh = bfgs_costs(mesh_pl, encode(mesh_pl.object_in_camera @ sample_qualified(pl.hand, obj, n, seed=seed)))
    fp, t_all = timed(lambda: plan_from_frame(sf.frame.depth, sf.frame.intrinsics, model, seed=seed), repeats=1)
    return {
        "object": name,
        "mesh_triangles": len(obj.faces),
        "frame": list(sf.frame.depth.shape),
        "object_pixels": int(seg.mask.sum()),
        "solid_triangles": len(obs.obj.faces),
        "solid_stride": obs.stride,
        "segmentation_s": t_seg,
        "solid_s": t_solid,
        "model_view_s": t_view,
        "observed": observed,
        "mesh": mesh,
        "plan_from_frame_s": t_all,
        "plan_from_frame_stages_s": fp.seconds,
    }


def print_report(res: dict) -> None:
    print(
        f"{res['object']}: frame {res['frame'][1]} x {res['frame'][0]}, {res['object_pixels']} object pixels; "
        f"solid {res['solid_triangles']} triangles (stride {res['solid_stride']}), mesh {res['mesh_triangles']}"
    )
    print(
        f"  segmentation {1000 * res['segmentation_s']:.0f} ms, solid {1000 * res['solid_s']:.0f} ms, "
        f"model view and features {1000 * res['model_view_s']:.0f} ms"
    )
    for key, label in (("observed", "observed barrier"), ("mesh", "mesh barrier (true mesh)")):
        r = res[key]
        print(
            f"  {label:<26} one BFGS run {r['one_run_ms']:6.1f} ms ({r['iterations_median']:.0f} iterations, "
            f"{r['evaluations_median']:.0f} evaluations of {r['evaluation_us']:.0f} us), "
            f"all starts as one batch {r['batch_s']:.2f} s"
        )
    print(f"  plan_from_frame, verified: {res['plan_from_frame_s']:.2f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="grasp6d bench frame", description=__doc__)
    ap.add_argument("--object", action="append", help="fixture object (repeatable; default: knot16k, bottle)")
    ap.add_argument("--starts", type=int, default=64)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    model = load_model(default_model_path())
    results = []
    for name in a.object or ["knot16k", "bottle"]:
        res = measure(model, name, a.starts, a.seed)
        print_report(res)
        results.append(res)
    if a.json:
        write_json(a.json, results, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
