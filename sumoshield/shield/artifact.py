"""Shield artifacts: numpy arrays plus JSON metadata in one ``.npz`` file.

An artifact never holds pickled objects (it is loaded with
``allow_pickle=False``), so a shield file cannot run code. The metadata records
what the arrays mean (game, spec hash, information model, delays, labels,
solver version) and a SHA-256 of every array; :func:`load_artifact` checks all of
it and fails closed with an :class:`~sumoshield.errors.ArtifactError` on a
corrupt, truncated or mismatched file. Files are written atomically (a
temporary file in the same folder, then a rename).

The cache (:func:`cache_dir`) keys artifacts by spec hash, information model and
largest delay, so the runtime finds precomputed shields without synthesising.
"""

from __future__ import annotations

import hashlib
import json
import os
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from sumoshield.errors import ArtifactError
from sumoshield.inputs import check_output_path, make_dir, write_atomically

FORMAT = "sumoshield-shield"
FORMAT_VERSION = 1

MAX_HORIZON = 12
"""The largest delay ``K`` an artifact holds (it is solved for delays ``0 .. K``): the
one limit that a run's delay budget (:class:`~sumoshield.sim.budget.DelayBudget`, whose
horizon is its bound plus the lost frames in drop mode), scenario validation,
synthesis, the CLI's ``synth --delay`` and the certificate check all read."""


@dataclass(frozen=True, eq=False)
class ShieldArtifact:
    """A synthesised shield: metadata and named arrays.

    Attributes:
        meta: What the arrays mean (and, once saved, every array's SHA-256).
        arrays: The tables and successor relations.
        content_hash: For an artifact read from a file, a BLAKE2b of its metadata
            exactly as stored: the metadata lists every array's SHA-256, shape and
            dtype, all checked against the loaded arrays, so this names everything
            that was loaded (what :func:`~sumoshield.shield.verify.verify_remembered`
            keys a passed certificate check by). None for one built in memory.
    """

    meta: dict[str, Any]
    arrays: dict[str, NDArray[Any]]
    content_hash: str | None = None

    @property
    def delays(self) -> list[int]:
        return list(self.meta["delays"])

    @property
    def max_delay(self) -> int:
        return max(self.delays)

    @property
    def nbytes(self) -> int:
        """About the size of its file (``np.savez`` stores the arrays uncompressed)."""
        return sum(int(a.nbytes) for a in self.arrays.values())


def _digest(arr: NDArray[Any]) -> str:
    return hashlib.sha256(np.ascontiguousarray(arr).data).hexdigest()


def save_artifact(artifact: ShieldArtifact, path: Path) -> Path:
    """Write atomically; returns the path."""
    path = check_output_path(Path(path), "shield artifact path")
    make_dir(path.parent, "shield artifact folder")
    meta = dict(artifact.meta)
    meta["format"] = FORMAT
    meta["format_version"] = FORMAT_VERSION
    meta["arrays"] = {
        name: {"sha256": _digest(a), "shape": list(a.shape), "dtype": a.dtype.str}
        for name, a in artifact.arrays.items()
    }
    blob = np.frombuffer(json.dumps(meta, sort_keys=True).encode(), dtype=np.uint8)

    def write(tmp: Path) -> None:
        with tmp.open("wb") as fh:  # a file object: np.savez would add ".npz" to a name
            np.savez(fh, meta=blob, **artifact.arrays)  # type: ignore[arg-type]

    return write_atomically(path, write)


def load_artifact(path: Path, expect: dict[str, Any] | None = None) -> ShieldArtifact:
    """Load and validate an artifact.

    Args:
        path: The ``.npz`` file.
        expect: Metadata values that must match (e.g. ``spec_hash``, ``info_model``).
    """
    path = Path(path)
    if path.is_dir():
        raise ArtifactError(f"Shield artifact {path} is a directory; a .npz file is required.")
    if path.exists() and not path.is_file():
        raise ArtifactError(
            f"Shield artifact {path} is not a regular file (a device, pipe or socket)."
        )
    if not path.is_file():
        raise ArtifactError(f"Shield artifact {path} does not exist.")
    try:
        # A damaged .npy header can make numpy's parser warn as well as fail.
        with warnings.catch_warnings(), np.load(path, allow_pickle=False) as npz:
            warnings.simplefilter("ignore")
            if not hasattr(npz, "files"):
                raise ValueError("not an .npz archive")
            raw = bytes(npz["meta"])
            meta = json.loads(raw.decode())
            arrays = {name: npz[name] for name in npz.files if name != "meta"}
    except Exception as exc:
        # The file is untrusted input, and numpy's zip and .npy header readers raise
        # a zoo of types on damage (ValueError, BadZipFile, EOFError, but also
        # tokenize.TokenError, SyntaxError, struct.error, NotImplementedError ...).
        detail = " ".join(f"{type(exc).__name__}: {exc}".split())[:200]
        raise ArtifactError(f"Shield artifact {path} is corrupt or truncated ({detail}).") from None
    if not isinstance(meta, dict):
        raise ArtifactError(f"Shield artifact {path} has metadata that is not a JSON object.")
    if meta.get("format") != FORMAT or meta.get("format_version") != FORMAT_VERSION:
        raise ArtifactError(
            f"Shield artifact {path} has format {meta.get('format')!r} version "
            f"{meta.get('format_version')!r}; expected {FORMAT!r} version {FORMAT_VERSION}."
        )
    listed = meta.get("arrays", {})
    if not isinstance(listed, dict) or set(listed) != set(arrays):
        raise ArtifactError(f"Shield artifact {path} does not hold the arrays its metadata lists.")
    for name, info in listed.items():
        arr = arrays[name]
        if not isinstance(info, dict) or arr.dtype.hasobject:
            raise ArtifactError(f"Shield artifact {path}: array '{name}' is not described.")
        if list(arr.shape) != info.get("shape") or arr.dtype.str != info.get("dtype"):
            raise ArtifactError(
                f"Shield artifact {path}: array '{name}' has the wrong shape or type."
            )
        if _digest(arr) != info.get("sha256"):
            raise ArtifactError(f"Shield artifact {path}: array '{name}' fails its checksum.")
    for key, want in (expect or {}).items():
        if meta.get(key) != want:
            raise ArtifactError(
                f"Shield artifact {path} was built for {key}={meta.get(key)!r}, "
                f"but {want!r} is required."
            )
    return ShieldArtifact(meta, arrays, hashlib.blake2b(raw, digest_size=32).hexdigest())


def cache_dir() -> Path:
    """Where synthesised shields are kept: ``$SUMOSHIELD_CACHE`` or ``~/.cache/sumoshield``."""
    env = os.environ.get("SUMOSHIELD_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "sumoshield"


def cache_name(game: str, spec_hash: str, info_model: str, max_delay: int) -> str:
    return f"{game}-{spec_hash[:16]}-{info_model}-k{max_delay}.npz"


def cached_candidates(game: str, spec_hash: str, info_model: str, delay: int) -> list[Path]:
    """Cached artifacts whose names say they cover ``delay``, smallest largest-delay first."""
    folder = cache_dir()
    if not folder.is_dir():
        return []
    prefix = f"{game}-{spec_hash[:16]}-{info_model}-k"
    found: list[tuple[int, Path]] = []
    for p in folder.glob(prefix + "*.npz"):
        try:
            k = int(p.name[len(prefix) : -len(".npz")])
        except ValueError:
            continue
        if k >= delay:
            found.append((k, p))
    return [p for _, p in sorted(found)]


def find_cached(game: str, spec_hash: str, info_model: str, delay: int) -> Path | None:
    """The cached artifact with the smallest largest-delay that covers ``delay``."""
    found = cached_candidates(game, spec_hash, info_model, delay)
    return found[0] if found else None
