"""docs/architecture.md's layout tables name every module of the tree, and nothing that is not there.

Each table sits under a heading that names its root (`### `rust/core/src/``, ..., `### Top level`
for the checkout's root); a row names its paths, relative to that root, in backticks in its first
cell. The modules: every `.rs` under rust/core/src and rust/py/src, every `.py` of the package
(not its fixtures) and of benchmarks/, and every script in scripts/."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DOC = ROOT / "docs" / "architecture.md"
#: each table's root, and the module files it must list (glob patterns under that root)
MODULES = {
    "rust/core/src": ["**/*.rs"],
    "rust/py/src": ["**/*.rs"],
    "grasp6d": ["**/*.py"],
    "benchmarks": ["*.py"],
    "scripts": ["*"],
}
TOP = "."  # the table under "### Top level"


def tables() -> dict[str, list[tuple[int, list[str]]]]:
    """{root: [(line number, the backticked paths of a row's first cell), ..]} of every table
    under a `###` heading that names a root."""
    found: dict[str, list[tuple[int, list[str]]]] = {}
    root = None
    for i, line in enumerate(DOC.read_text().splitlines(), 1):
        if line.startswith("#"):
            m = re.fullmatch(r"###\s+`([^`]+)/`\s*", line)
            root = m.group(1) if m else TOP if line.strip() == "### Top level" else None
            continue
        if root is None or not line.startswith("|"):
            continue
        first = line.split("|")[1]
        if set(first.strip()) <= set("-: "):
            continue  # the separator row
        paths = re.findall(r"`([^`]+)`", first)
        if paths:  # the header row names no path
            found.setdefault(root, []).append((i, paths))
    return found


def module_files(root: str) -> set[str]:
    base = ROOT / root
    files = {p for pattern in MODULES[root] for p in base.glob(pattern) if p.is_file()}
    rel = {p.relative_to(base).as_posix() for p in files}
    return {r for r in rel if not r.startswith("fixtures/") and "__pycache__" not in r}


def test_the_doc_has_a_table_for_every_root():
    found = tables()
    missing = [r for r in [TOP, *MODULES] if r not in found]
    assert not missing, f"docs/architecture.md has no layout table under a heading for: {missing}"


def test_every_module_is_in_its_table():
    found = tables()
    problems = []
    for root in MODULES:
        listed = {p.rstrip("/") for _, paths in found.get(root, []) for p in paths}
        assert module_files(root), f"no module files under {root}: the test looks in the wrong place"
        for rel in sorted(module_files(root) - listed):
            problems.append(
                f"{root}/{rel} is in no row of docs/architecture.md: add a row "
                f"'| `{rel}` | what it does |' to the table under the heading '### `{root}/`'"
            )
    assert not problems, "\n".join(problems)


def test_every_path_in_the_tables_exists():
    problems = []
    for root, rows in tables().items():
        for line, paths in rows:
            for p in paths:
                if not (ROOT / root / p).exists():
                    where = "the checkout's root" if root == TOP else f"{root}/"
                    problems.append(
                        f"docs/architecture.md:{line}: `{p}` does not exist under {where}: fix the row or remove it"
                    )
    assert not problems, "\n".join(problems)
