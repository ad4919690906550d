"""A run's ``--keep-sumo-files`` replayed with the ``sumo`` binary: the same departures?

For each scenario and seed: a shielded run with ``--tripinfo-output`` (through
``--sumo-args``) and ``--keep-sumo-files``, then ``sumo -c DIR/run.sumocfg
--tripinfo-output``; prints how many road users departed in the run, how many
of the replay's departures fall in the run's time (the run stops at the ego's
arrival, the replay at the scenario's end), how many the replay has in all, and
whether every departure (road user and time) in the run's window is the same.

    uv run python tools/compare_replay.py
    uv run python tools/compare_replay.py --seeds 10 --others stress
"""

from __future__ import annotations

import argparse
import dataclasses
import subprocess
import tempfile
import xml.etree.ElementTree as ET
from pathlib import Path

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.backend import SumoLaunch, sumo_binary
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.replay import CONFIG_NAME
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import OthersMode

UNFINISHED = ("--tripinfo-output.write-unfinished", "true")


def departures(tripinfo: Path) -> dict[str, float]:
    """Departure time by road user (the ego and the not-yet-departed left out)."""
    found = {e.get("id", ""): float(e.get("depart", "-1")) for e in ET.parse(tripinfo).getroot()}
    return {uid: t for uid, t in found.items() if t >= 0 and uid != EGO_ID}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["intersection", "crosswalk"])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--others", choices=["sumo", "stress"], default="sumo")
    args = parser.parse_args()
    print(f"others {args.others}")
    print(f"{'scenario':<13}{'seed':>4}{'run':>6}{'replay in window':>18}{'replay all':>12}  same")
    all_same = True
    for name in args.scenarios:
        cache = ShieldCache()
        for seed in range(args.seeds):
            scenario = load_scenario(name).with_overrides(seed=seed)
            with tempfile.TemporaryDirectory() as tmp:
                folder = Path(tmp)
                trips, replay = folder / "run.xml", folder / "replay.xml"
                launch = SumoLaunch(
                    options=("--tripinfo-output", str(trips), *UNFINISHED),
                    keep_files=folder / "keep",
                )
                config = RunConfig(scenario, others=OthersMode(args.others))
                run(dataclasses.replace(config, sumo=launch), quiet=True, cache=cache)
                cmd = [str(sumo_binary("sumo")), "-c", str(folder / "keep" / CONFIG_NAME),
                       "--tripinfo-output", str(replay), *UNFINISHED]  # fmt: skip
                subprocess.run(cmd, check=True, capture_output=True)
                ran, replayed = departures(trips), departures(replay)
            end = max(ran.values(), default=0.0)
            window = {u: t for u, t in replayed.items() if t <= end}
            same = window == ran
            all_same &= same
            print(f"{name:<13}{seed:>4}{len(ran):>6}{len(window):>18}{len(replayed):>12}  "
                  f"{'yes' if same else 'NO'}")  # fmt: skip
    print("every replay departed the run's road users at the same times: "
          + ("yes" if all_same else "NO"))  # fmt: skip


if __name__ == "__main__":
    main()
