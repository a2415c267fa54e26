"""``gmmcd evaluate-reaction``: compare the reaction baselines and saved agents on fixed seeds."""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from eval.cli.common import (
    HelpFormatter,
    add_out_dir_arguments,
    add_progress_argument,
    add_reaction_env_arguments,
    reaction_env_arguments,
    seed_list,
    whole_number,
)
from gmmcd_env.tasks.contacts import SCENARIOS

QUICK_TIMESTEPS = 2000  # --quick's training run: 10 episodes, enough to show the pipeline, not to learn
QUICK_EPISODES = 8
QUICK_SCENARIO = "hand"
QUICK_RESIDUAL = "admittance"


def evaluate_reaction_command(args: argparse.Namespace) -> int:
    from eval.output_dir import check_output_dir, output_dir

    check_output_dir(args.out, args.force)  # before the work, not after
    agents = [spec for text in args.agent or [] for spec in _agent_specs(text)]
    if args.seeds is not None and (args.episodes is not None or args.first_seed is not None):
        raise SystemExit("evaluate-reaction: give --seeds, or --episodes and --first-seed, not both")
    with output_dir(args.out, args.force) as out:
        files = _evaluate_reaction(args, out, agents)
    print(f"wrote {', '.join(str(Path(args.out) / f.relative_to(out)) for f in files)}")
    return 0


def _protocol_seeds(args: argparse.Namespace) -> tuple[int, ...]:
    if args.seeds is not None:
        return args.seeds
    episodes = args.episodes if args.episodes is not None else (QUICK_EPISODES if args.quick else 30)
    first = 1000 if args.first_seed is None else args.first_seed
    return tuple(range(first, first + episodes))


def _evaluate_reaction(args: argparse.Namespace, out: Path, agents: list) -> list[Path]:
    """The work of evaluate-reaction, written into ``out``; returns the files it wrote."""
    import pandas as pd
    from tqdm import tqdm

    from eval.reaction.evaluation import (
        SUMMARY_METRICS,
        PolicySpec,
        ReactionProtocol,
        comparisons,
        evaluate_policies,
        improvements,
        iqm_intervals,
        plot_intervals,
        plot_traces,
        summary_markdown,
    )
    from eval.reaction.training import TrainingConfig, load_config, train
    from gmmcd_env.policies.reaction import BASELINES

    notes = []
    env_arguments = reaction_env_arguments(args)
    arm_seeds = tuple(args.arm_seeds or [env_arguments.pop("arm_seed")])
    env_arguments.pop("arm_seed", None)
    if args.quick:
        config = TrainingConfig("sac", QUICK_TIMESTEPS, 0, QUICK_SCENARIO, args.env,
                                {**env_arguments, "arm_seed": arm_seeds[0]}, residual=QUICK_RESIDUAL,
                                curve_seeds=(5000, 5001), curve_every=QUICK_TIMESTEPS)
        start = time.perf_counter()
        train(config, out / "agent-sac-quick", progress=not args.no_progress)
        notes.append(f"--quick: SAC trained for {QUICK_TIMESTEPS} steps on {QUICK_SCENARIO} as a residual on "
                     f"{QUICK_RESIDUAL} ({time.perf_counter() - start:.0f} s), a pipeline check, not a trained agent.")
        agents = [*agents, PolicySpec("sac-quick", str(out / "agent-sac-quick"))]
    protocol = ReactionProtocol(tuple(args.scenario or SCENARIOS), _protocol_seeds(args), arm_seeds, args.env,
                                env_arguments)
    policies = [PolicySpec(name) for name in BASELINES] + agents
    for spec in agents:
        config, record = load_config(spec.agent)
        what = f"a residual on {config.residual}" if config.residual else "the whole action"
        notes.append(f"{spec.name}: {config.algo.upper()}, {config.timesteps} steps on {config.scenario}, {what} "
                     f"(training seed {config.seed}, arm {config.env.get('arm_seed', 0)}, "
                     f"{record.get('wall_seconds', '?')} s).")
    notes.append(f"{len(protocol.seeds)} seeds ({_seeds_text(protocol.seeds)}) on arm(s) "
                 f"{', '.join(map(str, arm_seeds))} per scenario, trigger {args.trigger}, {args.env}.")
    tasks = sum(len(spec.scenarios(protocol.scenarios)) for spec in policies) * len(arm_seeds)
    with tqdm(total=tasks, desc="policy x scenario x arm", disable=args.no_progress) as bar:
        frame, traces = evaluate_policies(policies, protocol, jobs=args.jobs, progress=bar.update)
    intervals = pd.concat([iqm_intervals(frame, metric) for metric in SUMMARY_METRICS], ignore_index=True)
    agent_names = list(dict.fromkeys(spec.name for spec in agents))
    paired = comparisons(frame, agent_names)
    improved = improvements(frame, agent_names)
    frame.to_csv(out / "reaction.csv", index=False)
    intervals.to_csv(out / "reaction_iqm.csv", index=False)
    paired.to_csv(out / "reaction_paired.csv", index=False)
    improved.to_csv(out / "reaction_improvement.csv", index=False)
    summary = summary_markdown(frame, intervals, paired, improved, notes)
    (out / "summary.md").write_text(summary)
    files = [out / "reaction.csv", out / "summary.md", plot_intervals(intervals, out / "reaction_iqm.png")]
    if not traces.empty:
        traces.to_csv(out / "reaction_traces.csv", index=False)
        files += [out / "reaction_traces.csv", plot_traces(traces, frame, out / "force_over_time.png")]
    print(summary)
    return files


def _seeds_text(seeds: tuple[int, ...]) -> str:
    contiguous = list(seeds) == list(range(seeds[0], seeds[0] + len(seeds)))
    return f"{seeds[0]}-{seeds[-1]}" if contiguous else ", ".join(map(str, seeds))


def _agent_specs(text: str) -> list:
    """``NAME=DIR`` or ``DIR`` (named after the directory) for ``--agent``: a directory written by train-reaction,
    or one whose subdirectories are (several training seeds, pooled under one name)."""
    from eval.reaction.evaluation import PolicySpec

    name, _, path = text.rpartition("=") if "=" in text else ("", "", text)
    directory = Path(path)
    if (directory / "config.json").exists():
        return [PolicySpec(name or directory.name, str(directory))]
    seeds = sorted(d for d in directory.glob("*") if (d / "config.json").exists()) if directory.is_dir() else []
    if not seeds:
        raise SystemExit(f"--agent: {directory} is not a directory written by gmmcd train-reaction (no config.json), "
                         "nor one that holds such directories")
    return [PolicySpec(name or directory.name, str(d)) for d in seeds]


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``gmmcd evaluate-reaction``."""
    p = sub.add_parser("evaluate-reaction", help="compare the reaction baselines and saved agents on fixed seeds",
                       formatter_class=HelpFormatter)
    p.add_argument("--agent", action="append", metavar="[NAME=]DIR",
                   help="a directory written by train-reaction, or one holding several (training seeds, pooled); "
                        "repeat for several")
    p.add_argument("--scenario", action="append", choices=SCENARIOS, help="repeat for several (default: all)")
    p.add_argument("--seeds", type=seed_list, metavar="A-B|A,B,...",
                   help="episode seeds (default: 1000-1029; 1000-1007 with --quick)")
    p.add_argument("--episodes", type=whole_number, help=f"seeds per scenario from --first-seed (default 30; "
                                                          f"{QUICK_EPISODES} with --quick)")
    p.add_argument("--first-seed", type=int, help="episode seeds run from here (default 1000)")
    add_reaction_env_arguments(p)
    p.add_argument("--arm-seeds", type=int, nargs="+", metavar="N",
                   help="evaluate on these as-built arms (default: --arm-seed's one)")
    p.add_argument("--quick", action="store_true",
                   help=f"also train a {QUICK_TIMESTEPS}-step SAC residual on {QUICK_RESIDUAL} on {QUICK_SCENARIO}, "
                        "and use fewer seeds")
    p.add_argument("--jobs", type=whole_number, default=0, help="worker processes (0: one per core)")
    add_out_dir_arguments(p, required=True, help="output directory")
    add_progress_argument(p)
    p.set_defaults(func=evaluate_reaction_command)
