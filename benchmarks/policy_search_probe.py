"""Does learning a baseline's own parameters beat it on unseen arms and seeds? A structured policy search.

    python benchmarks/policy_search_probe.py [--scenario hand] [--family admittance] [--train-seeds 0 1 2]
        [--episodes 24] [--evaluations 40] [--arm-seeds 1 2 3] [--seeds 1000-1029]

Runs ``eval.reaction.policy_search`` (a Nelder-Mead search over a baseline family's constants, on fixed training
episodes) once per training seed, on the training arm (the react env's default) with each training seed's own
episode seeds (``eval.reaction.training.TrainingConfig.first_training_seed``), which no evaluation or curve seed
repeats. The learnt constants of every training seed, the defaults and ``stop`` are then run on the unseen arms
and seeds: paired differences (each episode's mean over the training seeds; scipy's bootstrap over episodes),
rliable's IQM and its probability of improvement over training seeds x episodes. A probe: nothing is registered
or shipped.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import pandas as pd

from eval.cli.common import seed_list
from eval.reaction.episodes import run_episode
from eval.reaction.evaluation import iqm_intervals, paired_difference, probability_of_improvement
from eval.reaction.policy_search import FAMILY_CONSTANTS, build, search
from eval.reaction.training import TrainingConfig
from gmmcd_env import REACT_ENV_ID


def episodes(env_factory, family: str, kwargs: dict[str, float], arm_seeds, seeds, name: str) -> pd.DataFrame:
    rows = []
    for arm_seed in arm_seeds:
        env = env_factory(arm_seed)
        policy = build(env, family, kwargs)
        for seed in seeds:
            figures = run_episode(env, policy, seed)[0]
            rows.append({"policy": name, "arm_seed": arm_seed, "seed": seed, "train_seed": np.nan, **figures})
        env.close()
    return pd.DataFrame(rows)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="hand")
    parser.add_argument("--family", default="admittance", choices=sorted(FAMILY_CONSTANTS))
    parser.add_argument("--train-seeds", type=int, nargs="+", default=[0])
    parser.add_argument("--episodes", type=int, default=24, help="training episodes per evaluation of the objective")
    parser.add_argument("--evaluations", type=int, default=40, help="Nelder-Mead's budget of objective evaluations")
    parser.add_argument("--arm-seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--seeds", type=seed_list, default=tuple(range(1000, 1030)), metavar="A-B")
    args = parser.parse_args()

    start = time.perf_counter()
    env = gym.make(REACT_ENV_ID, reaction=args.scenario)
    learnt = {}
    for train_seed in args.train_seeds:
        first = TrainingConfig(scenario=args.scenario, seed=train_seed).first_training_seed
        found = search(env, args.family, [first + k for k in range(args.episodes)], args.evaluations)
        learnt[train_seed] = found.constants
        print(f"{args.scenario}, {args.family}, training seed {train_seed}: training return "
              f"{found.default_return:+.3f} at the defaults, {found.learnt_return:+.3f} learnt ({args.evaluations} "
              f"evaluations of {args.episodes} episodes, {time.perf_counter() - start:.0f} s so far)")
        print("  learnt: " + ", ".join(f"{n} {v:.3g}" for n, v in learnt[train_seed].items()), flush=True)
    env.close()

    def make(arm_seed: int) -> gym.Env:
        return gym.make(REACT_ENV_ID, reaction=args.scenario, arm_seed=arm_seed)

    parts = [episodes(make, name, {}, args.arm_seeds, args.seeds, name) for name in dict.fromkeys((args.family, "stop"))]
    parts += [episodes(make, args.family, kwargs, args.arm_seeds, args.seeds, "learnt").assign(train_seed=train_seed)
              for train_seed, kwargs in learnt.items()]
    frame = pd.concat(parts, ignore_index=True).assign(scenario=args.scenario)
    means = frame.groupby("policy")[["return", "peak_force_n", "success"]].mean()
    print(f"\nunseen arms {args.arm_seeds}, seeds {args.seeds[0]}-{args.seeds[-1]}, learnt pooled over training seeds "
          f"{args.train_seeds} (each episode's mean over them):")
    for metric, against in (("return", args.family), ("success", args.family), ("peak_force_n", args.family),
                            ("peak_force_n", "stop")):
        d = paired_difference(frame, args.scenario, "learnt", against, metric)
        print(f"  {metric}: {against} {means.loc[against, metric]:.3f}, learnt {means.loc['learnt', metric]:.3f}, "
              f"learnt - {against} {d['mean_diff']:+.3f} [{d['ci_low']:+.3f}, {d['ci_high']:+.3f}]")
    iqm = iqm_intervals(frame, "return").set_index("policy")
    print("  IQM return: " + ", ".join(f"{p} {r.iqm:.3f} [{r.ci_low:.3f}, {r.ci_high:.3f}]" for p, r in iqm.iterrows()))
    poi = probability_of_improvement(frame, args.scenario, "learnt", args.family)
    print(f"  P(learnt better than {args.family}): {poi['probability']:.2f} [{poi['ci_low']:.2f}, {poi['ci_high']:.2f}]"
          f"  ({time.perf_counter() - start:.0f} s in all)")


if __name__ == "__main__":
    main()
