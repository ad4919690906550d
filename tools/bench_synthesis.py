"""Benchmark shield synthesis: seconds per delay, whole process, peak memory.

Each configuration runs in a fresh process (``python -m sumoshield.cli synth
--json``), so "whole process" includes interpreter start, imports, building the
game, solving, heuristics and writing the artifact. Ratios compare with the
reference figures of ``paper-games.md``: the paper's Table 1 (AMD Ryzen 9 5900,
unoptimised build) and the reference implementation built with ``g++ -O2`` on
this machine kind.

    uv run python tools/bench_synthesis.py            # the issue's table
    uv run python tools/bench_synthesis.py --quick    # skip car delay 5
    uv run python tools/bench_synthesis.py --gridworld-series   # the paper's figure only

``--gridworld-series`` times, in this process, the series of the paper's
synthesis-time figure on park2 (maximally permissive strategy, robustness and
controllability shields, delays 0..3) against the reference log ``exp2.txt``.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from sumoshield.data import LAYOUTS_DIR

REPO = Path(__file__).resolve().parents[1]

PAPER_TABLE1 = {"paper-intersection": [1.5, 13, 48, 167], "paper-crosswalk": [0.8, 9, 34, 119]}
REFERENCE_O2 = {  # solve delays 0-3 total, whole process, peak GB
    "paper-intersection": (44.5, 85.0, 6.9),
    "paper-crosswalk": (27.2, 46.0, 4.1),
}
GRID_REFERENCE_LAST_STEP_S = 304.0  # exp2.txt: delta 6 (delay 3) alone
GRID_REFERENCE_POST_S = 2065.0  # exp2.txt: safety strategy delta 6 post-processing


@dataclass(frozen=True)
class Case:
    label: str
    spec: str
    delay: int
    info_model: str
    target_s: float | None
    target_gb: float | None = None


CASES = [
    Case("car full-state", "paper-intersection", 3, "full-state", 2.0, 1.5),
    Case("car ego-exact", "paper-intersection", 3, "ego-exact", None),
    Case("car ego-exact k=10", "paper-intersection", 10, "ego-exact", 1.0),
    Case("pedestrian full-state", "paper-crosswalk", 3, "full-state", 1.5),
    Case("gridworld park2 full-state", "paper-gridworld", 3, "full-state", 10.0),
    Case("car full-state k=5", "paper-intersection", 5, "full-state", 60.0, 8.0),
]


def run(case: Case, out_dir: Path) -> dict[str, object]:
    cmd = [
        sys.executable,
        "-m",
        "sumoshield.cli",
        "synth",
        f"shields/{case.spec}.toml",
        "--delay",
        str(case.delay),
        "--info-model",
        case.info_model,
        "--json",
        "--out",
        str(out_dir / f"{case.spec}-{case.info_model}-{case.delay}.npz"),
    ]
    start = time.perf_counter()
    proc = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, check=True)
    wall = time.perf_counter() - start
    result: dict[str, object] = json.loads(proc.stdout)
    result["wall_s"] = wall
    return result


# ../shared/reference/logs/exp2.txt (park2, the reference's half-move deltas 0..6): seconds
# of each "strategy delta = d" step, of each "safety strategy delta = d" and
# "controllability strategy delta = d" post-processing step (the best corrective action
# for every knowledge state), and of "populate controllability vector".
EXP2_STRATEGY_STEP_S = (0.042, 0.127, 0.256, 3.523, 8.68, 113.888, 304.251)
EXP2_SAFETY_POST_S = (0.284, 0.766, 5.422, 8.081, 111.534, 158.497, 2064.9)
EXP2_CONTROL_POST_S = (0.375, 0.37, 5.132, 8.395, 110.66, 158.645, 2070.96)
EXP2_SAFETY_VECTOR_S = 0.005
EXP2_CONTROL_VECTOR_S = 2.557
GRID_CONTROL_MAX_DELAY = 3  # the paper's cut-off d_max (rounds; the reference's delta 6)


def gridworld_series() -> None:
    """The paper's synthesis-time figure on park2, ours against ``exp2.txt``.

    Ours, per delay ``k`` (rounds): the solver step for ``k`` alone and the
    maximally permissive strategy of ``k`` (steps ``0..k``); the robustness shield
    (strategy of ``k`` plus ``phi_r``); the controllability shield (steps
    ``0..max(k, d_max)`` plus ``phi_c``). The reference's delay ``k`` is its delta
    ``2k``, reached through deltas ``0..2k``; its shields add a post-processing
    pass that stores the best corrective action of every knowledge state, which we
    compute on demand at run time instead (cached per visited knowledge state).
    """
    from sumoshield.games.heuristics import controllability, robustness
    from sumoshield.games.paper import Layout, gridworld
    from sumoshield.games.solve import FullStateSolver

    start = time.perf_counter()
    game = gridworld(Layout.load(LAYOUTS_DIR / "park2.txt")).game
    build_s = time.perf_counter() - start
    strategies = list(FullStateSolver(game).solve(GRID_CONTROL_MAX_DELAY))
    step = [s.seconds for s in strategies]
    t0 = time.perf_counter()
    robustness(game, strategies[0].allowed[:, 0] != 0)
    phi_r_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    controllability(strategies, GRID_CONTROL_MAX_DELAY)
    phi_c_s = time.perf_counter() - t0
    ref_cum = [sum(EXP2_STRATEGY_STEP_S[: d + 1]) for d in range(len(EXP2_STRATEGY_STEP_S))]
    print(
        f"gridworld park2 synthesis series ({game.n_states:,} states; build {build_s:.2f} s, "
        f"phi_r {phi_r_s * 1000:.1f} ms, phi_c {phi_c_s * 1000:.1f} ms), reference: exp2.txt"
    )
    print(
        f"{'delay':>5} {'winning':>10} | {'step ours':>9} {'ref':>8} {'ratio':>6} | "
        f"{'strategy':>8} {'ref':>8} {'ratio':>6} | {'robust.':>8} {'ref':>8} {'ratio':>6} | "
        f"{'control.':>8} {'ref':>8} {'ratio':>6}"
    )
    cmax = 2 * GRID_CONTROL_MAX_DELAY
    for k, strat in enumerate(strategies):
        d = 2 * k
        ours_step, ref_step = step[k], sum(EXP2_STRATEGY_STEP_S[max(d - 1, 0) : d + 1])
        ours_strat, ref_strat = sum(step[: k + 1]), ref_cum[d]
        ours_rob = ours_strat + phi_r_s
        ref_rob = ref_strat + EXP2_SAFETY_VECTOR_S + EXP2_SAFETY_POST_S[d]
        ours_ctl = sum(step[: max(k, GRID_CONTROL_MAX_DELAY) + 1]) + phi_c_s
        ref_ctl = ref_cum[cmax] + EXP2_CONTROL_VECTOR_S + EXP2_CONTROL_POST_S[d]
        cols = [
            (ours_step, ref_step),
            (ours_strat, ref_strat),
            (ours_rob, ref_rob),
            (ours_ctl, ref_ctl),
        ]
        body = " | ".join(f"{o:9.3f} {r:8.2f} {r / max(o, 1e-9):5.0f}x" for o, r in cols)
        print(f"{k:>5} {strat.winning:>10,} | {body}")
    print(
        "ratio = reference / ours. Reference shields include storing every knowledge "
        "state's corrective action; ours compute it lazily at run time."
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="skip the car delay-5 case")
    parser.add_argument(
        "--gridworld-series",
        action="store_true",
        help="only the paper's gridworld synthesis-time series (delays 0-3, vs exp2.txt)",
    )
    args = parser.parse_args()
    if args.gridworld_series:
        gridworld_series()
        return
    cases = [c for c in CASES if not (args.quick and c.delay == 5)]
    with tempfile.TemporaryDirectory() as tmp:
        for case in cases:
            r = run(case, Path(tmp))
            delays = r["delays"]
            assert isinstance(delays, list)
            per = ", ".join(f"k{d['delay']} {d['seconds']:.3f}s" for d in delays)
            solve = sum(float(d["seconds"]) for d in delays)
            wall, peak = float(r["wall_s"]), float(r["peak_rss_mb"])  # type: ignore[arg-type]
            verdict = ""
            if case.target_s is not None:
                ok = wall <= case.target_s and (
                    case.target_gb is None or peak / 1024 <= case.target_gb
                )
                verdict = (
                    f"target <= {case.target_s} s"
                    + (f", <= {case.target_gb} GB" if case.target_gb else "")
                    + (": met" if ok else ": MISSED")
                )
            print(f"{case.label}: {r['states']:,} states; {per}")
            print(
                f"    solve {solve:.2f} s, whole process {wall:.2f} s, "
                f"peak {peak:.0f} MB; {verdict}"
            )
            print(f"    winning {[d['winning'] for d in delays]}")
            if case.info_model == "full-state" and case.spec in PAPER_TABLE1 and case.delay == 3:
                paper = PAPER_TABLE1[case.spec]
                cum = [sum(float(d["seconds"]) for d in delays[: i + 1]) for i in range(4)]
                ratios = ", ".join(
                    f"k{i} {paper[i] / max(c, 1e-9):.0f}x" for i, c in enumerate(cum)
                )
                ref_solve, ref_whole, ref_gb = REFERENCE_O2[case.spec]
                print(f"    paper Table 1 / ours (cumulative): {ratios}")
                print(
                    f"    reference -O2 here / ours: solve {ref_solve / solve:.0f}x, "
                    f"whole process {ref_whole / wall:.0f}x, memory {ref_gb * 1024 / peak:.1f}x"
                )
            if case.spec == "paper-gridworld":
                last = float(delays[-1]["seconds"])
                print(
                    f"    reference log: delay 3 step {GRID_REFERENCE_LAST_STEP_S:.0f} s "
                    f"({GRID_REFERENCE_LAST_STEP_S / last:.0f}x ours), post-processing "
                    f"{GRID_REFERENCE_POST_S:.0f} s (ours: whole process {wall:.1f} s, "
                    f"{GRID_REFERENCE_POST_S / wall:.0f}x)"
                )
            sys.stdout.flush()


if __name__ == "__main__":
    main()
