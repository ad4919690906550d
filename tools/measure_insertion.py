"""How SUMO inserts vehicles in front of a red light: can they stop before it?

The composed shield holds a crossing stream at a red light, phantoms included
(vehicles SUMO may insert that the shield has not seen yet): it assumes SUMO
inserts a vehicle facing a red light only at a speed from which it can stop
before the stop line. For every insertion of a route file's vehicles on a
network this prints how many faced a red light next, the largest deceleration
they needed to stop at it, and how many needed more than their vType's
``decel``; the same for those facing a minor green (``g``: under
``right_of_way = "minor-green"`` their phantoms yield as observed vehicles do)
and those facing a minor link without a light (``m`` or a stop sign ``s``: under
``right_of_way = "priority"`` likewise); and the largest insertion speed over the
lane's speed limit::

    uv run python tools/measure_insertion.py NET.net.xml ROUTES.rou.xml [--end 3600]
"""

from __future__ import annotations

import argparse

from sumoshield.sim.session import import_libsumo


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("network")
    parser.add_argument("routes")
    parser.add_argument("--end", type=float, default=3600.0)
    args = parser.parse_args()
    ls = import_libsumo()
    ls.start([
        "sumo", "-n", args.network, "-r", args.routes, "--step-length", "0.1",
        "--no-step-log", "true", "--no-warnings", "true", "--end", str(args.end),
    ])  # fmt: skip
    inserted = red = too_fast = minor = minor_fast = unsig = unsig_fast = 0
    worst = ratio = minor_worst = unsig_worst = 0.0
    try:
        while ls.simulation.getMinExpectedNumber() > 0 and ls.simulation.getTime() < args.end:
            ls.simulationStep()
            for v in ls.simulation.getDepartedIDList():
                inserted += 1
                speed = ls.vehicle.getSpeed(v)
                ratio = max(ratio, speed / ls.lane.getMaxSpeed(ls.vehicle.getLaneID(v)))
                lights = ls.vehicle.getNextTLS(v)
                if lights and lights[0][3] == "g":  # minor green: it may have to yield
                    minor += 1
                    need = speed**2 / (2 * max(lights[0][2], 1e-6))
                    minor_worst = max(minor_worst, need)
                    minor_fast += need > ls.vehicle.getDecel(v) + 1e-6
                links = ls.vehicle.getNextLinks(v)
                if links and links[0][5] in "ms":  # a minor link without a light
                    unsig += 1
                    lane = ls.vehicle.getLaneID(v)
                    gap = ls.lane.getLength(lane) - ls.vehicle.getLanePosition(v)
                    need = speed**2 / (2 * max(gap, 1e-6))
                    unsig_worst = max(unsig_worst, need)
                    unsig_fast += need > ls.vehicle.getDecel(v) + 1e-6
                if not lights or lights[0][3] not in "rR":
                    continue
                red += 1
                need = speed**2 / (2 * max(lights[0][2], 1e-6))
                worst = max(worst, need)
                too_fast += need > ls.vehicle.getDecel(v) + 1e-6
    finally:
        ls.close()
    print(
        f"{inserted} insertions; {red} facing a red light next; largest deceleration needed "
        f"to stop at it {worst:.2f} m/s2; needing more than their decel: {too_fast}; "
        f"largest insertion speed / lane limit {ratio:.3f}; {minor} facing a minor green "
        f"(right of way, assumption 14), largest deceleration needed to stop at its stop "
        f"line {minor_worst:.2f} m/s2, needing more than their decel: {minor_fast}; "
        f"{unsig} facing a minor link without a light (right_of_way = priority), largest "
        f"deceleration needed to stop at it {unsig_worst:.2f} m/s2, needing more than "
        f"their decel: {unsig_fast}"
    )


if __name__ == "__main__":
    main()
