"""Time a recorded run against the unrecorded one: the cost of ``--record``.

Usage::

    uv run python tools/bench_recording.py [SCENARIO] [--seed S] [--reps N]
        [--flush-every K] [--no-shield]

Same scenario and seed for both; one warm-up run of each first (shield loading,
network parsing, the rerun import and its first blueprint are one-off costs of a
process, reported separately), then ``N`` alternating pairs. Prints the median
wall time of each, their ratio (target <= 1.3), the per-step overhead and the
size of the recording.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from sumoshield.runtime.loop import RunConfig, run
from sumoshield.sim.scenario import load_scenario


def main(argv: list[str] | None = None) -> int:
    """Run the benchmark and print what it measured."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", nargs="?", default="intersection")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--reps", type=int, default=7)
    parser.add_argument("--flush-every", type=int, default=None, help="default: the sink's")
    parser.add_argument("--no-shield", action="store_true")
    args = parser.parse_args(argv)
    config = RunConfig(
        load_scenario(args.scenario).with_overrides(seed=args.seed), shielded=not args.no_shield
    )
    from sumoshield.record.sink import FLUSH_EVERY

    flush_every = FLUSH_EVERY if args.flush_every is None else args.flush_every
    out = Path(tempfile.mkdtemp(prefix="bench-recording-")) / "run.rrd"

    def plain() -> float:
        start = time.perf_counter()
        run(config, quiet=True)
        return time.perf_counter() - start

    def recorded() -> float:
        from sumoshield.record import RerunSink

        start = time.perf_counter()
        run(config, RerunSink(out, flush_every=flush_every), quiet=True)
        return time.perf_counter() - start

    plain()
    first = recorded()
    bare: list[float] = []
    rec: list[float] = []
    for _ in range(args.reps):
        bare.append(plain())
        rec.append(recorded())
    steps = run(config, quiet=True).steps
    b, r = statistics.median(bare), statistics.median(rec)
    state = "unshielded" if args.no_shield else "shielded"
    print(f"{args.scenario} seed {args.seed} ({state}), {steps} decision steps, ", end="")
    print(f"flush every {flush_every}")
    for name, t in (("unrecorded", b), ("recorded  ", r)):
        per_step = t / steps * 1e6
        print(f"  {name}: median {t * 1000:.1f} ms over {args.reps} runs ({per_step:.0f} us/step)")
    print(f"  ratio recorded/unrecorded: {r / b:.2f}x (target <= 1.3x)", end="")
    print(f"; overhead {(r - b) / steps * 1e6:.0f} us/step")
    print(f"  first recorded run in this process (rerun import, blueprint): {first * 1000:.0f} ms")
    print(f"  recording size: {out.stat().st_size / 1024:.0f} KiB")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
