"""The car-following rule against RSS's safe longitudinal distance (ad-rss).

For ego and leader speeds and delays, prints the least gap (ego front to leader
back, the leader as observed ``delay`` decision periods ago) at which the
composed shield allows some action, and the least at which it allows
accelerating, next to RSS's ``d_min`` for the same numbers: response time = the
delay, the ego's ``accel``, its ``D`` braking (``decel``) as RSS's ``brake_min``,
the leader's ``emergencyDecel`` as ``brake_max``. The shield must never need
more than ``d_min`` (it allows every state RSS calls safe).

Usage (ad-rss is not a dependency of sumoshield; ``--with`` brings it for the run)::

    uv run --with ad-rss python tools/compare_rss.py
    uv run python tools/compare_rss.py --no-rss     # the shield's side only
"""

from __future__ import annotations

import argparse
import math

from sumoshield.abstraction.binding import ShieldCache
from sumoshield.runtime.commitment import CommitmentShield
from sumoshield.runtime.delay import DelayedObservation, DelayedView
from sumoshield.runtime.loop import RunConfig, bind
from sumoshield.sim.ids import EGO_ID
from sumoshield.sim.scenario import RoadUserKind, load_scenario
from sumoshield.sim.snapshot import RoadUser

SCENARIO = "intersection-following"
EGO_FRONT_M = 20.0
"""Where the ego is put: far enough before the junction that only the car ahead matters."""


def shield_for(delay: int) -> CommitmentShield:
    sc = load_scenario(SCENARIO).with_overrides(delay=delay)
    bound = bind(RunConfig(sc), ShieldCache(), quiet=True)
    assert bound is not None
    return CommitmentShield(bound)


def allowed(shield: CommitmentShield, ego_v: float, lead_v: float, gap: float, age: int) -> int:
    ego = RoadUser(
        EGO_ID, RoadUserKind.VEHICLE, EGO_ID, 0.0, 0.0, 0.0, ego_v, 5.0,
        shield.hull_entry_m - EGO_FRONT_M, 0.0, path_m=EGO_FRONT_M,
    )  # fmt: skip
    lead = RoadUser(
        "ahead.0", RoadUserKind.VEHICLE, "ahead", 0.0, 0.0, 0.0, lead_v, 5.0,
        math.inf, 0.0, path_m=EGO_FRONT_M + gap + shield.lengths["ahead"],
    )  # fmt: skip
    mask, _ = shield.allowed(ego, DelayedView(age, (DelayedObservation(lead, age, False),)))
    return mask


def least_gap(shield: CommitmentShield, ego_v: float, lead_v: float, age: int, bits: int) -> float:
    """The least gap (0.01 m) at which every action in ``bits`` is allowed (bisection)."""
    lo, hi = 0.0, 400.0
    if allowed(shield, ego_v, lead_v, hi, age) & bits != bits:
        return math.inf
    while hi - lo > 0.01:
        mid = (lo + hi) / 2
        if allowed(shield, ego_v, lead_v, mid, age) & bits == bits:
            hi = mid
        else:
            lo = mid
    return hi


def rss_d_min(
    ego_v: float, lead_v: float, response_s: float, accel: float, brake_min: float,
    brake_max: float, max_speed: float,
) -> float:  # fmt: skip
    """RSS's safe longitudinal distance, same direction, from ad-rss."""
    import ad_rss

    core, structured, physics = ad_rss.rss.core, ad_rss.rss.structured, ad_rss.physics

    def state(v: float, response: float) -> object:
        s = core.RelativeObjectState()
        s.structured_object_state.velocity.speed_lon_min = physics.Speed(v)
        s.structured_object_state.velocity.speed_lon_max = physics.Speed(v)
        s.structured_object_state.velocity.speed_lat_min = physics.Speed(0.0)
        s.structured_object_state.velocity.speed_lat_max = physics.Speed(0.0)
        s.structured_object_state.distance_to_enter_intersection = physics.Distance(1000.0)
        s.structured_object_state.distance_to_leave_intersection = physics.Distance(1000.0)
        s.structured_object_state.is_in_correct_lane = True
        d = s.dynamics
        d.alpha_lon.accel_max = physics.Acceleration(accel)
        d.alpha_lon.brake_min = physics.Acceleration(-brake_min)
        d.alpha_lon.brake_min_correct = physics.Acceleration(-brake_min)
        d.alpha_lon.brake_max = physics.Acceleration(-brake_max)
        d.response_time = physics.Duration(max(response, 1e-3))  # ad-rss needs > 0
        d.max_speed_on_acceleration = physics.Speed(max_speed)
        d.alpha_lat.accel_max = physics.Acceleration(0.2)  # lateral: unused here, but checked
        d.alpha_lat.brake_min = physics.Acceleration(-0.8)
        u = d.unstructured_settings  # unused here, but checked: ad-rss's defaults
        u.pedestrian_turning_radius = physics.Distance(2.0)
        u.drive_away_max_angle = physics.Angle(2.4)
        u.vehicle_yaw_rate_change = physics.AngularAcceleration(0.3)
        u.vehicle_min_radius = physics.Distance(3.5)
        u.vehicle_trajectory_calculation_step = physics.Duration(0.2)
        s.object_type = ad_rss.rss.world.ObjectType.OtherVehicle
        o = s.unstructured_object_state  # unused here, but checked
        o.yaw, o.yaw_rate = physics.Angle(0.0), physics.AngularVelocity(0.0)
        o.steering_angle = physics.Angle(0.0)
        o.dimension.length, o.dimension.width = physics.Distance(5.0), physics.Distance(1.8)
        o.center_point.x, o.center_point.y = physics.Distance(0.0), physics.Distance(0.0)
        o.speed_range.minimum, o.speed_range.maximum = physics.Speed(v), physics.Speed(v)
        return s

    out = physics.Distance(0.0)
    ok = structured.calculateSafeLongitudinalDistanceSameDirection(
        state(lead_v, response_s), state(ego_v, response_s), out
    )
    if not ok:
        raise RuntimeError("ad-rss could not compute the safe distance")
    return float(str(out))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--speeds", nargs="+", type=float, default=[5.0, 10.0, 15.0, 20.0])
    parser.add_argument("--delays", nargs="+", type=int, default=[0, 1, 2, 3])
    parser.add_argument("--no-rss", action="store_true", help="the shield's side only")
    args = parser.parse_args()
    sc = load_scenario(SCENARIO)
    ego = sc.ego
    lead = next(f for f in sc.flows if f.id == "ahead")
    print(
        f"{SCENARIO}: ego accel {ego.accel_mps2:g}, D {ego.decel_mps2:g} m/s2; leader brakes "
        f"up to {max(lead.decel_mps2, lead.emergency_decel_mps2):g} m/s2; decision period "
        f"{sc.decision_period_s:g} s"
    )
    print(f"{'delay':>5} {'v_ego':>6} {'v_lead':>6} {'any_m':>7} {'accel_m':>7} {'rss_m':>7}  ok")
    worst = 0.0
    for k in args.delays:
        shield = shield_for(k)
        for ve in args.speeds:
            for vl in args.speeds:
                anything = min(least_gap(shield, ve, vl, k, 1 << a) for a in range(3))
                acc = least_gap(shield, ve, vl, k, 0b100)
                rss = math.nan
                ok = ""
                if not args.no_rss:
                    rss = rss_d_min(
                        ve, vl, k * sc.decision_period_s, ego.accel_mps2, ego.decel_mps2,
                        max(lead.decel_mps2, lead.emergency_decel_mps2), ego.max_speed_mps,
                    )  # fmt: skip
                    ok = "yes" if anything <= rss + 0.01 else "NO"
                    worst = max(worst, anything - rss)
                print(f"{k:5d} {ve:6.1f} {vl:6.1f} {anything:7.2f} {acc:7.2f} {rss:7.2f}  {ok}")
    if not args.no_rss:
        print(f"largest (shield - RSS): {worst:+.2f} m (<= 0: the shield never needs more)")


if __name__ == "__main__":
    main()
