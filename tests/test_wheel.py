"""The wheel carries what a run needs: built, installed into a fresh virtual
environment outside the checkout, and run from there (no eclipse-sumo, no checkout)."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from tests.conftest import REPO

UV = os.environ.get("UV") or shutil.which("uv")
pytestmark = pytest.mark.skipif(UV is None, reason="needs uv to build and install the wheel")


def _uv(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    assert UV is not None
    return subprocess.run([UV, *args], cwd=cwd, capture_output=True, text=True, check=True)


@pytest.fixture(scope="module")
def wheel(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("dist")
    _uv("build", "--wheel", "--out-dir", str(out), cwd=REPO)
    (built,) = out.glob("sumoshield-*.whl")
    return built


def test_wheel_holds_the_bundled_files(wheel: Path) -> None:
    names = set(zipfile.ZipFile(wheel).namelist())
    for name in (
        "sumoshield/data/networks/intersection/intersection.net.xml",
        "sumoshield/data/networks/crosswalk/crosswalk.net.xml",
        "sumoshield/data/networks/junction/junction.net.xml",
        "sumoshield/data/scenarios/junction.toml",
        "sumoshield/data/scenarios/intersection-following.toml",
        "sumoshield/data/scenarios/intersection.toml",
        "sumoshield/data/scenarios/sweep-smoke.toml",
        "sumoshield/data/shields/sumo-crosswalk.toml",
        "sumoshield/data/shields/layouts/park2.txt",
    ):
        assert name in names, name
    # Every file of the checkout's top-level folders, mapped into the package, and
    # nothing of them at the wheel's top level.
    for folder in ("networks", "scenarios", "shields"):
        files = {
            p.relative_to(REPO).as_posix()
            for p in (REPO / folder).rglob("*")
            if p.is_file() and "__pycache__" not in p.parts
        }
        assert files
        assert {n for n in names if n.startswith(f"sumoshield/data/{folder}/")} == {
            f"sumoshield/data/{f}" for f in files
        }
    assert not any(
        n.startswith(("tests/", "tools/", "networks/", "scenarios/", "shields/")) for n in names
    )


def test_installed_wheel_runs_a_shielded_scenario(wheel: Path, tmp_path: Path) -> None:
    # The locked versions, so that the run is the one CI measures.
    requirements = tmp_path / "requirements.txt"
    _uv(
        "export", "--frozen", "--no-dev", "--no-emit-project", "--no-hashes",
        "--output-file", str(requirements), cwd=REPO,
    )  # fmt: skip
    venv = tmp_path / "venv"
    _uv("venv", "--python", sys.executable, str(venv), cwd=tmp_path)
    python = venv / "bin" / "python"
    _uv(
        "pip", "install", "--python", str(python), "-r", str(requirements), str(wheel), cwd=tmp_path
    )
    work = tmp_path / "elsewhere"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    env["SUMOSHIELD_CACHE"] = str(tmp_path / "cache")
    # Not the checkout's environment, whose eclipse-sumo puts sumo on PATH.
    env["PATH"] = os.pathsep.join(
        p for p in env.get("PATH", "").split(os.pathsep) if not Path(p, "sumo").exists()
    )
    where = subprocess.run(
        [str(python), "-c", "import sumoshield, sumoshield.data as d; print(d.DATA_DIR)"],
        cwd=work, env=env, capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert Path(where.stdout.strip()).is_relative_to(venv)
    done = subprocess.run(
        [str(venv / "bin" / "sumoshield"), "run", "crosswalk", "--delay", "1", "--seed", "3",
         "--json"],
        cwd=work, env=env, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)
    assert result["shielded"] and result["collisions"] == 0 and result["steps"] > 0
    assert not (venv / "bin" / "sumo-gui").exists()  # eclipse-sumo is an extra
    traci = subprocess.run(
        [str(venv / "bin" / "sumoshield"), "run", "crosswalk", "--backend", "traci"],
        cwd=work, env=env, capture_output=True, text=True, check=False,
    )  # fmt: skip
    assert traci.returncode == 2
    assert "install the 'sumo' extra" in traci.stderr and len(traci.stderr.splitlines()) == 1
