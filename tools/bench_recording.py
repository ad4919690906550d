"""Time a recorded run against the unrecorded one: the cost of ``--record``.

Usage::

    uv run python tools/bench_recording.py [SCENARIO] [--seed S] [--reps N]
        [--send-every-s S] [--no-shield]

Same scenario and seed for both; one warm-up run of each first (shield loading,
network parsing, the rerun import and its first blueprint are one-off costs of a
process, reported separately), then ``N`` alternating pairs. Prints the median
wall time of each, their ratio (target <= 1.3), the same for CPU time (all
threads of this process: steadier than wall time on a shared machine), the
per-step overhead, the size of the recording and the load average.
"""

from __future__ import annotations

import argparse
import os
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
    parser.add_argument("--send-every-s", type=float, default=None, help="default: the sink's")
    parser.add_argument("--no-shield", action="store_true")
    args = parser.parse_args(argv)
    config = RunConfig(
        load_scenario(args.scenario).with_overrides(seed=args.seed), shielded=not args.no_shield
    )
    from sumoshield.record.sink import SEND_EVERY_S

    send_every = SEND_EVERY_S if args.send_every_s is None else args.send_every_s
    out = Path(tempfile.mkdtemp(prefix="bench-recording-")) / "run.rrd"

    def plain() -> tuple[float, float]:
        start, cpu = time.perf_counter(), time.process_time()
        run(config, quiet=True)
        return time.perf_counter() - start, time.process_time() - cpu

    def recorded() -> tuple[float, float]:
        from sumoshield.record import RerunSink

        start, cpu = time.perf_counter(), time.process_time()
        run(config, RerunSink(out, send_every_s=send_every), quiet=True)
        return time.perf_counter() - start, time.process_time() - cpu

    plain()
    first = recorded()[0]
    bare: list[float] = []
    rec: list[float] = []
    bare_cpu: list[float] = []
    rec_cpu: list[float] = []
    for _ in range(args.reps):
        wall, cpu = plain()
        bare.append(wall)
        bare_cpu.append(cpu)
        wall, cpu = recorded()
        rec.append(wall)
        rec_cpu.append(cpu)
    steps = run(config, quiet=True).steps
    b, r = statistics.median(bare), statistics.median(rec)
    state = "unshielded" if args.no_shield else "shielded"
    print(f"{args.scenario} seed {args.seed} ({state}), {steps} decision steps, ", end="")
    print(f"sent every {send_every:g} s of wall time")
    for name, t in (("unrecorded", b), ("recorded  ", r)):
        per_step = t / steps * 1e6
        print(f"  {name}: median {t * 1000:.1f} ms over {args.reps} runs ({per_step:.0f} us/step)")
    print(f"  ratio recorded/unrecorded: {r / b:.2f}x (target <= 1.3x)", end="")
    print(f"; overhead {(r - b) / steps * 1e6:.0f} us/step")
    bc, rc = statistics.median(bare_cpu), statistics.median(rec_cpu)
    print(f"  CPU time (all threads): {bc * 1000:.1f} ms unrecorded, {rc * 1000:.1f} ms ", end="")
    print(f"recorded, ratio {rc / bc:.2f}x")
    print(f"  first recorded run in this process (rerun import, blueprint): {first * 1000:.0f} ms")
    print(f"  recording size: {out.stat().st_size / 1024:.0f} KiB")
    load = ", ".join(f"{v:.2f}" for v in os.getloadavg())
    print(f"  load average (1, 5, 15 min): {load} on {os.cpu_count()} CPUs")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
