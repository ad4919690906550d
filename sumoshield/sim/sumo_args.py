"""SUMO options a user may pass through to a run (``run --sumo-args``, ``[sumo] options``).

Only options that make SUMO *write* something are passed through: its output
files and their settings, the measuring devices, logs and the GUI's look. They
do not change what is simulated, so the shield stays sound and a run with them
gives the same result as one without (tested). Everything else is refused with
one line: the options the harness sets itself (:data:`HARNESS_OPTIONS`: the
step length, collision handling, teleporting, begin/end, seed, network and
routes: the shield is sound for exactly those) and any other option, which
could change the traffic the shield was solved for (``--scale``, additional
vehicles, another car-following model, ...).
"""

from __future__ import annotations

import difflib
import fnmatch
import functools
import shlex
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Final

from sumoshield import inputs
from sumoshield.errors import ConfigError

HARNESS_OPTIONS: Final[frozenset[str]] = frozenset(
    {
        "net-file", "n", "route-files", "r", "additional-files", "a", "configuration-file", "c",
        "step-length", "seed", "random", "begin", "b", "end", "e",
        "collision.check-junctions", "collision.action", "intermodal-collision.action",
        "collision.mingap-factor", "collision.stoptime",
        "time-to-teleport", "time-to-teleport.disconnected", "time-to-teleport.highways",
        "time-to-teleport.ride", "time-to-teleport.bidi", "time-to-teleport.remove",
        "pedestrian.model", "no-step-log", "no-warnings", "W", "duration-log.disable",
        "verbose", "v", "remote-port", "num-clients", "load-state", "start", "quit-on-end",
        "delay",
    }
)  # fmt: skip
"""Options the harness sets (see :func:`sumoshield.sim.session.sumo_options`) or
that replace its inputs (a configuration, additional files, a saved state) or its
TraCI connection. A test checks every option ``sumo_options`` writes is here."""

PASS_THROUGH: Final[tuple[str, ...]] = (
    "*-output",
    "*-output.*",
    "netstate-dump*",
    "output-prefix",
    "precision",
    "precision.geo",
    "human-readable-time",
    "device.fcd.*",
    "device.emissions.*",
    "device.ssm.*",
    "device.tripinfo.*",
    "device.vehroute.*",
    "log",
    "log.*",
    "message-log",
    "error-log",
    "gui-settings-file",
    "window-size",
    "window-pos",
)
"""Option names (patterns) that pass through: outputs, measuring devices, logs, looks."""

ALLOWED_TEXT: Final = (
    "only output options (--fcd-output, --tripinfo-output, --emission-output, "
    "--summary-output, any --*-output and its .settings, --netstate-dump, --output-prefix, "
    "--precision), the measuring devices (--device.fcd/emissions/ssm/tripinfo/vehroute.*), "
    "logs (--log, --message-log, --error-log) and the GUI's look (--gui-settings-file, "
    "--window-size, --window-pos)"
)

_PATH_VALUED: Final = ("*-output", "netstate-dump", "log", "message-log", "error-log")
"""Options whose value is a file SUMO writes (checked writable before the run)."""


GUI_OPTIONS: Final[frozenset[str]] = frozenset({"gui-settings-file", "window-size", "window-pos"})
"""sumo-gui's own pass-through options (the ``sumo`` binary does not know them)."""


@functools.lru_cache(maxsize=2)
def sumo_option_types(binary: str | None = None) -> Mapping[str, str]:
    """Every option of the ``sumo`` binary and its synonyms, with its type (``FILE``,
    ``BOOL``, ``FLOAT``, ...), read from ``sumo --save-template``.

    Cached per binary for the process (the binary does not change under it); empty
    when there is no binary or it fails (then names and values are not checked).
    """
    from sumoshield.errors import SimulationError
    from sumoshield.sim.backend import sumo_binary

    try:
        exe = binary or str(sumo_binary("sumo"))
        with tempfile.TemporaryDirectory(prefix="sumoshield-") as tmp:
            template = Path(tmp) / "template.xml"
            subprocess.run(
                [exe, "--save-template", str(template)],
                capture_output=True, check=True, timeout=30,
            )  # fmt: skip
            root = ET.parse(template).getroot()
    except (SimulationError, OSError, subprocess.SubprocessError, ET.ParseError):
        return {}
    types: dict[str, str] = {}
    for section in root:
        for el in section:
            kind = el.get("type", "STR")
            types[el.tag] = kind
            for synonym in el.get("synonymes", "").split():
                types[synonym] = kind
    return types


def split_sumo_args(text: str, where: str) -> tuple[str, ...]:
    """Split a ``--sumo-args`` string like a shell would, and check it.

    Raises:
        ConfigError: On unbalanced quotes or an option that is not passed through.
    """
    try:
        tokens = shlex.split(text)
    except ValueError as err:
        raise ConfigError(f"The {where} {text!r} cannot be split into options ({err}).") from None
    return check_pass_through(tokens, where)


def check_pass_through(tokens: Sequence[str], where: str) -> tuple[str, ...]:
    """Check SUMO options meant for a run; return them as given.

    ``--name value`` and ``--name=value`` are both accepted; a boolean option may
    stand alone. A value that is a file SUMO writes is checked to be writable.

    Args:
        tokens: The options, one token per shell word.
        where: Where they come from, for messages ("--sumo-args", "the 'options' of
            [sumo] in scenario x.toml").

    Raises:
        ConfigError: One line naming the option and what is allowed.
    """
    for name, spelled, value in _options(tokens, where):
        kind = _check_known(name, spelled, where)
        _check_name(name, spelled, where)
        if value is None and (kind == "FILE" or (kind is None and _is_path_valued(name))):
            raise ConfigError(
                f"SUMO option {spelled} in the {where} needs a file name (e.g. {spelled} "
                f"{name.split('-')[0]}.xml); alone, SUMO would write a file named 'true'."
            )
        if value is None and kind not in (None, "BOOL"):
            raise ConfigError(
                f"SUMO option {spelled} in the {where} needs a value (SUMO's type: {kind})."
            )
        if value is not None and _is_path_valued(name):
            try:
                inputs.check_output_path(Path(value), f"SUMO output {spelled}")
            except ConfigError as exc:
                raise ConfigError(f"{exc} (It is in the {where}.)") from None
    return tuple(tokens)


def output_paths(tokens: Sequence[str]) -> list[Path]:
    """The files passed-through options make SUMO write (their folders must exist)."""
    return [
        Path(value)
        for name, _, value in _options(tokens, "SUMO options")
        if value is not None and _is_path_valued(name)
    ]


def _options(tokens: Sequence[str], where: str) -> Iterator[tuple[str, str, str | None]]:
    """``(name, as spelled, value or None)`` per option."""
    pending: tuple[str, str] | None = None
    for token in tokens:
        if token.startswith("-") and len(token) > 1 and not _is_number(token):
            if pending is not None:
                yield (*pending, None)
            spelled, eq, value = token.partition("=")
            pending = (spelled.lstrip("-"), spelled)
            if eq:
                yield (*pending, value)
                pending = None
        elif pending is None:
            raise ConfigError(
                f"The {where} must be SUMO options (--name value). Got {token!r} where an "
                "option belongs."
            )
        else:
            yield (*pending, token)
            pending = None
    if pending is not None:
        yield (*pending, None)


def _is_path_valued(name: str) -> bool:
    return any(fnmatch.fnmatchcase(name, p) for p in _PATH_VALUED)


def _is_number(token: str) -> bool:
    try:
        float(token)
    except ValueError:
        return False
    return True


def _check_known(name: str, spelled: str, where: str) -> str | None:
    """The option's type (None: not known, as when there is no ``sumo`` binary).

    Raises:
        ConfigError: If SUMO has no option of that name.
    """
    if name in GUI_OPTIONS:
        return "FILE" if name == "gui-settings-file" else "STR"
    types = sumo_option_types()
    if not types:
        return None
    if name not in types:
        near = difflib.get_close_matches(name, list(types), n=3, cutoff=0.75)
        hint = f"; did you mean {' or '.join('--' + n for n in near)}?" if near else ""
        raise ConfigError(
            f"SUMO has no option {spelled} (in the {where}): `sumo --help` lists them{hint}"
        )
    return types[name]


def _check_name(name: str, spelled: str, where: str) -> None:
    if name in HARNESS_OPTIONS or name.startswith("collision."):
        raise ConfigError(
            f"SUMO option {spelled} in the {where} is set by the harness (the shield is sound "
            f"for its settings) and cannot be passed through; allowed are {ALLOWED_TEXT}."
        )
    if not any(fnmatch.fnmatchcase(name, p) for p in PASS_THROUGH):
        raise ConfigError(
            f"SUMO option {spelled} in the {where} is not passed through (it may change the "
            f"traffic the shield is solved for); allowed are {ALLOWED_TEXT}."
        )
