"""`grasp6d bench convergence`: do the simulated labels converge as the step and the solver are
refined, and how well do cheaper settings agree with the converged labels, per unit of cost?

The same qualified grasps of primitives, fixture meshes and procedural objects are labelled
along a ladder of steps (1/240 to 1/1920 s, 16 substeps x 4 PGS iterations, Coulomb friction
per contact point); the finest is the reference. Marginal grasps are chaotic: the chaos floor is
the agreement of the reference with itself when every grasp is moved by 0.1 mm, the best any
setting can do. Then each candidate setting (the defaults among them) is compared with the
reference: label agreement, robust fraction, labelled grasps per core-second, and how far the
phalanges sit inside the object at the end of closing.
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import trimesh

from grasp6d import Hand, Object, sample_qualified
from grasp6d._internal.io import write_json
from grasp6d._internal.seeds import rng
from grasp6d.cli.options import parse_overrides
from grasp6d.labels import LABEL_NAMES, ROBUST
from grasp6d.objects import fixture_object
from grasp6d.objects.procedural import make_object
from grasp6d.simulation import simulate

#: The converged settings, refined only in the step along the ladder.
CONVERGED = {"solver_iterations": 16, "pgs_iterations": 4, "simplified_friction": False}
LADDER = [("1/240 s", 1 / 240), ("1/480 s", 1 / 480), ("1/960 s", 1 / 960), ("1/1920 s", 1 / 1920)]
#: Cheaper settings compared with the reference: overrides of the package's defaults.
CANDIDATES = {
    "defaults": {},
    "defaults, simplified friction": {"simplified_friction": True},
    "1/120 s, 2 x 3": {"solver_iterations": 2, "pgs_iterations": 3},
    "1/120 s, 4 x 2": {"solver_iterations": 4},
    "1/120 s, 6 x 2": {"solver_iterations": 6},
    "1/240 s, 2 x 2": {"dt": 1 / 240, "solver_iterations": 2},
    "1/240 s, 3 x 2": {"dt": 1 / 240},
    "1/240 s, 4 x 2": {"dt": 1 / 240, "solver_iterations": 4},
    "1/240 s, 8 x 3": {"dt": 1 / 240, "solver_iterations": 8, "pgs_iterations": 3},
}
#: The chaos floor's perturbation of every grasp (m).
NUDGE = 1e-4


def objects() -> list[Object]:
    """Primitives (among them a light marker-like rod), fixture meshes, procedural shapes."""
    prims = [
        Object.from_trimesh(trimesh.creation.cylinder(radius=0.025, height=0.12, sections=48), name="cylinder"),
        Object.from_trimesh(trimesh.creation.icosphere(subdivisions=3, radius=0.035), name="sphere"),
        Object.from_trimesh(trimesh.creation.box((0.05, 0.08, 0.12)), name="box"),
        Object.from_trimesh(trimesh.creation.cylinder(radius=0.01, height=0.12, sections=24), name="rod"),
    ]
    meshes = [fixture_object(n) for n in ("bottle", "cone", "torus", "knot16k")]
    procedural = [make_object(7, i, kind) for i, kind in enumerate(("handle", "ell", "mug", "tee"))]
    return prims + meshes + procedural


def nudged(poses: np.ndarray, seed: int, index: int) -> np.ndarray:
    """The poses of object `index`, each moved NUDGE in a random direction."""
    d = rng(seed, "nudge", index).normal(size=(len(poses), 3))
    out = poses.copy()
    out[:, :3, 3] += NUDGE * d / np.linalg.norm(d, axis=1, keepdims=True)
    return out


@dataclass
class Run:
    """One setting's labels over every grasp, with its cost and penetrations."""

    name: str
    params: dict
    labels: np.ndarray
    cpu_seconds: float
    penetration: np.ndarray
    wall_seconds: float
    extra: dict = field(default_factory=dict)

    def row(self, reference: Run | None) -> dict:
        n = len(self.labels)
        out = {
            "setting": self.name,
            "params": self.params,
            **{LABEL_NAMES[k]: float(np.mean(self.labels == k)) for k in range(len(LABEL_NAMES))},
            "grasps_per_core_second": n / max(self.cpu_seconds, 1e-9),
            "penetration_after_closing_p95_mm": float(np.percentile(self.penetration, 95) * 1e3),
            "penetration_after_closing_max_mm": float(self.penetration.max() * 1e3),
            "labels": "".join(map(str, self.labels.tolist())),
            **self.extra,
        }
        if reference is not None:
            out["agreement_with_reference"] = float(np.mean(self.labels == reference.labels))
            both = (self.labels != 3) & (reference.labels != 3)
            out["robust_vs_not_agreement"] = float(
                np.mean((self.labels == ROBUST)[both] == (reference.labels == ROBUST)[both])
            )
        return out


def label_all(name, sets, params, seed, threads, perturb=None) -> Run:
    labels, pens, cpu = [], [], 0.0
    t0 = time.perf_counter()
    for i, (obj, poses) in enumerate(sets):
        P = poses if perturb is None else nudged(poses, perturb, i)
        r = simulate(Hand.default(), obj, P, seed=seed, threads=threads, **params)
        labels.append(r.labels)
        pens.append(r.penetration_after_closing)
        cpu += float(r.cpu_seconds.sum())
    return Run(name, params, np.concatenate(labels), cpu, np.concatenate(pens), time.perf_counter() - t0)


def ladder_rows(sets, seed: int, threads) -> tuple[list[dict], Run]:
    """The ladder of steps (the finest is the reference) and the chaos floor, as rows."""
    ladder = []
    for name, dt in LADDER:
        ladder.append(label_all(name, sets, dict(CONVERGED, dt=dt), seed, threads))
        print(
            f"  {name}: robust {np.mean(ladder[-1].labels == ROBUST):.3f} ({ladder[-1].wall_seconds:.0f} s)", flush=True
        )
    ref = ladder[-1]
    floor = label_all(f"{ref.name}, grasps moved 0.1 mm", sets, ref.params, seed, threads, perturb=seed)
    rows = []
    for k, run in enumerate(ladder):
        if k + 1 < len(ladder):
            run.extra["agreement_with_next_finer"] = float(np.mean(run.labels == ladder[k + 1].labels))
        rows.append(run.row(ref))
    rows.append(floor.row(ref))
    return rows, ref


def reused(path: Path, n: int, seed: int, names: list[str]) -> tuple[list[dict], Run]:
    """The ladder and floor rows of an earlier run of the same grasps, and its reference."""
    old = json.loads(path.read_text())
    if (old["grasps"], old.get("seed"), old["objects"]) != (n, seed, names):
        raise SystemExit(f"{path} holds other grasps ({old['grasps']} of {old['objects']}, seed {old.get('seed')})")
    rows = [r for r in old["rows"] if r["params"].get("solver_iterations") == CONVERGED["solver_iterations"]]
    best = next(r for r in rows if r.get("agreement_with_reference") == 1.0)
    labels = np.array([int(c) for c in best["labels"]])
    return rows, Run(best["setting"], best["params"], labels, 0.0, np.zeros(1), 0.0)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="grasp6d bench convergence", description=__doc__)
    ap.add_argument("--grasps", type=int, default=50, help="qualified grasps per object (default %(default)s)")
    ap.add_argument("--seed", type=int, default=0, help="sampling and shake seed (default %(default)s)")
    ap.add_argument(
        "--candidate",
        action="append",
        default=[],
        metavar="NAME:KEY=VALUE,...",
        help="a setting to compare with the reference, instead of the built-in list (repeatable)",
    )
    ap.add_argument("--threads", type=int, help="simulation threads (default: every core)")
    ap.add_argument(
        "--reference",
        type=Path,
        help="reuse the ladder and the chaos floor of an earlier --json of the same grasps (same --grasps and --seed)",
    )
    ap.add_argument("--json", type=Path, help="write every figure and label string here")
    a = ap.parse_args(argv)
    cands = CANDIDATES
    if a.candidate:
        cands = {}
        for c in a.candidate:
            name, _, kv = c.partition(":")
            cands[name] = parse_overrides([x for x in kv.split(",") if x])
    hand = Hand.default()
    sets = [(o, sample_qualified(hand, o, a.grasps, seed=a.seed + i)) for i, o in enumerate(objects())]
    n = sum(len(p) for _, p in sets)
    print(f"{n} qualified grasps of {len(sets)} objects ({', '.join(o.name for o, _ in sets)})", flush=True)
    if a.reference:
        rows, ref = reused(a.reference, n, a.seed, [o.name for o, _ in sets])
    else:
        rows, ref = ladder_rows(sets, a.seed, a.threads)
    for name, params in cands.items():
        rows.append(label_all(name, sets, params, a.seed, a.threads).row(ref))
        print(f"  {name}: agreement {rows[-1]['agreement_with_reference']:.3f}", flush=True)
    print(f"\nreference: {ref.name}, 16 substeps x 4 PGS, Coulomb friction per contact point")
    head = f"{'setting':<34}{'robust':>7}{'loose':>7}{'failed':>7}{'inval.':>7}{'agree':>7}{'next':>7}{'grasps/core-s':>15}{'pen p95/max mm':>16}"
    print(head)
    for r in rows:
        nxt = f"{r['agreement_with_next_finer']:.3f}" if "agreement_with_next_finer" in r else ""
        print(
            f"{r['setting']:<34}{r['robust']:>7.3f}{r['loose']:>7.3f}{r['failed']:>7.3f}{r['invalid']:>7.3f}"
            f"{r['agreement_with_reference']:>7.3f}{nxt:>7}{r['grasps_per_core_second']:>15.1f}"
            f"{r['penetration_after_closing_p95_mm']:>8.2f}/{r['penetration_after_closing_max_mm']:.1f}"
        )
    floor = next(r for r in rows if r["setting"].endswith("moved 0.1 mm"))
    print(f"chaos floor (the reference against itself, grasps moved 0.1 mm): {floor['agreement_with_reference']:.3f}")
    if a.json:
        out = {"grasps": n, "seed": a.seed, "objects": [o.name for o, _ in sets], "rows": rows}
        write_json(a.json, out, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
