"""Full reaction training: one agent per scenario and training seed, then the evaluation on unseen arms and seeds.

    python benchmarks/reaction_training.py --timesteps 80000 --seeds 0 1 2 --out out/reaction [--ship agents]

Trains, in parallel processes (one torch thread each), a SAC residual on each scenario's base (``--residual``,
by default the baseline with the best mean return on the tuning seeds 2000-2047 of arm 0: stop on obstacle,
admittance on hand, float on clamp), on arm 0, into ``OUT/agents/SCENARIO/seed-N``; then runs ``gmmcd
evaluate-reaction`` on arms and seeds that training never met (``--arm-seeds``, ``--eval-seeds``) with each
scenario's training seeds pooled under one name (``sac-SCENARIO``), so that the CIs cover training seeds as well
as episodes. ``--ship DIR`` copies the agents to ``DIR/SCENARIO/seed-N`` (the repository's ``agents/``). Prints
each run's wall time.
"""

from __future__ import annotations

import argparse
import shutil
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from eval.cli.main import main as gmmcd
from eval.reaction.training import TrainingConfig, plot_learning_curves, train
from gmmcd_env.tasks.contacts import SCENARIOS

RESIDUAL = {"obstacle": "stop", "hand": "admittance", "clamp": "float"}


def _train(config: TrainingConfig, out: Path) -> tuple[str, float]:
    import torch

    torch.set_num_threads(1)
    start = time.perf_counter()
    train(config, out, progress=False)
    return str(out), time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--timesteps", type=int, default=80_000)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--scenarios", nargs="+", choices=SCENARIOS, default=list(SCENARIOS))
    parser.add_argument("--algo", default="sac", choices=("ppo", "sac"))
    parser.add_argument("--residual", nargs="*", metavar="SCENARIO=BASE", default=[],
                        help="a scenario's base (default: " + ", ".join(f"{k}={v}" for k, v in RESIDUAL.items()) +
                             "); BASE 'none' learns the whole action")
    parser.add_argument("--critic-burn-in", type=int, default=0, help="SAC agent steps that train the critic only")
    parser.add_argument("--arm-seeds", default="1 2 3", help="the evaluation's arms (training uses arm 0)")
    parser.add_argument("--eval-seeds", default="1000-1029")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default="out/reaction")
    parser.add_argument("--ship", help="copy the trained agents here (DIR/SCENARIO/seed-N)")
    args = parser.parse_args()
    bases = {**RESIDUAL, **dict(text.split("=", 1) for text in args.residual)}
    out = Path(args.out)
    runs = [(TrainingConfig(args.algo, args.timesteps, seed, scenario, env={"arm_seed": 0},
                            residual=None if bases[scenario] == "none" else bases[scenario],
                            critic_burn_in=args.critic_burn_in),
             out / "agents" / scenario / f"seed-{seed}") for scenario in args.scenarios for seed in args.seeds]
    with ProcessPoolExecutor(args.jobs) as pool:
        for path, seconds in pool.map(_train, *zip(*runs)):
            print(f"trained {path} in {seconds:.0f} s", flush=True)
    plot_learning_curves({scenario: [path for config, path in runs if config.scenario == scenario]
                          for scenario in args.scenarios}, out / "learning_curves.png")
    agents = [a for scenario in args.scenarios for a in ("--agent", f"{args.algo}-{scenario}={out / 'agents' / scenario}")]
    gmmcd(["evaluate-reaction", "--seeds", args.eval_seeds, "--arm-seeds", *args.arm_seeds.split(), "--jobs",
           str(args.jobs), "--out", str(out / "evaluation"), "--no-progress", "--force", *agents])
    if args.ship:
        for config, path in runs:
            target = Path(args.ship) / config.scenario / path.name
            shutil.rmtree(target, ignore_errors=True)
            shutil.copytree(path, target)
        print(f"copied the agents to {args.ship}")


if __name__ == "__main__":
    main()
