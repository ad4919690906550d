"""The delay injector: fixed, random and lossy delivery."""

from __future__ import annotations

from sumoshield.runtime.delay import DelayInjector
from sumoshield.sim.scenario import DelayMode, RoadUserKind
from sumoshield.sim.snapshot import RoadUser


def user(uid: str, d: float) -> RoadUser:
    return RoadUser(uid, RoadUserKind.VEHICLE, "s", 0.0, 0.0, 0.0, 10.0, 5.0, d, 10.0)


def test_fixed_delay_shows_the_observation_k_steps_old() -> None:
    inj = DelayInjector(2)
    for step in range(6):
        inj.send(step, (user("a", 100.0 - step),))
        view = inj.view(step)
        if step < 2:
            assert view is None
        else:
            assert view is not None and len(view) == 1
            assert view[0].age == 2 and not view[0].stale
            assert view[0].user.dist_to_zone_m == 100.0 - (step - 2)


def test_random_delay_still_uses_the_k_step_old_observation() -> None:
    inj = DelayInjector(3, DelayMode.RANDOM, seed=5)
    for step in range(20):
        inj.send(step, (user("a", float(step)),))
        view = inj.view(step)
        if view is not None:
            assert view[0].age == 3 and view[0].user.dist_to_zone_m == step - 3


def test_lost_messages_fall_back_to_older_ones_and_are_stale() -> None:
    inj = DelayInjector(1, DelayMode.DROP, drop_probability=0.5, seed=1, keep_steps=10)
    stale = 0
    for step in range(200):
        inj.send(step, (user("a", float(step)),))
        view = inj.view(step)
        if view is None:
            continue
        obs = view[0]
        assert obs.user.dist_to_zone_m == step - obs.age
        if obs.stale:
            stale += 1
            assert obs.age > 1
        else:
            assert obs.age == 1
    assert 60 < stale < 140


def test_road_users_that_left_disappear_after_k_steps() -> None:
    inj = DelayInjector(2)
    inj.send(0, (user("a", 5.0), user("b", 9.0)))
    inj.send(1, (user("b", 8.0),))
    inj.send(2, (user("b", 7.0), user("c", 50.0)))
    view0 = inj.view(2)
    assert view0 is not None and {o.user.id for o in view0} == {"a", "b"}
    inj.send(3, (user("b", 6.0), user("c", 49.0)))
    view1 = inj.view(3)
    # "a" was gone at step 1; "c" is newer than the delay: covered by phantoms.
    assert view1 is not None and {o.user.id for o in view1} == {"b"}
