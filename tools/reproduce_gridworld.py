"""Reproduce the paper's gridworld Table 2: the treasure experiment on park2.

Synthesises the full-state shields of delays 0..3 once (both heuristics), then
plays every delay with every correction and prints mean score and mean
interventions per play beside the paper's Table 2 and the reference log's
replacement row, plus collisions with the kid (must be 0).

    uv run python tools/reproduce_gridworld.py                  # 100 plays x 2000 half-moves
    uv run python tools/reproduce_gridworld.py --plays 10 --json
    uv run python tools/reproduce_gridworld.py --strict-robot   # policy sensitivity check

Corrections: ``robustness`` and ``controllability`` (best forward-set mean),
``random`` (a uniformly random allowed move, the issue's baseline) and
``resample`` (the robot's own policy redrawn over the allowed moves: what the
reference's "trivial strategy" row actually does).
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from sumoshield.gridworld.correction import Correction
from sumoshield.gridworld.experiment import (
    TreasureConfig,
    TreasureResult,
    paper_setup,
    run_treasure,
)

DELAYS = (0, 1, 2, 3)

# Paper, Table 2 (safety-shielding-under-delayed-observation.tex, tab:exp3; copied in
# ../shared/spec/paper-games.md, "Published figures"): mean of 100 plays of 2000 half-moves.
PAPER_SCORE = {
    Correction.ROBUSTNESS: (42.5, 34.3, 31.5, 26.8),
    Correction.CONTROLLABILITY: (41.3, 33.9, 31.8, 27.5),
}
PAPER_INTERVENTIONS = {
    Correction.ROBUSTNESS: (90.9, 107.5, 114.1, 122.0),
    Correction.CONTROLLABILITY: (85.0, 95.9, 106.9, 122.7),
}
# ../shared/reference/logs/exp3.txt, "Game results for trivial strategy, 100 rounds
# with 2000 steps each": totals over 100 plays at delta = 0, 2, 4, 6 (half-moves).
REFERENCE_RANDOM_SCORE = (5007 / 100, 3604 / 100, 3462 / 100, 3018 / 100)
REFERENCE_RANDOM_INTERVENTIONS = (11741 / 100, 15044 / 100, 16012 / 100, 18224 / 100)


def reference(correction: Correction, metric: str) -> tuple[float, ...] | None:
    """The published figures a row is compared with (None: no counterpart)."""
    if correction.heuristic:
        return (PAPER_SCORE if metric == "score" else PAPER_INTERVENTIONS)[correction]
    return REFERENCE_RANDOM_SCORE if metric == "score" else REFERENCE_RANDOM_INTERVENTIONS


def cell(ours: float, ref: float | None) -> str:
    if ref is None:
        return f"{ours:7.1f}{'':17}"
    return f"{ours:7.1f} / {ref:6.1f} ({(ours - ref) / ref:+4.0%})"


def print_table(
    results: dict[tuple[Correction, int], TreasureResult], corrections: list[Correction]
) -> None:
    head = "".join(f"{'delay ' + str(k):>25}" for k in DELAYS)
    print(f"{'':32}{head}")
    print(f"{'':32}" + f"{'ours / reference (diff)':>25}" * len(DELAYS))
    for metric in ("score", "interventions"):
        for corr in corrections:
            ref = reference(corr, metric)
            means = [float(getattr(results[corr, k], metric).mean()) for k in DELAYS]
            row = "".join(f"{cell(m, ref[i] if ref else None):>25}" for i, m in enumerate(means))
            print(f"{metric + ', ' + corr.value:32}{row}")
    print("reference: paper Table 2 (robustness, controllability); exp3.txt 'trivial strategy'")
    print("  (random, resample; the reference resamples its policy over the allowed moves)")
    for corr in corrections:
        col = sum(int(results[corr, k].collisions.sum()) for k in DELAYS)
        fail = sum(int(results[corr, k].fail_closed.sum()) for k in DELAYS)
        print(f"collisions with the kid, {corr.value}: {col} (fail-closed moves: {fail})")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plays", type=int, default=100)
    parser.add_argument("--half-moves", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="print JSON instead of the table")
    parser.add_argument(
        "--strict-robot",
        action="store_true",
        help="robot weight 1/(1+d)^3 instead of the reference's 1/max(1,d)^3 (analysis only)",
    )
    args = parser.parse_args()
    start = time.perf_counter()
    setup, report = paper_setup(max(DELAYS), strict_robot=args.strict_robot)
    synth_s = time.perf_counter() - start
    corrections = list(Correction)
    results: dict[tuple[Correction, int], TreasureResult] = {}
    play_start = time.perf_counter()
    for k in DELAYS:
        for corr in corrections:
            cfg = TreasureConfig(k, corr, args.plays, args.half_moves, args.seed)
            results[corr, k] = run_treasure(setup, cfg)
    play_s = time.perf_counter() - play_start
    ties = {
        f"{c.value} delay {k}": setup.shields.tie_fraction(c, k)
        for c in corrections
        if c.heuristic
        for k in DELAYS
    }
    if args.json:
        out = {
            "plays": args.plays,
            "half_moves": args.half_moves,
            "seed": args.seed,
            "strict_robot": args.strict_robot,
            "synthesis_s": synth_s,
            "synthesis_per_delay_s": [s.seconds for s in report.strategies],
            "play_s": play_s,
            "results": [r.summary() for r in results.values()],
            "tie_fraction": ties,
        }
        json.dump(out, sys.stdout, indent=2)
        print()
        return 0
    print(
        f"Gridworld park2, treasure experiment: {args.plays} plays x {args.half_moves} half-moves "
        f"({(args.half_moves + 1) // 2} robot moves), seed {args.seed}"
        + (", strict robot" if args.strict_robot else "")
    )
    print_table(results, corrections)
    print(
        "corrections with a tied best score (label order decides): "
        + ", ".join(f"{k} {v:.0%}" for k, v in ties.items())
    )
    n_cfg = len(results)
    print(
        f"synthesis (delays 0-3, both heuristics) {synth_s:.1f} s; plays {play_s:.1f} s for "
        f"{n_cfg} configurations ({play_s / (n_cfg * args.plays) * 1000:.1f} ms per play)"
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
