"""A sweep killed with SIGKILL leaves no process behind (issue 22)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from sumoshield.sweep.store import ResultStore
from tests.conftest import REPO
from tests.sweep.conftest import SMOKE

psutil = pytest.importorskip("psutil")


def _alive(pids: list[int]) -> list[int]:
    """The pids that still run (a zombie waiting for init to reap it has ended)."""
    out = []
    for pid in pids:
        try:
            if psutil.Process(pid).status() != psutil.STATUS_ZOMBIE:
                out.append(pid)
        except psutil.NoSuchProcess:
            pass
    return out


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads the process tree")
def test_a_sigkilled_sweep_leaves_no_worker(tmp_path: Path, shield_cache: Path) -> None:
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "sumoshield.cli", "sweep", str(SMOKE), "--workers", "2",
           "--out", str(out), "--no-progress"]  # fmt: skip
    env = {**os.environ, "SUMOSHIELD_CACHE": str(shield_cache)}
    proc = subprocess.Popen(
        cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=REPO
    )
    store = ResultStore(out)
    children: list[int] = []
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline and proc.poll() is None:
            children = [c.pid for c in psutil.Process(proc.pid).children(recursive=True)]
            if len(children) >= 2 and store.runs_dir.is_dir():
                break  # the pool runs (its workers, rerun's resource tracker)
            time.sleep(0.05)
        assert proc.poll() is None, "the sweep ended before it could be killed"
        assert children
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 10
        while _alive(children) and time.monotonic() < deadline:
            time.sleep(0.1)
        left = _alive(children)
        assert not left, [psutil.Process(p).cmdline() for p in left]
    finally:
        for pid in _alive(children):
            os.kill(pid, signal.SIGKILL)  # only what this test started


def test_the_watch_thread_ends_an_orphan(tmp_path: Path) -> None:
    """The portable watch alone (no death signal): a grandchild whose parent exits ends."""
    flag = tmp_path / "pid"
    orphan = tmp_path / "orphan.py"
    orphan.write_text(
        "import os, sys, time\n"
        "from sumoshield.sweep.lifeline import watch_parent\n"
        "watch_parent(os.getppid(), 0.05)\n"
        "open(sys.argv[1], 'w').write(str(os.getpid()))\n"
        "time.sleep(60)\n"
    )
    code = (
        "import os, subprocess, sys, time\n"
        f"subprocess.Popen([sys.executable, {str(orphan)!r}, {str(flag)!r}])\n"
        f"while not os.path.exists({str(flag)!r}) or not open({str(flag)!r}).read():\n"
        "    time.sleep(0.02)\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60, cwd=REPO)
    pid = int(flag.read_text())
    deadline = time.monotonic() + 5
    while _alive([pid]) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not _alive([pid])


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="prctl is Linux's")
def test_death_signal_is_set_on_linux() -> None:
    # In a child: the request would otherwise tie this test process to its parent.
    code = (
        "import ctypes, signal; from sumoshield.sweep.lifeline import set_death_signal\n"
        "assert set_death_signal()\n"
        "got = ctypes.c_int(); libc = ctypes.CDLL('libc.so.6')\n"
        "assert libc.prctl(2, ctypes.byref(got), 0, 0, 0) == 0\n"  # PR_GET_PDEATHSIG
        "print(got.value == signal.SIGKILL)\n"
    )
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout == "True\n"
