"""Every ```python block of README.md and of docs/*.md runs as it is printed.

Each block is its own test case, in a fresh namespace and an empty working directory, so a
block that uses a name it does not import or define, or that reads a file it does not write,
fails. The ``jax.distributed`` block runs in a subprocess of its own: distributed
initialization is once per process.
"""

from __future__ import annotations

import re
import socket
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
FENCE = re.compile(r"^(?P<indent>[ \t]*)```(?P<lang>\S*)[ \t]*$")


def python_blocks(text: str, name: str = "README.md") -> list[tuple[int, str]]:
    """(line of the opening fence, dedented code) of every ```python block, in order."""
    blocks, lines, i = [], text.splitlines(), 0
    while i < len(lines):
        opening = FENCE.match(lines[i])
        if not opening:
            i += 1
            continue
        indent, start = opening["indent"], i
        i += 1
        while i < len(lines) and lines[i].strip() != "```":
            i += 1
        if i == len(lines):
            raise AssertionError(f"{name} line {start + 1}: unclosed code fence")
        if opening["lang"] == "python":
            body = [line[len(indent) :] if line.startswith(indent) else line for line in lines[start + 1 : i]]
            blocks.append((start + 1, textwrap.dedent("\n".join(body)) + "\n"))
        i += 1
    return blocks


BLOCKS = [
    (f"{page.relative_to(REPO)}:{line}", code)
    for page in PAGES
    for line, code in python_blocks(page.read_text(encoding="utf-8"), str(page.relative_to(REPO)))
]


def test_readme_and_docs_have_their_python_blocks():
    assert sum(where.startswith("README.md") for where, _ in BLOCKS) >= 1, "README.md has no python block"
    assert len(BLOCKS) >= 8, f"found {len(BLOCKS)} python blocks in README.md and docs/"


def test_every_relative_link_resolves():
    """Links between the pages, and from them to files, point at something that exists."""
    broken = []
    for page in PAGES:
        for target in re.findall(r"\]\(([^)\s#]+)(?:#[^)\s]*)?\)", page.read_text(encoding="utf-8")):
            if not re.match(r"[a-z]+:", target) and not (page.parent / target).exists():
                broken.append(f"{page.relative_to(REPO)} -> {target}")
    assert not broken, broken


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("localhost", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize(("line", "code"), BLOCKS, ids=[where for where, _ in BLOCKS])
def test_readme_block(line, code, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    if "jax.distributed" in code:  # once per process: run it in a fresh one
        code = re.sub(r"localhost:\d+", f"localhost:{_free_port()}", code)
        done = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True, timeout=300)
        assert done.returncode == 0, f"{line}:\n{done.stdout}\n{done.stderr}"
        return
    exec(compile(code, line, "exec"), {"__name__": "readme_" + re.sub(r"\W", "_", line)})
