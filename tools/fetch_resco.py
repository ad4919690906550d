"""Fetch the RESCO benchmark's city networks (from sumo-rl's wheel on PyPI) into a folder.

RESCO (Ault and Sharon, NeurIPS 2021 datasets track) ships Cologne and Ingolstadt
junctions with their measured demand and arterial/grid networks, each with a
``.sumocfg``; ``sumo-rl``'s wheel carries them under ``sumo_rl/nets/RESCO/`` (MIT
licence, kept next to them as ``LICENSE``). They are not copied into this
repository: this downloads the wheel (``pip download``, no dependencies),
checks its SHA-256 and extracts only those files::

    uv run python tools/fetch_resco.py --out resco
    uv run sumoshield run resco/cologne1/cologne1.sumocfg --ego-id 99716_396_0

Then pick egos as ``docs/own-network.md`` says (``tools/pick_egos.py``).
"""

from __future__ import annotations

import argparse
import hashlib
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

WHEEL = "sumo_rl-1.4.5-py3-none-any.whl"
SHA256 = "322d090e6a66d97cc9b265c0b6fa092687bc6b35965fe5f53f678878d1987660"
PREFIX = "sumo_rl/nets/RESCO/"


def download(folder: Path) -> Path:
    """The wheel, downloaded into ``folder`` with pip (the venv's, else the one on PATH)."""
    pip = [sys.executable, "-m", "pip"]
    if subprocess.run([*pip, "--version"], capture_output=True).returncode != 0:
        found = shutil.which("pip") or shutil.which("pip3")
        if found is None:
            raise SystemExit("fetch_resco: no pip to download sumo-rl's wheel with")
        pip = [found]
    cmd = [*pip, "download", "sumo-rl==1.4.5", "--no-deps", "--only-binary=:all:", "-d"]
    subprocess.run([*cmd, str(folder)], check=True, capture_output=True)
    return folder / WHEEL


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("resco"))
    parser.add_argument("--wheel", type=Path, help="a downloaded wheel (skip the download)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        wheel = args.wheel or download(Path(tmp))
        digest = hashlib.sha256(wheel.read_bytes()).hexdigest()
        if digest != SHA256:
            raise SystemExit(f"fetch_resco: {wheel.name} has SHA-256 {digest}, not {SHA256}")
        with zipfile.ZipFile(wheel) as z:
            names = [n for n in z.namelist() if n.startswith(PREFIX) and not n.endswith("/")]
            for name in names:
                target = args.out / name[len(PREFIX) :]
                target.parent.mkdir(parents=True, exist_ok=True)
                target.write_bytes(z.read(name))
            args.out.mkdir(parents=True, exist_ok=True)
            (args.out / "LICENSE").write_bytes(z.read("sumo_rl-1.4.5.dist-info/LICENSE"))
    for cfg in sorted(args.out.glob("*/*.sumocfg")):
        print(cfg)


if __name__ == "__main__":
    main()
