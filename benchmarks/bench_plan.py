"""`grasp6d bench plan`: the time of one run of the project's BFGS in the core (target <= 50 ms,
the image features cached) and of 64 starts as one batch in parallel (`Planner.plan_batch`,
target <= 1 s), side by side with scipy's BFGS on the same objective (the peer) and with scipy's
BFGS re-running the whole network at every step, as the paper's planner did. It runs in the
environment's thread settings, which it prints; `--busy 1` keeps a core busy meanwhile, as
another job on a shared machine would."""

from __future__ import annotations

import argparse
import contextlib
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch
from threadpoolctl import threadpool_info

from grasp6d._internal.io import write_json
from grasp6d.geometry.depth import Camera, render_depth
from grasp6d.geometry.hand import Hand
from grasp6d.geometry.sampling import sample_qualified
from grasp6d.model import MixinCNN, ModelConfig, default_model_path, load_model
from grasp6d.objects import fixture_object
from grasp6d.planning import PlanConfig, Planner
from grasp6d.poses import encode, features_of_rpy


class FullNetworkPlanner(Planner):
    """The same objective with the whole network, its convolutional stage too, re-run in torch at
    every evaluation, as the paper's planner did: its score enters the core's objective from
    outside, so it runs with scipy's BFGS (the project's runs wholly in the core)."""

    scores_in_core = False

    def _score_override(self, G):
        if self.config.score == "log_prob" or self.config.margin_translation or self.config.margin_rotation:
            raise ValueError("the whole-network planner scores x1 or the log-odds, without margins")
        F, J = features_of_rpy(G, self.encoding)
        x = torch.tensor(F, dtype=self.features.dtype, requires_grad=True)
        features = self.model.features(self.depth)
        output = "x1" if self.config.score == "x1" else "log_odds"
        s = self.model.score(features.expand(len(F), -1), x, output)
        (gF,) = torch.autograd.grad(s.sum(), x)
        return s.detach().double().numpy(), np.einsum("nd,ndk->nk", gF.double().numpy(), J)


@contextlib.contextmanager
def busy_cores(n: int):
    """`n` processes that each keep a core busy (another job on a shared machine), for the run."""
    procs = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(n)]
    try:
        time.sleep(0.5 if n else 0.0)  # let them start
        yield
    finally:
        for p in procs:
            p.kill()
            p.wait()


def thread_settings() -> dict:
    """The threads the benchmark runs with: BLAS (per library, outside the planner, which runs
    BLAS on one thread), torch's intra-op threads, and the Rust core's rayon pool."""
    blas = {
        f"{i['internal_api']} ({i['prefix']})": i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas"
    }
    return {
        "blas": blas,
        "blas_in_planner": 1,
        "torch": torch.get_num_threads(),
        "rayon": int(os.environ.get("RAYON_NUM_THREADS") or os.cpu_count() or 1),
        "cores": os.cpu_count(),
    }


def _runs(runs) -> dict:
    return {
        "starts": len(runs),
        "iterations_median": float(np.median([r.iterations for r in runs])),
        "evaluations_median": float(np.median([r.evaluations for r in runs])),
    }


def measure(planners: dict[str, Planner], starts, busy: int) -> dict:
    """One-by-one runs of each planner (the project's BFGS, scipy's BFGS with cached features and
    with the whole network per step), and the project's BFGS on all starts as one batch."""
    res: dict[str, Any] = {}
    one_by_one = {}
    with busy_cores(busy):
        for name, pl in planners.items():
            t0 = time.perf_counter()
            runs = one_by_one[name] = [pl.plan(g) for g in starts]
            total = time.perf_counter() - t0
            res[name] = {"one_run_ms": 1000 * float(np.median([r.seconds for r in runs])), "all_starts_s": total}
            res[name] |= _runs(runs)
        t0 = time.perf_counter()
        batch = planners["cached_features"].plan_batch(starts)
        total = time.perf_counter() - t0
    gap = [b.objective - r.objective for b, r in zip(batch, one_by_one["cached_features"], strict=True)]
    scipy_gap = [b.objective - r.objective for b, r in zip(batch, one_by_one["scipy_bfgs"], strict=True)]
    res["batched"] = {
        "all_starts_s": total,
        **_runs(batch),
        "objective_vs_one_by_one": float(np.median(gap)),
        "objective_vs_scipy": float(np.median(scipy_gap)),
    }
    return res


ROWS = {
    "cached_features": "BFGS in the core",
    "scipy_bfgs": "scipy's BFGS, cached",
    "full_network": "scipy's, whole network",
}


def print_report(res: dict, starts: int) -> None:
    b, th = res["batched"], res["threads"]
    blas = ", ".join(f"{k}: {v}" for k, v in th["blas"].items()) or "none found"
    print(
        f"planning benchmark, {res['model']}, fixture object {res['object']!r} ({res['triangles']} triangles), "
        f"{th['cores']} cores, {res['busy_processes']} kept busy"
    )
    print(f"threads: BLAS {blas} (1 inside the planner); torch {th['torch']}; rayon {th['rayon']}")
    print(f"{'':24}{'one BFGS run (median)':>24}{f'{starts} starts':>14}{'iterations':>12}{'evaluations':>13}")
    for key, label in ROWS.items():
        r = res[key]
        print(
            f"{label:<24}{r['one_run_ms']:>21.1f} ms{r['all_starts_s']:>12.2f} s"
            f"{r['iterations_median']:>12.0f}{r['evaluations_median']:>13.0f}"
        )
    print(
        f"{'all starts as one batch':<24}{'':>24}{b['all_starts_s']:>12.2f} s{b['iterations_median']:>12.0f}"
        f"{b['evaluations_median']:>13.0f}"
    )
    print(
        f"the batch's objectives minus one by one's, median {b['objective_vs_one_by_one']:+.3f} "
        f"(PlanConfig.batch_max_iter against max_iter iterations); minus scipy's BFGS's, median {b['objective_vs_scipy']:+.3f}"
    )
    c, f, sp = res["cached_features"], res["full_network"], res["scipy_bfgs"]
    print(
        f"targets: one run <= 50 ms, 64 starts <= 1 s; speed-up of caching the image features (scipy's BFGS both): "
        f"{f['one_run_ms'] / max(sp['one_run_ms'], 1e-9):.1f}x, of the core's BFGS over scipy's: {sp['one_run_ms'] / max(c['one_run_ms'], 1e-9):.1f}x"
    )


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="grasp6d bench plan", description=__doc__)
    ap.add_argument("--model", type=Path)
    ap.add_argument(
        "--object",
        action="append",
        help="fixture object (repeatable; default: bottle, 576 triangles, and knot16k, a real-size mesh of 16k)",
    )
    ap.add_argument("--starts", type=int, default=64)
    ap.add_argument("--threads", type=int, help="torch threads (default: the environment's, as a user would run it)")
    ap.add_argument(
        "--busy", type=int, default=0, help="processes that keep a core busy during the run (default %(default)s)"
    )
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    if a.threads is not None:
        torch.set_num_threads(a.threads)
    try:
        model, note = load_model(a.model or default_model_path()), "trained model"
    except FileNotFoundError:
        torch.manual_seed(0)
        model, note = MixinCNN(ModelConfig.from_camera(Camera())), "untrained model (no pretrained model found)"
    assert model.config.camera is not None  # set by ModelConfig.__post_init__
    camera = Camera.from_dict(model.config.camera)
    results = []
    for name in a.object or ["bottle", "knot16k"]:
        hand, obj = Hand.default(), fixture_object(name)
        depth = render_depth(obj, np.eye(3)[None], camera=camera)[0]
        planners = {
            "cached_features": Planner(model, hand, obj, depth, camera, config=PlanConfig()),
            "full_network": FullNetworkPlanner(model, hand, obj, depth, camera, config=PlanConfig(method="scipy-BFGS")),
            "scipy_bfgs": Planner(model, hand, obj, depth, camera, config=PlanConfig(method="scipy-BFGS")),
        }
        planner = planners["cached_features"]
        starts = encode(planner.object_in_camera @ sample_qualified(hand, obj, a.starts, seed=0))
        for pl in planners.values():
            pl.plan(starts[0])  # warm-up
        res: dict[str, Any] = {"model": note, "object": name, "triangles": len(obj.shape.faces)}
        res |= {"busy_processes": a.busy, "threads": thread_settings()} | measure(planners, starts, a.busy)
        print_report(res, a.starts)
        results.append(res)
    if a.json:
        write_json(a.json, results, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
