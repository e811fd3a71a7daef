"""The installed package declares every third-party module it imports, imports its extras lazily
with a message naming the extra, and carries its fixtures (hand, objects, data, model)."""

from __future__ import annotations

import ast
import functools
import importlib.metadata as md
import json
import os
import re
import sys
from pathlib import Path

import pytest

import grasp6d

PACKAGE = Path(grasp6d.__file__).resolve().parent
TESTS = Path(__file__).resolve().parent
#: Modules whose distribution has another name, for extras that are not installed here.
DISTRIBUTION_OF = {
    "PIL": "pillow",
    "fcl": "python-fcl",
    "open3d": "open3d-cpu",
    "mpl_toolkits": "matplotlib",
    "torch.utils.tensorboard": "tensorboard",
}


def normalise(name: str) -> str:
    return re.sub(r"[-_.]+", "-", name).lower()


def declared() -> dict[str, str | None]:
    """Distribution -> the extra that declares it (None: a runtime dependency)."""
    out: dict[str, str | None] = {}
    for req in md.requires("grasp6d") or []:
        m = re.match(r"\s*([A-Za-z0-9][A-Za-z0-9._-]*)", req)
        assert m, req
        extra = re.search(r"""extra\s*==\s*["']([^"']+)["']""", req)
        name = normalise(m.group(1))
        if extra is None or out.get(name, "") is not None:
            out[name] = None if extra is None else extra.group(1)
    return out


def imports(path: Path) -> list[tuple[str, int, ast.AST | None]]:
    """(module, line, enclosing function or None) of every absolute import in a file."""
    tree = ast.parse(path.read_text(), str(path))
    found = []

    def visit(node: ast.AST, func: ast.AST | None) -> None:
        for child in ast.iter_child_nodes(node):
            inner = child if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)) else func
            if isinstance(child, ast.Import):
                found.extend((a.name, child.lineno, func) for a in child.names)
            elif isinstance(child, ast.ImportFrom) and child.level == 0 and child.module:
                found.append((child.module, child.lineno, func))
            visit(child, inner)

    visit(tree, None)
    return found


@functools.cache
def _packages_distributions() -> dict[str, list[str]]:
    return dict(md.packages_distributions())


def distribution(module: str) -> str | None:
    """The distribution that provides `module`, or None for the standard library and grasp6d."""
    top = module.split(".")[0]
    if top in sys.stdlib_module_names or top == "grasp6d" or top == "__future__":
        return None
    for prefix, dist in DISTRIBUTION_OF.items():
        if module == prefix or module.startswith(prefix + "."):
            return dist
    installed = _packages_distributions().get(top)
    return normalise(installed[0] if installed else top)


def third_party(files: list[Path]) -> list[tuple[str, str, str, ast.AST | None]]:
    out = []
    for f in files:
        for module, line, func in imports(f):
            dist = distribution(module)
            if dist is not None:
                out.append((dist, module, f"{f.name}:{line}", func))
    return out


def test_every_import_of_the_package_is_declared():
    deps = declared()
    files = sorted(p for p in PACKAGE.rglob("*.py") if "fixtures" not in p.relative_to(PACKAGE).parts)
    assert len(files) > 10
    found = third_party(files)
    assert {"numpy", "torch", "safetensors"} <= {d for d, *_ in found}
    missing = [
        f"{where}: import {module} (distribution {dist})" for dist, module, where, _ in found if dist not in deps
    ]
    assert not missing, "imports that pyproject.toml does not declare:\n" + "\n".join(missing)


def test_extras_are_imported_lazily_with_a_message_naming_the_extra():
    deps = declared()
    files = sorted(p for p in PACKAGE.rglob("*.py") if "fixtures" not in p.relative_to(PACKAGE).parts)
    optional = [(dist, module, where, func) for dist, module, where, func in third_party(files) if deps.get(dist)]
    assert optional, "the package has extras (ray, open3d): their imports should be found"
    bad = []
    for dist, module, where, func in optional:
        extra = deps[dist]
        if func is None:
            bad.append(f"{where}: {module} (extra {extra}) is imported at module level")
        elif f"grasp6d[{extra}]" not in ast.unparse(func):
            bad.append(f"{where}: the function importing {module} never names 'grasp6d[{extra}]'")
    assert not bad, "\n".join(bad)


def test_the_tests_import_only_what_the_test_extra_declares():
    deps = declared()
    found = third_party(sorted(TESTS.glob("*.py")))
    local = {p.stem for p in TESTS.glob("*.py")}
    bad = [
        f"{where}: import {module} ({dist})"
        for dist, module, where, _ in found
        if module.split(".")[0] not in local and deps.get(dist, "missing") not in (None, "test")
    ]
    assert not bad, "test imports outside the runtime dependencies and the test extra:\n" + "\n".join(bad)


def test_fixtures_ship_inside_the_package():
    """Each shipped hand with its model and card, and the meshes of the demo and the tests."""
    fixtures = PACKAGE / "fixtures"
    for hand in grasp6d.Hand.names():
        for rel in [
            f"hand/{hand}.urdf",
            f"hand/{hand}.hand.json",
            f"model_{hand}/model.safetensors",
            f"model_{hand}/model.md",
        ]:
            assert (fixtures / rel).is_file(), f"{rel} is not in the installed package"
    assert len(list((fixtures / "objects").glob("*.ply"))) >= 5


@pytest.mark.skipif(
    not os.environ.get("GRASP6D_REQUIRE_INSTALLED"), reason="only where CI asks for the installed wheel"
)
def test_the_wheel_holds_no_dataset():
    """Datasets stay out of the wheel (the fixture dataset is read from the checkout by the tests):
    what is installed is the code, the extension, the stubs, the hands (with the vendors' collision
    meshes and licenses), object meshes and models."""
    files = [str(f) for f in md.distribution("grasp6d").files or [] if str(f).startswith("grasp6d/")]
    assert files, "the installed distribution lists no files"
    assert not [f for f in files if "/fixtures/data/" in f or f.endswith((".h5", ".partial"))]
    kinds = {Path(f).suffix for f in files}
    allowed = {
        ".py",
        ".pyi",
        ".so",
        ".typed",
        ".urdf",
        ".json",
        ".ply",
        ".stl",
        ".LICENSE",
        ".safetensors",
        ".md",
        ".png",
    }
    assert kinds <= allowed, kinds


@pytest.mark.skipif(
    not os.environ.get("GRASP6D_REQUIRE_INSTALLED"), reason="only where CI asks for the installed wheel"
)
def test_the_tests_run_against_the_installed_wheel():
    repo = TESTS.parent
    assert not PACKAGE.is_relative_to(repo), f"grasp6d was imported from the source tree ({PACKAGE})"
    dist = md.distribution("grasp6d")
    direct = json.loads(dist.read_text("direct_url.json") or "{}")
    assert not direct.get("dir_info", {}).get("editable"), f"an editable install: {direct}"
    assert (PACKAGE / "_core.pyi").is_file() and (PACKAGE / "py.typed").is_file()
