"""The SUMO-facing subcommands: ``run`` (and later ``view``, ``sweep``)."""

from __future__ import annotations

import argparse
from typing import Any


def cmd_run(args: argparse.Namespace) -> int:
    from sumoshield.cli import main

    return main(["synth", "shields/paper-intersection.toml", "--delay", "2"])


def register(sub: Any) -> None:
    run = sub.add_parser("run", help="a shielded run (for now: a synthesis demo)")
    run.set_defaults(func=cmd_run)
