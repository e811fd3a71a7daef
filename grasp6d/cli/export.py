"""`grasp6d export RUN`: ships a trained run as float16 weights, their config and a model card
(the data's generation, the training command and settings, Table I of `--evaluation` beside the
paper's, and the figures on `--check-data`, a dataset the model never saw)."""

from __future__ import annotations

from pathlib import Path

from ..evaluation.model_card import export_model
from .options import fail, parser


def main(argv=None) -> int:
    ap = parser("export", __doc__)
    ap.add_argument("run", type=Path, help="training run folder")
    ap.add_argument("--data", type=Path, required=True, help="the dataset it was trained on")
    ap.add_argument(
        "--evaluation", type=Path, required=True, help="JSON of `grasp6d evaluate classifier --model RUN --data DATA`"
    )
    ap.add_argument("--out", type=Path, required=True, help="destination folder (e.g. fixtures/model_robotiq_3f)")
    ap.add_argument("--name", default="model")
    ap.add_argument(
        "--check-data",
        type=Path,
        help="a dataset the model never saw, measured on the shipped weights (e.g. fixtures/data)",
    )
    ap.add_argument("--notes", type=Path, help="a Markdown file appended to the card")
    a = ap.parse_args(argv)
    try:
        paths = export_model(
            a.run, a.data, a.evaluation, a.out, a.name, a.check_data, a.notes.read_text() if a.notes else ""
        )
    except (ValueError, FileNotFoundError) as e:
        return fail("export", e)
    for k, v in paths.items():
        print(f"{k}: {v}")
    return 0
