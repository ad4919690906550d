"""An independent brute-force solver: knowledge games built from the definitions.

Written for clarity, not speed: explicit knowledge states in Python sets and the
plain greatest-fixpoint iteration. It shares no code with the fast solver except
the game's adjacency arrays.
"""

from __future__ import annotations

from itertools import product

from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import Game

Knowledge = tuple[int, tuple[int, ...]]


def _rounds(game: Game) -> tuple[dict[tuple[int, int], set[int]], dict[tuple[int, int], bool]]:
    succ: dict[tuple[int, int], set[int]] = {}
    safe: dict[tuple[int, int], bool] = {}
    for s in range(game.n_ctrl):
        for a in range(game.n_labels):
            outcomes = [int(t) for t in game.ego[a].row(s)]
            safe[(s, a)] = (
                bool(outcomes)
                and not game.unsafe_ctrl[s]
                and not any(game.unsafe_env[t] for t in outcomes)
            )
            succ[(s, a)] = {int(x) for t in outcomes for x in game.env.row(t)}
    return succ, safe


def full_state(game: Game, k: int) -> dict[Knowledge, frozenset[int]]:
    """Allowed actions of every winning knowledge state ``(s, h)``, ``|h| = k``."""
    succ, safe = _rounds(game)
    labels = range(game.n_labels)
    if k == 0:
        win = {s for s in range(game.n_ctrl) if not game.unsafe_ctrl[s]}
        while True:
            new = {s for s in win if any(safe[(s, a)] and succ[(s, a)] <= win for a in labels)}
            if new == win:
                break
            win = new
        return {
            (s, ()): frozenset(a for a in labels if safe[(s, a)] and succ[(s, a)] <= win)
            for s in win
        }

    def allowed(q: Knowledge, region: set[Knowledge]) -> frozenset[int]:
        s, h = q
        return frozenset(
            a for a in labels if all((s2, (*h[1:], a)) in region for s2 in succ[(s, h[0])])
        )

    region = {
        (s, h) for s in range(game.n_ctrl) for h in product(labels, repeat=k) if safe[(s, h[0])]
    }
    while True:
        new = {q for q in region if allowed(q, region)}
        if new == region:
            break
        region = new
    return {q: allowed(q, region) for q in region}


def ego_exact(game: FactoredGame, k: int) -> dict[tuple[int, int], frozenset[int]]:
    """Allowed actions per ``(e, o_old)``: the other's last ``k`` moves are unseen.

    The real state is ``(e, path)`` with ``path`` the other's states from ``k``
    rounds ago to now; the shield sees ``(e, path[0])``, so its belief is every
    path of ``k`` moves from ``path[0]``. Parts include their passed states.
    """
    n_e, n_o = game.n_ego + 1, game.n_other + 1
    ego = game.ego_with_sink()
    other = game.other_with_sink()
    unsafe = game.unsafe_with_sinks()
    labels = range(len(game.labels))

    def paths(o: int, length: int) -> list[tuple[int, ...]]:
        out = [(o,)]
        for _ in range(length):
            out = [(*p, int(x)) for p in out for x in other.row(p[-1])]
        return out

    belief = {o: paths(o, k) for o in range(n_o)}

    def allowed(e: int, o: int, region: set[tuple[int, int]]) -> frozenset[int]:
        acts = []
        for a in labels:
            outcomes = [int(x) for x in ego[a].row(e)]
            if not outcomes:
                continue
            ok = True
            for e2 in outcomes:
                for p in belief[o]:
                    if unsafe[e2, p[-1]]:
                        ok = False
                    # next round the shield sees the path's second state
                    nxt = p[1] if k > 0 else None
                    for o2 in other.row(p[-1]):
                        seen = nxt if nxt is not None else int(o2)
                        if (e2, seen) not in region:
                            ok = False
            if ok:
                acts.append(a)
        return frozenset(acts)

    region = {
        (e, o)
        for e in range(n_e)
        for o in range(n_o)
        if not any(unsafe[e, p[-1]] for p in belief[o])
    }
    while True:
        new = {(e, o) for (e, o) in region if allowed(e, o, region)}
        if new == region:
            break
        region = new
    return {(e, o): allowed(e, o, region) for (e, o) in region}
