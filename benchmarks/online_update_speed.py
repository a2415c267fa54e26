"""Each registered detector's online ``update`` per control step of 4 joints, side by side in one run.

    python benchmarks/online_update_speed.py [--rounds 7] [--steps 5000]

The requirement for a detector in the 500 Hz loop: at most 50 us per step for 4 joints. Every detector is fitted
on a 20 s collision-free excitation episode (the supervised track's on a 20 s labelled episode with pushes, seed 1)
and updated on the infos of a 20 s test episode with pushes (seed 3), built beforehand as the env hands them over.
The machine is shared, so each round updates every detector once, in alternating order; the table shows the median
over rounds and the best round (us per step, mean over the episode's steps).
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

import gmmcd_env
from detectors import REGISTRY, SUPERVISED_REGISTRY
from gmmcd_env.data.infos import infos_of

LIMIT_US = 50.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=7)
    parser.add_argument("--steps", type=int, default=5000)
    args = parser.parse_args()
    fit = gmmcd_env.collect(episodes=1, seed=0, trajectory="excitation", pushes=False, episode_seconds=20.0)
    labelled = gmmcd_env.collect(episodes=1, seed=1, episode_seconds=20.0)
    test = gmmcd_env.collect(episodes=1, seed=3, episode_seconds=20.0)
    infos = infos_of(test)[: args.steps]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        detectors = {name: cls().fit(fit) for name, cls in REGISTRY.items()}
        detectors.update({name: cls().fit(labelled) for name, cls in SUPERVISED_REGISTRY.items()})
    for detector in detectors.values():  # compile and warm up
        detector.reset()
        for info in infos[:50]:
            detector.update(None, info)
    times: dict[str, list[float]] = {name: [] for name in detectors}
    for r in range(args.rounds):
        order = list(detectors) if r % 2 == 0 else list(reversed(detectors))
        for name in order:
            detector = detectors[name]
            detector.reset()
            start = time.perf_counter()
            for info in infos:
                detector.update(None, info)
            times[name].append(1e6 * (time.perf_counter() - start) / len(infos))
    print(f"online update, us per control step of 4 joints ({len(infos)} steps, {args.rounds} rounds):")
    print("| detector | median | best | within 50 us |")
    print("|---|---:|---:|:---|")
    for name, values in times.items():
        median = statistics.median(values)
        print(f"| {name} | {median:.1f} | {min(values):.1f} | {'yes' if median <= LIMIT_US else 'no'} |")


if __name__ == "__main__":
    main()
