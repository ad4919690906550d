"""How a run talks to SUMO: libsumo in-process, or a SUMO binary through TraCI.

libsumo and the TraCI client have the same domain API (``vehicle``, ``person``,
``simulation``, ``gui``, the ``constants`` and the subscriptions), so one
:class:`~sumoshield.sim.session.SumoSession` drives either through a
:class:`SumoConnection`:

* :attr:`Backend.LIBSUMO` (the default): SUMO inside this process, headless and
  fastest; one simulation per process.
* :attr:`Backend.TRACI`: the ``sumo`` binary as a subprocess, over a TraCI
  socket; headless, same results as libsumo for the same seed (tested).
* :attr:`Backend.GUI`: ``sumo-gui`` over TraCI, to watch a run: the view frames
  the ego and its conflict zones, the ego's colour shows the shield's verdict each
  decision step (:data:`VERDICT_COLOURS`), and :mod:`sumoshield.sim.overlay` draws
  the legend, the delayed observations and what the shield believes of them. It
  needs a display.

The binaries are the ones eclipse-sumo installs (:func:`sumo_binary`), else the
first on ``PATH``.
"""

from __future__ import annotations

import enum
import os
import shutil
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import IO, Any, Final

from sumoshield.errors import SimulationError

GUI_VIEW: Final = "View #0"
"""sumo-gui's first (and only) view."""

DEFAULT_GUI_DELAY_MS: Final = 1000.0
"""sumo-gui's ``--delay`` by default: real time. SUMO scales it by the step length
(it is milliseconds per simulated second, measured: 50 steps of 0.1 s took 5.5 s
at 1000, 1.1 s at 100)."""


class Backend(enum.Enum):
    """Which SUMO a run drives."""

    LIBSUMO = "libsumo"
    """SUMO in this process (headless; the default, fastest)."""
    TRACI = "traci"
    """The ``sumo`` binary through TraCI (headless)."""
    GUI = "gui"
    """``sumo-gui`` through TraCI (needs a display)."""


class EgoVerdict(enum.Enum):
    """The shield's verdict at a decision step, as the GUI shows it."""

    KEPT = "kept"
    """The controller's proposed action is allowed and applied."""
    INTERVENED = "intervened"
    """The shield replaced the proposed action by an allowed one."""
    FAIL_SAFE = "fail-safe"
    """Nothing is allowed (an empty set, or nothing known): the fail-safe action."""
    UNSHIELDED = "unshielded"
    """No shield: the reckless agent's action as proposed."""


VERDICT_COLOURS: Final[dict[EgoVerdict, tuple[int, int, int, int]]] = {
    EgoVerdict.KEPT: (0, 200, 0, 255),  # green
    EgoVerdict.INTERVENED: (255, 140, 0, 255),  # orange
    EgoVerdict.FAIL_SAFE: (230, 0, 0, 255),  # red
    EgoVerdict.UNSHIELDED: (200, 0, 200, 255),  # magenta
}
"""The ego's colour in sumo-gui by verdict (RGBA)."""

OTHERS_COLOUR: Final = (150, 170, 200, 255)
"""The tracked other vehicles' colour in sumo-gui (pale blue: apart from the
verdict colours and from SUMO's default yellow)."""


@dataclass(frozen=True, slots=True)
class SumoLaunch:
    """How a run starts SUMO (part of a picklable run config).

    Attributes:
        backend: libsumo, the ``sumo`` binary through TraCI, or ``sumo-gui``.
        gui_delay_ms: sumo-gui's ``--delay``, ms of wall time per simulated second
            (1000: real time; 0: as fast as it goes; GUI only).
        options: SUMO options passed through (checked:
            :func:`~sumoshield.sim.sumo_args.check_pass_through`).
        keep_files: Folder to write the run's ``run.sumocfg`` and routes to (for a
            replay), or None.
    """

    backend: Backend = Backend.LIBSUMO
    gui_delay_ms: float = DEFAULT_GUI_DELAY_MS
    options: tuple[str, ...] = ()
    keep_files: Path | None = None


DEFAULT_LAUNCH: Final = SumoLaunch()
"""libsumo, nothing passed through, nothing kept."""


@dataclass(slots=True)
class SumoConnection:
    """An open SUMO simulation.

    Attributes:
        api: The libsumo module or a ``traci.Connection``: the same domain API
            (``api.vehicle``, ``api.simulation``, ``api.simulationStep()``, ...).
        constants: The TraCI constants (``VAR_POSITION``, ...) of that API.
        backend: Which SUMO it is.
        process: The SUMO subprocess (TraCI only).
        stderr: Where it writes its errors.
        errors: What the API raises when SUMO has gone (closed window, crash).
    """

    api: Any
    constants: ModuleType
    backend: Backend
    process: subprocess.Popen[bytes] | None = None
    stderr: IO[bytes] | None = None
    errors: tuple[type[Exception], ...] = ()

    @property
    def has_gui(self) -> bool:
        """The simulation is shown in sumo-gui."""
        return self.backend is Backend.GUI

    def close(self) -> None:
        """End the simulation (and, through TraCI, wait for SUMO to exit)."""
        try:
            self.api.close()
        except self.errors:  # SUMO already gone (its window was closed): reap it
            if self.process is not None:
                self.process.kill()
                self.process.wait()
        finally:
            if self.stderr is not None:
                self.stderr.close()

    def sumo_error(self) -> str:
        """SUMO's first ``Error:`` message so far (TraCI only; empty if none)."""
        return "" if self.stderr is None else _first_error(self.stderr, errors_only=True)


@contextmanager
def stdout_silenced() -> Iterator[None]:
    """Redirect fd 1 to /dev/null (catches C-level prints as well)."""
    with open(os.devnull, "wb") as devnull, fd_redirected(1, devnull):
        yield


@contextmanager
def fd_redirected(fd: int, target: IO[bytes]) -> Iterator[None]:
    """Redirect a file descriptor (1: stdout, 2: stderr) to ``target``, C level included."""
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved = os.dup(fd)
    try:
        os.dup2(target.fileno(), fd)
        yield
    finally:
        for stream in (sys.stdout, sys.stderr):
            stream.flush()
        os.dup2(saved, fd)
        os.close(saved)


def import_libsumo() -> ModuleType:
    """Import libsumo with its import-time stdout noise discarded."""
    if "libsumo" in sys.modules:
        loaded: ModuleType = sys.modules["libsumo"]
        return loaded
    with stdout_silenced():
        import libsumo
    module: ModuleType = libsumo
    return module


def sumo_binary(name: str) -> Path:
    """The path of a SUMO binary (``sumo``, ``sumo-gui``).

    The one eclipse-sumo installs (``sumo.SUMO_HOME/bin``: the real binary, not
    the Python launcher it puts next to the interpreter, so that the process the
    harness starts, waits for and stops is SUMO itself); else the one on ``PATH``.

    Raises:
        SimulationError: If there is none.
    """
    try:
        import sumo  # eclipse-sumo

        home: str | None = getattr(sumo, "SUMO_HOME", None)
    except ImportError:
        home = None
    if home is not None and (Path(home) / "bin" / name).is_file():
        return Path(home) / "bin" / name
    found = shutil.which(name)
    if found is None:
        raise SimulationError(
            f"The SUMO binary {name!r} is neither in eclipse-sumo nor on PATH; install "
            "the 'sumo' extra (pip install 'sumoshield[sumo]', uv sync --extra sumo) or SUMO."
        )
    return Path(found)


def backend_binary(backend: Backend) -> Path | None:
    """The SUMO binary a backend starts (None for libsumo, which runs in-process).

    The run calls it before any synthesis, so that a missing binary is one line
    at once, not after the shield is built.

    Raises:
        SimulationError: If the binary is missing (see :func:`sumo_binary`).
    """
    if backend is Backend.LIBSUMO:
        return None
    return sumo_binary("sumo-gui" if backend is Backend.GUI else "sumo")


def open_connection(
    backend: Backend, options: list[str], gui_delay_ms: float = DEFAULT_GUI_DELAY_MS
) -> SumoConnection:
    """Start SUMO with ``options`` (a command line without the binary).

    Args:
        backend: Which SUMO.
        options: SUMO's options.
        gui_delay_ms: sumo-gui's ``--delay`` (ms per simulated second).

    Raises:
        SimulationError: If SUMO does not start (the message says why, in one line).
    """
    if backend is Backend.LIBSUMO:
        ls = import_libsumo()
        with tempfile.TemporaryFile() as errors:
            try:
                with stdout_silenced(), fd_redirected(2, errors):
                    ls.start(["sumo", *options])
            except Exception as err:  # libsumo raises its own TraCIException
                raise SimulationError(
                    f"SUMO failed to start: {_first_error(errors) or err}"
                ) from None
        return SumoConnection(ls, ls.constants, backend)
    binary = backend_binary(backend)
    assert binary is not None
    if backend is Backend.GUI:
        # --start: run at once; --quit-on-end: close the window when the run ends
        # (TraCI's close waits for the process, so a window left open would hold
        # the run's result back until it is closed by hand).
        extra = ["--start", "--quit-on-end", "--delay", repr(float(gui_delay_ms))]
    else:
        extra = []
    return _start_traci([str(binary), *options, *extra], backend)


def _start_traci(cmd: list[str], backend: Backend) -> SumoConnection:
    """Start a SUMO binary as a TraCI server and connect to it.

    The connection is not registered in traci's module-level pool (no
    ``traci.start``): each session owns its own. Nothing is printed: SUMO's
    stdout goes to /dev/null, its stderr to a temporary file whose first error
    becomes the message of a :class:`SimulationError`.
    """
    import traci
    from sumolib.miscutils import getFreeSocketPort

    port = getFreeSocketPort()
    stderr = tempfile.TemporaryFile()  # noqa: SIM115 - owned by the SumoConnection, closed by it
    try:
        proc = subprocess.Popen(
            [*cmd, "--remote-port", str(port)], stdout=subprocess.DEVNULL, stderr=stderr
        )
    except OSError as err:
        stderr.close()
        raise SimulationError(f"SUMO failed to start: {err}") from err
    try:
        conn = _connect(traci, port, proc, stderr)
    except BaseException:
        proc.kill()
        proc.wait()
        stderr.close()
        raise
    errors = (traci.exceptions.FatalTraCIError, traci.exceptions.TraCIException, OSError)
    return SumoConnection(conn, traci.constants, backend, proc, stderr, errors)


def _connect(traci: Any, port: int, proc: subprocess.Popen[bytes], stderr: IO[bytes]) -> Any:
    """Connect to the SUMO just started (it needs a moment to load the network)."""
    deadline = time.monotonic() + 60.0
    while True:
        if proc.poll() is not None:
            detail = _first_error(stderr) or f"exit status {proc.returncode}"
            raise SimulationError(f"SUMO failed to start: {detail}{_display_hint(proc)}")
        try:
            return traci.connection.Connection("localhost", port, proc, None, False)
        except OSError:
            if time.monotonic() > deadline:
                raise SimulationError(
                    f"SUMO failed to start: no TraCI connection on port {port} in 60 s."
                ) from None
            time.sleep(0.02)


def _first_error(stream: IO[bytes], errors_only: bool = False) -> str:
    """SUMO's first error message (its ``Error:`` line and its continuation), else
    (unless ``errors_only``) its first line; empty if there is none."""
    stream.flush()
    stream.seek(0)
    lines = [ln.rstrip() for ln in stream.read().decode("utf-8", "replace").splitlines()]
    stream.seek(0, os.SEEK_END)
    lines = [ln for ln in lines if ln.strip()]
    first = next((i for i, ln in enumerate(lines) if ln.startswith("Error:")), None)
    if first is None:
        return lines[0].strip() if lines and not errors_only else ""
    message = [lines[first]]
    for ln in lines[first + 1 :]:
        if ln.startswith((" ", "\t")):
            message.append(ln.strip())
        else:
            break
    return " ".join(message)


def _binary_name(proc: subprocess.Popen[bytes]) -> str:
    args = proc.args
    first = args[0] if isinstance(args, list) else args
    return Path(str(first)).name


def _display_hint(proc: subprocess.Popen[bytes]) -> str:
    if _binary_name(proc) == "sumo-gui" and not os.environ.get("DISPLAY"):
        return (
            " (sumo-gui needs a display and DISPLAY is not set: try xvfb-run, or --backend traci)"
        )
    return ""
