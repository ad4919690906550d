"""How far SUMO's pedestrians stray from a smooth walk: the displacement allowance.

The pedestrian abstraction assumes that a pedestrian's planar distance ``q`` to
the conflict region stays within ``J`` of a smooth coordinate that changes at
most ``u`` m/s (``u``: the top speed times the speed margin), and, for the
route-following assumption, that its progress along the crossing in its
walking direction never goes back by more than ``2 J``. For every pedestrian
trace (every SUMO step) this prints the smallest ``J`` that explains it:
``max over pairs (|q_j - q_i| - u (t_j - t_i)) / 2`` (in one dimension the
pairwise condition is exactly what a ``u``-Lipschitz coordinate within ``J``
of every observation needs), and the largest backward progress.

    uv run python tools/measure_pedestrian_displacement.py --seeds 50
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from sumoshield.abstraction.kinds import load_any_spec, scenario_game
from sumoshield.data import DATA_DIR
from sumoshield.sim.scenario import load_scenario
from sumoshield.sim.session import OthersMode, SumoSession


def needed_displacement(t: np.ndarray, q: np.ndarray, u: float) -> float:
    dt = np.abs(t[:, None] - t[None, :])
    dq = np.abs(q[:, None] - q[None, :])
    return float(max(0.0, (dq - u * dt).max() / 2))


def backward_progress(s: np.ndarray) -> float:
    """The largest drop of ``s`` after any earlier value."""
    return float(max(0.0, (np.maximum.accumulate(s) - s).max()))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--first-seed", type=int, default=0)
    args = parser.parse_args()
    spec = load_any_spec(DATA_DIR / "shields" / "sumo-crosswalk.toml")
    for mode in (OthersMode.SUMO, OthersMode.STRESS):
        worst = {1.0: 0.0, 1.25: 0.0}
        back = 0.0
        traces = 0
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            sc = dataclasses.replace(load_scenario("crosswalk"), duration_s=100.0)
            sc = sc.with_overrides(seed=seed)
            sg = scenario_game(spec.game, spec.parameters, sc)
            crossing = sg.geometry.crossings[0]
            top = max(f.top_speed_mps for f in sc.flows)
            seen: dict[str, list[tuple[float, float, float]]] = {}
            with SumoSession(sc, mode, geometry=sg.geometry) as sim:
                while sim.time_s < sc.duration_s and not sim.ego_arrived:
                    snap = sim.observe()
                    if snap is not None and snap.others:
                        qs = sg.pedestrian_q(snap.others)
                        for user, q in zip(snap.others, qs, strict=True):
                            along = crossing.crossing_coordinate(user.x_m, user.y_m)
                            seen.setdefault(user.id, []).append((snap.time_s, float(q), along))
                    sim.step()
            for uid, rows in seen.items():
                arr = np.array(rows)
                direction = sg.geometry.walking_direction(uid.rpartition(".")[0]) or 1
                traces += 1
                for margin in worst:
                    worst[margin] = max(
                        worst[margin], needed_displacement(arr[:, 0], arr[:, 1], top * margin)
                    )
                back = max(back, backward_progress(direction * arr[:, 2]))
        print(
            f"{mode.value}: {traces} pedestrian traces, seeds {args.first_seed}.."
            f"{args.first_seed + args.seeds - 1}; displacement J needed: "
            + ", ".join(f"{v:.2f} m at speed margin {m}" for m, v in worst.items())
            + f"; largest backward progress along the crossing {back:.2f} m"
        )


if __name__ == "__main__":
    main()
