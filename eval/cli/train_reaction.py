"""``gmmcd train-reaction``: train a stable-baselines3 agent on the react task (extra 'rl')."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from eval.cli.common import (
    HelpFormatter,
    Registered,
    add_out_dir_arguments,
    add_progress_argument,
    add_reaction_env_arguments,
    reaction_env_arguments,
    seed_list,
    whole_number,
)
from gmmcd_env.tasks.contacts import SCENARIOS


def train_reaction_command(args: argparse.Namespace) -> int:
    from eval.output_dir import check_output_dir, output_dir
    from eval.reaction.training import TrainingConfig, train

    config = TrainingConfig(args.algo, args.timesteps, args.seed, args.scenario, args.env, reaction_env_arguments(args),
                            residual=args.residual, curve_seeds=args.curve_seeds, curve_every=args.curve_every,
                            critic_burn_in=args.critic_burn_in)
    check_output_dir(args.out, args.force)  # before the training, not after
    start = time.perf_counter()
    with output_dir(args.out, args.force) as tmp:
        train(config, tmp, progress=not args.no_progress)
    what = f" as a residual on {args.residual}" if args.residual else ""
    print(f"trained {args.algo.upper()} on {args.scenario}{what} for {args.timesteps} steps in "
          f"{time.perf_counter() - start:.0f} s; wrote {Path(args.out) / 'model.zip'}, its config.json and its "
          "learning curve (learning_curve.csv, learning_curve.png)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``gmmcd train-reaction``."""
    from eval.reaction.training import ALGORITHMS, CURVE_SEEDS

    p = sub.add_parser("train-reaction", help="train a stable-baselines3 agent on the react task (extra 'rl')",
                       formatter_class=HelpFormatter)
    p.add_argument("--algo", choices=ALGORITHMS, default="sac", help="stable-baselines3 algorithm")
    p.add_argument("--timesteps", type=whole_number, default=50_000, help="agent steps of training (at least 1)")
    p.add_argument("--seed", type=whole_number, default=0,
                   help="training seed (the network's initialisation and the training episodes' contacts)")
    baselines = Registered("gmmcd_env.policies.reaction:BASELINES")
    p.add_argument("--residual", choices=baselines, metavar="BASE",
                   help="learn a correction to this baseline (one of gmmcd_env.policies.reaction.BASELINES: ignore, "
                        "stop, float, reflex, admittance, retract) instead of the whole action")
    p.add_argument("--curve-seeds", type=seed_list, default=CURVE_SEEDS, metavar="A-B|A,B,...",
                   help="the learning curve's held-out episode seeds")
    p.add_argument("--curve-every", type=whole_number, default=10_000, help="agent steps between learning-curve points")
    p.add_argument("--critic-burn-in", type=int, default=0, metavar="STEPS",
                   help="SAC: agent steps during which only the critic learns (the actor stays as initialised)")
    p.add_argument("--scenario", choices=SCENARIOS, default="hand", help="contact scenario to train on")
    add_reaction_env_arguments(p)
    add_out_dir_arguments(p, required=True, help="directory for model.zip, normalization.npz and config.json")
    add_progress_argument(p)
    p.set_defaults(func=train_reaction_command)
