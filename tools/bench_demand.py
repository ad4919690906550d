"""How fast a scenario's demand files are read: synthetic route files of N vehicles.

Writes a ``.rou.xml`` with N ``<vehicle>``s (with ``<route>``s over the bundled
intersection's network, 1 s apart) and times ``read_demand_files`` on it (best of
3; ``read_demand`` would answer the repeats from its cache), printing seconds
and microseconds per vehicle for each N; it should grow linearly in N::

    uv run python tools/bench_demand.py --vehicles 4000 16000 64000
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from sumoshield.data import DATA_DIR
from sumoshield.sim.demand import OwnEdgeTraffic, read_demand_files

ROUTES = (("W2C", "C2E"), ("E2C", "C2W"), ("N2C", "C2S"))
"""Routes that cross the ego's (S2C, C2N) on the intersection."""


def write(path: Path, n: int) -> None:
    lines = ["<routes>", '  <vType id="car" accel="2.6" decel="4.5" maxSpeed="13.89"/>']
    for i in range(n):
        route = " ".join(ROUTES[i % len(ROUTES)])
        lines.append(
            f'  <vehicle id="v{i}" type="car" depart="{i}.00"><route edges="{route}"/></vehicle>'
        )
    lines.append("</routes>")
    path.write_text("\n".join(lines) + "\n")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--vehicles", type=int, nargs="+", default=[4000, 16000, 64000])
    args = parser.parse_args()
    network = DATA_DIR / "networks" / "intersection" / "intersection.net.xml"
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.vehicles:
            path = Path(tmp) / f"demand{n}.rou.xml"
            write(path, n)
            best = float("inf")
            for _ in range(3):
                start = time.perf_counter()
                demand, _ = read_demand_files(
                    (path,), network, None, ("S2C", "C2N"), OwnEdgeTraffic.KEEP, "bench"
                )
                best = min(best, time.perf_counter() - start)
            print(
                f"{n:7d} vehicles, {len(demand.streams)} streams: {best:.2f} s "
                f"({best / n * 1e6:.1f} us per vehicle)"
            )


if __name__ == "__main__":
    main()
