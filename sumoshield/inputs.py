"""Every file the harness reads and every path it writes, checked in one place.

Reading a scenario, shield spec, sweep file, layout, network or artifact, and
preparing an output path, fails in many ways the operating system and the
parsers report with their own exceptions (``UnicodeDecodeError``,
``IsADirectoryError``, ``NotADirectoryError``, ``SAXParseException`` ...). The
functions here turn each of them into a :class:`~sumoshield.errors.ConfigError`
of one line that names the file (or the option) and says what is allowed, so
that the CLI prints it and exits with status 2.

The command-line value types (``--delay``, ``--max-memory`` ...) live here too:
they reject what argparse would otherwise let through (``inf``, ``nan``).

This module imports nothing from the SUMO side: the game core uses it as well.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import re
import threading
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any, TypeVar

from sumoshield.errors import ConfigError

_T = TypeVar("_T")

MAX_TEXT_BYTES = 16 * 2**20
"""Largest text input (scenario, spec, sweep, layout) read: 16 MiB."""


def one_line(text: str) -> str:
    """``text`` as one printable line: control and line-breaking characters escaped.

    Messages quote paths and values as given, and a file name may hold a newline
    or a record separator (which ``str.splitlines`` breaks on too).
    """
    return "".join(c if c.isprintable() else c.encode("unicode_escape").decode() for c in text)


def _describe(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def read_bytes(path: Path, what: str, limit: int | None = None) -> bytes:
    """The bytes of a file that must exist and be a regular file.

    Args:
        path: The file.
        what: What it is, for messages ("Scenario file", "Shield spec").
        limit: Refuse files larger than this many bytes.
    """
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{what} {path} is a directory; a file is required.")
    if not path.exists():
        raise ConfigError(f"{what} {path} does not exist.")
    if not path.is_file():
        raise ConfigError(f"{what} {path} is not a regular file.")
    try:
        if limit is not None and path.stat().st_size > limit:
            raise ConfigError(f"{what} {path} is larger than {limit // 2**20} MiB.")
        return path.read_bytes()
    except OSError as exc:
        raise ConfigError(f"{what} {path} cannot be read ({_describe(exc)}).") from None


def read_text(path: Path, what: str) -> str:
    """The UTF-8 text of a file (see :func:`read_bytes`)."""
    data = read_bytes(path, what, MAX_TEXT_BYTES)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{what} {Path(path)} is not UTF-8 text (byte 0x{data[exc.start]:02x} at "
            f"offset {exc.start})."
        ) from None


def read_toml(path: Path, what: str) -> dict[str, Any]:
    """A TOML document read from a UTF-8 file."""
    text = read_text(path, what)
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        if text.lstrip().startswith("<"):
            raise ConfigError(_xml_hint(Path(path), text, what)) from None
        raise ConfigError(f"{what} {Path(path).name} is not valid TOML: {exc}.") from None


def _xml_hint(path: Path, text: str, what: str) -> str:
    """One line for an XML file given where a TOML scenario belongs (a ``.sumocfg``)."""
    import xml.etree.ElementTree as ET

    try:
        root = ET.fromstring(text)
    except ET.ParseError:
        return f"{what} {path.name} is XML, not a TOML scenario (docs/own-network.md)."
    net = root.find("./input/net-file")
    if root.tag != "configuration" or net is None:
        return f"{what} {path.name} is XML ({root.tag}), not a TOML scenario (docs/own-network.md)."
    return (
        f"{what} {path.name} is a SUMO configuration, not a scenario: "
        f"`sumoshield scenario {path.name} --ego-id VEHICLE --out scenario.toml` writes its "
        "scenario, with VEHICLE of its route files as the ego (a .sumocfg file name also runs "
        "as it is: `sumoshield run CFG.sumocfg --ego-id VEHICLE`; docs/own-network.md)."
    )


def parse_file(path: Path, what: str, parse: Callable[[Path], _T], allowed: str) -> _T:
    """Run a third-party parser on a file, turning its failures into one line.

    Args:
        path: The file (checked to exist and be a regular file first).
        what: What it is, for messages.
        parse: The parser (e.g. sumolib's network reader).
        allowed: What the file must be ("a SUMO .net.xml network").
    """
    check_input_file(path, what)
    try:
        return parse(path)
    except ConfigError:
        raise
    except Exception as exc:  # parsers raise their own types (SAXParseException ...)
        detail = " ".join(str(exc).split()) or type(exc).__name__
        raise ConfigError(f"{what} {path} must be {allowed} ({detail[:200]}).") from None


def check_input_file(path: Path, what: str) -> None:
    """Refuse, in one line, an input path that is missing, a folder or not a regular file."""
    path = Path(path)
    if path.is_dir():
        raise ConfigError(f"{what} {path} is a directory; a file is required.")
    if path.exists() and not path.is_file():
        raise ConfigError(f"{what} {path} is not a regular file (a device, pipe or socket).")
    if not path.is_file():
        raise ConfigError(f"{what} {path} does not exist.")


def check_output_path(path: Path, what: str) -> Path:
    """Check, before any work, that a file can be written at ``path``.

    The path must not be a directory, and each existing ancestor must be a
    directory (``README.md/x.npz`` is refused); missing folders are created when
    the file is written. Nothing is created here. An existing path must be a
    regular file: the atomic write renames over whatever the path names, so a
    device (``/dev/full``, ``/dev/null``), pipe or socket would be replaced.
    """
    path = Path(path)
    if "\0" in str(path):
        raise ConfigError(f"The {what} {str(path)!r} holds a NUL character (no file can).")
    if path.is_dir():
        raise ConfigError(f"The {what} {path} is a directory; a file path is required.")
    if path.exists() and not path.is_file():
        raise ConfigError(
            f"The {what} {path} is not a regular file (a device, pipe or socket); "
            "a regular file or a new path is required."
        )
    check_output_dir(path.parent, what, of=path)
    return path


def check_output_dir(path: Path, what: str, of: Path | None = None) -> Path:
    """Check, before any work, that ``path`` is (or can be made) a writable folder."""
    path = Path(path)
    target = of if of is not None else path
    probe = path
    while not probe.exists():
        if probe.is_symlink():
            raise ConfigError(f"The {what} {target} goes through a broken link ({probe}).")
        if probe.parent == probe:
            break
        probe = probe.parent
    if probe.exists() and not probe.is_dir():
        raise ConfigError(
            f"The {what} {target} needs {probe} to be a folder, but it is "
            f"{'a file' if probe.is_file() else 'a device, pipe or socket'}; choose another path."
        )
    if probe.exists() and not os.access(probe, os.W_OK | os.X_OK):
        raise ConfigError(f"The {what} {target} cannot be written ({probe} is not writable).")
    if probe.exists():
        why = _cannot_create_in(probe)
        if why is not None:  # as root, access() says yes to /proc, /sys, read-only mounts
            raise ConfigError(f"The {what} {target} cannot be written (in {probe}: {why}).")
    return path


def _cannot_create_in(folder: Path) -> str | None:
    """None if a file can be created in ``folder`` (tried, and removed), else why not."""
    probe = folder / f".sumoshield-probe.{os.getpid()}"
    try:
        fd = os.open(probe, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o600)
    except FileExistsError:
        return None  # a probe of this process is there: the folder takes files
    except OSError as exc:
        return _describe(exc)
    os.close(fd)
    with contextlib.suppress(OSError):
        probe.unlink()
    return None


def write_atomically(path: Path, write: Callable[[Path], None]) -> Path:
    """Write ``path`` through ``write(tmp)`` on a temporary file beside it, then a rename.

    A reader never sees half a file, and a failed or interrupted write leaves
    nothing behind. The temporary file is ``.<name>.<pid>-<thread>.tmp`` (hidden, and
    recognisable by folders that clean up after a killed process): each writer has its
    own, so two processes or threads writing one path at once (two sweep workers
    saving the shield both synthesised) each publish a whole file, the last one staying.
    """
    if "\0" in str(path):  # the OS takes no such name (Python raises ValueError)
        raise ConfigError(f"{str(path)!r} cannot be written (its name holds a NUL character).")
    if path.exists() and not path.is_file():  # the rename would replace a device
        raise ConfigError(f"{path} is not a regular file; it is not written over.")
    tmp = path.with_name(f".{path.name}.{os.getpid()}-{threading.get_ident()}.tmp")
    try:
        write(tmp)
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise ConfigError(f"{path} cannot be written ({_describe(exc)}).") from None
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise
    return path


def make_dir(path: Path, what: str, of: Path | None = None) -> Path:
    """Create a folder (and its parents), or say in one line why it cannot be.

    Args:
        path: The folder.
        what: What it is ("sweep results folder"), or, with ``of``, what it holds
            ("SUMO output").
        of: The file the folder is made for, if any.
    """
    target = f"{what} {path}" if of is None else f"folder {path} of the {what} {of}"
    check_output_dir(path, what if of is None else f"{what} path", of=of)
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ConfigError(f"The {target} cannot be created ({_describe(exc)}).") from None
    return Path(path)


# -- command-line values ------------------------------------------------------------


def int_in(lo: int, hi: int | None = None) -> Callable[[str], int]:
    """An argparse type: an int in ``[lo, hi]`` (no upper bound if ``hi`` is None)."""
    allowed = f"an int in [{lo}, {hi}]" if hi is not None else f"an int >= {lo}"

    def parse(text: str) -> int:
        try:
            value = int(text.strip())
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}") from None
        if value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
        return value

    return parse


def float_in(lo: float, hi: float, unit: str = "", lo_open: bool = False) -> Callable[[str], float]:
    """An argparse type: a finite float in ``[lo, hi]`` (``(lo, hi]`` if ``lo_open``)."""
    allowed = f"a number in {'(' if lo_open else '['}{_num(lo)}, {_num(hi)}]{unit}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}") from None
        ok = math.isfinite(value) and (lo < value if lo_open else lo <= value) and value <= hi
        if not ok:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
        return value

    return parse


def _num(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:g}"


MAX_MEMORY_GIB = 1 << 20
"""Largest ``--max-memory`` accepted (1 PiB): beyond any machine, below overflow."""


def memory_bytes(text: str) -> int:
    """An argparse type: ``--max-memory`` in GiB, as bytes."""
    gib = float_in(0, MAX_MEMORY_GIB, " GiB", lo_open=True)(text)
    return int(gib * 2**30)


_ADDRESS = re.compile(r"^((tcp|tls|ucx|ws|wss)://)?(\[[0-9a-fA-F:]+\]|[A-Za-z0-9.-]+):(\d{1,5})$")


def scheduler_address(text: str) -> str:
    """An argparse type: a Dask scheduler address, ``[tcp://]host:port``."""
    match = _ADDRESS.match(text)
    if match is None or not 1 <= int(match.group(4)) <= 65535:
        raise argparse.ArgumentTypeError(
            f"must be a scheduler address such as tcp://10.0.0.5:8786, got {text!r}"
        )
    return text
