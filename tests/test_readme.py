"""The README's Python runs as shown, from any folder (not only the checkout's root)."""

from __future__ import annotations

import re
from pathlib import Path

README = Path(__file__).resolve().parent.parent / "README.md"


def test_the_readme_python_runs_anywhere(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(), re.S)
    assert blocks, "the README has no Python example"
    monkeypatch.chdir(tmp_path)
    names: dict = {}
    exec(compile(blocks[0], "README.md", "exec"), names)
    assert names["poses"].shape == (500, 4, 4)
    assert names["d"].shape == (500,) and names["grad"].shape == (500, 6)
    assert names["depth"].shape == (8, 128, 128)
