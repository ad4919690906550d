"""Runs the headline sweep leaves out: the paper's shields in SUMO, and delays
injected above the shield's bound.

* ``reference``: the paper's intersection and crosswalk games as shields (full
  state, their own rounding map), in the same runs as the sweep's shielded ones.
* ``unsound``: a shield synthesised for delay ``b`` while the injector delays
  observations by ``k > b`` (``--allow-unsound``).

Prints collisions, empty allowed sets and interventions per configuration.

    uv run python tools/measure_shield_variants.py [--seeds 50] [--workers 2]
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict
from pathlib import Path
from typing import Any

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.data import DATA_DIR
from sumoshield.games.solve import InfoModel
from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.scenario import load_scenario
from sumoshield.sweep.lifeline import spawn_pool

REPO = Path(__file__).resolve().parents[1]
DENSITIES = {"intersection": (450.0, 900.0), "crosswalk": (150.0, 450.0)}
REFERENCE = {
    "intersection": DATA_DIR / "shields" / "paper-intersection.toml",
    "crosswalk": DATA_DIR / "shields" / "paper-crosswalk.toml",
}


def one(job: tuple[str, str, int, float, int, int]) -> tuple[tuple[Any, ...], dict[str, Any]]:
    variant, name, delay, density, seed, bound = job
    sc = load_scenario(name).with_overrides(delay=delay, seed=seed, density_per_h=density)
    if variant == "reference":
        config = RunConfig(sc, info_model=InfoModel.FULL_STATE, shield_spec=REFERENCE[name])
    else:
        config = RunConfig(sc, shield_delay=bound, allow_unsound=True)
    r = run(config, quiet=True)
    return (variant, name, delay, density, bound), {
        "collided": r.collisions > 0,
        "empty": r.empty_allowed_steps,
        "empty_runs": r.empty_allowed_steps > 0,
        "interventions": r.interventions,
        "arrived": r.ego_travel_time_s is not None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=50)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    jobs = []
    for name, densities in DENSITIES.items():
        for density in densities:
            for seed in range(args.seeds):
                for delay in range(4):
                    jobs.append(("reference", name, delay, density, seed, delay))
                for bound in (0, 1):
                    jobs.append(("unsound", name, 3, density, seed, bound))
    # Synthesise every shield once, before the workers start.
    cache = ShieldCache()
    for name, spec in REFERENCE.items():
        cache.shield(cache.spec(spec), InfoModel.FULL_STATE, 3)
        sc = load_scenario(name)
        assert sc.shield is not None
        for bound in (0, 1):
            cache.shield(cache.spec(sc.shield), InfoModel.EGO_EXACT, bound)
    start = time.perf_counter()
    rows: dict[tuple[Any, ...], list[dict[str, Any]]] = defaultdict(list)
    with spawn_pool(args.workers) as pool:
        for key, row in pool.map(one, jobs, chunksize=8):
            rows[key].append(row)
    print(f"{len(jobs)} runs in {time.perf_counter() - start:.0f} s on {args.workers} workers")
    print(
        "variant    scenario      delay density bound  runs collided  runs-with-empty "
        "empty-steps interventions arrived"
    )
    for key in sorted(rows):
        rs = rows[key]
        variant, name, delay, density, bound = key
        print(
            f"{variant:10s} {name:13s} {delay:5d} {density:7.0f} {bound:5d} {len(rs):5d} "
            f"{sum(r['collided'] for r in rs):8d} {sum(r['empty_runs'] for r in rs):16d} "
            f"{sum(r['empty'] for r in rs):11d} "
            f"{sum(r['interventions'] for r in rs) / len(rs):13.1f} "
            f"{sum(r['arrived'] for r in rs):7d}"
        )


if __name__ == "__main__":
    main()
