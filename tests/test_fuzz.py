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
import os
import re
import shutil
import tomllib
from collections.abc import Callable
from pathlib import Path
from typing import Any
from unittest import mock

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st
from hypothesis.errors import InvalidArgument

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
    # Output targets that are not files (issue 22): a FIFO, links to a device and to
    # a folder, a broken link, a read-only folder.
    os.mkfifo(box / "fifo")
    (box / "devlink").symlink_to("/dev/null")
    (box / "dirlink").symlink_to(box / "adir")
    (box / "broken").symlink_to(box / "nowhere" / "x")
    (box / "rodir").mkdir(mode=0o555)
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
ODD_PLACES = ["fifo", "fifo/x.npz", "devlink", "dirlink", "dirlink/x.npz", "broken",
              "broken/x.npz", "rodir", "rodir/x.npz", "/dev/null", "/dev/full", "/dev/zero",
              "/proc/nope/x.npz", "/proc/self/status", "/sys/x.npz", "/"]  # fmt: skip
"""Paths that are devices, pipes, links, read-only or unwritable places."""
paths = st.one_of(
    safe_names,
    st.sampled_from(["README.md", "README.md/x.npz", "adir", "adir/x.npz", "cache", "out.npz"]),
    st.sampled_from(ODD_PLACES),
)
sumo_args = st.lists(
    st.one_of(
        st.sampled_from(["--fcd-output", "--tripinfo-output", "--fcd-output.geo", "--precision",
                         "--device.ssm.probability", "--scale", "--bogus", "--step-length",
                         "--fcd-output=x.xml", "--log", "-e"]),
        paths,
        numbers,
    ),
    min_size=1,
    max_size=4,
).map(" ".join)  # fmt: skip
viewer_urls = st.sampled_from(
    ["rerun+http://127.0.0.1:1/proxy", "rerun+http://127.0.0.1:99999/proxy", "http://x", "",
     "rerun+http://[::1]:1/proxy", "rerun+http://127.0.0.1:x/proxy"]
)  # fmt: skip
caches = st.one_of(st.just("cache"), st.sampled_from(["", "README.md", "new/cache", *ODD_PLACES]))
"""Values of SUMOSHIELD_CACHE."""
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
                "--duration": numbers,
                "--connect": viewer_urls,
                "--spawn": None,
                "--sumo-args": sumo_args,
                "--keep-sumo-files": paths,
                "--ego": st.sampled_from(["reckless", "sumo", "x"]),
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
    plot = st.tuples(st.just(["plot"]), paths.map(lambda s: [s]), st.just([]))
    return st.one_of(synth, run, sweep, verify, view, plot).map(lambda t: [*t[0], *t[1], *t[2]])


def _cli_property(sandbox: Path, argv: list[str], cache: str = "cache") -> None:
    before = set(sandbox.rglob("*"))
    out, err = io.StringIO(), io.StringIO()
    code: int | str = "started"
    with (
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
        contextlib.suppress(Started),
        mock.patch.dict(os.environ, {"SUMOSHIELD_CACHE": cache}),
    ):
        code = main(argv)
    with contextlib.suppress(InvalidArgument):  # outside hypothesis (the odd-place tests)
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
        if p.suffix == ".npz" and p.is_file():  # whatever was written is whole
            load_artifact(p)
    for p in set(sandbox.rglob("*")) - before:  # keep the sandbox as it was
        if p.exists() and p.name not in ("mutated.toml", "mutated.npz"):
            shutil.rmtree(p) if p.is_dir() else p.unlink()


@pytest.fixture
def cli_sandbox(
    sandbox: Path, small_artifact: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> Path:
    monkeypatch.chdir(sandbox)
    monkeypatch.setenv("SUMOSHIELD_CACHE", str(sandbox / "cache"))
    # An empty SUMOSHIELD_CACHE (one of the cases) means $XDG_CACHE_HOME/sumoshield:
    # the test's, not the user's.
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg-cache"))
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
@given(_argv(), caches)
def test_cli_survives_arbitrary_options(cli_sandbox: Path, argv: list[str], cache: str) -> None:
    _cli_property(cli_sandbox, argv, cache)


@pytest.mark.slow
@SLOW
@given(_argv(), caches)
def test_cli_survives_arbitrary_options_long(
    cli_sandbox: Path, argv: list[str], cache: str
) -> None:
    _cli_property(cli_sandbox, argv, cache)


NUL_NAMES = ["\0", "nul\0/x.npz"]
"""Names no file can have (Python raises ValueError for them, not OSError): the
long fuzzer found ``synth ... --out '\\x00'`` escaping as a traceback."""


@pytest.mark.parametrize("target", [*ODD_PLACES, *NUL_NAMES])
@pytest.mark.parametrize(
    "argv",
    [
        ["synth", "shields/paper-gridworld.toml", "--delay", "0", "--out"],
        ["run", "intersection", "--record"],
        ["run", "intersection", "--keep-sumo-files"],
        ["sweep", "sweep-smoke", "--out"],
        ["verify"],
        ["view"],
        ["run"],
    ],
)
def test_every_odd_target_is_clean(cli_sandbox: Path, argv: list[str], target: str) -> None:
    """Each odd place as each kind of output (and input): one line and exit 2, or fine."""
    _cli_property(cli_sandbox, [*argv, target])
    _cli_property(cli_sandbox, ["run", "intersection", "--sumo-args", f"--fcd-output {target}"])


@pytest.mark.parametrize("cache", ["", "README.md", *ODD_PLACES])
def test_every_odd_cache_is_clean(cli_sandbox: Path, cache: str) -> None:
    _cli_property(cli_sandbox, ["synth", "shields/paper-gridworld.toml", "--delay", "0"], cache)
    _cli_property(cli_sandbox, ["run", "intersection"], cache)


# -- demand and network files (XML of every shape) --------------------------------------

NETWORK = DATA_DIR / "networks" / "intersection" / "intersection.net.xml"
EDGES = ["S2C", "C2N", "W2C", "C2E", "E2C", "C2W", "N2C", "C2S"]
DEMAND_SCENARIO = f"""network = {json.dumps(str(NETWORK))}
demand = ["demand.rou.xml"]
duration_s = 60.0

[ego]
route = ["S2C", "C2N"]
depart_s = 10.0
max_speed_mps = 20.0
accel_mps2 = 3.0
decel_mps2 = 4.5
emergency_decel_mps2 = 9.0
target_speed_mps = 13.9
"""
NETWORK_SCENARIO = DEMAND_SCENARIO.replace(
    f"network = {json.dumps(str(NETWORK))}", 'network = "net.net.xml"'
).replace('demand = ["demand.rou.xml"]\n', "")

TAGS = ["routes", "vType", "route", "vehicle", "trip", "flow", "person", "personFlow", "walk",
        "param", "stop", "interval", "additional", "ride", "vTypeDistribution", "x"]  # fmt: skip
ATTRS = ["id", "type", "depart", "edges", "from", "to", "route", "vClass", "accel", "decel",
         "emergencyDecel", "sigma", "tau", "length", "width", "minGap", "maxSpeed", "speedFactor",
         "speedDev", "departPos", "arrivalPos", "departLane", "departSpeed", "begin", "end",
         "period", "number", "probability", "vehsPerHour", "key", "value", "impatience",
         "jmIgnoreFoeProb", "jmDriveAfterRedTime"]  # fmt: skip
attr_values = st.one_of(
    st.sampled_from(EDGES),
    st.lists(st.sampled_from(EDGES), max_size=4).map(" ".join),
    numbers,
    st.sampled_from(["random", "free", "max", "base", "normc(1,0.1,0.2,2)", "uniform(0,1)",
                     "passenger", "pedestrian", "bicycle", "v", "r", "t", "ego", "ego_type"]),
    st.text(max_size=8),
)  # fmt: skip


def _xml_text(s: str) -> str:
    """``s`` as an XML attribute value (characters XML cannot hold dropped)."""
    ok = "".join(c for c in s if c in "\t\n\r" or (" " <= c <= "\ud7ff") or c >= "\ue000")
    return json.dumps(ok.replace("&", "&amp;").replace("<", "&lt;"))[1:-1].replace('\\"', "&quot;")


@st.composite
def elements(draw: st.DrawFn, depth: int = 0) -> str:
    tag = draw(st.sampled_from(TAGS))
    attrs = draw(st.dictionaries(st.sampled_from(ATTRS), attr_values, max_size=5))
    text = " ".join(f'{k}="{_xml_text(v)}"' for k, v in attrs.items())
    children = draw(st.lists(elements(depth + 1), max_size=3)) if depth < 3 else []
    return f"<{tag} {text}>{''.join(children)}</{tag}>" if children else f"<{tag} {text}/>"


@st.composite
def demand_documents(draw: st.DrawFn) -> bytes:
    """A route file: random elements, or one of the odd shapes parsers trip on."""
    shape = draw(st.sampled_from(["elements", "elements", "elements", "deep", "huge", "bomb",
                                  "external", "bytes", "mutated"]))  # fmt: skip
    if shape == "elements":
        body = "".join(draw(st.lists(elements(), max_size=6)))
        return f"<routes>{body}</routes>".encode()
    if shape == "deep":  # nesting far past any recursion limit
        n = draw(st.sampled_from([200, 5000, 100_000]))
        return ("<routes>" + "<vehicle>" * n + "</vehicle>" * n + "</routes>").encode()
    if shape == "huge":  # many road users (a few MB)
        n = draw(st.sampled_from([2000, 30_000]))
        rows = "".join(
            f'<vehicle id="v{i}" depart="{i % 50}"><route edges="W2C C2E"/></vehicle>'
            for i in range(n)
        )
        return f"<routes>{rows}</routes>".encode()
    if shape == "bomb":  # entity expansion ("billion laughs")
        ents = '<!ENTITY a "aaaaaaaaaa">' + "".join(
            f'<!ENTITY {c} "{("&" + p + ";") * 10}">'
            for p, c in zip("abcdefgh", "bcdefghi", strict=True)
        )
        return f'<!DOCTYPE routes [{ents}]><routes><vType id="&i;"/></routes>'.encode()
    if shape == "external":  # an external entity (must not be read)
        return (
            b'<!DOCTYPE routes [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
            b'<routes><vType id="&x;"/></routes>'
        )
    if shape == "bytes":
        return draw(st.binary(max_size=300))
    good = bytearray(b'<routes><vType id="c" accel="2"/><vehicle id="v" depart="0" type="c">'
                     b'<route edges="W2C C2E"/></vehicle></routes>')  # fmt: skip
    for _ in range(draw(st.integers(1, 4))):
        i = draw(st.integers(0, len(good) - 1))
        good[i : i + draw(st.integers(0, 3))] = draw(st.binary(max_size=3))
    return bytes(good)


@st.composite
def networks(draw: st.DrawFn) -> bytes:
    """The bundled network with a few attribute values or bytes changed, or a file of
    another shape (deep, huge, an entity bomb, bytes) where the network should be."""
    if draw(st.integers(0, 4)) == 0:
        return draw(demand_documents())
    text = NETWORK.read_text(encoding="utf-8")
    for _ in range(draw(st.integers(1, 3))):
        if draw(st.booleans()):
            values = re.findall(r'="([^"]*)"', text)
            old = draw(st.sampled_from(values))
            new = _xml_text(draw(st.one_of(numbers, attr_values)))
            text = text.replace(f'"{old}"', f'"{new}"', 1)
        else:
            i = draw(st.integers(0, len(text) - 1))
            text = text[:i] + draw(st.text(max_size=3)) + text[i + draw(st.integers(0, 5)) :]
    return text.encode("utf-8", "replace")


def _demand_property(sandbox: Path, data: bytes) -> None:
    (sandbox / "demand.rou.xml").write_bytes(data)
    path = sandbox / "demand-scenario.toml"
    path.write_text(DEMAND_SCENARIO, encoding="utf-8")
    _must_be_clean(load_scenario, path)


def _network_property(sandbox: Path, data: bytes) -> None:
    (sandbox / "net.net.xml").write_bytes(data)
    path = sandbox / "net-scenario.toml"
    path.write_text(NETWORK_SCENARIO, encoding="utf-8")
    _must_be_clean(load_scenario, path)


@FAST
@given(demand_documents())
def test_demand_files_of_every_shape_are_clean(sandbox: Path, data: bytes) -> None:
    _demand_property(sandbox, data)


@FAST
@given(networks())
def test_damaged_networks_are_clean(sandbox: Path, data: bytes) -> None:
    _network_property(sandbox, data)


@pytest.mark.slow
@SLOW
@given(demand_documents())
def test_demand_files_of_every_shape_are_clean_long(sandbox: Path, data: bytes) -> None:
    _demand_property(sandbox, data)


@pytest.mark.slow
@SLOW
@given(networks())
def test_damaged_networks_are_clean_long(sandbox: Path, data: bytes) -> None:
    _network_property(sandbox, data)
