"""`grasp6d bench spacing`: what spacing the grasps of a sampling line does to a dataset.

The same procedural objects are sampled with every qualified position of a line kept (the
paper's) and with kept positions at least `--spacing` apart, and the grasps are simulated. Printed
for each: the lines the grasps come from, the label balance, how often two consecutive grasps of
a line share their label (how alike neighbours are), and the sampling and simulation times.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from grasp6d import Hand
from grasp6d._internal.io import write_json
from grasp6d.geometry.sampling import sample_qualified_with_stats
from grasp6d.labels import FAILED, INVALID, LOOSE, ROBUST
from grasp6d.objects import discover
from grasp6d.simulation import simulate


def one_setting(hand, objects, grasps: int, spacing: float) -> dict:
    labels, same, lines, t_sample, t_sim = [], [], 0, 0.0, 0.0
    for i, obj in enumerate(objects):
        t = time.perf_counter()
        poses, st = sample_qualified_with_stats(hand, obj, grasps, seed=100 + i, spacing=spacing)
        t_sample += time.perf_counter() - t
        t = time.perf_counter()
        res = simulate(hand, obj, poses, seed=i)
        t_sim += time.perf_counter() - t
        labels.append(res.labels)
        lines += st.lines
        same += [res.labels[k] == res.labels[k + 1] for k in range(len(poses) - 1) if st.line[k] == st.line[k + 1]]
    L = np.concatenate(labels)
    fractions = {
        name: float(np.mean(code == L))
        for name, code in [("robust", ROBUST), ("loose", LOOSE), ("failed", FAILED), ("invalid", INVALID)]
    }
    return {
        "spacing_m": spacing,
        "grasps": len(L),
        "lines": lines,
        **fractions,
        "neighbours_share_label": float(np.mean(same)) if same else None,
        "neighbour_pairs": len(same),
        "sampling_seconds": t_sample,
        "simulation_seconds": t_sim,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="grasp6d bench spacing", description=__doc__)
    ap.add_argument("--objects", default="procedural:24:11", help="object source (default %(default)s)")
    ap.add_argument("--grasps", type=int, default=500, help="qualified grasps per object (default %(default)s)")
    ap.add_argument("--spacing", type=float, default=0.02, help="spacing compared with none (m, default %(default)s)")
    ap.add_argument("--json", type=Path)
    a = ap.parse_args(argv)
    hand = Hand.default()
    objects = [r.load() for r in discover(a.objects)]
    rows = [one_setting(hand, objects, a.grasps, s) for s in (0.0, a.spacing)]
    print(f"{a.grasps} qualified grasps of each of {len(objects)} objects ({a.objects}), simulated at the defaults")
    print(
        f"{'spacing':>8}{'lines':>7}{'per line':>9}{'robust':>8}{'loose':>7}{'failed':>8}{'neighbours alike':>18}{'sampling':>10}{'simulation':>12}"
    )
    for r in rows:
        print(
            f"{1000 * r['spacing_m']:>6.0f}mm{r['lines']:>7}{r['grasps'] / r['lines']:>9.1f}{100 * r['robust']:>7.1f}%"
            f"{100 * r['loose']:>6.1f}%{100 * r['failed']:>7.1f}%{100 * (r['neighbours_share_label'] or 0):>17.1f}%"
            f"{r['sampling_seconds']:>9.1f}s{r['simulation_seconds']:>11.1f}s"
        )
    if a.json:
        write_json(a.json, rows, indent=1)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
