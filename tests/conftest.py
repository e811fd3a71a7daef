"""Shared fixtures: the default hand, simple objects, exact geometry used as independent truth,
and the source checkout's benchmarks."""

import importlib
import importlib.metadata
import sys
from pathlib import Path

import numpy as np
import pytest
import trimesh

import grasp6d

#: The benchmarks folder of the source checkout these tests belong to (absent elsewhere: the
#: benchmarks are not installed with the package).
BENCHMARKS = Path(__file__).resolve().parent.parent / "benchmarks"
#: A small dataset of the shipped meshes (`grasp6d generate --objects fixtures`), which the shipped
#: model never saw: its card states the model's figures on it, and a test checks them. In the
#: source checkout only: datasets are not installed with the package.
FIXTURE_DATA = Path(__file__).resolve().parent.parent / "fixtures" / "data"


def refined_step(hand) -> dict:
    """Half the hand's step and twice its substeps: the refinement a physical label must survive."""
    from grasp6d.simulation import default_params

    d = default_params(hand)
    return {"dt": d["dt"] / 2, "solver_iterations": 2 * d["solver_iterations"]}


def installed(distribution: str) -> bool:
    """Whether a distribution is installed (not merely a folder of that name on sys.path, such as
    Ray's own /tmp/ray seen from a test run in /tmp)."""
    try:
        importlib.metadata.version(distribution)
    except importlib.metadata.PackageNotFoundError:
        return False
    return True


def benchmark(name: str):
    """The module benchmarks.<name> of the source checkout; skips where there is none. The
    checkout goes at the end of sys.path, so that grasp6d stays the package under test."""
    if not (BENCHMARKS / "__init__.py").is_file():
        pytest.skip("no source checkout beside the tests: the benchmarks are not installed with the package")
    if str(BENCHMARKS.parent) not in sys.path:
        sys.path.append(str(BENCHMARKS.parent))
    return importlib.import_module(f"benchmarks.{name}")


@pytest.fixture(scope="session")
def hand():
    return grasp6d.Hand.default()


@pytest.fixture(scope="session")
def box_object():
    return grasp6d.Object.from_trimesh(trimesh.creation.box((0.06, 0.04, 0.08)), name="box")


@pytest.fixture(scope="session")
def torus_object():
    return grasp6d.Object.from_trimesh(
        trimesh.creation.torus(0.05, 0.018, major_sections=48, minor_sections=24), name="torus"
    )


def box_corners(T, half):
    """The 8 corners (8,3) of a box of half extents `half` at pose T."""
    s = np.array([[i, j, k] for i in (-1, 1) for j in (-1, 1) for k in (-1, 1)], dtype=float)
    return (T[:3, :3] @ (s * half).T).T + T[:3, 3]


def box_overlap(T1, h1, T2, h2):
    """Exact separating-axis test of two boxes: the smallest overlap along the 15 candidate axes
    (positive: they intersect by at least that much along every axis; negative: separated)."""
    A, B = T1[:3, :3], T2[:3, :3]
    axes = [A[:, i] for i in range(3)] + [B[:, i] for i in range(3)]
    axes += [np.cross(A[:, i], B[:, j]) for i in range(3) for j in range(3)]
    c1, c2 = box_corners(T1, h1), box_corners(T2, h2)
    worst = np.inf
    for axis in axes:
        n = np.linalg.norm(axis)
        if n < 1e-9:
            continue
        a = axis / n
        p1, p2 = c1 @ a, c2 @ a
        worst = min(worst, min(p1.max(), p2.max()) - max(p1.min(), p2.min()))
    return worst
