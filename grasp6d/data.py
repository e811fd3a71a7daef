"""The fixtures shipped inside the package (grasp6d/fixtures links to the repository's fixtures/):
the hand description, a few small object meshes, small golden data and the pretrained model."""

from __future__ import annotations

from pathlib import Path

FIXTURES = Path(__file__).resolve().parent / "fixtures"
OBJECTS = FIXTURES / "objects"


def fixture_object_paths() -> list[Path]:
    """The fixture meshes, sorted by name."""
    from .objects import MESH_SUFFIXES

    return sorted(p for p in OBJECTS.iterdir() if p.suffix.lower() in MESH_SUFFIXES)


def fixture_object(name: str):
    """A fixture object by file stem (e.g. "bottle"), as a grasp6d.Object."""
    from .objects import Object

    paths = {p.stem: p for p in fixture_object_paths()}
    if name not in paths:
        raise ValueError(f"no fixture object {name!r}; available: {sorted(paths)}")
    return Object.load(paths[name])


MODEL_DIR = FIXTURES / "model"
#: A small dataset of the fixture objects (made by `grasp6d generate --objects fixtures`), which the
#: shipped model never saw: its model card states the model's figures on it, and a test checks them.
DATA_DIR = FIXTURES / "data"


def default_model_path() -> Path:
    """The shipped pretrained model (its model card is fixtures/model/model.md)."""
    p = MODEL_DIR / "model.safetensors"
    if not p.is_file():
        raise FileNotFoundError(f"no pretrained model at {p}; pass --model RUN (train one with `grasp6d train`)")
    return p
