"""The ``sumoshield`` command line.

Every deliberate error (:class:`~sumoshield.errors.SumoShieldError`) becomes one
line on stderr and exit status 2. With ``--json`` a command prints exactly one
JSON object on stdout and nothing else; progress goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import NoReturn

from sumoshield import inputs
from sumoshield.data import SHIELDS_DIR, locate
from sumoshield.errors import ConfigError, SumoShieldError
from sumoshield.games.solve import DelayedStrategy, InfoModel
from sumoshield.games.spec import KINDS, ShieldSpec, parse_spec
from sumoshield.shield.artifact import (
    MAX_HORIZON,
    ShieldArtifact,
    cache_dir,
    cache_name,
    load_artifact,
    save_artifact,
)
from sumoshield.shield.synth import stderr_log, synthesize


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


class OneLineParser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line on stderr and exit status 2.

    argparse prints the whole usage block before its message; the CLI's contract is
    one line per error, naming the option and what is allowed.
    """

    def error(self, message: str) -> NoReturn:
        print(f"{self.prog}: error: {inputs.one_line(' '.join(message.split()))}", file=sys.stderr)
        raise SystemExit(2)


def load_synth_spec(value: Path) -> ShieldSpec:
    """``synth``'s spec: what :func:`~sumoshield.abstraction.kinds.load_any_spec` reads,
    but a spec of the paper's games without importing the SUMO abstraction (its scenario,
    network and geometry modules are a tenth of a second of a synthesis' start-up)."""
    path = locate(value, "shields")
    raw = inputs.read_toml(path, "Shield spec")
    game = raw.get("game")
    if isinstance(game, str) and game in KINDS:
        return parse_spec(raw, path, KINDS)
    from sumoshield.abstraction.kinds import ALL_KINDS  # reads networks for SUMO specs

    return parse_spec(raw, path, ALL_KINDS)


def cmd_synth(args: argparse.Namespace) -> int:
    spec = load_synth_spec(Path(args.spec))
    model = InfoModel(args.info_model) if args.info_model else None
    # Refuse an unwritable destination before solving, not after.
    if args.out:
        inputs.check_output_path(Path(args.out), "--out path")
    else:
        inputs.check_output_dir(cache_dir(), "shield cache folder (SUMOSHIELD_CACHE)")

    def progress(s: DelayedStrategy) -> None:
        print(f"delay {s.delay}: {s.winning:,} winning in {s.seconds:.3f} s", file=sys.stderr)

    artifact, report = synthesize(spec, args.delay, model, args.max_memory, progress, stderr_log)
    out = (
        Path(args.out)
        if args.out
        else cache_dir()
        / cache_name(spec.game, spec.spec_hash, report.info_model.value, args.delay)
    )
    stderr_log(f"writing {artifact.nbytes / 1e6:,.1f} MB to {out}")
    save_artifact(artifact, out)
    summary = {
        "game": spec.game,
        "states": report.states,
        "unsafe": report.unsafe,
        "info_model": report.info_model.value,
        "delays": [
            {"delay": s.delay, "winning": s.winning, "seconds": round(s.seconds, 4)}
            for s in report.strategies
        ],
        "peak_rss_mb": round(peak_rss_mb(), 1),
        "artifact": str(out),
    }
    if args.json:
        print(json.dumps(summary))
    else:
        print(
            f"{spec.game}: {report.states:,} states, {report.unsafe:,} unsafe, "
            f"{report.info_model.value} model"
        )
        for d in summary["delays"]:  # type: ignore[attr-defined]
            print(
                f"  delay {d['delay']}: {d['winning']:,} winning knowledge states, {d['seconds']} s"
            )
        print(f"  peak memory {summary['peak_rss_mb']} MB; artifact {out}")
    return 0


def claimed_spec(artifact: ShieldArtifact, path: Path) -> Path:
    """The bundled spec an artifact's metadata names (``shields/<spec_file>``)."""
    name = artifact.meta.get("spec_file")
    if not isinstance(name, str) or not name or Path(name).name != name:
        raise ConfigError(f"Shield artifact {path} names no spec file; pass --spec.")
    spec = SHIELDS_DIR / name
    if not spec.is_file():
        raise ConfigError(
            f"Shield artifact {path} claims spec {name}, which is not in {SHIELDS_DIR}; "
            "pass --spec (the spec file, or the scenario of a shield = 'auto' shield)."
        )
    return spec


def verify_spec(value: str, artifact: ShieldArtifact) -> ShieldSpec:
    """``verify --spec``: a spec file, a bundled spec, or a scenario (its shield's spec,
    derived in memory for ``shield = "auto"``)."""
    from sumoshield.abstraction.binding import ShieldCache, shield_spec_for
    from sumoshield.abstraction.kinds import load_any_spec
    from sumoshield.sim.scenario import load_scenario

    path = locate(value, "shields")
    if path.suffix == ".toml" and {"network", "ego"} <= inputs.read_toml(path, "Spec").keys():
        model = InfoModel(str(artifact.meta.get("info_model", InfoModel.EGO_EXACT.value)))
        return ShieldCache().spec(shield_spec_for(load_scenario(path), model, None))
    return load_any_spec(path)


def cmd_verify(args: argparse.Namespace) -> int:
    from sumoshield.shield.verify import verify_against_spec

    path = Path(args.shield)
    artifact = load_artifact(path)
    spec = verify_spec(args.spec, artifact) if args.spec else None
    if spec is None:
        from sumoshield.abstraction.kinds import load_any_spec  # SUMO specs read their network

        spec = load_any_spec(claimed_spec(artifact, path))
    report = verify_against_spec(artifact, spec, where=str(path))
    summary = {
        "artifact": str(path),
        "spec": str(spec.path),
        "game": report.game,
        "info_model": report.info_model.value,
        "states": report.states,
        "delays": [
            {"delay": d.delay, "winning": d.winning, "seconds": round(d.seconds, 4)}
            for d in report.delays
        ],
        "build_s": round(report.build_s, 4),
        "seconds": round(report.seconds, 4),
        "peak_rss_mb": round(peak_rss_mb(), 1),
    }
    if args.json:
        print(json.dumps(summary))
        return 0
    winning = ", ".join(f"{d.winning:,}" for d in report.delays)
    print(
        f"{path}: a certificate for {spec.path.name} ({report.info_model.value}, "
        f"{report.states:,} states) at delays 0..{report.delays[-1].delay} "
        f"(winning {winning}); checked in {report.seconds:.2f} s after building the game "
        f"in {report.build_s:.2f} s; peak memory {summary['peak_rss_mb']} MB"
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="sumoshield", description="Delay-resilient safety shields for SUMO simulations."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    synth = sub.add_parser("synth", help="solve a shield spec for delays 0..K, write an artifact")
    synth.add_argument("spec", help="shield spec TOML (e.g. shields/paper-intersection.toml)")
    synth.add_argument(
        "--delay",
        type=inputs.int_in(0, MAX_HORIZON),
        default=3,
        help="largest delay K in decision steps (a step is the spec's round_s, or its "
        "scenario's decision_period_s: 0.5 s in the bundled traffic specs, so 3 = 1.5 s); "
        "solved for every delay 0..K",
    )
    synth.add_argument(
        "--info-model",
        choices=[m.value for m in InfoModel],
        help="what the delay hides from the shield: ego-exact = only the other road users; "
        "full-state = the whole state (default: the spec's info_model)",
    )
    synth.add_argument("--out", help="artifact path (default: the shield cache)")
    synth.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    synth.add_argument(
        "--max-memory",
        type=inputs.memory_bytes,
        default=None,
        metavar="GIB",
        help="refuse requests estimated to need more (default: 3/4 of RAM)",
    )
    synth.set_defaults(func=cmd_synth)

    verify = sub.add_parser(
        "verify", help="check a shield artifact as a certificate for its spec's game"
    )
    verify.add_argument("shield", metavar="SHIELD.npz", help="a shield artifact")
    verify.add_argument(
        "--spec",
        help="the spec it claims to implement, or the scenario of a shield = 'auto' shield "
        "(default: the spec its metadata names)",
    )
    verify.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    verify.set_defaults(func=cmd_verify)

    from sumoshield import commands  # the SUMO-facing commands, kept apart

    commands.register(sub)
    return parser


def joined_option_values(argv: Sequence[str], options: tuple[str, ...]) -> list[str]:
    """``--opt VALUE`` as ``--opt=VALUE`` for options whose value starts with ``-``.

    argparse takes ``--sumo-args --fcd-output=x.xml`` for two options and refuses
    it ("expected one argument"); a value of ``--sumo-args`` is always SUMO options.
    """
    out: list[str] = []
    tokens = list(argv)
    i = 0
    while i < len(tokens):
        if tokens[i] in options and i + 1 < len(tokens):
            out.append(f"{tokens[i]}={tokens[i + 1]}")
            i += 2
        else:
            out.append(tokens[i])
            i += 1
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = joined_option_values(sys.argv[1:] if argv is None else argv, ("--sumo-args",))
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help (0) or a usage error (2, one line printed)
        return exc.code if isinstance(exc.code, int) else 2
    try:
        code: int = args.func(args)
    except SumoShieldError as exc:
        print(f"sumoshield: error: {inputs.one_line(str(exc))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sumoshield: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `sumoshield plot DIR | head -1`: the reader has gone
        # Point stdout at /dev/null so the interpreter's last flush does not raise again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 141  # the shell's status for a pipe closed under a writer (128 + SIGPIPE)
    return code


if __name__ == "__main__":
    sys.exit(main())
