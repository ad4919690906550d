"""Shields as certificates: check an artifact's tables against the game, in one pass.

A winning region is a *certificate*: whatever produced it, it can be checked
without solving anything. For each delay ``k`` the allowed table defines the
winning region ``W = {knowledge states with a non-empty allowed set}``, and it is
a sound shield exactly when

1. ``W`` excludes every unsafe state (and, in the full-state model, every
   knowledge state whose oldest pending action may reach one);
2. every action allowed at a knowledge state of ``W`` keeps *every* successor
   knowledge state inside ``W`` (so, by induction, the play stays safe forever);
3. ``W`` contains the game's initial state (for some pending actions).

Each condition is one vectorised pass over the table (the check never iterates
to a fixpoint), against the game *rebuilt from the spec*: nothing the artifact
says about the game is trusted. The knowledge-state games are the solver's
(:mod:`sumoshield.games.solve`):

* **full state** — knowledge states ``(s, h)``, ``h = (b, g)`` with ``b`` the
  oldest pending action; the table is ``allowed[s, idx(h)]``, ``idx`` with ``h1``
  most significant. ``(s, (b, g)) ∈ W`` needs round ``b`` from ``s`` to be safe,
  and action ``a`` allowed there needs ``(s', (g, a)) ∈ W`` for every ``s'`` that
  round ``b`` may lead to. At delay 0 the knowledge state is ``s`` and action
  ``a`` needs round ``a`` safe and every successor in ``W``.
* **ego-exact** — knowledge states ``(e, o_old)`` of the delay-0 game whose
  unsafe set is inflated by the other's ``k``-round reachable set
  (:func:`~sumoshield.games.solve.inflate_unsafe`); ``a`` allowed at ``(e, o)``
  needs ``a`` legal, every ego outcome ``(e', o)`` safe and every ``(e', o')``,
  ``o'`` a move of the other from ``o``, in ``W``.

Conditions 1–3 make the table a sound shield; the successor arrays the runtime
uses for forward sets (``round_succ_*``, ``ego_succ_*``, ``other_succ``) are
compared with the rebuilt game as well. The heuristic arrays (``robustness``,
``controllability``) only rank allowed actions and are checked for shape only.
The tables need not be maximally permissive: a smaller certificate is still sound.

:func:`check_structure` is the part that needs no game (shapes, delays, label
bits, index ranges): :class:`~sumoshield.shield.shield.Shield` runs it on every
artifact it wraps, so a truncated or renamed table fails as one line, not as an
``IndexError`` mid-run.

:func:`verify_remembered` is the check a *load* runs: it remembers a passed check
in a small file beside the artifact (:func:`memo_path`) and skips the game's
rebuild and the tables' pass the next time the same content is loaded by the same
checker. Its docstring states what that memo trusts.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import stat
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sumoshield.errors import ArtifactError, SumoShieldError
from sumoshield.games.factored import FactoredGame
from sumoshield.games.game import BoolArray, Game
from sumoshield.games.solve import InfoModel, inflate_unsafe, mask_dtype
from sumoshield.games.spec import ShieldSpec
from sumoshield.inputs import write_atomically
from sumoshield.shield.artifact import MAX_HORIZON, ShieldArtifact

CHUNK_ENTRIES = 1 << 22
"""Gathered entries per chunk of rows (bounds the checker's working memory)."""

CHECKER_VERSION = 1
"""Bump whenever the certificate check changes (or what it rebuilds the game from,
where the spec hash does not already say so): a pass remembered by another
version is not trusted (:func:`verify_remembered`)."""

MEMO_SUFFIX = ".verified"
"""A remembered check of ``x.npz`` is ``x.npz.verified`` (the cache's glob, ``*.npz``,
does not see it)."""

MEMO_FORMAT = "sumoshield-verified"
MEMO_MAX_BYTES = 1 << 16


@dataclass(frozen=True, slots=True)
class DelayCheck:
    """One delay's certificate check: the winning region's size and the time taken."""

    delay: int
    winning: int
    seconds: float


@dataclass(frozen=True, slots=True)
class VerifyReport:
    """A passed check of one artifact against its game."""

    game: str
    info_model: InfoModel
    states: int
    delays: tuple[DelayCheck, ...]
    build_s: float
    seconds: float


def _name(artifact: ShieldArtifact, where: str | None) -> str:
    return where or f"for {artifact.meta.get('game', '?')}"


# -- structure (no game needed) ----------------------------------------------------


def check_structure(artifact: ShieldArtifact, where: str | None = None) -> None:
    """The checks that need no game: what the metadata says the arrays are.

    Delays are ``0 … K`` with one ``allowed_k`` table each; every table has the
    shape its delay and information model imply and no bit beyond the labels;
    the successor arrays index within range; the heuristic arrays have one entry
    per state. Raises :class:`ArtifactError` naming the first failure.
    """
    label = f"Shield artifact {_name(artifact, where)}"
    meta, arrays = artifact.meta, artifact.arrays

    def fail(what: str) -> ArtifactError:
        return ArtifactError(f"{label} {what}; delete it and synthesise it again.")

    labels = meta.get("labels")
    if not isinstance(labels, list) or not 1 <= len(labels) <= 64:
        raise fail("has no valid 'labels' list in its metadata")
    if not all(isinstance(x, str) for x in labels):
        raise fail("has non-string labels in its metadata")
    try:
        model = InfoModel(str(meta.get("info_model")))
    except ValueError:
        raise fail(f"has an unknown information model {meta.get('info_model')!r}") from None
    delays = meta.get("delays")
    if (
        not isinstance(delays, list)
        or not delays
        or delays != list(range(len(delays)))
        or len(delays) > MAX_HORIZON + 1
    ):
        raise fail(f"lists delays {delays!r}; expected 0, 1, ..., K with K <= {MAX_HORIZON}")
    held = sorted(name for name in arrays if name.startswith("allowed_"))
    want = sorted(f"allowed_{k}" for k in delays)
    if held != want:
        raise fail(
            f"holds tables {', '.join(held) or 'none'} but its metadata lists delays "
            f"0..{delays[-1]}"
        )
    n_labels = len(labels)
    dtype = mask_dtype(n_labels)
    tables = [arrays[f"allowed_{k}"] for k in delays]
    for k, t in enumerate(tables):
        if t.dtype != dtype or t.ndim != 2:
            raise fail(f"has table allowed_{k} of type {t.dtype} and {t.ndim} dimensions")
        if n_labels < dtype.itemsize * 8 and np.any(t >> dtype.type(n_labels)):
            raise fail(f"has table allowed_{k} allowing actions beyond its {n_labels} labels")
    winning = meta.get("winning")
    if winning is not None and winning != [int(np.count_nonzero(t)) for t in tables]:
        raise fail("has winning counts in its metadata that do not match its tables")
    # The row counts come from the successor arrays (the game), the tables must fit them.
    if model is InfoModel.FULL_STATE:
        first = arrays.get("round_succ_0")
        n = first.shape[0] if first is not None and first.ndim == 2 else tables[0].shape[0]
        succ = [f"round_succ_{a}" for a in range(n_labels)]
        _check_index_arrays(arrays, succ, n, 0, n, fail)
        for k, t in enumerate(tables):
            if t.shape != (n, n_labels**k):
                raise fail(
                    f"has table allowed_{k} of shape {t.shape}; expected ({n}, {n_labels**k})"
                )
        n_states = n
    else:
        first, other = arrays.get("ego_succ_0"), arrays.get("other_succ")
        n_e = first.shape[0] if first is not None and first.ndim == 2 else tables[0].shape[0]
        n_o = other.shape[0] if other is not None and other.ndim == 2 else tables[0].shape[1]
        _check_index_arrays(arrays, [f"ego_succ_{a}" for a in range(n_labels)], n_e, -1, n_e, fail)
        _check_index_arrays(arrays, ["other_succ"], n_o, -1, n_o, fail)
        for k, t in enumerate(tables):
            if t.shape != (n_e, n_o):
                raise fail(f"has table allowed_{k} of shape {t.shape}; expected ({n_e}, {n_o})")
        n_states = n_e * n_o
    heuristic = meta.get("heuristic")
    if heuristic not in ("robustness", "controllability"):
        raise fail(f"has an unknown heuristic {heuristic!r} in its metadata")
    for name in ("robustness", "controllability"):
        arr = arrays.get(name)
        if arr is None and name != heuristic:
            continue
        if arr is None or arr.shape != (n_states,) or arr.dtype.kind not in "iuf":
            got = "missing" if arr is None else f"of shape {arr.shape}"
            raise fail(f"has heuristic array '{name}' {got}; expected ({n_states},) numbers")


def _check_index_arrays(
    arrays: dict[str, NDArray[Any]],
    names: list[str],
    rows: int,
    lo: int,
    hi_excl: int,
    fail: Callable[[str], ArtifactError],
) -> None:
    """Successor arrays: present, ``rows`` rows of ints, entries in ``[lo, hi_excl]``."""
    for name in names:
        arr = arrays.get(name)
        if arr is None:
            raise fail(f"lacks array '{name}'")
        if arr.ndim != 2 or arr.shape[0] != rows or arr.dtype.kind not in "iu":
            raise fail(f"has array '{name}' of shape {arr.shape}; expected ({rows}, width) ints")
        if arr.size and (int(arr.min()) < lo or int(arr.max()) > hi_excl):
            raise fail(f"has array '{name}' indexing outside [{lo}, {hi_excl}]")


# -- the certificate ------------------------------------------------------------------


def verify_artifact(
    artifact: ShieldArtifact, game: Game | FactoredGame, where: str | None = None
) -> VerifyReport:
    """Check every delay's table of an artifact as a certificate for ``game``.

    Args:
        artifact: The loaded artifact (checksums already checked).
        game: The game rebuilt from the spec: factored for the ego-exact model,
            flat (:meth:`~sumoshield.games.spec.ShieldSpec.build_flat`) for full state.
        where: How to name the artifact in messages (its path).

    Raises:
        ArtifactError: One line naming the delay, the condition that fails, how
            many knowledge states fail it and the first of them.
    """
    start = time.perf_counter()
    check_structure(artifact, where)
    label = f"Shield artifact {_name(artifact, where)}"
    model = InfoModel(artifact.meta["info_model"])
    tables = [artifact.arrays[f"allowed_{k}"] for k in artifact.delays]
    labels = list(artifact.meta["labels"])
    if labels != list(game.labels):
        raise ArtifactError(
            f"{label} has labels {labels}, but game {game.name} has {list(game.labels)}."
        )
    checks = []
    if model is InfoModel.FULL_STATE:
        if not isinstance(game, Game):
            raise TypeError("the full-state model is checked against the flat game")
        _same_arrays(artifact, label, "round_succ", list(game.rounds.succ))
        for k, table in enumerate(tables):
            t0 = time.perf_counter()
            _full_state_delay(label, game, k, table)
            checks.append(DelayCheck(k, int(np.count_nonzero(table)), time.perf_counter() - t0))
        states = game.n_ctrl
    else:
        if not isinstance(game, FactoredGame):
            raise TypeError("the ego-exact model is checked against the factored game")
        ego = [rel.padded(fill=-1) for rel in game.ego_with_sink()]
        other = game.other_with_sink().padded(fill=-1)
        _same_arrays(artifact, label, "ego_succ", ego)
        _same_arrays(artifact, label, "other_succ", [other])
        for k, table in enumerate(tables):
            t0 = time.perf_counter()
            _ego_exact_delay(label, game, ego, other, k, table)
            checks.append(DelayCheck(k, int(np.count_nonzero(table)), time.perf_counter() - t0))
        states = (game.n_ego + 1) * (game.n_other + 1)
    return VerifyReport(game.name, model, states, tuple(checks), 0.0, time.perf_counter() - start)


def game_for(spec: ShieldSpec, model: InfoModel) -> Game | FactoredGame:
    """The game a spec's shield of that model is a certificate for."""
    return spec.build_flat() if model is InfoModel.FULL_STATE else spec.build()


def verify_against_spec(
    artifact: ShieldArtifact, spec: ShieldSpec, where: str | None = None
) -> VerifyReport:
    """Check an artifact against the spec it claims: metadata, then the certificate.

    The game, the spec hash and the information model must be the spec's (a
    stale artifact fails here); then the game is rebuilt from the spec and every
    delay's table is checked (:func:`verify_artifact`).
    """
    check_claims(artifact, spec, where)
    return _check_certificate(artifact, spec, where)


def _check_certificate(
    artifact: ShieldArtifact, spec: ShieldSpec, where: str | None
) -> VerifyReport:
    """The expensive part: the game rebuilt from the spec, every delay's table checked."""
    start = time.perf_counter()
    game = game_for(spec, InfoModel(artifact.meta["info_model"]))
    build_s = time.perf_counter() - start
    report = verify_artifact(artifact, game, where)
    return dataclasses.replace(report, build_s=build_s)


def check_claims(artifact: ShieldArtifact, spec: ShieldSpec, where: str | None = None) -> None:
    """The cheap part of :func:`verify_against_spec`: the structure, and the game,
    spec hash and information model the metadata claims are the spec's."""
    label = f"Shield artifact {_name(artifact, where)}"
    check_structure(artifact, where)
    meta = artifact.meta
    if meta.get("game") != spec.game:
        raise ArtifactError(
            f"{label} is a shield for game {meta.get('game')!r}, but spec {spec.path.name} "
            f"is game {spec.game!r}."
        )
    if meta.get("spec_hash") != spec.spec_hash:
        raise ArtifactError(
            f"{label} was built for spec hash {str(meta.get('spec_hash'))[:16]}, but spec "
            f"{spec.path.name} has {spec.spec_hash[:16]} (the spec or its scenario changed); "
            f"synthesise it again."
        )
    model = InfoModel(meta["info_model"])
    if model not in spec.kind.info_models:
        raise ArtifactError(
            f"{label} uses the {model.value} model, which game {spec.game} does not support."
        )


# -- a passed check, remembered --------------------------------------------------------


def memo_path(path: Path) -> Path:
    """Where a passed check of the artifact at ``path`` is remembered."""
    return path.with_name(path.name + MEMO_SUFFIX)


def memo_key(artifact: ShieldArtifact, spec: ShieldSpec) -> dict[str, Any] | None:
    """What a remembered check must match: the checker's version, the loaded
    content's hash and the spec hash checked against (None: nothing to key by, an
    artifact built in memory)."""
    if artifact.content_hash is None:
        return None
    return {
        "format": MEMO_FORMAT,
        "checker_version": CHECKER_VERSION,
        "content_hash": artifact.content_hash,
        "spec_hash": spec.spec_hash,
    }


def verify_remembered(
    artifact: ShieldArtifact, spec: ShieldSpec, path: Path
) -> VerifyReport | None:
    """:func:`verify_against_spec`, skipped when a pass of the same content is remembered.

    The structure and the metadata's claims (game, spec hash, information model)
    are checked on every load (:func:`check_claims`, cheap). The certificate check
    (the game rebuilt from the spec, one pass per delay) runs only if
    :func:`memo_path` does not hold a pass keyed by :func:`memo_key`: the
    :data:`CHECKER_VERSION`, the spec hash, and the artifact's
    :attr:`~sumoshield.shield.artifact.ShieldArtifact.content_hash` (a hash of
    the metadata as stored, which carries the SHA-256 of every array, each checked
    at load: a changed table, a changed claim or another file changes it). A pass
    is then written beside the artifact, atomically; a memo that cannot be written
    (a read-only cache) only means the check runs again next time.

    Threat model. The memo guards against what the cache meets by accident or
    from a stale tool: a corrupted, truncated, edited or replaced artifact, one
    built for another spec, one checked by an older checker: each is checked
    again, and a failing one is refused. It does **not** guard against someone
    who can write the cache folder on purpose: the memo is not a secret (its key
    is a public hash of the artifact), so whoever forges an artifact can forge a
    matching memo beside it. The cache folder is the user's own
    (``SUMOSHIELD_CACHE`` or ``~/.cache/sumoshield``), writable by nobody else;
    against a writer of it this memo adds nothing, and neither would the
    artifact's own checksums. (Keying it by a secret, say an HMAC whose key lives
    outside the cache, would close that; it is not done.) Where the cache is
    shared with others, run ``sumoshield verify`` on an artifact, which always
    checks, or delete the ``*.verified`` files. The spec hash covers the spec,
    its scenario's derived parameters and the abstraction's version, so a game
    that the code now builds differently is a new spec hash, except for a change
    that bumps none of them: bump :data:`CHECKER_VERSION` then.

    Args:
        artifact: The artifact loaded from ``path``.
        spec: The spec it must implement.
        path: Its file (the memo lives beside it).

    Returns:
        The report of a check that ran now, or None for a remembered pass.

    Raises:
        ArtifactError: As :func:`verify_against_spec`.
    """
    where = str(path)
    check_claims(artifact, spec, where)
    key = memo_key(artifact, spec)
    memo = memo_path(path)
    if key is not None and _read_memo(memo) == key:
        return None
    report = _check_certificate(artifact, spec, where)
    if key is not None:
        _write_memo(memo, {**key, "seconds": round(report.build_s + report.seconds, 6)})
    return report


def _read_memo(memo: Path) -> dict[str, Any] | None:
    """The key fields of a memo file, or None for anything but a small regular JSON file."""
    try:
        fd = os.open(memo, os.O_RDONLY | os.O_NONBLOCK)  # a FIFO put there must not block
    except OSError:
        return None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode) or info.st_size > MEMO_MAX_BYTES:
            return None
        found = json.loads(os.read(fd, MEMO_MAX_BYTES).decode())
    except (OSError, ValueError):
        return None
    finally:
        os.close(fd)
    if not isinstance(found, dict):
        return None
    return {k: found.get(k) for k in ("format", "checker_version", "content_hash", "spec_hash")}


def _write_memo(memo: Path, content: dict[str, Any]) -> None:
    def write(tmp: Path) -> None:
        tmp.write_text(json.dumps(content, sort_keys=True) + "\n")

    with contextlib.suppress(OSError, SumoShieldError):  # else the next load checks again
        write_atomically(memo, write)


def _same_arrays(
    artifact: ShieldArtifact, label: str, prefix: str, expected: list[NDArray[Any]]
) -> None:
    """The artifact's successor arrays are the rebuilt game's."""
    for a, want in enumerate(expected):
        name = prefix if prefix == "other_succ" else f"{prefix}_{a}"
        got = artifact.arrays.get(name)
        if got is None or got.shape != want.shape or not np.array_equal(got, want):
            raise ArtifactError(
                f"{label}: array '{name}' is not the successor relation of the game its "
                "spec builds (a shield for another game or spec); synthesise it again."
            )


def _fail_at(label: str, k: int, what: str, bad: BoolArray, describe: Callable[[int], str]) -> None:
    count = int(np.count_nonzero(bad))
    if count:
        first = int(np.flatnonzero(bad.reshape(-1))[0])
        raise ArtifactError(
            f"{label} is not a certificate: at delay {k}, {count:,} knowledge states {what} "
            f"(first: {describe(first)})."
        )


def _knowledge_state(lo: int, width: int, b: int) -> Callable[[int], str]:
    """Names the ``i``-th entry of a chunk ``(rows from lo) x (g in [0, width))`` under ``b``."""

    def describe(i: int) -> str:
        return f"state {lo + i // width}, history index {b * width + i % width}"

    return describe


def _full_state_delay(label: str, game: Game, k: int, table: NDArray[Any]) -> None:
    """Conditions 1–3 for one delay of the full-state model."""
    r = game.rounds
    n, A = game.n_ctrl, game.n_labels
    dtype = table.dtype
    if table.shape[0] != n:
        raise ArtifactError(
            f"{label} has {table.shape[0]:,} controller states, but game {game.name} has "
            f"{n:,} (a shield for another game or spec)."
        )
    H1 = A ** max(k - 1, 0)
    win = table != 0
    # masks[s, g]: bit a says (s, (g, a)) is in W; the padding row n allows all.
    masks = np.empty((n + 1, H1), dtype=dtype)
    masks[n] = np.iinfo(dtype).max
    if k == 0:
        masks[:n, 0] = np.where(win[:, 0], masks[n, 0], 0)
    else:
        w3 = win.reshape(n, H1, A)
        masks[:n] = 0
        for a in range(A):
            masks[:n] |= w3[:, :, a].astype(dtype) << dtype.type(a)
    t3 = table.reshape(n, A, H1) if k else table
    for b in range(A):
        succ = r.succ[b]
        chunk = max(1, CHUNK_ENTRIES // max(1, succ.shape[1] * H1))
        for lo in range(0, n, chunk):
            rows = slice(lo, min(n, lo + chunk))
            acc = masks[succ[rows, 0]]
            for j in range(1, succ.shape[1]):
                acc &= masks[succ[rows, j]]
            if k == 0:
                # The knowledge state is s; action b needs round b safe, successors in W.
                bit = (table[rows, 0] >> dtype.type(b)) & 1 != 0
                ok = r.safe_move[b][rows] & (acc[:, 0] != 0)
                _fail_at(
                    label,
                    k,
                    f"allow action {game.labels[b]!r} into an unsafe state or out of the "
                    "winning region",
                    bit & ~ok,
                    _knowledge_state(lo, 1, 0),
                )
                continue
            here = t3[rows, b, :]
            _fail_at(
                label,
                k,
                f"are winning although the pending action {game.labels[b]!r} may reach an "
                "unsafe state",
                (here != 0) & ~r.safe_move[b][rows, None],
                _knowledge_state(lo, H1, b),
            )
            _fail_at(
                label,
                k,
                "allow an action with a successor outside the winning region",
                (here & ~acc) != 0,
                _knowledge_state(lo, H1, b),
            )
    if not win[game.initial].any():
        raise ArtifactError(
            f"{label} is not a certificate: at delay {k} the initial state {game.initial} "
            "is not winning for any pending actions."
        )


def _ego_exact_delay(
    label: str,
    game: FactoredGame,
    ego: list[NDArray[Any]],
    other: NDArray[Any],
    k: int,
    table: NDArray[Any],
) -> None:
    """Conditions 1–3 for one delay of the ego-exact model."""
    n_e, n_o = game.n_ego + 1, game.n_other + 1
    if table.shape != (n_e, n_o):
        raise ArtifactError(
            f"{label} has tables of shape {table.shape}, but game {game.name} has "
            f"({n_e}, {n_o}) (a shield for another game or spec)."
        )
    unsafe = inflate_unsafe(game, k)
    win = table != 0

    def at(i: int) -> str:
        return f"ego {i // n_o}, other {i % n_o}"

    _fail_at(label, k, "are winning although unsafe (with the delay's inflation)", win & unsafe, at)
    # env_ok[e', o]: the ego's outcome (e', o) is safe and every move of the other stays in W.
    win_ext = np.hstack([win, np.ones((n_e, 1), dtype=bool)])
    o_idx = np.where(other >= 0, other, n_o)
    env_ok = np.empty((n_e + 1, n_o), dtype=bool)
    env_ok[n_e] = True  # padding of the ego's successor rows
    chunk = max(1, CHUNK_ENTRIES // max(1, n_o * other.shape[1]))
    for lo in range(0, n_e, chunk):
        rows = slice(lo, min(n_e, lo + chunk))
        env_ok[rows] = ~unsafe[rows] & win_ext[rows][:, o_idx].all(axis=2)
    for a, succ in enumerate(ego):
        legal: BoolArray = np.asarray((succ >= 0).any(axis=1))
        e_idx = np.where(succ >= 0, succ, n_e)
        dt = table.dtype
        bit = (table >> dt.type(a)) & 1 != 0
        ok = np.empty((n_e, n_o), dtype=bool)
        chunk = max(1, CHUNK_ENTRIES // max(1, n_o * succ.shape[1]))
        for lo in range(0, n_e, chunk):
            rows = slice(lo, min(n_e, lo + chunk))
            ok[rows] = env_ok[e_idx[rows]].all(axis=1) & legal[rows, None]
        _fail_at(
            label,
            k,
            f"allow action {game.labels[a]!r} with an unsafe outcome or a successor outside "
            "the winning region",
            bit & ~ok,
            at,
        )
    e0, o0 = game.initial
    if not bool(table[e0, o0]):
        raise ArtifactError(
            f"{label} is not a certificate: at delay {k} the initial state "
            f"(ego {e0}, other {o0}) is not winning."
        )
