"""The documentation renders: every code fence is closed and no heading is swallowed by one.

Parsed with markdown-it-py (CommonMark; installed with rich, which renders gac's terminal output). An unclosed
fence turns the rest of a page into code, which is what docs/cli.md once did after "With `--operator all`".
"""

from __future__ import annotations

import pytest
from helpers import ROOT
from markdown_it import MarkdownIt

PAGES = sorted((ROOT / "docs").glob("*.md")) + [ROOT / "README.md", ROOT / "bench" / "README.md"]


@pytest.mark.parametrize("page", PAGES, ids=lambda p: str(p.relative_to(ROOT)))
def test_page_renders_with_closed_fences_and_its_headings(page):
    text = page.read_text()
    lines = text.split("\n")
    tokens = MarkdownIt("commonmark").parse(text)
    headings = {t.map[0] for t in tokens if t.type == "heading_open" and t.map}
    swallowed = [i + 1 for i, line in enumerate(lines) if line.startswith("## ") and i not in headings]
    assert not swallowed, f"{page.name}: lines {swallowed} look like headings but render inside a code block"
    for t in tokens:
        if t.type == "fence" and t.map and t.map[1] >= len(lines) - 1:
            closing = lines[t.map[1] - 1].strip()
            assert closing.startswith(t.markup), f"{page.name}: the fence opened at line {t.map[0] + 1} is not closed"


def test_the_check_sees_an_unclosed_fence(tmp_path):
    """The property can fail: the broken docs/cli.md passage, reproduced."""
    text = '# page\n\n```json\n{"a": 1}\n\n## next section\n\ntext\n'
    tokens = MarkdownIt("commonmark").parse(text)
    headings = {t.map[0] for t in tokens if t.type == "heading_open" and t.map}
    assert 5 not in headings  # "## next section" is inside the code block
