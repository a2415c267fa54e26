"""Does learning a baseline's own parameters beat it on unseen arms and seeds? A structured policy search.

    python benchmarks/policy_search_probe.py [--scenario hand] [--family admittance] [--train-seeds 0 1 2]
        [--episodes 24] [--evaluations 40] [--arm-seeds 1 2 3] [--seeds 1000-1029]

The SAC and PPO agents of ``gmmcd train-reaction`` lose to their bases (README, *Collision reaction*): their critic,
learning from a few hundred episodes whose returns spread by 1.5-2, does not resolve differences of about 0.1. A
search over a handful of a baseline's parameters needs no critic: on a fixed set of training episodes (common
random numbers, so that two parameter sets meet the same contacts) the mean return is a deterministic function of
the parameters, which scipy's Nelder-Mead can climb. The parameters are the family's constructor arguments (for
``admittance``: its damping and dead band, and every baseline's contact-over level and hold time, return speed and
estimate filter), searched as log-factors of their defaults, from the defaults.

Training episodes are the training arm's (the react env's default arm) with seeds of each training seed's range
(``eval.reaction.training.TrainingConfig.first_training_seed``), which no evaluation or curve seed repeats; the
learnt parameters are the best point the search evaluated. The learnt parameters of every training seed, the
defaults and ``stop`` are then evaluated on the unseen arms and seeds: paired differences (each episode's mean over
the training seeds; scipy's bootstrap over episodes), rliable's IQM and its probability of improvement over
training seeds x episodes. A probe: nothing is registered or shipped.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import pandas as pd
from scipy.optimize import minimize

from eval.cli.common import seed_list
from eval.reaction.episodes import run_episode
from eval.reaction.evaluation import iqm_intervals, probability_of_improvement
from eval.reaction.training import TrainingConfig
from eval.stats import mean_ci
from gmmcd_env import REACT_ENV_ID
from gmmcd_env.policies import reaction
from gmmcd_env.policies.reaction import BASELINES

PHASES = {"level": reaction.CONTACT_OVER_LEVEL, "over_seconds": reaction.CONTACT_OVER_SECONDS,
          "return_speed": reaction.RETURN_SPEED, "time_constant": reaction.ESTIMATE_TIME_CONSTANT}
FAMILIES = {  # each family's own parameters and their defaults; the phases' are added to every one
    "admittance": {"damping": reaction.ADMITTANCE_DAMPING, "dead_band": reaction.CONTACT_OVER_LEVEL},
    "float": {"stiffness": reaction.FLOAT_STIFFNESS, "damping": reaction.FLOAT_DAMPING},
    "stop": {},
}
MAX_FACTOR = 20.0  # no parameter leaves [default / 20, default x 20]


def parameters(family: str, log_factors: np.ndarray) -> dict[str, float]:
    """The family's keyword arguments at ``log_factors`` (0: the defaults)."""
    defaults = {**FAMILIES[family], **PHASES}
    factors = np.exp(np.clip(log_factors, -np.log(MAX_FACTOR), np.log(MAX_FACTOR)))
    return {name: float(value * f) for (name, value), f in zip(defaults.items(), factors)}


def mean_return(env: gym.Env, family: str, kwargs: dict[str, float], seeds: list[int]) -> float:
    policy = BASELINES[family](env, **kwargs)
    return float(np.mean([run_episode(env, policy, seed)[0]["return"] for seed in seeds]))


def episodes(env_factory, family: str, kwargs: dict[str, float], arm_seeds, seeds, name: str) -> pd.DataFrame:
    rows = []
    for arm_seed in arm_seeds:
        env = env_factory(arm_seed)
        policy = BASELINES[family](env, **kwargs)
        for seed in seeds:
            figures = run_episode(env, policy, seed)[0]
            rows.append({"policy": name, "arm_seed": arm_seed, "seed": seed, "train_seed": np.nan, **figures})
        env.close()
    return pd.DataFrame(rows)


def search(env: gym.Env, family: str, train_seeds: list[int], evaluations: int) -> tuple[dict[str, float], float, float]:
    """(the learnt parameters, the training return at the defaults, at the learnt ones): the best point Nelder-Mead
    evaluated, from the defaults."""
    trace: list[tuple[float, np.ndarray]] = []

    def objective(x: np.ndarray) -> float:
        trace.append((mean_return(env, family, parameters(family, x), train_seeds), x.copy()))
        return -trace[-1][0]

    x0 = np.zeros(len({**FAMILIES[family], **PHASES}))
    simplex = np.vstack([x0, x0 + 0.5 * np.eye(len(x0))])  # +65 % on each parameter in turn
    minimize(objective, x0, method="Nelder-Mead",
             options={"maxfev": evaluations, "initial_simplex": simplex, "xatol": 0.05, "fatol": 0.01})
    best, x = max(trace, key=lambda item: item[0])
    return parameters(family, x), trace[0][0], best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="hand")
    parser.add_argument("--family", default="admittance", choices=sorted(FAMILIES))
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
        learnt[train_seed], before, after = search(env, args.family, [first + k for k in range(args.episodes)],
                                                   args.evaluations)
        print(f"{args.scenario}, {args.family}, training seed {train_seed}: training return {before:+.3f} at the "
              f"defaults, {after:+.3f} learnt ({args.evaluations} evaluations of {args.episodes} episodes, "
              f"{time.perf_counter() - start:.0f} s so far)")
        print("  learnt: " + ", ".join(f"{n} {v:.3g}" for n, v in learnt[train_seed].items()), flush=True)
    env.close()

    def make(arm_seed: int) -> gym.Env:
        return gym.make(REACT_ENV_ID, reaction=args.scenario, arm_seed=arm_seed)

    parts = [episodes(make, name, {}, args.arm_seeds, args.seeds, name) for name in dict.fromkeys((args.family, "stop"))]
    parts += [episodes(make, args.family, kwargs, args.arm_seeds, args.seeds, "learnt").assign(train_seed=train_seed)
              for train_seed, kwargs in learnt.items()]
    frame = pd.concat(parts, ignore_index=True).assign(scenario=args.scenario)
    per_episode = frame.groupby(["policy", "arm_seed", "seed"])[["return", "peak_force_n", "success"]].mean()
    print(f"\nunseen arms {args.arm_seeds}, seeds {args.seeds[0]}-{args.seeds[-1]}, learnt pooled over training seeds "
          f"{args.train_seeds} (each episode's mean over them):")
    for metric, against in (("return", args.family), ("success", args.family), ("peak_force_n", args.family),
                            ("peak_force_n", "stop")):
        a, b = per_episode.loc["learnt", metric], per_episode.loc[against, metric]
        mean, low, high = mean_ci((a - b).to_numpy(dtype=float))
        print(f"  {metric}: {against} {b.mean():.3f}, learnt {a.mean():.3f}, learnt - {against} {mean:+.3f} "
              f"[{low:+.3f}, {high:+.3f}]")
    iqm = iqm_intervals(frame, "return").set_index("policy")
    print("  IQM return: " + ", ".join(f"{p} {r.iqm:.3f} [{r.ci_low:.3f}, {r.ci_high:.3f}]" for p, r in iqm.iterrows()))
    poi = probability_of_improvement(frame, args.scenario, "learnt", args.family)
    print(f"  P(learnt better than {args.family}): {poi['probability']:.2f} [{poi['ci_low']:.2f}, {poi['ci_high']:.2f}]"
          f"  ({time.perf_counter() - start:.0f} s in all)")


if __name__ == "__main__":
    main()
