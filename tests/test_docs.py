"""Every relative link in the user-facing markdown resolves to an existing file (anchors ignored).

Checked: README.md, CHANGELOG.md, models/README.md and docs/**/*.md. Links inside code (fenced
blocks and `inline code`) are not links; absolute URLs (http:, https:, mailto:) are not checked.
"""

from __future__ import annotations

import pathlib
import re

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[1]
FILES = sorted({ROOT / "README.md", ROOT / "CHANGELOG.md", ROOT / "models" / "README.md",
                *(ROOT / "docs").rglob("*.md")})

FENCE = re.compile(r"^(```|~~~).*?^\1", re.S | re.M)
INLINE_CODE = re.compile(r"`[^`\n]*`")
# [text](target) and ![alt](target); the target ends at whitespace or the closing parenthesis
INLINE_LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
REFERENCE_DEF = re.compile(r"^\s{0,3}\[[^\]]+\]:\s*<?(\S+?)>?(?:\s+.*)?$", re.M)
EXTERNAL = re.compile(r"^[a-zA-Z][a-zA-Z0-9+.-]*:")  # http:, https:, mailto:, ...


def links(text: str) -> list[str]:
    text = INLINE_CODE.sub("", FENCE.sub("", text))
    return INLINE_LINK.findall(text) + REFERENCE_DEF.findall(text)


def broken(path: pathlib.Path) -> list[str]:
    out = []
    for target in links(path.read_text(encoding="utf-8")):
        if EXTERNAL.match(target) or target.startswith("#"):
            continue
        rel = target.split("#", 1)[0].split("?", 1)[0]
        if not rel:
            continue
        if not (path.parent / rel).exists():
            out.append(target)
    return out


def test_the_checked_files_exist():
    assert (ROOT / "README.md").is_file() and (ROOT / "CHANGELOG.md").is_file()
    assert len(FILES) > 5


@pytest.mark.parametrize("path", FILES, ids=lambda p: str(p.relative_to(ROOT)))
def test_relative_links_resolve(path: pathlib.Path):
    assert broken(path) == [], f"{path.relative_to(ROOT)}: broken relative links"


def test_the_checker_finds_a_broken_link(tmp_path: pathlib.Path):
    page = tmp_path / "page.md"
    (tmp_path / "there.md").write_text("x")
    page.write_text("[ok](there.md#a) [gone](missing.md) `[code](nope.md)`\n\n```\n[fenced](nope2.md)\n```\n"
                    "[web](https://example.org/x.md) [anchor](#here)\n\n[ref]: also_missing.md\n")
    assert broken(page) == ["missing.md", "also_missing.md"]
