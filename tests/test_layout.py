"""The package's layout keeps the rules of docs/architecture.md: imports follow the data flow, the
command line and the seeds each live in one place, imports inside functions say why, and no
function is longer than a reader can hold in their head."""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

import grasp6d
from grasp6d._internal import seeds

PACKAGE = Path(grasp6d.__file__).resolve().parent
#: The stages in data-flow order: a module may import its own stage and the ones before it.
STAGES = [
    "_internal",
    "labels",
    "poses",
    "objects",
    "geometry",
    "observation",
    "simulation",
    "dataset",
    "model",
    "training",
    "planning",
    "viz",
    "evaluation",
    "cli",
]
LONGEST = 80


def modules() -> list[tuple[str, Path, ast.Module]]:
    """(stage, path, tree) of every module of the package below its top-level __init__."""
    out = []
    for path in sorted(PACKAGE.rglob("*.py")):
        rel = path.relative_to(PACKAGE)
        if rel.parts[0] == "fixtures" or rel == Path("__init__.py"):
            continue
        out.append((rel.parts[0].removesuffix(".py"), path, ast.parse(path.read_text(), str(path))))
    return out


def imported_stages(path: Path, tree: ast.Module) -> list[tuple[str, int]]:
    """The stage of every import of the package in a module, with its line."""
    package = path.relative_to(PACKAGE).parent.parts
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.ImportFrom) and node.level:
            base = list(package[: len(package) - node.level + 1])
            target = [*base, *(node.module or "").split(".")] if node.module else base
            if target and target[0]:
                found.append((target[0], node.lineno))
            else:  # `from .. import x`: the names are the stages
                found += [(a.name, node.lineno) for a in node.names]
        elif isinstance(node, ast.ImportFrom) and (node.module or "").startswith("grasp6d."):
            found.append((node.module.split(".")[1], node.lineno))
    return [(s, line) for s, line in found if s in STAGES]


def test_every_stage_is_known():
    assert sorted({stage for stage, _, _ in modules()} - {"_core"}) == sorted(STAGES)


def test_imports_follow_the_data_flow():
    bad = [
        f"{path.relative_to(PACKAGE)}:{line}: {stage} imports {target}"
        for stage, path, tree in modules()
        for target, line in imported_stages(path, tree)
        if STAGES.index(target) > STAGES.index(stage)
    ]
    assert not bad, "imports against the data flow:\n" + "\n".join(bad)


def test_the_command_line_lives_in_cli():
    bad = [
        f"{path.relative_to(PACKAGE)}:{node.lineno}"
        for stage, path, tree in modules()
        if stage != "cli"
        for node in ast.walk(tree)
        if isinstance(node, ast.Import) and any(a.name == "argparse" for a in node.names)
    ]
    assert not bad, "argparse outside grasp6d/cli: " + ", ".join(bad)


def test_numpy_generators_are_derived_in_one_place():
    words = ("SeedSequence", "default_rng", "PCG64")
    bad = [
        f"{path.relative_to(PACKAGE)}"
        for _, path, _ in modules()
        if path.name != "seeds.py" and any(w in path.read_text() for w in words)
    ]
    assert not bad, f"numpy generators made outside grasp6d/_internal/seeds.py: {bad}"


def test_imports_inside_functions_say_why():
    bad = []
    for _, path, tree in modules():
        lines = path.read_text().splitlines()
        for f in ast.walk(tree):
            if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for node in ast.walk(f):
                    line = lines[node.lineno - 1] if isinstance(node, (ast.Import, ast.ImportFrom)) else ""
                    if line and "# cost" not in line and "optional extra" not in line:
                        bad.append(f"{path.relative_to(PACKAGE)}:{node.lineno}: {line.strip()}")
    assert not bad, "imports inside functions without a '# cost' or 'optional extra' comment:\n" + "\n".join(bad)


def test_no_function_is_longer_than_a_reader_can_hold():
    long = [
        f"{path.relative_to(PACKAGE)}:{f.lineno} {f.name} ({f.end_lineno - f.lineno + 1} lines)"
        for _, path, tree in modules()
        for f in ast.walk(tree)
        if isinstance(f, (ast.FunctionDef, ast.AsyncFunctionDef)) and f.end_lineno - f.lineno + 1 > LONGEST
    ]
    assert not long, "\n".join(long)


def test_the_top_level_has_about_a_dozen_entries():
    entries = {p.name for p in PACKAGE.iterdir() if p.name != "__pycache__" and not p.name.endswith((".so", ".pyd"))}
    code = entries - {"__init__.py", "_core.pyi", "py.typed", "fixtures"}
    assert {s if s.startswith("_") or (PACKAGE / s).is_dir() else f"{s}.py" for s in STAGES} == code


def test_the_streams_derive_their_documented_words():
    for name, s in seeds.STREAMS.items():
        words = {
            "seed": 11,
            "salt": [11, s.salt],
            "index,salt": [11, 4, s.salt],
            "salt,index": [11, s.salt, 4],
            "seed32": [11, 0, 4, s.salt],
        }[s.layout]
        index = None if s.layout in ("seed", "salt") else 4
        want = np.random.default_rng(np.random.SeedSequence(words)).random(3)
        np.testing.assert_array_equal(seeds.rng(11, name, index).random(3), want, err_msg=name)
    assert len({(s.salt, s.layout) for s in seeds.STREAMS.values()}) == len(seeds.STREAMS)
    with pytest.raises(ValueError, match="needs an item index"):
        seeds.rng(0, "epoch")
    with pytest.raises(ValueError, match="takes no item index"):
        seeds.rng(0, "bootstrap", 3)
