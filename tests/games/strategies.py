"""Hypothesis strategies for random small games."""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import Csr, Game


def _relation(draw: st.DrawFn, n: int, n_targets: int, allow_empty: bool) -> Csr:
    src, dst = [], []
    for i in range(n):
        targets = draw(
            st.sets(st.integers(0, n_targets - 1), min_size=0 if allow_empty else 1, max_size=3)
        )
        src += [i] * len(targets)
        dst += sorted(targets)
    return Csr.from_pairs(n, np.array(src, dtype=np.int64), np.array(dst, dtype=np.int64))


@st.composite
def games(draw: st.DrawFn) -> Game:
    n_c = draw(st.integers(1, 6))
    n_e = draw(st.integers(1, 6))
    n_labels = draw(st.integers(1, 3))
    ego = tuple(_relation(draw, n_c, n_e, allow_empty=True) for _ in range(n_labels))
    env = _relation(draw, n_e, n_c, allow_empty=False)
    unsafe_c = np.array(draw(st.lists(st.booleans(), min_size=n_c, max_size=n_c)), dtype=bool)
    unsafe_e = np.array(draw(st.lists(st.booleans(), min_size=n_e, max_size=n_e)), dtype=bool)
    # Sparse unsafe sets make for more interesting (non-trivially winning) games.
    unsafe_c &= np.array(draw(st.lists(st.booleans(), min_size=n_c, max_size=n_c)), dtype=bool)
    unsafe_e &= np.array(draw(st.lists(st.booleans(), min_size=n_e, max_size=n_e)), dtype=bool)
    labels = tuple("abc"[:n_labels])
    return Game("random", labels, ego, env, unsafe_c, unsafe_e, 0)


@st.composite
def factored_games(draw: st.DrawFn) -> FactoredGame:
    n_e = draw(st.integers(1, 4))
    n_o = draw(st.integers(1, 4))
    n_labels = draw(st.integers(1, 3))
    ego = tuple(_relation(draw, n_e, n_e + 1, allow_empty=True) for _ in range(n_labels))
    other = _relation(draw, n_o, n_o + 1, allow_empty=False)
    cells = draw(st.lists(st.booleans(), min_size=n_e * n_o, max_size=n_e * n_o))
    sparse = draw(st.lists(st.booleans(), min_size=n_e * n_o, max_size=n_e * n_o))
    unsafe = (np.array(cells) & np.array(sparse)).reshape(n_e, n_o)
    return FactoredGame("random", tuple("abc"[:n_labels]), ego, other, unsafe, (0, 0))
