"""What the ``gmmcd`` subcommands share: help formatting, argument types and the common options."""

from __future__ import annotations

import argparse
import importlib
from collections.abc import Sequence
from functools import cached_property
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gmmcd_env.envs.registration import ENV_ID, ENV_IDS, REACT_ENV_ID

if TYPE_CHECKING:
    import pandas as pd


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Each option's help with its default, where it has one (not None, nor a flag's False)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


class Registered(Sequence):
    """The names in one or more registries (``"module:attribute"``), imported only when argparse needs them (to
    check a value or show the choices), so that the registry's imports do not slow every command."""

    def __init__(self, *where: str):
        self.where = where

    @cached_property
    def names(self) -> list[str]:
        found = []
        for where in self.where:
            module, _, attribute = where.partition(":")
            found.extend(getattr(importlib.import_module(module), attribute))
        return found

    def __getitem__(self, index):
        return self.names[index]

    def __len__(self) -> int:
        return len(self.names)

    def __str__(self) -> str:
        return ", ".join(self.names)


def whole_number(text: str) -> int:
    """An int >= 0, for argparse."""
    try:
        value = int(text)
    except ValueError:
        value = -1
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a whole number >= 0, got {text!r}")
    return value


def detector_spec(spec: str) -> tuple[str, Any]:
    """(name, detector) for a registered name or a ``package.module:Class`` path, for argparse."""
    from detectors import load_detector

    try:
        return load_detector(spec)
    except ValueError as err:
        raise argparse.ArgumentTypeError(str(err).removeprefix("detector: ")) from err


def add_detector_argument(parser: argparse.ArgumentParser, default: str = "all registered") -> None:
    """``--detector`` (repeatable), each checked and loaded while parsing: a list of (name, detector)."""
    action = parser.add_argument(
        "--detector", action="append", type=detector_spec, metavar="NAME|module:Class",
        help=f"a registered detector (%(registered)s) or a 'package.module:Class' path; repeat for several "
             f"(default: {default})")
    # shown by %(registered)s, imported only then
    action.registered = Registered("detectors:REGISTRY", "detectors:SUPERVISED_REGISTRY")


def add_env_arguments(parser: argparse.ArgumentParser) -> None:
    """The environment's keyword arguments as command-line options."""
    g = parser.add_argument_group("environment")
    g.add_argument("--env", choices=list(ENV_IDS.values()), default=ENV_ID, help="Gymnasium env id")
    g.add_argument("--trajectory", choices=["test", "excitation"], default="test",
                   help="the test motion (sines and constant speeds) or the excitation trajectory (Eq. 10)")
    g.add_argument("--no-pushes", action="store_true", help="collision-free runs (for fitting detectors)")
    g.add_argument("--arm-seed", type=int, default=0,
                   help="which as-built arm (its model error, friction and actuator spread)")
    g.add_argument("--model-error-scale", type=float, default=None,
                   help="spread of the as-built arm around its CAD model (0: the arm is its CAD model; default: the "
                        "tier's)")
    g.add_argument("--tier", default="paper", help="hardware tier (gmmcd_env.sim.tiers: paper, fine, worn, hobby)")
    g.add_argument("--friction-scale", type=float, default=None,
                   help="multiplies every friction level (wear; default: the tier's)")
    g.add_argument("--fidelity", choices=["low_cost", "ideal"], default="low_cost",
                   help="ideal: no friction, no model error, exact sensing and ideal actuators")
    g.add_argument("--episode-seconds", type=float, default=60.0, help="simulated seconds per episode")
    g.add_argument("--physics-substeps", type=int, default=None,
                   help="physics steps per 2 ms control step (default: the env id's own)")
    g.add_argument("--excitation-seed", type=int, default=0,
                   help="which excitation trajectory (with --trajectory excitation)")


def env_kwargs(args: argparse.Namespace) -> dict[str, Any]:
    """Keyword arguments for ``gymnasium.make`` from parsed options."""
    kwargs = {"trajectory": args.trajectory, "pushes": not args.no_pushes, "arm_seed": args.arm_seed,
              "model_error_scale": args.model_error_scale, "friction_scale": args.friction_scale,
              "fidelity": args.fidelity, "episode_seconds": args.episode_seconds, "tier": args.tier,
              "excitation_seed": args.excitation_seed}
    if args.physics_substeps is not None:
        kwargs["physics_substeps"] = args.physics_substeps
    return kwargs


def add_progress_argument(parser: argparse.ArgumentParser) -> None:
    """``--no-progress``."""
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def add_out_dir_arguments(parser: argparse.ArgumentParser, **out: Any) -> None:
    """``--out DIR`` (``out``: its keyword arguments, e.g. default and help) and ``--force``, for a command
    that writes through ``eval.output_dir``."""
    parser.add_argument("--out", metavar="DIR", **out)
    parser.add_argument("--force", action="store_true",
                        help="write into --out even if it holds files gmmcd did not write (they are kept)")


def chosen_detectors(chosen: list[tuple[str, Any]] | None, supervised: bool = False) -> list[tuple[str, Any]]:
    """The detectors given with --detector, or every registered one, those of the supervised track (which learn
    from labelled runs) only where ``supervised``."""
    from detectors import REGISTRY, SUPERVISED_REGISTRY, load_detector

    return chosen or [load_detector(name) for name in (*REGISTRY, *(SUPERVISED_REGISTRY if supervised else ()))]


def checked_cache(args: argparse.Namespace) -> Path:
    """The rollout cache directory, made and checked for writing before the work starts."""
    from eval.cache_dirs import rollout_cache
    from eval.output_dir import check_writable_dir

    return check_writable_dir(Path(args.cache) if args.cache else rollout_cache())


def benchmark_names() -> Registered:
    """The registered benchmarks' names, read when argparse first needs them (per parser: a test may add one)."""
    return Registered("eval.bench.specs:BENCHMARKS")


def add_reaction_env_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--env", default=REACT_ENV_ID, help="the react task's env id")
    p.add_argument("--trigger", default="GMM",
                   help="what starts the reaction: a detector name (fitted on the arm's excitation data) or 'truth'")
    p.add_argument("--arm-seed", type=int, default=0, help="which as-built arm")
    p.add_argument("--action", choices=["impedance", "torque"], default="impedance",
                   help="the react task's action: reference velocities under the controller's law, or torque offsets")


def seed_list(text: str) -> tuple[int, ...]:
    """``"1000-1029"``, ``"3,5,7"`` or a mix (``"1-3,9"``): the seeds, in order, each once."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            low, dash, high = part.strip().partition("-")
            first, last = int(low), int(high) if dash else int(low)
            if last < first or first < 0:
                raise ValueError
            seeds += range(first, last + 1)
    except ValueError as err:
        raise argparse.ArgumentTypeError(f"expected seeds as A-B ranges or A,B,C lists of integers >= 0, got {text!r}") from err
    return tuple(dict.fromkeys(seeds))


def reaction_env_arguments(args: argparse.Namespace) -> dict:
    """The react-task arguments the reaction commands share."""
    return {"trigger": args.trigger, "arm_seed": args.arm_seed, "action": args.action}


def tuning_parser(description: str) -> argparse.ArgumentParser:
    """A benchmark script's parser with ``--arms`` (default the tuning arms, ``eval.bench.specs.TUNING_ARMS``) and
    ``--jobs``: the scripts that choose a detector's settings or probe an idea away from the benchmark's arms."""
    from eval.bench.specs import TUNING_ARMS

    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("--arms", type=seed_list, default=TUNING_ARMS, metavar="A-B", help="as-built tuning arms")
    parser.add_argument("--jobs", type=int, default=0, help="workers for the rollouts (0: one per core)")
    return parser


def candidate_rows(arm: Any, paths: dict, headline: str, candidates: dict[str, Any]) -> list[dict]:
    """Each of ``candidates`` (name: detector) fitted and scored on one tuning arm (an ``ArmRuns`` whose rollouts
    ``paths`` holds): its FP at 90 % TP (%) and median delay, as rows for ``print_over_arms`` (a worker's task)."""
    import warnings

    from eval.bench.rollouts import load
    from eval.scoring.evaluation import evaluate

    fit, test = load(arm.fit, paths), load(arm.test, paths)
    rows = []
    for name, detector in candidates.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            evaluation = evaluate(name, detector, fit, test, headline)
        rows.append({"arm": arm.arm_seed, "detector": name, "FP@TP90 %": 100 * evaluation.summary["fp_at_tp90"],
                     "median delay ms": evaluation.summary["median_delay_ms"]})
    return rows


def print_over_arms(table: pd.DataFrame, caption: str, digits: int = 2) -> None:
    """A tuning-arm script's report of ``table`` (one row per arm and detector, columns ``arm``,
    ``detector``, ``FP@TP90 %`` and more): each column's mean over arms, then FP@TP90 per arm, detectors in the
    order they came."""
    print(f"\n{caption}:")
    print(table.drop(columns="arm").groupby("detector", sort=False).mean().round(digits).to_markdown())
    print("\nper arm, FP@TP90 %:")
    per_arm = table.pivot(index="arm", columns="detector", values="FP@TP90 %")
    print(per_arm[list(dict.fromkeys(table["detector"]))].round(2).to_markdown())
