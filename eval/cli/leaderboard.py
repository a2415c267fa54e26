"""``gmmcd leaderboard``: run a benchmark and write its leaderboard."""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

from eval.cli.common import (
    HelpFormatter,
    add_detector_argument,
    add_out_dir_arguments,
    add_progress_argument,
    benchmark_names,
    checked_cache,
    chosen_detectors,
    whole_number,
)
from gmmcd_env.envs.registration import ENV_ID, ENV_IDS


def leaderboard_command(args: argparse.Namespace) -> int:
    """Run the standard benchmark and write the leaderboard."""
    from eval.bench.leaderboard import run_leaderboard
    from eval.bench.specs import BENCHMARKS, DEFAULT_BENCHMARK
    from eval.output_dir import check_output_dir
    from eval.report.outputs import write_outputs
    from eval.report.tables import markdown_table

    check_output_dir(args.out, args.force)
    spec = BENCHMARKS[args.benchmark or (f"{DEFAULT_BENCHMARK}-quick" if args.quick else DEFAULT_BENCHMARK)]
    if args.env is not None:
        spec = replace(spec, name=f"{spec.name} protocol", env_id=args.env)
    if args.arms is not None:
        spec = spec.with_arms(args.arms)
    detectors = chosen_detectors(args.detector, supervised=args.supervised)
    start = time.perf_counter()
    if args.tier == "all":
        return _tier_map(args, spec, detectors, start)
    if args.tier is not None:
        spec = spec.with_tier(args.tier)
    cache = checked_cache(args)
    result = run_leaderboard(spec, detectors, cache, jobs=args.jobs, progress=not args.no_progress,
                             backend=args.backend)
    written = time.perf_counter()
    files = write_outputs(result, args.out, args.force, jobs=args.jobs, figures=cache / "figures")
    print(f"{result.description}\n")
    print(markdown_table(result.table(), can_rank=result.can_rank))
    phases = ", ".join(f"{phase} {seconds:.1f} s" for phase, seconds in
                       {**result.seconds, "outputs": time.perf_counter() - written}.items())
    print(f"\nwrote {', '.join(str(p) for p in files.values())} and ROC plots in {time.perf_counter() - start:.0f} s "
          f"({phases})")
    return 0


def _tier_map(args: argparse.Namespace, spec, detectors, start: float) -> int:
    """``--tier all``: the benchmark on every hardware tier, and the tier map."""
    from eval.bench.tier_map import run_tier_map, tier_map
    from eval.report.tier_map import tier_map_markdown, write_tier_map
    from gmmcd_env.sim.tiers import TIERS

    cache = checked_cache(args)
    results = run_tier_map(spec, list(TIERS), detectors, cache, jobs=args.jobs,
                           progress=not args.no_progress, backend=args.backend)
    files = write_tier_map(results, args.out, args.force, jobs=args.jobs, figures=cache / "figures")
    print(tier_map_markdown(tier_map({tier: result.per_arm() for tier, result in results.items()})))
    print(f"wrote {', '.join(str(p) for p in files.values())} and one leaderboard per tier in "
          f"{time.perf_counter() - start:.0f} s")
    return 0


def tier_name(text: str) -> str:
    """A hardware tier's name or "all", for argparse (the tiers are imported only when the option is used)."""
    from gmmcd_env.sim.tiers import TIERS

    if text != "all" and text not in TIERS:
        raise argparse.ArgumentTypeError(f"expected one of {sorted(TIERS)} or 'all', got {text!r}")
    return text


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``gmmcd leaderboard``."""
    p = sub.add_parser("leaderboard", help="run the standard benchmark and write the leaderboard",
                       formatter_class=HelpFormatter)
    p.add_argument("--quick", action="store_true", help="the small version (well under a minute)")
    p.add_argument("--benchmark", choices=benchmark_names(), metavar="NAME",
                   help="one of %(choices)s (default: bench-v2, or bench-v2-quick with --quick; bench-v1 and bench-v0 "
                        "reproduce their published tables)")
    p.add_argument("--tier", type=tier_name, metavar="NAME|all",
                   help="the hardware tier (gmmcd_env.sim.tiers: paper, fine, worn, hobby) to run the benchmark on "
                        "(default: the benchmark's own, bench-v2's is paper), or all: one leaderboard per tier "
                        "and the tier map")
    p.add_argument("--env", choices=list(ENV_IDS.values()),
                   help=f"run the benchmark's protocol on this env id instead of its own "
                        f"(e.g. {ENV_ID}: bench-v0 is defined on {ENV_IDS[0]})")
    p.add_argument("--arms", type=int, metavar="N",
                   help="the benchmark's first N arms only (on every tier): a smaller run than the sized one")
    add_detector_argument(p)
    p.add_argument("--supervised", action="store_true",
                   help="also run the supervised track (GB-sup), which learns from labelled pushed runs the benchmark "
                        "adds to each arm (bench-v2: 3 x 60 s, about a third more time cold)")
    add_out_dir_arguments(p, default="leaderboard", help="output directory (an earlier output there is replaced)")
    p.add_argument("--cache", metavar="DIR", help="rollout cache directory (default: $GMMCD_CACHE or "
                                                  "~/.cache/gmmcd/rollouts)")
    p.add_argument("--jobs", type=whole_number, default=0, help="parallel workers (0: one per core)")
    p.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="where the workers run: local processes, or Ray tasks (extra 'ray'; a local Ray unless "
                        "one is running)")
    add_progress_argument(p)
    p.set_defaults(func=leaderboard_command)
