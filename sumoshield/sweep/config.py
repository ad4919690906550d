"""Typed, validated sweep files (TOML into a frozen dataclass) and their grid.

A sweep file names the scenarios and the axes of the grid::

    scenarios = ["intersection", "crosswalk"]   # bundled names or paths
    delay_steps = [0, 1, 2, 3]
    density_per_h = [450, 900]                  # or a table per scenario
    seeds = 16                                  # a count (0..15) or a list
    shielded = [true, false]
    info_models = ["ego-exact", "full-state"]
    others = ["sumo"]                           # optional: "sumo", "stress"
    ego_drivers = ["reckless", "sumo"]          # optional: "sumo" adds SUMO's driver

A ``sumo`` ego driver (SUMO's own driver model, the permissiveness baseline) is
never shielded and ignores observations: it runs once per scenario, density,
seed and ``others`` mode, whatever the delays and information models, and the
summary measures the reckless ego's cells against it.

Every axis but ``scenarios`` and ``delay_steps`` is optional. Unknown keys,
wrong types and out-of-range values raise :class:`~sumoshield.errors.ConfigError`
with one line naming the file and the key.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Final

from sumoshield.data import locate
from sumoshield.errors import ConfigError
from sumoshield.games.solve import InfoModel
from sumoshield.inputs import read_toml
from sumoshield.runtime.loop import EgoDriver
from sumoshield.sim import files
from sumoshield.sim.budget import MAX_DELAY_STEPS
from sumoshield.sim.scenario import MAX_DENSITY_PER_H, Scenario, load_scenario
from sumoshield.sim.session import OthersMode

ALLOWED_KEYS: Final[tuple[str, ...]] = (
    "scenarios",
    "delay_steps",
    "density_per_h",
    "seeds",
    "shielded",
    "info_models",
    "others",
    "ego_drivers",
)
MAX_SEED: Final[int] = 2**31 - 1
MAX_RUNS: Final[int] = 1_000_000
"""Most runs a sweep may have: at ~0.5 s a run, a million keep two cores busy for
three days (and the grid's points fit in memory); a larger grid is refused at load,
in one line, not by running out of memory listing it."""


@dataclass(frozen=True, slots=True)
class GridPoint:
    """The coordinates of one run in a sweep; its :attr:`key` names it everywhere.

    Attributes:
        scenario: Scenario name (the TOML file's stem).
        delay: Injected observation delay, decision steps (also the shield's bound).
        density_per_h: Road users per hour per direction of every flow, or None
            for the scenario's own densities.
        seed: Seed of SUMO and of the harness.
        shielded: Shielded, or the reckless agent unshielded.
        info_model: The shield's information model.
        others: SUMO's drivers and walkers, or the stress driver.
        ego_driver: The reckless agent (shielded or not), or SUMO's own driver
            (unshielded; its delay and information model do not matter and are
            stored as null).
    """

    scenario: str
    delay: int
    density_per_h: float | None
    seed: int
    shielded: bool
    info_model: InfoModel
    others: OthersMode
    ego_driver: EgoDriver = EgoDriver.RECKLESS

    @property
    def key(self) -> str:
        """A file-name-safe name made of the coordinates, unique within a sweep.

        Distinct densities always give distinct keys (450 and 450.0000001 too):
        the density is written as the shortest text that reads back as the same
        float.
        """
        density = "default" if self.density_per_h is None else density_text(self.density_per_h)
        if self.ego_driver is EgoDriver.SUMO:
            return f"{self.scenario}_rho{density}_s{self.seed}_sumo-driver_{self.others.value}"
        guard = "shielded" if self.shielded else "unshielded"
        return (
            f"{self.scenario}_d{self.delay}_rho{density}_s{self.seed}_{guard}"
            f"_{self.info_model.value}_{self.others.value}"
        )

    def coordinates(self) -> dict[str, Any]:
        """The coordinates as plain values (one row's grid columns)."""
        sumo = self.ego_driver is EgoDriver.SUMO
        return {
            "scenario": self.scenario,
            "delay": None if sumo else self.delay,
            "density_per_h": self.density_per_h,
            "seed": self.seed,
            "shielded": self.shielded,
            "info_model": None if sumo else self.info_model.value,
            "others": self.others.value,
            "ego_driver": self.ego_driver.value,
        }


def density_text(value: float) -> str:
    """A density as in a key: ``450`` for 450.0, ``450.0000001`` for 450.0000001.

    ``:g`` where it reads back as the same float, else ``repr`` (the shortest
    text that does): two different floats never give the same text.
    """
    short = f"{value:g}"
    return short if float(short) == value else repr(value)


@dataclass(frozen=True, slots=True)
class SweepConfig:
    """A validated sweep.

    Attributes:
        source: The sweep file (for messages).
        scenarios: The loaded scenarios, by name, in file order.
        delay_steps: Delays to inject.
        density_per_h: Per scenario name, the densities (None: the scenario's own).
        seeds: Seeds of every grid cell.
        shielded: Shielded and/or unshielded.
        info_models: Information models of the shield.
        others: Driver models of the other road users.
        ego_drivers: Who drives the ego (SUMO's driver: one unshielded
            reference run per scenario, density, seed and ``others``).
    """

    source: Path
    scenarios: tuple[Scenario, ...]
    delay_steps: tuple[int, ...]
    density_per_h: Mapping[str, tuple[float | None, ...]]
    seeds: tuple[int, ...]
    shielded: tuple[bool, ...]
    info_models: tuple[InfoModel, ...]
    others: tuple[OthersMode, ...]
    ego_drivers: tuple[EgoDriver, ...] = (EgoDriver.RECKLESS,)

    def run_count(self) -> int:
        """How many points :meth:`points` lists (computed without listing them)."""
        per_density = len(self.seeds) * len(self.others)
        reckless = len(self.info_models) * len(self.delay_steps) * len(self.shielded)
        runs = int(EgoDriver.RECKLESS in self.ego_drivers) * reckless
        runs += int(EgoDriver.SUMO in self.ego_drivers)
        return sum(len(self.density_per_h[sc.name]) for sc in self.scenarios) * per_density * runs

    def points(self) -> list[GridPoint]:
        """Every grid point, ordered so that runs sharing a shield are adjacent.

        Workers keep the shields they loaded; runs of one scenario, information
        model and delay next to each other mean each worker loads each shield
        once, not once per run. SUMO-driver runs (no shield) come last per scenario.
        """
        out: list[GridPoint] = []
        for sc in self.scenarios:
            if EgoDriver.RECKLESS in self.ego_drivers:
                for info, delay, others, shielded, density, seed in itertools.product(
                    self.info_models,
                    self.delay_steps,
                    self.others,
                    self.shielded,
                    self.density_per_h[sc.name],
                    self.seeds,
                ):
                    out.append(GridPoint(sc.name, delay, density, seed, shielded, info, others))
            if EgoDriver.SUMO in self.ego_drivers:
                for others, density, seed in itertools.product(
                    self.others, self.density_per_h[sc.name], self.seeds
                ):
                    out.append(
                        GridPoint(
                            sc.name,
                            0,
                            density,
                            seed,
                            False,
                            InfoModel.EGO_EXACT,
                            others,
                            EgoDriver.SUMO,
                        )
                    )
        return out

    def scenario(self, name: str) -> Scenario:
        """The loaded scenario of that name."""
        return next(s for s in self.scenarios if s.name == name)


def point_scenario(base: Scenario, point: GridPoint) -> Scenario:
    """The scenario of one grid point: delay, seed and (if given) the density of its
    TOML flows applied."""
    return base.with_overrides(
        delay=point.delay, seed=point.seed, density_per_h=point.density_per_h
    )


def load_sweep(path: str | Path) -> SweepConfig:
    """Read and validate a sweep file.

    Scenario paths are resolved against the sweep file's folder, then the
    working directory; bundled names (``intersection``, ``crosswalk``, ``junction``) need
    no path.
    ``path`` may name a bundled sweep (``sweep-smoke``; see
    :func:`sumoshield.data.locate`).

    Raises:
        ConfigError: On any invalid content, or if the file does not exist.
    """
    path = locate(path, "scenarios")
    return parse_sweep(read_toml(path, "Sweep file"), path)


def parse_sweep(raw: Mapping[str, Any], source: Path) -> SweepConfig:
    """Validate an already parsed sweep document (see :func:`load_sweep`)."""
    label = f"sweep {source.name}"
    for key in raw:
        if key not in ALLOWED_KEYS:
            raise ConfigError(
                f"The {key!r} parameter of {label} is unknown. "
                f"Allowed parameters here: {', '.join(ALLOWED_KEYS)}."
            )

    def fail(key: str, what: str, got: Any) -> ConfigError:
        return ConfigError(f"The {key!r} parameter of {label} must be {what}. Got {got!r} instead.")

    def listed(key: str, default: list[Any] | None) -> list[Any]:
        if key not in raw:
            if default is None:
                raise ConfigError(f"The {key!r} parameter of {label} is missing.")
            return default
        value = raw[key]
        values = value if isinstance(value, list) else [value]
        if not values:
            raise fail(key, "a non-empty list", value)
        if len(set(map(repr, values))) != len(values):
            raise fail(key, "a list without repeats", value)
        return values

    refs = listed("scenarios", None)
    if not all(isinstance(r, str) and r for r in refs):
        raise fail("scenarios", "a list of scenario names or paths", raw["scenarios"])
    scenarios = tuple(_load_ref(label, r, source) for r in refs)
    names = [s.name for s in scenarios]
    if len(set(names)) != len(names):
        raise fail("scenarios", "a list of scenarios with distinct names", names)

    delays = listed("delay_steps", None)
    if not all(_is_int(d) and 0 <= d <= MAX_DELAY_STEPS for d in delays):
        raise fail("delay_steps", f"a list of ints in [0, {MAX_DELAY_STEPS}]", raw["delay_steps"])

    seeds_raw = raw.get("seeds", 1)
    if _is_int(seeds_raw):
        if not 1 <= seeds_raw <= 100_000:
            raise fail("seeds", "a count in [1, 100000] or a list of seeds", seeds_raw)
        seeds = list(range(seeds_raw))
    else:
        seeds = listed("seeds", None)
        if not all(_is_int(s) and 0 <= s <= MAX_SEED for s in seeds):
            raise fail("seeds", f"a count or a list of ints in [0, {MAX_SEED}]", seeds_raw)

    shielded = listed("shielded", [True, False])
    if not all(isinstance(s, bool) for s in shielded):
        raise fail("shielded", "true, false or a list of them", raw["shielded"])

    info_names = [m.value for m in InfoModel]
    infos = listed("info_models", [InfoModel.EGO_EXACT.value])
    if not all(isinstance(m, str) and m in info_names for m in infos):
        raise fail("info_models", f"a list of {', '.join(info_names)}", raw["info_models"])

    others_names = [m.value for m in OthersMode]
    others = listed("others", [OthersMode.SUMO.value])
    if not all(isinstance(m, str) and m in others_names for m in others):
        raise fail("others", f"a list of {', '.join(others_names)}", raw["others"])

    driver_names = [d.value for d in EgoDriver]
    drivers = listed("ego_drivers", [EgoDriver.RECKLESS.value])
    if not all(isinstance(d, str) and d in driver_names for d in drivers):
        raise fail("ego_drivers", f"a list of {', '.join(driver_names)}", raw["ego_drivers"])

    densities = _densities(label, raw.get("density_per_h"), names, fail)
    for sc in scenarios:
        if any(d is not None for d in densities[sc.name]) and not sc.has_toml_flows:
            raise ConfigError(
                f"The 'density_per_h' parameter of {label} sets a density for scenario "
                f"{sc.name!r}, whose traffic all comes from its demand files, which no density "
                "changes; leave it out for that scenario (a table keyed by scenario name)."
            )
    config = SweepConfig(
        source=source,
        scenarios=scenarios,
        delay_steps=tuple(delays),
        density_per_h=densities,
        seeds=tuple(seeds),
        shielded=tuple(shielded),
        info_models=tuple(InfoModel(m) for m in infos),
        others=tuple(OthersMode(m) for m in others),
        ego_drivers=tuple(EgoDriver(d) for d in drivers),
    )
    runs = config.run_count()
    if runs > MAX_RUNS:
        raise ConfigError(
            f"The grid of {label} has {runs:,} runs; at most {MAX_RUNS:,} are run (about three "
            "days on two cores): fewer seeds, delays or densities, or several sweeps."
        )
    return config


def _is_int(value: Any) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _load_ref(label: str, ref: str, source: Path) -> Scenario:
    scenario = _find_ref(label, ref, source)
    if scenario.sumo_options:
        raise ConfigError(
            f"The 'scenarios' parameter of {label} names {ref!r}, whose [sumo] options "
            "would make every run of the sweep write the same SUMO output files; sweeps "
            "take no SUMO options (remove its [sumo] table, or run it with sumoshield run)."
        )
    return scenario


def _find_ref(label: str, ref: str, source: Path) -> Scenario:
    if ref in files.SCENARIO_NAMES:
        return load_scenario(ref)
    for candidate in (source.parent / ref, Path(ref)):
        if candidate.is_file():
            return load_scenario(candidate.resolve())
    raise ConfigError(
        f"The 'scenarios' parameter of {label} names {ref!r}, which is neither a bundled "
        f"scenario ({', '.join(files.SCENARIO_NAMES)}) nor a file."
    )


def _densities(
    label: str, raw: Any, names: list[str], fail: Any
) -> dict[str, tuple[float | None, ...]]:
    what = (
        f"a list of numbers in [0, {MAX_DENSITY_PER_H:g}] (road users per hour per direction), "
        "or a table of such lists keyed by scenario name"
    )

    def numbers(key: str, value: Any) -> tuple[float | None, ...]:
        values = value if isinstance(value, list) else [value]
        ok = all(
            isinstance(v, int | float) and not isinstance(v, bool) and 0 <= v <= MAX_DENSITY_PER_H
            for v in values
        )
        if not values or not ok or len(set(values)) != len(values):
            raise fail(key, what, value)
        return tuple(float(v) for v in values)

    if raw is None:
        return {n: (None,) for n in names}
    if isinstance(raw, Mapping):
        for name in raw:
            if name not in names:
                raise ConfigError(
                    f"The 'density_per_h.{name}' parameter of {label} is unknown. "
                    f"Allowed parameters here: {', '.join(names)}."
                )
        return {n: numbers(f"density_per_h.{n}", raw[n]) if n in raw else (None,) for n in names}
    same = numbers("density_per_h", raw)
    return {n: same for n in names}
