"""How far SUMO moves a pedestrian's distance to the conflict region per period.

The crosswalk game bounds the change of that distance ``q`` by
``top speed x margin x period + pedestrian_jump_m``; this prints the largest
observed approach and retreat per decision period over many seeds, with SUMO's
walkers and in stress mode, next to the bound.

    uv run python tools/measure_pedestrian_jumps.py [--seeds 100]
"""

from __future__ import annotations

import argparse
import dataclasses

from sumoshield.abstraction.kinds import load_any_spec, scenario_game
from sumoshield.data import DATA_DIR
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import OthersMode, SumoSession


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=100)
    args = parser.parse_args()
    spec = load_any_spec(DATA_DIR / "shields" / "sumo-crosswalk.toml")
    for mode in (OthersMode.SUMO, OthersMode.STRESS):
        approach = retreat = 0.0
        samples = 0
        walk = 0.0
        far_jump = 0.0  # the largest q at which a period exceeded walking at top speed
        bound = 0.0
        for seed in range(args.seeds):
            sc = dataclasses.replace(load_scenario("crosswalk"), duration_s=100.0)
            sc = sc.with_overrides(seed=seed)
            sg = scenario_game(spec.game, spec.parameters, sc)
            assert sg.params.pedestrian is not None
            bound = sg.params.pedestrian.reach(sg.params.timing)
            walk = sg.params.pedestrian.max_speed_mps * sg.params.timing.period_s
            prev: dict[str, float] = {}
            with SumoSession(sc, mode, geometry=sg.geometry) as sim:
                while sim.time_s < sc.duration_s and not sim.ego_arrived:
                    snap = sim.observe()
                    if snap is not None:
                        now = dict(
                            zip(
                                [u.id for u in snap.others],
                                sg.pedestrian_q(snap.others),
                                strict=True,
                            )
                        )
                        for uid, q in now.items():
                            if uid in prev:
                                approach = max(approach, prev[uid] - float(q))
                                retreat = max(retreat, float(q) - prev[uid])
                                samples += 1
                                if abs(float(q) - prev[uid]) > walk:
                                    far_jump = max(far_jump, min(prev[uid], float(q)))
                        prev = {k: float(v) for k, v in now.items()}
                        sim.set_ego_speed_profile(0.0)
                    for _ in range(sc.steps_per_decision):
                        sim.step()
        print(
            f"{mode.value}: {samples} pedestrian periods over {args.seeds} seeds; largest "
            f"approach {approach:.2f} m, retreat {retreat:.2f} m; the game's bound {bound:.2f} m; "
            f"changes above walking ({walk:.2f} m) only within {far_jump:.2f} m of the region"
        )


if __name__ == "__main__":
    main()
