"""The repository speaks for itself: no tracked file refers to design notes that only its
developers had, or names a path of a developer's machine.

Text files are read line by line; binary files (a NUL byte in their first 8 kB) are skipped, except
the artefacts that carry text inside: HDF5 attributes (and string datasets) are read with h5py,
safetensors metadata with safetensors. The tracked files come from `git ls-files` in the checkout
that holds this test file; elsewhere (the tests run against an installed wheel from a copy without
git) the tests skip, saying why."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: Tracked files not checked: Cargo.lock lists third-party packages, whatever their names.
EXCEPT = {"Cargo.lock"}
#: What no tracked file may contain: the design notes (their folder, their names) and the absolute
#: paths of a developer's machine. (Spelled so that this file does not match itself.)
FORBIDDEN = re.compile(
    r"\.\./shared"
    r"|DESIGN\.md|HAND\.md"
    r"|/roo[t]/|/wor[k]/|/User[s]/|[A-Za-z]:\\+User[s]"
    r"|/hom[e]/[^/\s\"']+/|/tm[p]/[^/\s\"']+/"
)
HDF5_SUFFIXES = (".h5", ".hdf5")


def tracked_files() -> list[str]:
    """The repository's tracked files (relative paths), or a skip saying why there are none."""
    git = shutil.which("git")
    if git is None:
        pytest.skip("git is not installed: cannot list the tracked files")
    try:
        top = subprocess.run(
            [git, "rev-parse", "--show-toplevel"], check=False, cwd=ROOT, capture_output=True, text=True, timeout=60
        )
    except OSError as e:
        pytest.skip(f"git could not run in {ROOT}: {e}")
    if top.returncode != 0 or Path(top.stdout.strip()).resolve() != ROOT:
        pytest.skip(f"{ROOT} (the folder above this test file) is not a git checkout of grasp6d")
    out = subprocess.run([git, "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True, timeout=60).stdout
    return [name for name in out.decode().split("\0") if name and name not in EXCEPT]


def regular_files(names: list[str]) -> list[tuple[str, Path]]:
    """(name, path) of the tracked files present as regular files (not links, not deleted)."""
    return [(n, ROOT / n) for n in names if (ROOT / n).is_file() and not (ROOT / n).is_symlink()]


def findings(text: str) -> list[str]:
    """Each forbidden match in `text`, with the rest of its path (up to a space or a quote)."""
    return [m.group(0) + re.match(r"[^\s\"',;)\]]*", text[m.end() :]).group(0) for m in FORBIDDEN.finditer(text)]


def test_the_pattern_catches_what_it_should():
    for bad in (
        "see ../sha" + "red/HAN" + "D.md",
        "DESIG" + "N.md",
        '"model": "/roo' + 't/g6d/run2/model.safetensors"',
        "/wor" + "k/main/grasp6d/fixtures/objects/bottle.ply",
        "/hom" + "e/alice/data",
        "/tm" + "p/pytest-of-bob/x",
        "/User" + "s/carol/g6d",
        "C:\\\\User" + "s\\\\dave",
        "C:\\User" + "s\\dave",
    ):
        assert findings(bad), bad
    for good in (
        "docs/robotiq_3f.md",
        "fixtures:objects/bottle.ply",
        "~/.venvs/grasp6d",
        "/target/",
        "run2/model.safetensors",
    ):
        assert not findings(good), good


def test_no_tracked_text_file_names_the_design_notes_or_a_machines_paths():
    found = []
    checked = 0
    for name, path in regular_files(tracked_files()):
        data = path.read_bytes()
        if b"\0" in data[:8192] or name.endswith((*HDF5_SUFFIXES, ".safetensors")):
            continue  # binary: see the next test for those that carry text
        checked += 1
        for i, line in enumerate(data.decode("utf-8", errors="replace").splitlines(), 1):
            found += [f"{name}:{i}: {hit!r}" for hit in findings(line)]
    assert checked > 50, f"only {checked} text files checked"
    assert not found, "tracked files name the design notes or a machine's paths:\n" + "\n".join(found)


def test_no_dataset_or_model_file_names_the_design_notes_or_a_machines_paths():
    import h5py
    from safetensors import safe_open

    found = []
    checked = 0
    for name, path in regular_files(tracked_files()):
        if name.endswith(HDF5_SUFFIXES):
            checked += 1
            with h5py.File(path, "r") as f:
                for key, obj in _h5_objects(f):
                    for attr, value in obj.attrs.items():
                        found += [f"{name}[{key} attribute {attr}]: {hit!r}" for hit in findings(_text(value))]
                    if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "SOU":
                        found += [f"{name}[{key}]: {hit!r}" for hit in findings(_text(obj[()]))]
        elif name.endswith(".safetensors"):
            checked += 1
            with safe_open(str(path), framework="np") as f:
                for key, value in (f.metadata() or {}).items():
                    found += [f"{name}[metadata {key}]: {hit!r}" for hit in findings(value)]
    assert checked > 0, "no HDF5 or safetensors file among the tracked files"
    assert not found, "dataset or model files name the design notes or a machine's paths:\n" + "\n".join(found)


def _h5_objects(f) -> list:
    """(name, object) of an HDF5 file's root and of every group and dataset in it."""
    items = [("/", f)]
    f.visititems(lambda key, obj: items.append((key, obj)))
    return items


def _text(value) -> str:
    """An attribute or dataset value as text (strings, bytes, arrays of them, numbers)."""
    import numpy as np

    if isinstance(value, bytes):
        return value.decode("utf-8", errors="replace")
    if isinstance(value, np.ndarray):
        return "\n".join(_text(v) for v in value.ravel().tolist())
    return str(value)
