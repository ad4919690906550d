"""The delay injector: fixed, random and lossy delivery."""

from __future__ import annotations

import numpy as np

from sumoshield.runtime.delay import DelayInjector
from sumoshield.sim.budget import DelayBudget
from sumoshield.sim.scenario import DelayMode, RoadUserKind
from sumoshield.sim.snapshot import RoadUser


def user(uid: str, d: float) -> RoadUser:
    return RoadUser(uid, RoadUserKind.VEHICLE, "s", 0.0, 0.0, 0.0, 10.0, 5.0, d, 10.0)


class ScriptedLosses:
    """Stands in for the injector's generator: one draw per frame, lost on True."""

    def __init__(self, lost: list[bool]) -> None:
        self.lost = iter(lost)

    def random(self) -> float:
        return 0.0 if next(self.lost) else 1.0


def lossy(k: int, losses: int, lost: list[bool]) -> DelayInjector:
    inj = DelayInjector(k, DelayMode.DROP, 0.5, max_consecutive_losses=losses)
    inj.rng = ScriptedLosses(lost)  # type: ignore[assignment]
    return inj


def test_fixed_delay_shows_the_observation_k_steps_old() -> None:
    inj = DelayInjector(2)
    for step in range(6):
        inj.send(step, (user("a", 100.0 - step),))
        view = inj.view(step)
        if step < 2:
            assert view is None
        else:
            assert view is not None and view.age == 2 and len(view.observations) == 1
            obs = view.observations[0]
            assert obs.age == 2 and not obs.stale
            assert obs.user.dist_to_zone_m == 100.0 - (step - 2)


def test_random_delay_still_uses_the_k_step_old_observation() -> None:
    inj = DelayInjector(3, DelayMode.RANDOM, seed=5)
    for step in range(20):
        inj.send(step, (user("a", float(step)),))
        view = inj.view(step)
        if view is not None:
            assert view.age == 3 and view.observations[0].user.dist_to_zone_m == step - 3


def test_a_lost_frame_falls_back_to_the_newest_delivered_one_with_its_true_age() -> None:
    k, p, seed = 1, 0.5, 1
    # One draw per frame, in order: the same generator says which frames were lost.
    lost = np.random.default_rng(seed).random(200) < p
    inj = DelayInjector(k, DelayMode.DROP, p, seed=seed, max_consecutive_losses=50)
    ages = []
    for step in range(200):
        inj.send(step, (user("a", float(step)),))
        view = inj.view(step)
        delivered = [s for s in range(step - k + 1) if not lost[s]]
        if not delivered:
            assert view is None
            continue
        assert view is not None
        newest = delivered[-1]
        assert view.age == step - newest
        assert [o.user.dist_to_zone_m for o in view.observations] == [float(newest)]
        assert all(o.age == view.age and o.stale == (view.age > k) for o in view.observations)
        ages.append(view.age)
    assert min(ages) == k and max(ages) > k + 2


def test_the_contents_of_a_lost_frame_are_never_used() -> None:
    # Frame 1 (with road users "a" and "b") is lost; frame 0 had "a" only.
    inj = lossy(k=1, losses=3, lost=[False, True, False, False])
    inj.send(0, (user("a", 50.0),))
    inj.send(1, (user("a", 49.0), user("b", 80.0)))
    view = inj.view(1)
    assert view is not None and view.age == 1
    assert [(o.user.id, o.user.dist_to_zone_m) for o in view.observations] == [("a", 50.0)]
    inj.send(2, (user("a", 48.0), user("b", 79.0)))
    view = inj.view(2)
    # Not a word of frame 1, not even "b": it is new to the shield (phantoms cover it).
    assert view is not None and view.age == 2
    assert [(o.user.id, o.user.dist_to_zone_m) for o in view.observations] == [("a", 50.0)]
    inj.send(3, ())
    view = inj.view(3)
    assert view is not None and view.age == 1
    assert [(o.user.id, o.user.dist_to_zone_m) for o in view.observations] == [
        ("a", 48.0),
        ("b", 79.0),
    ]


def test_history_reaches_back_to_the_horizon_and_no_further() -> None:
    k, losses = 2, 3
    horizon = DelayBudget(k, k, DelayMode.DROP.counted_losses(losses)).horizon
    assert horizon == 5
    # Frame 0 delivered, then exactly L lost, then delivered.
    inj = lossy(k, losses, [False, True, True, True, False, False, False])
    for step in range(7):
        inj.send(step, (user("a", float(step)),))
        view = inj.view(step)
        assert not inj.beyond_bound(step)
        if step < k:
            assert view is None
            continue
        assert view is not None
        expected = 0 if step - k < 4 else step - k
        assert view.age == step - expected
        assert view.observations[0].user.dist_to_zone_m == expected
    # At step 5 the view was frame 0, H steps old: the injector still had it.
    assert len(inj._frames) == horizon + 1


def test_more_losses_in_a_row_than_assumed_means_nothing_is_known() -> None:
    k, losses = 1, 2
    # Frame 0 delivered, then L + 1 lost.
    inj = lossy(k, losses, [False, True, True, True, False])
    known = []
    for step in range(5):
        inj.send(step, (user("a", float(step)),))
        known.append((inj.view(step) is not None, inj.beyond_bound(step)))
    # Step 3 reads frame 0 at age H = 3; step 4 would need age 4 > H.
    assert known == [(False, False), (True, False), (True, False), (True, False), (False, True)]


def test_drop_probability_one_sees_nobody_and_is_beyond_the_bound_from_h_on() -> None:
    k, losses = 3, 3
    inj = DelayInjector(k, DelayMode.DROP, 1.0, seed=4, max_consecutive_losses=losses)
    for step in range(30):
        inj.send(step, (user("a", 1.0), user("b", 2.0)))
        assert inj.view(step) is None
        # Until H steps have passed the run has simply not received anything yet.
        assert inj.beyond_bound(step) == (step >= k + losses)


def test_the_horizon_is_k_without_losses() -> None:
    assert DelayInjector(3, DelayMode.FIXED, max_consecutive_losses=3).horizon == 3
    assert DelayInjector(3, DelayMode.RANDOM, max_consecutive_losses=3).horizon == 3
    assert DelayInjector(3, DelayMode.DROP, max_consecutive_losses=3).horizon == 6
    assert DelayInjector(0, DelayMode.DROP, max_consecutive_losses=0).horizon == 0
    assert DelayInjector(3, DelayMode.DROP, 0.1, max_consecutive_losses=2).horizon == 5


def test_road_users_that_left_disappear_after_k_steps() -> None:
    inj = DelayInjector(2)
    inj.send(0, (user("a", 5.0), user("b", 9.0)))
    inj.send(1, (user("b", 8.0),))
    inj.send(2, (user("b", 7.0), user("c", 50.0)))
    view0 = inj.view(2)
    assert view0 is not None and {o.user.id for o in view0.observations} == {"a", "b"}
    inj.send(3, (user("b", 6.0), user("c", 49.0)))
    view1 = inj.view(3)
    # "a" was gone at step 1; "c" is newer than the delay: covered by phantoms.
    assert view1 is not None and {o.user.id for o in view1.observations} == {"b"}
