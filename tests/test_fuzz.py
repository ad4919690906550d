"""A fuzzer: no input crashes the loaders or the CLI, and nothing is left half-written.

Properties (hypothesis), each in a fast default version and a long ``slow`` one:

* arbitrary bytes as a scenario, shield spec, sweep file or shield artifact;
* arbitrary TOML documents (keys drawn from the real ones and random ones);
* mutated versions of every bundled scenario, spec and sweep file (values replaced
  by values of any type, keys deleted or renamed, bytes flipped or cut);
* arbitrary option values on every subcommand, through ``sumoshield.cli.main``.

A loader either returns or raises a :class:`SumoShieldError` whose message is one
line; the CLI returns 0, or 2 with exactly one line on stderr and no traceback,
and leaves no temporary file behind. The CLI runs in a sandbox folder (relative
paths land there) with its own shield cache; the long jobs (synthesis, a SUMO
run, a sweep) are replaced by stand-ins once every check before them has passed:
``synthesize`` returns a real precomputed artifact, ``run`` and ``run_sweep``
stop the command as "started".
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import shutil
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from sumoshield.cli import main
from sumoshield.data import DATA_DIR
from sumoshield.errors import SumoShieldError
from sumoshield.games.spec import load_spec
from sumoshield.shield.artifact import load_artifact, save_artifact
from sumoshield.shield.shield import Shield
from sumoshield.shield.synth import synthesize
from sumoshield.sim.scenario import load_scenario
from sumoshield.sweep.config import load_sweep

SCENARIOS = sorted(
    p for p in (DATA_DIR / "scenarios").glob("*.toml") if not p.stem.startswith("sweep")
)
SWEEPS = sorted((DATA_DIR / "scenarios").glob("sweep-*.toml"))
SPECS = sorted((DATA_DIR / "shields").glob("*.toml"))

FAST = settings(
    max_examples=60,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)
SLOW = settings(
    max_examples=1500,
    deadline=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


# -- TOML documents ------------------------------------------------------------------


def _keys_of(doc: Any, out: set[str]) -> set[str]:
    if isinstance(doc, dict):
        for k, v in doc.items():
            out.add(k)
            _keys_of(v, out)
    elif isinstance(doc, list):
        for v in doc:
            _keys_of(v, out)
    return out


def _bundled_docs() -> dict[Path, dict[str, Any]]:
    return {p: tomllib.loads(p.read_text()) for p in [*SCENARIOS, *SWEEPS, *SPECS]}


KNOWN_KEYS = sorted(set().union(*(_keys_of(d, set()) for d in _bundled_docs().values())))

keys = st.one_of(
    st.sampled_from(KNOWN_KEYS), st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=8)
)
scalars = st.one_of(
    st.integers(-(2**63), 2**63 - 1),
    st.integers(-3, 600),
    st.floats(allow_nan=True, allow_infinity=True),
    st.booleans(),
    st.text(max_size=12),
    st.sampled_from(["intersection", "crosswalk", "pyproject.toml", "README.md", ".", "", "-1"]),
    st.sampled_from([*(str(p) for p in SCENARIOS), "networks", "shields", "scenarios/x.toml"]),
)
values = st.recursive(
    scalars,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(keys, inner, max_size=4),
    max_leaves=12,
)
documents = st.dictionaries(keys, values, max_size=8)


def _toml_key(k: str) -> str:
    bare = k and all(c.isalnum() or c in "_-" for c in k) and k.isascii()
    return k if bare else _toml_string(k)


def _toml_string(s: str) -> str:
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return _toml_string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return "{" + ", ".join(f"{_toml_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"


def to_toml(doc: dict[str, Any]) -> str:
    """A TOML document (inline tables and arrays only) that parses back to ``doc``."""
    return "".join(f"{_toml_key(k)} = {_toml_value(v)}\n" for k, v in doc.items())


def _paths(doc: Any, prefix: tuple[Any, ...] = ()) -> list[tuple[Any, ...]]:
    out = []
    items = (
        doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else []
    )
    for k, v in items:
        out.append((*prefix, k))
        out.extend(_paths(v, (*prefix, k)))
    return out


@st.composite
def mutated(draw: st.DrawFn, source: Path) -> bytes:
    """A bundled file with a few mutations: structural (values, keys) or on its bytes."""
    text = source.read_text()
    doc = tomllib.loads(text)
    params = doc.get("parameters")
    if isinstance(params, dict) and "scenario" in params:
        # Keep the spec's relative scenario path valid from the sandbox.
        params["scenario"] = str((source.parent / params["scenario"]).resolve())
    if draw(st.booleans()):
        for _ in range(draw(st.integers(1, 3))):
            paths = _paths(doc)
            if not paths:
                break
            path = draw(st.sampled_from(paths))
            parent: Any = doc
            for step in path[:-1]:
                parent = parent[step]
            op = draw(st.sampled_from(["set", "set", "delete", "rename"]))
            if op == "set":
                parent[path[-1]] = draw(values)
            elif op == "delete" and isinstance(parent, dict):
                del parent[path[-1]]
            elif op == "rename" and isinstance(parent, dict):
                parent[draw(keys)] = parent.pop(path[-1])
        return to_toml(doc).encode()
    data = bytearray(to_toml(doc).encode())
    for _ in range(draw(st.integers(1, 4))):
        if not data:
            break
        i = draw(st.integers(0, len(data) - 1))
        op = draw(st.sampled_from(["flip", "cut", "insert"]))
        if op == "flip":
            data[i] = draw(st.integers(0, 255))
        elif op == "cut":
            del data[i : i + draw(st.integers(1, 40))]
        else:
            data[i:i] = draw(st.binary(max_size=8))
    return bytes(data)


# -- the loaders, in-process -----------------------------------------------------------


def _artifact_loader(path: Path) -> object:
    return Shield(load_artifact(path), where=str(path))


LOADERS: dict[str, Callable[[Path], object]] = {
    "scenario": load_scenario,
    "spec": load_spec,
    "sweep": load_sweep,
    "artifact": _artifact_loader,
}


def _must_be_clean(load: Callable[[Path], object], path: Path) -> None:
    try:
        load(path)
    except SumoShieldError as exc:
        message = str(exc)
        assert message and "\n" not in message, message
        event(f"refused: {type(exc).__name__}")
    else:
        event("loaded")


@pytest.fixture(scope="module")
def sandbox(tmp_path_factory: pytest.TempPathFactory) -> Path:
    box = tmp_path_factory.mktemp("fuzz")
    (box / "README.md").write_text("a file where a folder may be expected\n")
    (box / "adir").mkdir()
    (box / "cache").mkdir()
    return box


@pytest.fixture(scope="module")
def small_artifact(sandbox: Path) -> Path:
    """A real artifact (the gridworld at delay 0) for the artifact loaders and ``verify``."""
    spec = load_spec(DATA_DIR / "shields" / "paper-gridworld.toml")
    return save_artifact(synthesize(spec, 0)[0], sandbox / "grid-k0.npz")


def _bytes_property(sandbox: Path, kind: str, data: bytes) -> None:
    path = sandbox / f"bytes-{kind}.toml"
    path.write_bytes(data)
    _must_be_clean(LOADERS[kind], path)


def _document_property(sandbox: Path, kind: str, doc: dict[str, Any]) -> None:
    path = sandbox / f"doc-{kind}.toml"
    path.write_text(to_toml(doc), encoding="utf-8")
    _must_be_clean(LOADERS[kind], path)


def _mutation_property(sandbox: Path, kind: str, data: bytes) -> None:
    path = sandbox / f"mutated-{kind}.toml"
    path.write_bytes(data)
    _must_be_clean(LOADERS[kind], path)


def _artifact_property(sandbox: Path, small: Path, edits: list[tuple[int, int, int]]) -> None:
    data = bytearray(small.read_bytes())
    for pos, value, cut in edits:
        if not data:
            break
        i = pos % len(data)
        if cut:
            del data[i : i + cut]
        else:
            data[i] = value
    path = sandbox / "mutated.npz"
    path.write_bytes(bytes(data))
    _must_be_clean(_artifact_loader, path)


kinds = st.sampled_from(["scenario", "spec", "sweep"])
bundled = st.sampled_from(
    [(p, "scenario") for p in SCENARIOS]
    + [(p, "sweep") for p in SWEEPS]
    + [(p, "spec") for p in SPECS]
)
edits = st.lists(
    st.tuples(st.integers(0, 2**20), st.integers(0, 255), st.sampled_from([0, 0, 0, 1, 64])),
    min_size=1,
    max_size=6,
)


@FAST
@given(st.sampled_from([*LOADERS]), st.binary(max_size=300))
def test_loaders_survive_arbitrary_bytes(sandbox: Path, kind: str, data: bytes) -> None:
    _bytes_property(sandbox, kind, data)


@FAST
@given(kinds, documents)
def test_loaders_survive_arbitrary_toml(sandbox: Path, kind: str, doc: dict[str, Any]) -> None:
    _document_property(sandbox, kind, doc)


@FAST
@given(bundled.flatmap(lambda pk: st.tuples(st.just(pk[1]), mutated(pk[0]))))
def test_loaders_survive_mutated_bundled_files(sandbox: Path, case: tuple[str, bytes]) -> None:
    _mutation_property(sandbox, *case)


@FAST
@given(edits)
def test_artifact_loader_survives_damage(
    sandbox: Path, small_artifact: Path, changes: list[tuple[int, int, int]]
) -> None:
    _artifact_property(sandbox, small_artifact, changes)


@pytest.mark.slow
@SLOW
@given(st.sampled_from([*LOADERS]), st.binary(max_size=2000))
def test_loaders_survive_arbitrary_bytes_long(sandbox: Path, kind: str, data: bytes) -> None:
    _bytes_property(sandbox, kind, data)


@pytest.mark.slow
@SLOW
@given(kinds, documents)
def test_loaders_survive_arbitrary_toml_long(sandbox: Path, kind: str, doc: dict[str, Any]) -> None:
    _document_property(sandbox, kind, doc)


@pytest.mark.slow
@SLOW
@given(bundled.flatmap(lambda pk: st.tuples(st.just(pk[1]), mutated(pk[0]))))
def test_loaders_survive_mutated_bundled_files_long(sandbox: Path, case: tuple[str, bytes]) -> None:
    _mutation_property(sandbox, *case)


@pytest.mark.slow
@SLOW
@given(edits)
def test_artifact_loader_survives_damage_long(
    sandbox: Path, small_artifact: Path, changes: list[tuple[int, int, int]]
) -> None:
    _artifact_property(sandbox, small_artifact, changes)


# -- the CLI, in-process ---------------------------------------------------------------


class Started(Exception):
    """A stand-in job was reached: every check before it passed."""


safe_names = st.text("abcdefghijklmnopqrstuvwxyz0123456789._-", min_size=0, max_size=12)
numbers = st.one_of(
    st.integers(-(2**70), 2**70).map(str),
    st.integers(-2, 14).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["inf", "-inf", "nan", "1e309", "0", "-0", " 3", "0x10", "1_000", ""]),
)
paths = st.one_of(
    safe_names,
    st.sampled_from(["README.md", "README.md/x.npz", "adir", "adir/x.npz", "cache", "out.npz"]),
)
option_values = st.one_of(numbers, paths, st.text(max_size=8))


def _options(spec: dict[str, st.SearchStrategy[str] | None]) -> st.SearchStrategy[list[str]]:
    """Some of the options (flags when the strategy is None), in any order."""

    @st.composite
    def build(draw: st.DrawFn) -> list[str]:
        names = draw(st.lists(st.sampled_from(sorted(spec)), unique=True, max_size=len(spec)))
        argv: list[str] = []
        for name in names:
            strategy = spec[name]
            argv.append(name)
            if strategy is not None:
                argv.append(draw(st.one_of(strategy, option_values)))
        return argv

    return build()


def _files(kind: list[Path]) -> st.SearchStrategy[str]:
    return st.one_of(st.sampled_from([str(p) for p in kind]), paths, st.just("mutated.toml"))


def _argv() -> st.SearchStrategy[list[str]]:
    models = st.sampled_from(["ego-exact", "full-state", "partial"])
    synth = st.tuples(
        st.just(["synth"]),
        _files(SPECS).map(lambda s: [s]),
        _options(
            {
                "--delay": numbers,
                "--info-model": models,
                "--out": paths,
                "--max-memory": numbers,
                "--json": None,
            }
        ),
    )
    run = st.tuples(
        st.just(["run"]),
        st.one_of(st.sampled_from(["intersection", "crosswalk"]), _files(SCENARIOS)).map(
            lambda s: [s]
        ),
        _options(
            {
                "--delay": numbers,
                "--seed": numbers,
                "--density": numbers,
                "--no-shield": None,
                "--info-model": models,
                "--others": st.sampled_from(["sumo", "stress", "x"]),
                "--shield": _files(SPECS),
                "--shield-delay": numbers,
                "--allow-unsound": None,
                "--record": paths,
                "--json": None,
            }
        ),
    )
    sweep = st.tuples(
        st.just(["sweep"]),
        _files(SWEEPS).map(lambda s: [s]),
        _options(
            {
                "--workers": numbers,
                "--backend": st.sampled_from(["local", "dask", "x"]),
                "--scheduler": st.sampled_from(["tcp://127.0.0.1:1", ""]),
                "--out": paths,
                "--record-interventions": None,
                "--no-progress": None,
            }
        ),
    )
    verify = st.tuples(
        st.just(["verify"]),
        st.one_of(st.just("grid-k0.npz"), st.just("mutated.npz"), paths).map(lambda s: [s]),
        _options({"--spec": _files(SPECS), "--json": None}),
    )
    view = st.tuples(st.just(["view"]), paths.map(lambda s: [s]), st.just([]))
    return st.one_of(synth, run, sweep, verify, view).map(lambda t: [*t[0], *t[1], *t[2]])


def _cli_property(sandbox: Path, argv: list[str]) -> None:
    before = set(sandbox.rglob("*"))
    out, err = io.StringIO(), io.StringIO()
    code: int | str = "started"
    with (
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
        contextlib.suppress(Started),
    ):
        code = main(argv)
    event(f"{argv[0]}: {'exit ' if code != 'started' else ''}{code}")
    lines = err.getvalue().splitlines()
    assert "Traceback" not in err.getvalue()
    assert code in (0, 2, "started"), (argv, code, lines)
    if code == 2:
        assert len(lines) == 1 and lines[0].startswith("sumoshield"), (argv, lines)
    new = set(sandbox.rglob("*")) - before
    left = [p for p in new if p.name.endswith(".tmp")]
    assert not left, (argv, left)
    if code == 2:  # a refused command writes no file (folders it made may stay)
        assert not [p for p in new if p.is_file()], (argv, new)
    for p in new:
        if p.suffix == ".npz":  # whatever was written is whole
            load_artifact(p)
    for p in set(sandbox.rglob("*")) - before:  # keep the sandbox as it was
        if p.exists() and p.name not in ("mutated.toml", "mutated.npz"):
            shutil.rmtree(p) if p.is_dir() else p.unlink()


@pytest.fixture
def cli_sandbox(sandbox: Path, small_artifact: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(sandbox)
    monkeypatch.setenv("SUMOSHIELD_CACHE", str(sandbox / "cache"))
    grid_spec = load_spec(DATA_DIR / "shields" / "paper-gridworld.toml")
    stand_in = synthesize(grid_spec, 0)

    def fake_synthesize(*args: object, **kwargs: object) -> object:
        return stand_in

    def started(*args: object, **kwargs: object) -> None:
        raise Started

    monkeypatch.setattr("sumoshield.cli.synthesize", fake_synthesize)
    monkeypatch.setattr("sumoshield.runtime.loop.run", started)
    monkeypatch.setattr("sumoshield.sweep.driver.run_sweep", started)
    monkeypatch.delenv("DISPLAY", raising=False)  # view: print how to open, never a viewer
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    (sandbox / "mutated.toml").write_text(SCENARIOS[0].read_text())
    shutil.copy(small_artifact, sandbox / "mutated.npz")
    return sandbox


@FAST
@given(_argv())
def test_cli_survives_arbitrary_options(cli_sandbox: Path, argv: list[str]) -> None:
    _cli_property(cli_sandbox, argv)


@pytest.mark.slow
@SLOW
@given(_argv())
def test_cli_survives_arbitrary_options_long(cli_sandbox: Path, argv: list[str]) -> None:
    _cli_property(cli_sandbox, argv)
