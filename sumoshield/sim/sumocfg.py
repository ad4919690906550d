"""A SUMO configuration (``.sumocfg``) as a scenario.

``sumoshield run CITY.sumocfg --ego-id ID`` runs a vehicle of the configuration's
demand as the shielded ego; ``sumoshield scenario CITY.sumocfg --ego-id ID``
writes the equivalent scenario TOML for editing. What is read from the
configuration (paths relative to its folder, as SUMO resolves them):

* ``net-file`` and ``route-files``: the scenario's ``network`` and ``demand``
  (trips without routes are routed once: :mod:`sumoshield.sim.trips`);
* ``begin`` and ``end``: ``begin_s`` and ``duration_s`` (without an ``end``, the
  run lasts until 30 minutes after the ego's departure);
* ``seed``: the scenario's ``seed``;
* output options (``tripinfo-output``, ``fcd-output``, ...): passed through to
  the run, as ``[sumo] options`` (:mod:`sumoshield.sim.sumo_args`);
* report options (``verbose``, ``no-step-log``, ...): ignored, the harness sets them.

Refused with one line naming the option: ``additional-files`` (not modelled),
a ``step-length`` other than the harness's 0.1 s (at 0.5 s two cars can pass
through each other undetected, and the shield is solved for 0.1 s steps), and
any option that changes what is simulated (the ones ``--sumo-args`` refuses,
unless it has the value the harness sets anyway, like ``time-to-teleport -1``).
The derived scenario has ``shield = "auto"``.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Final

from sumoshield.errors import ConfigError
from sumoshield.inputs import parse_file, write_atomically

STEP_LENGTH_S: Final = 0.1
"""The step length a configuration may ask for (the scenarios' default)."""

AFTER_EGO_S: Final = 1800.0
"""Without an ``end``: how long after the ego's departure the run lasts at most."""

REPORT_OPTIONS: Final = frozenset(
    {"verbose", "v", "no-step-log", "no-warnings", "W", "duration-log.disable",
     "duration-log.statistics", "xml-validation", "xml-validation.net",
     "xml-validation.routes", "step-log.period", "print-options", "log", "l",
     "message-log", "error-log"}
)  # fmt: skip
"""Options about SUMO's console output: the harness sets its own."""

SAME_AS_HARNESS: Final = {
    "time-to-teleport": "-1",
    "time-to-teleport.disconnected": "-1",
    "collision.action": "warn",
    "collision.check-junctions": "true",
}
"""Harness options a configuration may repeat with the harness's own value."""


@dataclass(frozen=True, slots=True)
class SumoConfig:
    """What a ``.sumocfg`` says, resolved (module docstring).

    Attributes:
        path: The configuration file.
        network: The ``net-file``.
        demand: The ``route-files``, in order.
        begin_s: ``begin`` (0 if absent).
        end_s: ``end``, or None.
        seed: ``seed``, or None.
        outputs: Output options passed through to the run (``--name value`` tokens).
    """

    path: Path
    network: Path
    demand: tuple[Path, ...]
    begin_s: float
    end_s: float | None
    seed: int | None
    outputs: tuple[str, ...]


def is_sumocfg(path: str | Path) -> bool:
    """Whether a scenario argument names a SUMO configuration (by its suffix)."""
    return str(path).endswith((".sumocfg", ".sumo.cfg"))


def read_sumocfg(path: Path) -> SumoConfig:
    """Read a configuration (module docstring).

    Raises:
        ConfigError: One line naming the file and the option on anything refused.
    """
    from sumoshield.sim.sumo_args import check_pass_through

    path = Path(path)
    root = parse_file(path, "SUMO configuration", lambda p: ET.parse(p).getroot(),
                      "a SUMO configuration (<configuration>)")  # fmt: skip
    name = path.name
    if root.tag not in ("configuration", "sumoConfiguration"):
        raise ConfigError(f"SUMO configuration {name} must have a <configuration> root element. "
                          f"Got <{root.tag}> instead.")  # fmt: skip
    options: dict[str, str] = {}
    for el in root.iter():
        if el is root or len(el) or el.get("value") is None:
            continue  # a section (<input>, <time>, ...) or not an option
        options[el.tag] = el.get("value", "")

    def number(key: str) -> float | None:
        if key not in options:
            return None
        try:
            return float(options[key])
        except ValueError:
            raise ConfigError(
                f"The option {key!r} of SUMO configuration {name} must be a number of seconds. "
                f"Got {options[key]!r} instead."
            ) from None

    folder = path.parent
    if "net-file" not in options:
        raise ConfigError(f"SUMO configuration {name} has no 'net-file'; the scenario needs "
                          "its network.")  # fmt: skip
    network = folder / options.pop("net-file")
    demand = tuple(folder / f for f in re.split(r"[,\s]+", options.pop("route-files", "")) if f)
    if not demand:
        raise ConfigError(f"SUMO configuration {name} has no 'route-files'; the ego is a "
                          "vehicle of its demand.")  # fmt: skip
    if options.get("additional-files", "").strip():
        raise ConfigError(
            f"The option 'additional-files' of SUMO configuration {name} is not honoured "
            "(the shield does not model what additional files add: detectors, programs, "
            "stops); remove it, or move its vTypes into a route file."
        )
    options.pop("additional-files", None)
    step = number("step-length")
    if step is not None and abs(step - STEP_LENGTH_S) > 1e-9:
        raise ConfigError(
            f"The option 'step-length' of SUMO configuration {name} must be {STEP_LENGTH_S:g} "
            f"(the step the shield is sound for; at 0.5 s two cars can pass through each "
            f"other undetected). Got {options['step-length']!r} instead."
        )
    begin, end = number("begin"), number("end")
    seed = None
    if "seed" in options:
        if not options["seed"].isdigit():
            raise ConfigError(f"The option 'seed' of SUMO configuration {name} must be a "
                              f"whole number. Got {options['seed']!r} instead.")  # fmt: skip
        seed = int(options["seed"])
    outputs: list[str] = []
    for key, value in options.items():
        if key in ("step-length", "begin", "end", "seed") or key in REPORT_OPTIONS:
            continue
        if SAME_AS_HARNESS.get(key) == value:
            continue
        outputs += [f"--{key}", value]
        check_pass_through(tuple(outputs[-2:]), f"option {key!r} of SUMO configuration {name}")
    return SumoConfig(path, network, demand, begin or 0.0, end, seed, tuple(outputs))


def _depart_of(cfg: SumoConfig, ego_id: str) -> float:
    """The ego vehicle's departure, from the route files (its id must be there)."""
    for file in cfg.demand:
        for _, el in ET.iterparse(file, events=("end",)):
            if el.tag in ("vehicle", "trip") and el.get("id") == ego_id:
                try:
                    return float(el.get("depart", ""))
                except ValueError:
                    break
    raise ConfigError(
        f"--ego-id must be the id of a <vehicle> or <trip> with a numeric depart in the "
        f"route files of SUMO configuration {cfg.path.name}. Got {ego_id!r} instead."
    )


def scenario_toml(cfg: SumoConfig, ego_id: str, folder: Path | None = None) -> str:
    """The scenario of ``cfg`` with vehicle ``ego_id`` as the ego, as TOML text.

    Args:
        cfg: The configuration read.
        ego_id: A vehicle of its route files.
        folder: Where the TOML will live (paths relative to it); None: absolute paths.
    """

    def where(p: Path) -> str:
        p = p.resolve()
        return str(p) if folder is None else os.path.relpath(p, folder.resolve())

    depart = _depart_of(cfg, ego_id)
    end = cfg.end_s if cfg.end_s is not None else depart + AFTER_EGO_S
    lines = [
        f"# The scenario of SUMO configuration {cfg.path.name}, vehicle {ego_id} as the ego",
        f"# (sumoshield scenario {cfg.path.name} --ego-id {ego_id}).",
        f"network = {json.dumps(where(cfg.network))}",
        f"demand = [{', '.join(json.dumps(where(d)) for d in cfg.demand)}]",
        f"begin_s = {cfg.begin_s!r}",
        f"duration_s = {max(end - cfg.begin_s, 0.0)!r}",
        'shield = "auto"',
    ]
    if cfg.seed is not None:
        lines.append(f"seed = {cfg.seed}")
    if cfg.outputs:
        lines += ["", "[sumo]", f"options = [{', '.join(json.dumps(o) for o in cfg.outputs)}]"]
    lines += ["", "[ego]", f"id = {json.dumps(ego_id)}", ""]
    return "\n".join(lines)


def scenario_file(cfg_path: Path, ego_id: str) -> Path:
    """The scenario of a configuration and ego, written once into the cache.

    Keyed by the configuration's path and content and the ego: editing the
    configuration gives a new file. Named after the configuration, so that runs
    and recordings say ``cologne1``.
    """
    from sumoshield.shield.artifact import cache_dir

    cfg = read_sumocfg(cfg_path)
    text = scenario_toml(cfg, ego_id)
    key = hashlib.sha256(f"{cfg_path.resolve()}\n{text}".encode()).hexdigest()[:16]
    out = cache_dir() / "scenarios" / key / f"{cfg_path.name.split('.')[0]}.toml"
    if not out.is_file() or out.read_text(encoding="utf-8") != text:
        out.parent.mkdir(parents=True, exist_ok=True)
        # A temporary name of this process's own: two processes writing it at once
        # (parallel runs of one configuration) must not share one.
        write_atomically(out, lambda part: _write_text(part, text))
    return out


def _write_text(path: Path, text: str) -> None:
    path.write_text(text, encoding="utf-8")
