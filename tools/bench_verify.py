"""Benchmark the certificate check: what verifying adds to loading a shield.

For each artifact (default: every ``*.npz`` in the shield cache), in a fresh
process: the time to load it (checksums and metadata), the structure check
(:func:`~sumoshield.shield.verify.check_structure`, which every load runs), the
game rebuilt from the spec, and the certificate check per delay
(:func:`~sumoshield.shield.verify.verify_artifact`, which loading from the cache
runs unless ``verify=False``); and the process's peak memory.

    uv run python tools/bench_verify.py                       # the shield cache
    uv run python tools/bench_verify.py A.npz B.npz           # given artifacts
    uv run python tools/bench_verify.py --spec S.toml A.npz   # against another spec
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path


def measure(path: Path, spec_path: Path | None) -> dict[str, object]:
    """Time loading and checking one artifact (in this process)."""
    from sumoshield.abstraction.kinds import load_any_spec as load_spec
    from sumoshield.cli import claimed_spec
    from sumoshield.games.solve import InfoModel
    from sumoshield.shield.artifact import load_artifact
    from sumoshield.shield.verify import check_structure, game_for, verify_artifact

    t0 = time.perf_counter()
    artifact = load_artifact(path)
    t1 = time.perf_counter()
    check_structure(artifact)
    t2 = time.perf_counter()
    spec = load_spec(spec_path or claimed_spec(artifact, path))
    t3 = time.perf_counter()
    game = game_for(spec, InfoModel(artifact.meta["info_model"]))
    t4 = time.perf_counter()
    report = verify_artifact(artifact, game, str(path))
    t5 = time.perf_counter()
    return {
        "artifact": path.name,
        "game": spec.game,
        "info_model": artifact.meta["info_model"],
        "states": report.states,
        "delays": artifact.max_delay,
        "load_s": t1 - t0,
        "structure_s": t2 - t1,
        "spec_s": t3 - t2,
        "build_s": t4 - t3,
        "verify_s": t5 - t4,
        "per_delay_s": [round(d.seconds, 4) for d in report.delays],
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("artifacts", nargs="*", type=Path)
    parser.add_argument("--spec", type=Path, help="check against this spec (default: claimed)")
    parser.add_argument("--one", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.artifacts[0], args.spec)))
        return 0
    paths = args.artifacts
    if not paths:
        from sumoshield.shield.artifact import cache_dir

        paths = sorted(cache_dir().glob("*.npz"))
    print(
        f"{'artifact':<58} {'states':>10} {'K':>2} {'load':>6} {'struct':>6} {'build':>6} "
        f"{'verify':>6} {'peak MB':>8}  per delay (s)"
    )
    for path in paths:
        cmd = [sys.executable, __file__, "--one", str(path)]
        if args.spec:
            cmd += ["--spec", str(args.spec)]
        proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
        if proc.returncode != 0:
            last = (proc.stderr.strip().splitlines() or ["?"])[-1]
            print(f"{path.name:<58} FAILED: {last}")
            continue
        r = json.loads(proc.stdout)
        print(
            f"{r['artifact']:<58} {r['states']:>10,} {r['delays']:>2} {r['load_s']:>6.2f} "
            f"{r['structure_s']:>6.2f} {r['build_s']:>6.2f} {r['verify_s']:>6.2f} "
            f"{r['peak_rss_mb']:>8.0f}  {r['per_delay_s']}"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
