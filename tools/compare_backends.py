"""libsumo against TraCI (the ``sumo`` binary; ``sumo-gui`` with --gui): same runs, wall time.

For each scenario and seed, run the shielded ego with each backend, and print
collisions, interventions, the ego's travel time, whether every decision step
was the same (proposed and applied action, the ego's and every observed road
user's distance and speed), and the wall time of each run. The shield and the
geometry are loaded once per scenario (a shared cache), so the wall times are
the runs' own.

    uv run python tools/compare_backends.py                       # 5 seeds, both scenarios
    uv run python tools/compare_backends.py --seeds 10 --others stress
    xvfb-run -a uv run python tools/compare_backends.py --gui --gui-delay 0   # sumo-gui too
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from typing import Any

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.loop import DecisionLog, RunConfig, RunResult, run
from sumoshield.sim.backend import Backend, SumoLaunch
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import OthersMode


def timed(config: RunConfig, cache: ShieldCache) -> tuple[RunResult, list[Any], float]:
    sink = DecisionLog()
    t0 = time.perf_counter()
    result = run(config, sink, quiet=True, cache=cache)
    return result, sink.steps, time.perf_counter() - t0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["intersection", "crosswalk"])
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--others", choices=["sumo", "stress"], default="sumo")
    parser.add_argument("--gui", action="store_true", help="also sumo-gui (needs a display)")
    parser.add_argument(
        "--gui-delay", type=float, default=0.0, help="sumo-gui's ms per simulated second"
    )
    args = parser.parse_args()
    backends = [SumoLaunch(Backend.LIBSUMO), SumoLaunch(Backend.TRACI)]
    if args.gui:
        backends.append(SumoLaunch(Backend.GUI, gui_delay_ms=args.gui_delay))
    names = [b.backend.value for b in backends]
    print(f"others {args.others}; per backend ({', '.join(names)}): collisions, interventions, "
          "travel time; 'same steps': every decision step equal to libsumo's")  # fmt: skip
    head = f"{'scenario':<13}{'seed':>4}  {'collisions':<12}{'interventions':<16}{'travel s':<18}"
    print(head + f"{'same steps':<11}" + "".join(f"{n + ' s':>10}" for n in names))
    totals = dict.fromkeys(names, 0.0)
    all_same = True
    for name in args.scenarios:
        cache = ShieldCache()
        base = RunConfig(load_scenario(name), others=OthersMode(args.others))
        run(base, quiet=True, cache=cache)  # load (or synthesise) the shield once
        for seed in range(args.seeds):
            config = dataclasses.replace(base, scenario=base.scenario.with_overrides(seed=seed))
            rows = [timed(dataclasses.replace(config, sumo=b), cache) for b in backends]
            same = all(steps == rows[0][1] for _, steps, _ in rows)
            outcome = {(r.collisions, r.interventions, r.ego_travel_time_s) for r, _, _ in rows}
            same = same and len(outcome) == 1
            all_same &= same
            for n, (_, _, wall) in zip(names, rows, strict=True):
                totals[n] += wall
            col = "/".join(str(r.collisions) for r, _, _ in rows)
            itv = "/".join(str(r.interventions) for r, _, _ in rows)
            travel = "/".join(str(r.ego_travel_time_s) for r, _, _ in rows)
            walls = "".join(f"{wall:>10.2f}" for _, _, wall in rows)
            verdict = "yes" if same else "NO"
            print(f"{name:<13}{seed:>4}  {col:<12}{itv:<16}{travel:<18}{verdict:<11}{walls}")
    ref = totals[names[0]]
    print("total wall: " + ", ".join(f"{n} {t:.2f} s ({t / ref:.2f}x libsumo)"
                                     for n, t in totals.items()))  # fmt: skip
    print("all runs identical across backends: " + ("yes" if all_same else "NO"))


if __name__ == "__main__":
    main()
