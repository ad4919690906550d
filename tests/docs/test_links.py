"""Every relative Markdown link in README.md and docs/*.md points to a file that exists.

A link with an anchor (``docs/cli.md#what-run-prints``) must also name a heading of
that file, spelled as GitHub spells heading anchors. Links inside fenced code blocks
and inline code are not links; links to other sites are not checked (no network).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from tests.conftest import REPO

PAGES = [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]
FENCE = re.compile(r"^ {0,3}(```|~~~)\s*(\S*)")
LINK = re.compile(r"!?\[[^\]]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
CODE_SPAN = re.compile(r"`[^`]*`")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def prose_lines(text: str) -> list[tuple[int, str]]:
    """The lines outside fenced code blocks, numbered from 1.

    As in CommonMark, a fence with an info string (```` ```sh ````) only opens a
    block; inside one it is text, and only a bare fence closes it.
    """
    lines, fenced = [], False
    for number, line in enumerate(text.splitlines(), start=1):
        fence = FENCE.match(line)
        if fence and (not fenced or not fence.group(2)):
            fenced = not fenced
        elif not fenced:
            lines.append((number, line))
    return lines


def fence_errors(text: str) -> list[str]:
    """Blocks left open, and fences with an info string inside a block (a missing close)."""
    errors, opened = [], 0
    for number, line in enumerate(text.splitlines(), start=1):
        fence = FENCE.match(line)
        if fence is None:
            continue
        if not opened:
            opened = number
        elif not fence.group(2):
            opened = 0
        else:
            errors.append(f"line {number}: {line.strip()} inside the block opened on line {opened}")
    if opened:
        errors.append(f"the block opened on line {opened} is never closed")
    return errors


def slug(heading: str) -> str:
    """GitHub's anchor for a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link's text only
    text = re.sub(r"[^\w\- ]", "", text.lower())
    return text.replace(" ", "-")


def anchors(page: Path) -> set[str]:
    """Every heading anchor of ``page`` (a repeated heading gets ``-1``, ``-2``, ...)."""
    seen: dict[str, int] = {}
    found = set()
    for _, line in prose_lines(page.read_text(encoding="utf-8")):
        match = HEADING.match(line)
        if match is None:
            continue
        base = slug(match.group(2))
        count = seen.get(base, 0)
        seen[base] = count + 1
        found.add(base if count == 0 else f"{base}-{count}")
    return found


def broken_links(page: Path) -> list[str]:
    """Each relative link of ``page`` whose file or heading does not exist."""
    broken = []
    for number, line in prose_lines(page.read_text(encoding="utf-8")):
        for target in LINK.findall(CODE_SPAN.sub("", line)):
            if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.I):  # https:, mailto:, ...
                continue
            path, _, anchor = target.partition("#")
            dest = (page.parent / path).resolve() if path else page
            where = f"{page.name}:{number}: {target}"
            if not dest.exists():
                broken.append(f"{where} (no file {dest})")
            elif anchor and (dest.suffix != ".md" or anchor not in anchors(dest)):
                broken.append(f"{where} (no heading #{anchor} in {dest.name})")
    return broken


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(REPO).as_posix())
def test_every_relative_link_resolves(page: Path) -> None:
    assert broken_links(page) == []


@pytest.mark.parametrize("page", PAGES, ids=lambda p: p.relative_to(REPO).as_posix())
def test_every_code_block_is_closed(page: Path) -> None:
    assert fence_errors(page.read_text(encoding="utf-8")) == []


def test_a_block_left_open_is_found() -> None:
    text = "```sh\nuv run x\n\nprose\n\n```sh\nuv run y\n```\n```text\nz\n"
    assert fence_errors(text) == [
        "line 6: ```sh inside the block opened on line 1",
        "the block opened on line 9 is never closed",
    ]


def test_the_readme_links_every_docs_page() -> None:
    """A page no one links to is a page a newcomer never finds."""
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    linked = {t.partition("#")[0] for t in LINK.findall(readme)}
    pages = {f"docs/{p.name}" for p in (REPO / "docs").glob("*.md")}
    assert pages - linked == set()


def test_a_missing_file_and_a_missing_heading_are_found(tmp_path: Path) -> None:
    (tmp_path / "other.md").write_text("# Some title\n\n## What `run` prints\n", encoding="utf-8")
    page = tmp_path / "page.md"
    page.write_text(
        "# Page\n\n"
        "[ok](other.md) [ok](other.md#what-run-prints) [ok](#page) [ok](https://x.org/a.md)\n"
        "`[code](nowhere.md)`\n"
        "```sh\n[fenced](nowhere.md)\n```\n"
        "[gone](nowhere.md) [bad anchor](other.md#nothing) [self](#no-such)\n",
        encoding="utf-8",
    )
    assert broken_links(page) == [
        f"page.md:8: nowhere.md (no file {tmp_path.resolve() / 'nowhere.md'})",
        "page.md:8: other.md#nothing (no heading #nothing in other.md)",
        "page.md:8: #no-such (no heading #no-such in page.md)",
    ]


def test_anchors_are_spelled_as_github_spells_them(tmp_path: Path) -> None:
    page = tmp_path / "p.md"
    page.write_text(
        "# SUMO: sumo-gui, SUMO's outputs, replays\n## From a .sumocfg: the RESCO city networks\n"
        "## Speed\n## Speed\n```toml\n# not a heading\n```\n",
        encoding="utf-8",
    )
    assert anchors(page) == {
        "sumo-sumo-gui-sumos-outputs-replays",
        "from-a-sumocfg-the-resco-city-networks",
        "speed",
        "speed-1",
    }
