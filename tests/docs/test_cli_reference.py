"""docs/cli.md names every flag of every ``sumoshield`` command, in that command's section."""

from __future__ import annotations

import argparse
import re

import pytest

from sumoshield.cli import build_parser
from tests.conftest import REPO

REFERENCE = REPO / "docs" / "cli.md"


def commands() -> dict[str, argparse.ArgumentParser]:
    """The subcommands' parsers, by name."""
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


def section(command: str) -> str:
    """The text of docs/cli.md under ``### `sumoshield COMMAND ...` ``, to the next heading."""
    text = REFERENCE.read_text(encoding="utf-8")
    match = re.search(rf"^### `sumoshield {command}\b[^\n]*\n(.*?)(?=^#)", text, re.M | re.S)
    assert match is not None, f"docs/cli.md has no section for sumoshield {command}"
    return match.group(1)


@pytest.mark.parametrize("command", sorted(commands()))
def test_every_flag_is_in_its_commands_section(command: str) -> None:
    flags = {
        flag
        for action in commands()[command]._actions
        for flag in action.option_strings
        if flag not in ("-h", "--help")
    }
    text = section(command)
    assert {f for f in flags if not re.search(rf"`{re.escape(f)}[` ]", text)} == set()
