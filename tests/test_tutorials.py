"""The tutorials (docs/tutorials/) run as written: each page's blocks, in order, in a temporary
folder of its own. ```python blocks share one namespace per page; ```bash blocks are `grasp6d`
commands, run in this process through `grasp6d.cli.main` (the same code as the installed command,
without a new interpreter importing torch for each); a block with `title="NAME"` is a file
written under that name; other blocks (```console, ```text) are shown only. A block whose first
line is `# needs: WHAT` runs, with every block after it on its page, only where WHAT is
available; elsewhere the page's test runs what comes before it and then skips, saying why."""

from __future__ import annotations

import re
import shlex
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
from conftest import installed

import grasp6d.cli

TUTORIALS = Path(__file__).resolve().parent.parent / "docs" / "tutorials"
PAGES = sorted(p.name for p in TUTORIALS.glob("*.md") if p.name != "index.md")
RUNNABLE = ("python", "bash")


def _cuda() -> bool:
    import torch

    return torch.cuda.is_available()


#: what a block may need: (is it there?, why not)
NEEDS = {
    "ray": (lambda: installed("ray"), "Ray is not installed (pip install 'grasp6d[ray]')"),
    "cuda": (_cuda, "torch sees no CUDA GPU"),
}


@dataclass
class Block:
    lang: str
    title: str | None
    code: str
    line: int  #: the fence's line in the page (1-based)

    @property
    def needs(self) -> str | None:
        m = re.match(r"#\s*needs:\s*(\S+)", self.code.lstrip())
        return m.group(1) if m else None


def blocks(page: Path) -> list[Block]:
    """The page's fenced blocks (fences at the start of a line), in order."""
    out, lines, i = [], page.read_text().split("\n"), 0
    while i < len(lines):
        m = re.match(r"```(\w+)(.*)$", lines[i])
        if m:
            end = next(j for j in range(i + 1, len(lines)) if lines[j].startswith("```"))
            title = re.search(r'title="([^"]+)"', m.group(2))
            out.append(Block(m.group(1), title.group(1) if title else None, "\n".join(lines[i + 1 : end]), i + 1))
            i = end
        i += 1
    return out


def commands(block: Block) -> list[str]:
    """A bash block's commands: lines joined at a trailing backslash, comments and blanks left out."""
    joined = re.sub(r"\\\n\s*", " ", block.code)
    return [c for c in (line.strip() for line in joined.split("\n")) if c and not c.startswith("#")]


def run(block: Block, page: str, names: dict) -> None:
    where = f"{page}:{block.line}"
    if block.title is not None:
        Path(block.title).write_text(block.code + "\n")
    elif block.lang == "python":
        exec(compile(block.code, where, "exec"), names)
    elif block.lang == "bash":
        for command in commands(block):
            argv = shlex.split(command, comments=True)
            assert argv[0] == "grasp6d", f"{where}: a bash block of a tutorial holds grasp6d commands, got {command!r}"
            assert grasp6d.cli.main(argv[1:]) == 0, f"{where}: {command} failed"
            _end_of_process()


def _end_of_process() -> None:
    """What the end of a command's process would stop: a Ray instance it started."""
    ray = sys.modules.get("ray")
    if ray is not None and installed("ray") and ray.is_initialized():
        ray.shutdown()


def test_there_are_tutorials_and_each_checks_what_it_made():
    assert {"plan_your_object.md", "your_hand.md", "dataset_and_model.md", "ray.md", "gpu.md"} <= set(PAGES)
    for name in PAGES:
        code = [b for b in blocks(TUTORIALS / name) if b.lang in RUNNABLE and b.title is None]
        assert code, f"{name} has nothing to run"
        assert "assert " in [b for b in code if b.lang == "python"][-1].code, (
            f"{name}: its last Python block checks nothing"
        )
        for b in code:
            assert b.needs in (None, *NEEDS), f"{name}:{b.line}: unknown need {b.needs!r} (known: {sorted(NEEDS)})"


@pytest.mark.parametrize("page", PAGES)
def test_the_tutorial_runs_as_written(page, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MPLBACKEND", "Agg")
    names: dict = {"__name__": "__tutorial__"}
    try:
        for block in blocks(TUTORIALS / page):
            if block.lang not in RUNNABLE and block.title is None:
                continue
            if block.needs is not None:
                available, why = NEEDS[block.needs]
                if not available():
                    pytest.skip(f"{page} from line {block.line} on needs {block.needs}: {why}")
            run(block, page, names)
    finally:
        _end_of_process()
