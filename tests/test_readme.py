"""The Python code the README and docs/API.md show runs as written (in a scratch folder)."""

from __future__ import annotations

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]


def python_blocks(path: pathlib.Path) -> list[str]:
    return re.findall(r"```python\n(.*?)```", path.read_text(), flags=re.S)


@pytest.mark.parametrize("doc", ["README.md", "docs/API.md"])
def test_the_python_sections_run(doc, tmp_path, monkeypatch):
    import matplotlib

    matplotlib.use("Agg")
    blocks = python_blocks(ROOT / doc)
    assert blocks, f"{doc} has no python section"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for code in blocks:  # the blocks of one page build on each other, as a reader runs them
        exec(compile(code, doc, "exec"), namespace)
