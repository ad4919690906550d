"""The size of the wheel and of a fresh environment with and without the extras.

Builds the wheel, then installs it with the locked versions (``uv export``) into a
new virtual environment per extra set, and prints the sizes and install times::

    uv run python tools/measure_install.py
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
EXTRA_SETS: tuple[tuple[str, ...], ...] = ((), ("sumo",), ("dask",), ("sumo", "dask"))


def uv(*args: str) -> None:
    exe = os.environ.get("UV") or shutil.which("uv")
    if exe is None:
        raise SystemExit("uv not found")
    subprocess.run([exe, *args], cwd=REPO, check=True, capture_output=True, text=True)


def size_mb(path: Path) -> float:
    total = 0
    for root, _dirs, names in os.walk(path):
        for name in names:
            file = Path(root) / name
            if not file.is_symlink():
                total += file.stat().st_size
    return total / 1e6


def main(argv: list[str] | None = None) -> int:
    argparse.ArgumentParser(description=__doc__.splitlines()[0]).parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp_name:
        tmp = Path(tmp_name)
        uv("build", "--wheel", "--out-dir", str(tmp / "dist"))
        (wheel,) = (tmp / "dist").glob("sumoshield-*.whl")
        print(f"wheel {wheel.name}: {wheel.stat().st_size / 1e3:,.0f} kB")
        print(f"{'extras':<14} {'environment':>12} {'install':>9}")
        for extras in EXTRA_SETS:
            label = "+".join(extras) or "none"
            req = tmp / f"req-{label}.txt"
            extra_args = [a for e in extras for a in ("--extra", e)]
            uv(
                "export", "--frozen", "--no-dev", "--no-emit-project", "--no-hashes",
                *extra_args, "--output-file", str(req),
            )  # fmt: skip
            venv = tmp / f"venv-{label}"
            uv("venv", "--python", sys.executable, str(venv))
            start = time.perf_counter()
            uv("pip", "install", "--python", str(venv / "bin" / "python"), "-r", str(req),
               str(wheel))  # fmt: skip
            seconds = time.perf_counter() - start
            print(f"{label:<14} {size_mb(venv):>9,.0f} MB {seconds:>7.1f} s")
    print("(install times are with uv's cache warm: links, not downloads)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
