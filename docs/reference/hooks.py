"""Checks of the API reference, run by mkdocs before it builds (mkdocs.yml `hooks`). Each problem
is a warning, which `mkdocs build --strict` turns into a failed build:

- every module of the package is on a reference page (a `::: grasp6d.x.y` line), so that a new
  module cannot go undocumented; the command line and the internals are left out;
- every public module, class, function and method has a docstring (public: its name and those of
  the objects holding it do not start with `_`; names a module imports are not its own). The
  compiled core's stub `grasp6d/_core.pyi` is on a page, but as a private module it is not held
  to this: the Python functions that wrap it carry the documentation.

The package is read from the source by griffe, as mkdocstrings reads it: nothing is imported.
"""

from __future__ import annotations

import logging
import re
from pathlib import Path

import griffe

log = logging.getLogger("mkdocs.hooks.reference")
ROOT = Path(__file__).resolve().parents[2]
PACKAGE = "grasp6d"
#: not in the reference: the command line (its `--help` is its documentation) and the plumbing
NOT_DOCUMENTED = ("grasp6d.cli", "grasp6d._internal", "grasp6d.fixtures")


def _under(path: str, prefixes: tuple[str, ...]) -> bool:
    return any(path == p or path.startswith(p + ".") for p in prefixes)


def package_modules(root: Path = ROOT) -> list[str]:
    """Every module and subpackage of the package's source tree (the stub `_core.pyi` included)."""
    names = []
    for f in sorted((root / PACKAGE).rglob("*.py*")):
        if f.suffix not in (".py", ".pyi") or f.stem == "__main__":
            continue
        parts = f.relative_to(root).with_suffix("").parts
        name = ".".join(parts[:-1] if f.stem == "__init__" else parts)
        if not _under(name, NOT_DOCUMENTED):
            names.append(name)
    return sorted(set(names))


def documented_modules(docs: Path) -> set[str]:
    """The objects named by `::: NAME` lines of the reference pages."""
    found: set[str] = set()
    for page in (docs / "reference").glob("*.md"):
        found |= set(re.findall(r"^::: *([\w.]+)", page.read_text(), re.M))
    return found


def undocumented(obj: griffe.Object) -> list[str]:
    """The public modules, classes, functions and methods under `obj` that have no docstring."""
    missing = []
    for name, member in obj.members.items():
        if member.is_alias or name.startswith("_") or _under(member.path, NOT_DOCUMENTED):
            continue
        if member.is_module or member.is_class or member.is_function:
            if not member.docstring:
                missing.append(f"{member.path} ({member.relative_filepath}:{member.lineno})")
            if not member.is_function:
                missing += undocumented(member)
    return missing


def on_pre_build(config) -> None:
    docs = Path(config["docs_dir"])
    for name in sorted(set(package_modules()) - documented_modules(docs)):
        log.warning(f"module {name} is on no page of {docs.name}/reference/: add a '::: {name}' line")
    package = griffe.load(PACKAGE, search_paths=[str(ROOT)], resolve_aliases=False)
    if not package.docstring:
        log.warning(f"package {PACKAGE} has no docstring")
    for what in undocumented(package):
        log.warning(f"no docstring: {what}")
