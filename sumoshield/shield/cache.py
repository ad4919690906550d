"""The shield cache used as a cache: a bad entry is set aside, never trusted or fatal.

:func:`load_cached` tries the cached artifacts that cover a delay, smallest
first. Each is checked before use: checksums and metadata
(:func:`~sumoshield.shield.artifact.load_artifact`), its delays against its name
and its tables (:func:`~sumoshield.shield.verify.check_structure`), and, unless
``verify=False``, the tables as a certificate against the game rebuilt from the
spec (:func:`~sumoshield.shield.verify.verify_remembered`: a pass is remembered
beside the file, so the next load of the same content skips it). A file that fails
is renamed to ``<name>.bad`` with one line on stderr saying why and which command
rebuilds it, and the next candidate is tried; with none left the caller
synthesises a fresh one.

(This lives beside :mod:`.artifact` rather than in it: it returns a
:class:`~sumoshield.shield.shield.Shield`, whose module imports :mod:`.artifact`.)
"""

from __future__ import annotations

import contextlib
import os
import sys
from pathlib import Path
from typing import TextIO

from sumoshield.errors import ArtifactError
from sumoshield.games.solve import InfoModel
from sumoshield.games.spec import ShieldSpec
from sumoshield.inputs import check_output_dir, one_line
from sumoshield.shield.artifact import cache_dir, cached_candidates, load_artifact
from sumoshield.shield.shield import Shield
from sumoshield.shield.verify import memo_path, verify_remembered


def load_cached(
    spec: ShieldSpec,
    info_model: InfoModel,
    min_delay: int,
    verify: bool = True,
    stream: TextIO | None = None,
) -> Shield | None:
    """The smallest valid cached shield of a spec covering ``min_delay``, or None.

    Args:
        spec: The spec the shield must implement.
        info_model: Its information model.
        min_delay: The largest delay the caller needs.
        verify: Check the tables as a certificate (one pass per delay; see
            ``tools/bench_verify.py`` for its cost). Without it, the checksums,
            metadata and table shapes are still checked.
        stream: Where the set-aside notes go (stderr).

    Raises:
        ConfigError: If no valid shield is cached and the cache folder cannot
            take a new one (checked before the caller synthesises).
    """
    for path in cached_candidates(spec.game, spec.spec_hash, info_model.value, min_delay):
        if not path.is_file():
            continue  # another process set it aside meanwhile
        try:
            return _check(path, spec, info_model, verify)
        except ArtifactError as exc:
            set_aside(path, str(exc), rebuild_command(spec, info_model, path), stream)
    check_output_dir(cache_dir(), "shield cache folder (SUMOSHIELD_CACHE)")
    return None


def _check(path: Path, spec: ShieldSpec, info_model: InfoModel, verify: bool) -> Shield:
    artifact = load_artifact(
        path, {"game": spec.game, "spec_hash": spec.spec_hash, "info_model": info_model.value}
    )
    named = int(path.stem.rsplit("-k", 1)[1])
    if artifact.max_delay != named:
        raise ArtifactError(
            f"Shield artifact {path} holds delays 0..{artifact.max_delay}, but its name says "
            f"0..{named}."
        )
    shield = Shield(artifact, where=str(path))
    if verify:
        verify_remembered(artifact, spec, path)
    return shield


def rebuild_command(spec: ShieldSpec, info_model: InfoModel, path: Path) -> str:
    """The command that writes a fresh artifact to ``path``."""
    k = path.stem.rsplit("-k", 1)[1]
    return f"sumoshield synth {spec.path} --delay {k} --info-model {info_model.value}"


def set_aside(path: Path, reason: str, rebuild: str, stream: TextIO | None = None) -> Path:
    """Rename a bad cache file to ``<name>.bad`` and say so in one line."""
    bad = path.with_name(path.name + ".bad")
    try:
        os.replace(path, bad)
        done = f"renamed it to {bad.name}"
    except OSError as exc:
        done = f"could not rename it ({exc.strerror}); delete it"
    with contextlib.suppress(OSError):  # its remembered check, if any, no longer applies
        memo_path(path).unlink(missing_ok=True)
    line = (
        f"sumoshield: set aside a bad cached shield: {reason.rstrip('.')}; {done}; "
        f"the next valid one or a fresh synthesis is used (`{rebuild}` rebuilds it)."
    )
    print(one_line(line), file=stream or sys.stderr)
    return bad
