"""`grasp6d toy`: the paper's toy problem (IV.B, Fig. 7), can a classifier's score be climbed?

A 20x20 matrix of zeros holds a few random rectangular blobs of ones. A mix-in network shaped like
the grasp CNN classifies the matrix's value at a query (x, y); then L-BFGS-B ascent on its score
from random starts should end on a blob. Prints the network's error and the ascent's success
beside the paper's, and draws a trajectory on the score surface.
"""

from __future__ import annotations

from pathlib import Path

import torch

from .._internal.io import write_json
from ..evaluation.paper import TOY_ERROR_BELOW
from ..evaluation.toy import ToyConfig, run_toy
from ..model.network import ACTIVATIONS
from .options import default_of, fail, parser


def main(argv=None) -> int:
    ap = parser("toy", __doc__)
    d = ToyConfig()
    ap.add_argument("--json", type=Path, help="write the results as JSON")
    ap.add_argument(
        "--out", type=Path, default=Path("toy"), help="folder of the trajectory figure (default %(default)s)"
    )
    ap.add_argument("--steps", type=int, default=d.steps, help="training steps (default %(default)s)")
    ap.add_argument("--seconds", type=float, help="stop training after this wall time")
    ap.add_argument("--seed", type=int, default=d.seed)
    ap.add_argument("--activation", choices=tuple(ACTIVATIONS), default=d.activation)
    ap.add_argument("--test-matrices", type=int, default=default_of(run_toy, "test_matrices"))
    ap.add_argument("--ascent-matrices", type=int, default=default_of(run_toy, "ascent_matrices"))
    ap.add_argument("--starts", type=int, default=default_of(run_toy, "starts"), help="random starts per ascent matrix")
    ap.add_argument(
        "--threads",
        type=int,
        default=1,
        help="torch threads (default 1: the toy's layers are small, and more threads mostly add synchronisation)",
    )
    ap.add_argument("--no-progress", action="store_true")
    a = ap.parse_args(argv)
    torch.set_num_threads(max(1, a.threads))
    try:
        cfg = ToyConfig(steps=a.steps, seed=a.seed, activation=a.activation)
        cfg.validate()
        res = run_toy(cfg, a.seconds, a.test_matrices, a.ascent_matrices, a.starts, a.out, progress=not a.no_progress)
    except ValueError as e:
        return fail("toy", e)
    print(
        f"toy problem ({cfg.size}x{cfg.size}, {res['training']['steps']} steps in {res['training']['seconds']:.0f} s): "
        f"error {100 * res['error']:.2f} % (paper: < {100 * TOY_ERROR_BELOW:.0f} %; always-zero would err {100 * res['ones_fraction']:.1f} %), "
        f"balanced error {100 * res['balanced_error']:.2f} %"
    )
    print(
        f"ascent ends on a blob from {100 * res['success']:.1f} % of {res['starts']} random starts "
        f"({100 * res['success_from_off_blob']:.1f} % of the {res['off_blob_starts']} starts off the blobs); "
        f"{res['mean_iterations']:.1f} L-BFGS-B iterations on average"
    )
    if "figure" in res:
        print(f"figure -> {res['figure']}")
    if a.json:
        write_json(a.json, res, indent=1)
    return 0
