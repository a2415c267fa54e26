"""Does a residual SAC lose to its base because it explores too widely? A probe with small, fixed exploration.

    python benchmarks/residual_exploration_probe.py [--scenario hand] [--residual admittance] [--out DIR]
        [--timesteps 40000] [--critic-burn-in 10000] [--log-std -2] [--ent-coef 0.001]

The registered recipe (``gmmcd train-reaction --residual BASE``) zeroes the correction's mean at the start, so the
untrained agent acts as its base, but SAC's log standard deviation starts as initialised (about 1 before the tanh)
and its entropy coefficient is learnt towards an entropy of -4: the actions it explores with lie up to a quarter of
full scale (45 deg/s) off the base's, and the critic learns returns under that noise. This trains the same residual
(arm 0, training seed 0, the same burn-in) with the log standard deviation's layer set to a constant ``--log-std``
(pre-tanh std e^-2 = 0.14 by default, about 6 deg/s) and a fixed entropy coefficient ``--ent-coef``, and prints the
learning curve (mean return on the held-out curve seeds 5000-5007 of arm 0, beside the base's). A probe: nothing in
the package changes.

2026-12-22, 40k steps, burn-in 10k, two runs sharing 2 cores (13 min each): hand on ``admittance`` -2.76 (the base)
to -3.54, -3.09 and -3.13 at 20k, 30k and 40k steps; obstacle on ``stop`` -3.76 to -3.97, -3.88 and -4.24. The
agents fall below their bases after the burn-in as the registered recipe's do, so wide exploration is not why.
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

import pandas as pd

from eval.reaction import training
from eval.reaction.training import TrainingConfig, train


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="hand", choices=("obstacle", "hand", "clamp"))
    parser.add_argument("--residual", default="admittance", help="the baseline the agent corrects")
    parser.add_argument("--timesteps", type=int, default=40_000)
    parser.add_argument("--critic-burn-in", type=int, default=10_000)
    parser.add_argument("--log-std", type=float, default=-2.0, help="the actor's constant initial log std")
    parser.add_argument("--ent-coef", type=float, default=0.001, help="SAC's fixed entropy coefficient")
    parser.add_argument("--out", type=Path, default=Path("out/residual-exploration"))
    args = parser.parse_args()
    import torch

    build_model, algorithm = training._build_model, training._algorithm

    def quiet_model(config: TrainingConfig, env):
        model = build_model(config, env)
        with torch.no_grad():
            model.actor.log_std.weight.zero_()
            model.actor.log_std.bias.fill_(args.log_std)
        return model

    # the registered recipe's model with two settings changed, without a training option for a probe
    training._build_model = quiet_model
    training._algorithm = lambda name: functools.partial(algorithm(name), ent_coef=args.ent_coef)
    torch.set_num_threads(1)
    out = args.out / f"{args.scenario}-{args.residual}"
    train(TrainingConfig(timesteps=args.timesteps, scenario=args.scenario, residual=args.residual,
                         critic_burn_in=args.critic_burn_in, env={"arm_seed": 0}), out, progress=False)
    curve = pd.read_csv(out / "learning_curve.csv")
    print(curve[["steps", "return_mean", "reference", "reference_return", "success", "peak_force_n"]]
          .round(3).to_markdown(index=False))


if __name__ == "__main__":
    main()
