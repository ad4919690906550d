"""The ``sumoshield`` command line.

Every deliberate error (:class:`~sumoshield.errors.SumoShieldError`) becomes one
line on stderr and exit status 2. With ``--json`` a command prints exactly one
JSON object on stdout and nothing else; progress goes to stderr.
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
from collections.abc import Sequence
from pathlib import Path

from sumoshield.errors import SumoShieldError
from sumoshield.games.solve import DelayedStrategy, InfoModel
from sumoshield.shield.artifact import cache_dir, cache_name, save_artifact
from sumoshield.shield.synth import stderr_log, synthesize


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _memory_bytes(text: str) -> int:
    try:
        gib = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number of GiB, got {text!r}") from None
    if gib <= 0:
        raise argparse.ArgumentTypeError(f"must be positive, got {text!r}")
    return int(gib * 2**30)


def _delay(text: str) -> int:
    try:
        k = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an int in [0, 12], got {text!r}") from None
    if not 0 <= k <= 12:
        raise argparse.ArgumentTypeError(f"must be an int in [0, 12], got {text!r}")
    return k


def cmd_synth(args: argparse.Namespace) -> int:
    from sumoshield.abstraction.kinds import load_any_spec  # reads networks for SUMO specs

    spec = load_any_spec(Path(args.spec))
    model = InfoModel(args.info_model) if args.info_model else None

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


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="sumoshield", description="Delay-resilient safety shields for SUMO simulations."
    )
    sub = parser.add_subparsers(dest="command", required=True)

    synth = sub.add_parser("synth", help="solve a shield spec for delays 0..K, write an artifact")
    synth.add_argument("spec", help="shield spec TOML (e.g. shields/paper-intersection.toml)")
    synth.add_argument("--delay", type=_delay, default=3, help="largest delay K in rounds")
    synth.add_argument("--info-model", choices=[m.value for m in InfoModel])
    synth.add_argument("--out", help="artifact path (default: the shield cache)")
    synth.add_argument("--json", action="store_true", help="print one JSON object on stdout")
    synth.add_argument(
        "--max-memory",
        type=_memory_bytes,
        default=None,
        metavar="GIB",
        help="refuse requests estimated to need more (default: 3/4 of RAM)",
    )
    synth.set_defaults(func=cmd_synth)

    from sumoshield import commands  # the SUMO-facing commands, kept apart

    commands.register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        code: int = args.func(args)
    except SumoShieldError as exc:
        print(f"sumoshield: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("sumoshield: interrupted", file=sys.stderr)
        return 130
    return code


if __name__ == "__main__":
    sys.exit(main())
