"""How slowly SUMO's walkers cross: the keep-walking assumption's minimum speed.

The ``keep-walking`` pedestrian assumption says that a pedestrian on a crossing
keeps walking towards its end: its coordinate along the crossing, in the
direction it walks, grows at no less than ``v_min`` m/s, within the
displacement allowance ``J`` (``u(t2) - u(t1) >= v_min (t2 - t1) - 2 J`` for
any two observations on the crossing). For every walker seen on a crossing of
the ego's route (every SUMO step, SUMO's own ego driver) this prints the
largest ``v_min`` its trace satisfies, ``min over pairs (du + 2 J) / dt``, and
that speed over its desired speed (``desiredMaxSpeed * speedFactor``), the least
over all walkers, the slowest trace, and how many walkers stood still for a step
on a crossing.

    uv run python tools/measure_pedestrian_progress.py --scenario crosswalk junction \
        --persons-per-h 150 450 --seeds 0:20
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from sumoshield.sim.geometry import conflict_geometry
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from sumoshield.sim.session import OthersMode, SumoSession

J_M = 0.75
"""The displacement allowance of the bundled pedestrian shields (``auto``)."""


def least_rate(t: np.ndarray, u: np.ndarray, slack_m: float) -> float:
    """``min over pairs i < j of (u_j - u_i + slack) / (t_j - t_i)``."""
    if len(t) < 2:
        return float("inf")
    dt = t[None, :] - t[:, None]
    du = u[None, :] - u[:, None]
    ok = dt > 0
    return float(((du + slack_m) / np.where(ok, dt, 1.0))[ok].min())


def measure(name: str, per_h: float | None, seeds: range, others: OthersMode) -> None:
    rates: list[float] = []
    slowest = (float("inf"), "")
    ratios: list[float] = []
    stopped = 0
    for seed in seeds:
        sc = load_scenario(name).with_overrides(seed=seed)
        if per_h is not None:
            flows = tuple(
                dataclasses.replace(f, per_h=per_h)
                if f.kind is RoadUserKind.PERSON else f
                for f in sc.flows
            )  # fmt: skip
            sc = dataclasses.replace(sc, flows=flows)
        geometry = conflict_geometry(sc)
        crossings = {c.crossing_lane_id: c for c in geometry.crossings}
        traces: dict[tuple[str, str], list[tuple[float, float]]] = {}
        desired: dict[str, float] = {}
        by_id = {f.id: f for f in sc.flows}
        with SumoSession(sc, others, geometry=geometry, drive_ego=False) as sim:
            ls = sim.api
            while sim.time_s < sc.duration_s:
                for pid in ls.person.getIDList():
                    lane = ls.person.getLaneID(pid)
                    c = crossings.get(lane)
                    if c is None:
                        continue
                    x, y = ls.person.getPosition(pid)
                    d = c.axial_direction(ls.person.getAngle(pid))
                    traces.setdefault((pid, lane), []).append(
                        (sim.time_s, d * c.crossing_coordinate(x, y))
                    )
                    if pid not in desired:
                        flow = by_id[pid.rpartition(".")[0]]
                        desired[pid] = flow.max_speed_mps * ls.person.getSpeedFactor(pid)
                sim.step()
        for (pid, lane), rows in traces.items():
            arr = np.array(rows)
            rate = least_rate(arr[:, 0], arr[:, 1], 2 * J_M)
            if not np.isfinite(rate):
                continue
            if rate < slowest[0]:
                slowest = (
                    rate,
                    f"seed {seed} {pid} on {lane} from {arr[0, 0]:.1f} s to {arr[-1, 0]:.1f} s",
                )
            rates.append(rate)
            ratios.append(rate / desired[pid])
            steps = np.diff(arr[:, 1])
            stopped += bool((steps <= 1e-6).any())
    density = "its own density" if per_h is None else f"{per_h:g} persons/h per flow"
    if not rates:
        print(f"{name}, {density}: no walker seen on a crossing")
        return
    print(
        f"{name}, {density}, {others.value} road users, seeds {seeds.start}..{seeds.stop - 1}: "
        f"{len(rates)} crossings walked; least v_min {min(rates):.3f} m/s "
        f"(5th percentile {np.percentile(rates, 5):.3f}); least v_min / desired speed "
        f"{min(ratios):.3f}; {stopped} walkers stood still for a step on a crossing; "
        f"slowest: {slowest[1]}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", nargs="+", default=["crosswalk", "junction"])
    parser.add_argument("--persons-per-h", nargs="+", type=float, default=[None])
    parser.add_argument("--seeds", default="0:20", help="first:stop")
    args = parser.parse_args()
    lo, hi = (int(x) for x in args.seeds.split(":"))
    for name in args.scenario:
        for per_h in args.persons_per_h:
            measure(name, per_h, range(lo, hi), OthersMode.SUMO)


if __name__ == "__main__":
    main()
