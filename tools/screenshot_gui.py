"""A shielded run in sumo-gui, with a screenshot at the first step of each verdict colour.

Needs a display; on a server run it under Xvfb::

    xvfb-run -a -s "-screen 0 1280x1024x24" uv run python tools/screenshot_gui.py intersection out/
    xvfb-run -a uv run python tools/screenshot_gui.py crosswalk out/ --seed 2

It prints each PNG written (TraCI's ``gui.screenshot`` of the view that follows
the ego) with the decision step and the verdict its colour shows.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.loop import NullSink, RunConfig, bind, drive
from sumoshield.sim.backend import GUI_VIEW, Backend, EgoVerdict, SumoLaunch
from sumoshield.sim.overlay import Observed
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import SumoSession, Watched

SETTLE_STEPS = 8
"""Decision steps after the ego's departure before the first screenshot (the
view has zoomed in on it by then)."""


class Screenshots(Watched):
    """A :class:`~sumoshield.runtime.loop.Simulator` around a GUI session that
    takes a screenshot the first time each verdict is shown."""

    def __init__(self, sim: SumoSession, out: Path, stem: str) -> None:
        super().__init__(sim)
        self.session, self.out, self.stem = sim, out, stem
        self.decisions = 0
        self.shot: set[EgoVerdict] = set()
        self.warmup = out / ".warmup.png"

    def show_verdict(self, verdict: EgoVerdict, ghosts: Sequence[Observed] | None) -> None:
        self.sim.show_verdict(verdict, ghosts)
        self.decisions += 1
        if self.decisions == 1:  # sumo-gui's first screenshot shows a stale, unzoomed view
            self.session.api.gui.screenshot(GUI_VIEW, str(self.warmup.resolve()), 1000, 750)
        if self.decisions > SETTLE_STEPS and verdict not in self.shot:
            self.shot.add(verdict)
            path = self.out / f"{self.stem}-{verdict.value}.png"
            self.session.api.gui.screenshot(GUI_VIEW, str(path.resolve()), 1000, 750)
            print(f"{path}: decision step {self.decisions}, t = {self.sim.time_s:.1f} s, "
                  f"ego {verdict.value}")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario")
    parser.add_argument("out", type=Path)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--no-shield", action="store_true")
    parser.add_argument("--gui-delay", type=float, default=0.0, help="ms per simulated second")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    scenario = load_scenario(args.scenario).with_overrides(seed=args.seed)
    config = RunConfig(
        scenario,
        shielded=not args.no_shield,
        sumo=SumoLaunch(Backend.GUI, gui_delay_ms=args.gui_delay),
    )
    cache = ShieldCache()
    shield = bind(config, cache, quiet=True)
    stem = f"{scenario.name}-seed{args.seed}"
    with SumoSession(scenario, geometry=cache.geometry(scenario), launch=config.sumo) as sim:
        shots = Screenshots(sim, args.out, stem)
        result = drive(config, shield, shots, NullSink())
    shots.warmup.unlink(missing_ok=True)
    print(f"{result.collisions} collisions, {result.interventions} interventions, "
          f"travel time {result.ego_travel_time_s} s")  # fmt: skip


if __name__ == "__main__":
    main()
