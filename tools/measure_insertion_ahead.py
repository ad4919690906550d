"""How SUMO inserts vehicles in front of others: could a follower that sees them late stop?

A vehicle SUMO inserts on the ego's lanes ahead of it is not modelled by the
composed shield (``docs/soundness.md``, assumption 5): the shield assumes that
SUMO inserts one only into a gap the ego can brake for, as it assumes of lane
changers. SUMO checks the follower's secure gap at insertion (with the
follower's ``decel``, ``tau`` and ``minGap``) but knows nothing of a follower
that sees the new vehicle only ``--reaction`` seconds later. For every
insertion of a SUMO configuration's vehicles that has a follower on its lane or
the lanes before it (within ``--look`` metres), this prints how the gap, the
follower's speed and the deceleration it would need compare: the follower keeps
accelerating at ``--accel`` for the reaction time (it has not seen the new
vehicle), then brakes, while the new vehicle brakes at ``--leader-decel`` from
its insertion speed (its worst case in the shield's model)::

    uv run python tools/measure_insertion_ahead.py CFG.sumocfg [--end S] [--reaction 1.0]

The gap is bumper to bumper (TraCI's ``getFollower`` gap plus the follower's
``minGap``); the deceleration needed is that of the follower's braking distance
against the gap left when both stop (infinite: it cannot stop, whatever its
brakes).
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from sumoshield.sim.session import import_libsumo


def needed_decel(
    gap_m: float,
    v_mps: float,
    leader_mps: float,
    reaction_s: float,
    accel: float,
    lead_decel: float,
) -> float:
    """The follower's deceleration needed to stop behind the leader: it accelerates at
    ``accel`` for ``reaction_s`` first; the leader brakes at once at ``lead_decel``."""
    v1 = v_mps + accel * reaction_s
    blind = v_mps * reaction_s + accel * reaction_s**2 / 2
    room = gap_m + leader_mps**2 / (2 * lead_decel) - blind
    if room <= 0:
        return math.inf
    return v1**2 / (2 * room)


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", type=Path)
    parser.add_argument("--end", type=float, default=3600.0, help="stop at this time (s)")
    parser.add_argument("--reaction", type=float, default=1.0, help="the follower's delay (s)")
    parser.add_argument("--accel", type=float, default=3.0, help="the follower's, meanwhile")
    parser.add_argument("--leader-decel", type=float, default=9.0, help="the new vehicle's")
    parser.add_argument("--look", type=float, default=100.0, help="how far back a follower")
    parser.add_argument(
        "--follower-tau",
        type=float,
        default=None,
        help="give every vehicle this tau once inserted (as the harness gives the shielded ego "
        "its reaction time): SUMO's insertion check then keeps that follower's secure gap",
    )
    args = parser.parse_args(argv)
    ls = import_libsumo()
    ls.start([
        "sumo", "-c", str(args.config), "--no-step-log", "true", "--no-warnings", "true",
        "--end", str(args.end),
    ])  # fmt: skip
    inserted = followed = 0
    rows: list[tuple[float, float, str, str, float, float, float]] = []
    try:
        while ls.simulation.getMinExpectedNumber() > 0 and ls.simulation.getTime() < args.end:
            ls.simulationStep()
            for vid in ls.simulation.getDepartedIDList():
                inserted += 1
                if args.follower_tau is not None:
                    ls.vehicle.setTau(vid, args.follower_tau)
                follower, gap = ls.vehicle.getFollower(vid, args.look)
                if not follower:
                    continue
                followed += 1
                gap += ls.vehicle.getMinGap(follower)  # TraCI's gap leaves the follower's out
                v = ls.vehicle.getSpeed(follower)
                need = needed_decel(
                    gap, v, ls.vehicle.getSpeed(vid), args.reaction, args.accel, args.leader_decel
                )
                rows.append(
                    (need, ls.simulation.getTime(), vid, follower, gap, v, ls.vehicle.getSpeed(vid))
                )
    finally:
        ls.close()
    print(
        f"{args.config.name}: {inserted} insertions, {followed} with a follower within "
        f"{args.look:g} m; follower blind for {args.reaction:g} s at +{args.accel:g} m/s^2, "
        f"the new vehicle braking at {args.leader_decel:g} m/s^2"
    )
    if not rows:
        return
    needs = sorted(r[0] for r in rows)
    for limit in (4.5, 9.0):
        over = sum(n > limit for n in needs)
        print(f"  needing more than {limit:g} m/s^2: {over} of {len(needs)}")
    print(f"  smallest gap (bumper to bumper) {min(r[4] for r in rows):.2f} m; the 5 hardest:")
    for need, t, vid, follower, gap, v, vl in sorted(rows, reverse=True)[:5]:
        print(
            f"    {t:8.1f} s  {vid} ahead of {follower}: gap {gap:.2f} m, follower "
            f"{v:.2f} m/s, new vehicle {vl:.2f} m/s, needs {need:.2f} m/s^2"
        )


if __name__ == "__main__":
    main()
