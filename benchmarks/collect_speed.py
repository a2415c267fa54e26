"""Simulated seconds per wall second of ``gmmcd_env.collect``, this checkout against another one, side by side.

    git worktree add /tmp/before <rev>   # e.g. the commit before a speed-up
    python benchmarks/collect_speed.py --against /tmp/before [--rounds 5] [--seconds 20] [--env-id ...]

Each round runs one fresh process per checkout, in alternating order, so that the machine's load hits
both alike; a process first collects a short episode (imports, compilation caches and Pinocchio's model
load stay out of the figure), then times ``collect`` of one episode of ``--seconds``. The ratio of the
medians is the figure to read.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
from pathlib import Path

_PROGRAM = """
import time, warnings
warnings.simplefilter("ignore")
import gmmcd_env
gmmcd_env.collect(episodes=1, seed=0, episode_seconds=1.0, env_id={env_id!r})
start = time.perf_counter()
gmmcd_env.collect(episodes=1, seed=1, episode_seconds={seconds!r}, env_id={env_id!r})
print({seconds!r} / (time.perf_counter() - start))
"""


def rate(checkout: Path, seconds: float, env_id: str) -> float:
    """Simulated seconds per wall second of one ``collect`` in a fresh process importing ``checkout``."""
    env = {**os.environ, "PYTHONPATH": str(checkout)}
    result = subprocess.run([sys.executable, "-c", _PROGRAM.format(seconds=seconds, env_id=env_id)], env=env,
                            cwd=checkout, capture_output=True, text=True, check=True)
    return float(result.stdout.split()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", required=True, type=Path, help="the other checkout (e.g. a git worktree)")
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per timed collect")
    parser.add_argument("--env-id", default="gmmcd_env/LowCostArm-v1")
    args = parser.parse_args()
    here = Path(__file__).resolve().parent.parent
    checkouts = {"this checkout": here, f"against ({args.against})": args.against.resolve()}
    rates: dict[str, list[float]] = {name: [] for name in checkouts}
    for r in range(args.rounds):
        order = list(checkouts) if r % 2 == 0 else list(reversed(checkouts))
        for name in order:
            rates[name].append(rate(checkouts[name], args.seconds, args.env_id))
        print(f"round {r + 1}: " + ", ".join(f"{n} {rates[n][-1]:.1f}" for n in checkouts), flush=True)
    medians = {name: statistics.median(values) for name, values in rates.items()}
    for name, value in medians.items():
        print(f"{name}: median {value:.1f} simulated s per wall s ({value * 500:.0f} control steps/s)")
    this, other = medians.values()
    print(f"ratio (this / against): {this / other:.2f}x  [{args.env_id}, {args.seconds:g} s episodes, {args.rounds} rounds]")


if __name__ == "__main__":
    main()
