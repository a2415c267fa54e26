"""Wall time of ``gmmcd leaderboard --quick``, this checkout against another one, side by side.

    git worktree add /tmp/before <rev>   # e.g. the commit before a speed-up
    python benchmarks/leaderboard_speed.py --against /tmp/before [--rounds 3] [-- <leaderboard arguments>]

The leaderboard arguments replace the default ``--quick`` (``-- --quick --jobs 1``, say).

Each round runs the command once per checkout, in alternating order, each from an empty cache of its own (the
rollouts are simulated and every detector fitted: the figure a newcomer's first run meets after setup), so that
the machine's load hits both alike. Both run on this interpreter (its virtualenv) with the checkout first on the
path. Prints every round and the medians; the ratio of the medians is the figure to read.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def wall_time(checkout: Path, arguments: list[str]) -> float:
    """Seconds of one ``gmmcd leaderboard`` run in ``checkout`` with an empty cache."""
    with tempfile.TemporaryDirectory() as scratch:
        env = {**os.environ, "PYTHONPATH": str(checkout), "XDG_CACHE_HOME": scratch}
        env.pop("GMMCD_CACHE", None)
        command = [sys.executable, "-m", "eval.cli.main", "leaderboard", "--no-progress",
                   "--out", str(Path(scratch) / "out"), *arguments]
        start = time.perf_counter()
        subprocess.run(command, env=env, cwd=checkout, capture_output=True, text=True, check=True)
        return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--against", type=Path, required=True, help="the other checkout")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("arguments", nargs="*", default=["--quick"], help="leaderboard arguments (default --quick)")
    args = parser.parse_args()
    here = Path(__file__).resolve().parent.parent
    checkouts = {"this": here, "against": args.against.resolve()}
    times: dict[str, list[float]] = {name: [] for name in checkouts}
    for k in range(args.rounds):
        order = list(checkouts) if k % 2 == 0 else list(reversed(checkouts))
        for name in order:
            times[name].append(wall_time(checkouts[name], args.arguments))
            print(f"round {k + 1}: {name} ({checkouts[name]}) {times[name][-1]:.1f} s", flush=True)
    medians = {name: statistics.median(values) for name, values in times.items()}
    print(f"medians: this {medians['this']:.1f} s, against {medians['against']:.1f} s, "
          f"ratio {medians['this'] / medians['against']:.2f} ({' '.join(args.arguments)}, {os.cpu_count()} cores)")


if __name__ == "__main__":
    main()
