"""The README's quick start shows what ``sumoshield run`` prints."""

from __future__ import annotations

import re

import pytest

from sumoshield.cli import main
from tests.conftest import REPO


def test_the_quick_start_shows_the_first_run_verbatim(capsys: pytest.CaptureFixture[str]) -> None:
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    block = re.search(r"The run prints [^\n]*:\n\n```text\n(.*?)```", readme, re.DOTALL)
    assert block is not None, "the quick start's output block is gone"
    shown = block.group(1).splitlines()
    assert main(["run"]) == 0
    printed = capsys.readouterr().out.splitlines()
    timing = re.compile(r"  wall \d+\.\d\d s, shield decision \d+ us per step; the comparison ")
    assert timing.match(shown[-1]) and timing.match(printed[-1]), (shown[-1], printed[-1])
    assert printed[:-1] == shown[:-1]  # all but the wall and decision times
