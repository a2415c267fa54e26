"""Why does a residual SAC lose to its base? Probes: small, fixed exploration; the base's state in the observation.

    python benchmarks/residual_exploration_probe.py [--scenario hand] [--residual admittance] [--out DIR]
        [--timesteps 40000] [--critic-burn-in 10000] [--log-std -2] [--ent-coef 0.001]
        [--registered-exploration] [--base-state] [--action-penalty 0.01]

The registered recipe (``gmmcd train-reaction --residual BASE``) zeroes the correction's mean at the start, so the
untrained agent acts as its base, but SAC's log standard deviation starts as initialised (about 1 before the tanh)
and its entropy coefficient is learnt towards an entropy of -4: the actions it explores with lie up to a quarter of
full scale (45 deg/s) off the base's, and the critic learns returns under that noise. This trains the same residual
(arm 0, training seed 0, the same burn-in) with the log standard deviation's layer set to a constant ``--log-std``
(pre-tanh std e^-2 = 0.14 by default, about 6 deg/s) and a fixed entropy coefficient ``--ent-coef``, and prints the
learning curve (mean return on the held-out curve seeds 5000-5007 of arm 0, beside the base's). A probe: nothing in
the package changes.

``--base-state`` adds to what the agent sees the base's own state, which the registered residual's observation
lacks: its phase (react, return, track, one-hot) and the external-torque estimate its rules read (the residual
low-passed at 50 ms, Nm). Without it the critic's problem is not Markov: the same observation and base action can
come before a return or before more yielding. With ``--registered-exploration`` the exploration is the registered
recipe's (only ``--base-state`` differs from it then).

2026-12-22, 40k steps, burn-in 10k, two runs sharing 2 cores (13 min each): hand on ``admittance`` -2.76 (the base)
to -3.54, -3.09 and -3.13 at 20k, 30k and 40k steps; obstacle on ``stop`` -3.76 to -3.97, -3.88 and -4.24. The
agents fall below their bases after the burn-in as the registered recipe's do, so wide exploration is not why.
With ``--registered-exploration --base-state``, four runs sharing 2 cores (about 45 min each): hand -3.12, -2.83,
-2.94 and obstacle -3.89, -3.88, -4.39 at 20k, 30k and 40k steps, against the registered recipe's run beside them
(``--registered-exploration``) at -2.89, -3.05, -2.98 and -4.75, -4.27, -4.32: still below the bases, so the
missing state is not why either (one training seed each; the curve's 8 episodes do not separate the two).

``--action-penalty LAMBDA`` subtracts LAMBDA |a|^2 (a the correction, in its units of [-1, 1] per joint) from each
training step's reward, so that the critic itself prices a correction and the actor leaves its base only where the
critic expects a gain larger than that (residual policies with a penalty on the correction's size: Silver et al.,
"Residual policy learning", 2018, discuss regularising the residual; the value is ours). The curve's returns are the
unshaped task's. With the registered exploration it is the only change. 2026-12-25, ``--registered-exploration
--action-penalty 0.01``, two runs sharing 2 cores (8.5 min each): hand on ``admittance`` -2.77 (the base) to -2.84,
-2.96 and -2.93 at 20k, 30k and 40k steps; obstacle on ``stop`` -3.76 to -3.79, -3.91 and -4.06. They fall less far
than the unpenalised runs, and still below their bases.
"""

from __future__ import annotations

import argparse
import functools
from pathlib import Path

import numpy as np
import pandas as pd
from gymnasium import spaces

from eval.reaction import training
from eval.reaction.training import TrainingConfig, train
from gmmcd_env.policies import residual

PHASES = ("react", "return", "track")


def observe_base_state() -> None:
    """Patch the residual's observation to end with its base's phase and estimate (the ``--base-state`` probe): each
    base made records itself when it acts, and the observation built right after reads that base's state."""
    make_base, augmented, wrapper_init = residual.make_base, residual.augmented_observation, residual.ResidualReaction.__init__
    acting: list = [None]

    def recording_base(env, base):
        policy = make_base(env, base)
        predict = policy.predict

        def recorded(*args, **kwargs):
            acting[0] = policy
            return predict(*args, **kwargs)

        policy.predict = recorded
        return policy

    def with_state(observation, base_action):
        policy = acting[0]
        phase = np.array([policy.phase == p for p in PHASES], dtype=np.float32)
        return np.concatenate([augmented(observation, base_action), phase, policy.estimate]).astype(np.float32)

    def wider(self, env, base, scale=residual.RESIDUAL_SCALE):
        wrapper_init(self, env, base, scale)
        extra = len(PHASES) + len(self.base.estimate)
        box = self.observation_space
        self.observation_space = spaces.Box(np.r_[box.low, np.full(extra, -np.inf)].astype(np.float32),
                                            np.r_[box.high, np.full(extra, np.inf)].astype(np.float32))

    residual.make_base, residual.augmented_observation, residual.ResidualReaction.__init__ = (recording_base, with_state,
                                                                                               wider)


def penalise_corrections(weight: float) -> None:
    """Patch the residual wrapper so that each step's reward loses ``weight`` |a|^2 (the ``--action-penalty`` probe);
    the learning curve's episodes run on the raw react env, unshaped."""
    step = residual.ResidualReaction.step

    def penalised(self, action):
        observation, reward, terminated, truncated, info = step(self, action)
        return observation, reward - weight * float(np.square(action).sum()), terminated, truncated, info

    residual.ResidualReaction.step = penalised


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="hand", choices=("obstacle", "hand", "clamp"))
    parser.add_argument("--residual", default="admittance", help="the baseline the agent corrects")
    parser.add_argument("--timesteps", type=int, default=40_000)
    parser.add_argument("--critic-burn-in", type=int, default=10_000)
    parser.add_argument("--log-std", type=float, default=-2.0, help="the actor's constant initial log std")
    parser.add_argument("--ent-coef", type=float, default=0.001, help="SAC's fixed entropy coefficient")
    parser.add_argument("--registered-exploration", action="store_true", help="keep the registered recipe's")
    parser.add_argument("--base-state", action="store_true", help="the base's phase and estimate in the observation")
    parser.add_argument("--action-penalty", type=float, default=0.0, help="reward - this x |correction|^2 in training")
    parser.add_argument("--out", type=Path, default=Path("out/residual-exploration"))
    args = parser.parse_args()
    import torch

    if args.base_state:
        observe_base_state()
    if args.action_penalty:
        penalise_corrections(args.action_penalty)

    build_model, algorithm = training._build_model, training._algorithm

    def quiet_model(config: TrainingConfig, env):
        model = build_model(config, env)
        with torch.no_grad():
            model.actor.log_std.weight.zero_()
            model.actor.log_std.bias.fill_(args.log_std)
        return model

    if not args.registered_exploration:  # the registered recipe's model with two settings changed
        training._build_model = quiet_model
        training._algorithm = lambda name: functools.partial(algorithm(name), ent_coef=args.ent_coef)
    torch.set_num_threads(1)
    # one directory per variant, so that runs of several variants under one --out keep each its own curve
    variant = (("-registered" if args.registered_exploration else "-quiet") + ("-state" if args.base_state else "")
               + (f"-penalty{args.action_penalty:g}" if args.action_penalty else ""))
    out = args.out / f"{args.scenario}-{args.residual}{variant}"
    train(TrainingConfig(timesteps=args.timesteps, scenario=args.scenario, residual=args.residual,
                         critic_burn_in=args.critic_burn_in, env={"arm_seed": 0}), out, progress=False)
    curve = pd.read_csv(out / "learning_curve.csv")
    print(curve[["steps", "return_mean", "reference", "reference_return", "success", "peak_force_n"]]
          .round(3).to_markdown(index=False))


if __name__ == "__main__":
    main()
