"""The files shipped inside the package: grasp6d/fixtures links to the repository's fixtures/
(the hand descriptions, a few object meshes, the pretrained models). The small dataset of those
meshes in the repository's fixtures/data stays out of the wheel (the tests find it in the checkout)."""

from __future__ import annotations

from pathlib import Path

FIXTURES = Path(__file__).resolve().parent.parent / "fixtures"
#: The shipped hands, NAME.urdf and NAME.hand.json each (docs/hands.md; the paper's: docs/robotiq_3f.md).
HAND_DIR = FIXTURES / "hand"
#: Six small meshes (bottle, box, cone, cylinder, knot16k, torus).
OBJECTS_DIR = FIXTURES / "objects"
#: The pretrained models, one folder per shipped hand (`model_dir`).
MODELS_DIR = FIXTURES


def model_dir(hand: str) -> Path:
    """The shipped model of the hand called `hand`: model.safetensors, its config, card and
    calibration figure."""
    return MODELS_DIR / f"model_{hand}"
