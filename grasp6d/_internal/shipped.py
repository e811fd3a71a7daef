"""The files shipped inside the package: grasp6d/fixtures links to the repository's fixtures/
(the hand description, a few object meshes, a small dataset of them, the pretrained model)."""

from __future__ import annotations

from pathlib import Path

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"
#: The shipped hands, NAME.urdf and NAME.hand.json each (docs/hands.md; the paper's: docs/robotiq_3f.md).
HAND_DIR = FIXTURES / "hand"
#: Six small meshes (bottle, box, cone, cylinder, knot16k, torus).
OBJECTS_DIR = FIXTURES / "objects"
#: A small dataset of those meshes (`grasp6d generate --objects fixtures`), which the shipped model
#: never saw: its model card states the model's figures on it, and a test checks them.
DATA_DIR = FIXTURES / "data"
#: The pretrained models, one folder per shipped hand (`model_dir`).
MODELS_DIR = FIXTURES


def model_dir(hand: str) -> Path:
    """The shipped model of the hand called `hand`: model.safetensors, its config, card and
    calibration figure."""
    return MODELS_DIR / f"model_{hand}"
