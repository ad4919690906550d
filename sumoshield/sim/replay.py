"""The SUMO files of a run, kept for a replay (``run --keep-sumo-files DIR``).

:func:`keep_sumo_files` writes ``DIR/run.sumocfg`` and ``DIR/routes.rou.xml``:
the run's SUMO options (step length, seed, collision handling, ...) with the
network referred to by its absolute path, so that ``sumo-gui -c DIR/run.sumocfg``
(or ``sumo``) plays the run's traffic again.

What a replay reproduces: the demand (every road user with its departure time,
route and type) and SUMO's own drivers and walkers, with the run's seed. What it
does not: the ego is driven by SUMO's driver model there, not by the shield
(there is no shield in a replay), so everything that reacts to the ego may move
differently after it appears; road users driven by the stress mode are driven by
SUMO, so there even departures may differ (a vehicle inserted behind a
stress-braking one departs when there is room). Passed-through output options
are not written into it: give them to the replay's command line
(``sumo -c DIR/run.sumocfg --fcd-output fcd.xml``).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Final
from xml.sax.saxutils import quoteattr

from sumoshield import inputs

CONFIG_NAME: Final = "run.sumocfg"
ROUTES_NAME: Final = "routes.rou.xml"

_HEADER: Final = """<?xml version="1.0" encoding="UTF-8"?>
<!-- Written by sumoshield (run, keep-sumo-files): the SUMO options and traffic
     of one run. Replay with: sumo-gui -c run.sumocfg
     A replay reproduces the demand and SUMO's own drivers; the ego is driven by
     SUMO here, not by the shield, and stress-driven road users are not reproduced. -->
"""


def sumocfg_xml(options: Sequence[str]) -> str:
    """A SUMO configuration file holding a command line (``--name value`` pairs)."""
    lines = [_HEADER + "<configuration>"]
    tokens = list(options)
    for name, value in zip(tokens[::2], tokens[1::2], strict=True):
        if not name.startswith("--"):
            raise ValueError(f"not an option: {name!r}")
        lines.append(f"    <{name[2:]} value={quoteattr(value)}/>")
    lines.append("</configuration>")
    return "\n".join(lines) + "\n"


def check_keep_dir(folder: Path) -> Path:
    """Check before any work that the replay files can be written into ``folder``."""
    inputs.check_output_dir(folder, "--keep-sumo-files folder")
    for name in (CONFIG_NAME, ROUTES_NAME):
        inputs.check_output_path(folder / name, "--keep-sumo-files file")
    return folder


def keep_sumo_files(folder: Path, options: Sequence[str], routes: Path) -> Path:
    """Write a run's configuration and routes into ``folder``; return the ``.sumocfg``.

    Args:
        folder: Where to write (created if missing).
        options: The run's SUMO options as ``--name value`` pairs; the
            ``--route-files`` value is replaced by the copy in ``folder`` (a name
            relative to the configuration, as SUMO resolves it) and the
            ``--net-file`` made absolute.
        routes: The run's route file.
    """
    inputs.make_dir(check_keep_dir(folder), "--keep-sumo-files folder")
    text = routes.read_text(encoding="utf-8")
    inputs.write_atomically(folder / ROUTES_NAME, lambda tmp: _write_text(tmp, text))
    tokens = list(options)
    for i, name in enumerate(tokens[:-1]):
        if name == "--route-files":
            tokens[i + 1] = ROUTES_NAME
        elif name == "--net-file":
            tokens[i + 1] = str(Path(tokens[i + 1]).resolve())
    config = sumocfg_xml(tokens)
    return inputs.write_atomically(folder / CONFIG_NAME, lambda tmp: _write_text(tmp, config))


def _write_text(path: Path, text: str) -> None:
    path.write_text(text, encoding="utf-8")
