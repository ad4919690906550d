"""Rebuild the bundled SUMO networks from their plain-XML sources.

Usage::

    uv run python tools/build_networks.py           # rewrite networks/*/*.net.xml
    uv run python tools/build_networks.py --check   # build into a temp dir, compare

Uses the netconvert of the installed ``eclipse-sumo`` package. The output is made
deterministic by running from the repository root with relative paths and by
dropping netconvert's leading "generated on <date>" comment.
"""

from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

from sumoshield.data import NETWORKS_DIR
from sumoshield.sim.files import NETWORK_NAMES, network_path, network_sources

NETCONVERT_OPTIONS: tuple[str, ...] = (
    "--no-turnarounds",
    "true",
    "--offset.disable-normalization",
    "true",
    "--no-warnings",
    "true",
)
"""Options shared by every bundled network (keep the source coordinates as is)."""

_HEADER = re.compile(r"<!-- generated on .*?-->\s*", re.DOTALL)


def netconvert_binary() -> str:
    """Return the netconvert executable next to the running interpreter, or on PATH."""
    local = Path(sys.executable).parent / "netconvert"
    if local.exists():
        return str(local)
    found = shutil.which("netconvert")
    if found is None:
        raise SystemExit("netconvert not found (install eclipse-sumo)")
    return found


def build(name: str, out: Path) -> None:
    """Build network ``name`` into ``out`` with the header comment stripped."""
    cmd = [netconvert_binary()]
    for option, path in network_sources(name).items():
        cmd += [f"--{option}", str(path.relative_to(NETWORKS_DIR))]
    cmd += [*NETCONVERT_OPTIONS, "--output-file", str(out)]
    subprocess.run(cmd, cwd=NETWORKS_DIR, check=True, capture_output=True, text=True)
    text = out.read_text(encoding="utf-8")
    out.write_text(_HEADER.sub("", text, count=1), encoding="utf-8")


def main(argv: list[str] | None = None) -> int:
    """Rebuild (or with ``--check`` verify) every bundled network."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="compare, do not write")
    args = parser.parse_args(argv)
    stale = []
    with tempfile.TemporaryDirectory() as tmp:
        for name in NETWORK_NAMES:
            target = network_path(name)
            built = Path(tmp) / target.name
            build(name, built)
            if args.check:
                same = target.exists() and target.read_bytes() == built.read_bytes()
                print(f"{name}: {'up to date' if same else 'STALE'} ({target})")
                if not same:
                    stale.append(name)
            else:
                shutil.copyfile(built, target)
                print(f"{name}: wrote {target}")
    return 1 if stale else 0


if __name__ == "__main__":
    raise SystemExit(main())
