"""`grasp6d bench NAME`: runs a benchmark of the source checkout's `benchmarks/` folder.

The benchmarks are not part of the installed package (they measure it, and need what only a
checkout has: the reference loops, the optional Open3D comparison). The folder is found, first
match wins: $GRASP6D_BENCHMARKS; beside the package (an editable install, `maturin develop`); the
working folder's `benchmarks/`. Its parent goes at the end of sys.path, so that `grasp6d` itself
stays the package that is running.
"""

from __future__ import annotations

import importlib
import os
import sys
from pathlib import Path

ENV = "GRASP6D_BENCHMARKS"


def _is_checkout(folder: Path) -> bool:
    """Whether `folder` is the benchmarks/ folder of a grasp6d source checkout."""
    root = folder.parent
    return (folder / "__init__.py").is_file() and (root / "pyproject.toml").is_file() and (root / "grasp6d").is_dir()


def benchmarks_folder() -> Path | None:
    """The `benchmarks/` folder of a source checkout, or None."""
    candidates = [Path(os.environ[ENV])] if os.environ.get(ENV) else []
    candidates += [Path(__file__).resolve().parents[2] / "benchmarks", Path.cwd() / "benchmarks"]
    for folder in candidates:
        if folder.name == "benchmarks" and _is_checkout(folder.resolve()):
            return folder.resolve()
    return None


def run_benchmark(module: str, argv: list[str]) -> int:
    """Runs `benchmarks.<module>.main(argv)`; 2 with a message where there is no source checkout."""
    folder = benchmarks_folder()
    if folder is None:
        print(
            "grasp6d bench: the benchmarks live in a source checkout's benchmarks/ folder, outside the "
            f"installed package; run this from the checkout's root, or set {ENV}=<checkout>/benchmarks",
            file=sys.stderr,
        )
        return 2
    root = str(folder.parent)
    if root not in sys.path:
        sys.path.append(root)
    return int(importlib.import_module(f"benchmarks.{module}").main(argv) or 0)
