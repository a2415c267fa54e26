"""The ``gmmcd`` command line: demo rollouts, datasets, figures, the leaderboard and scoring a log.

A subcommand is a function ``command(args) -> int`` set as ``func`` on its subparser; ``main`` runs
it and turns the ordinary failures into one line on stderr: ``ValueError``, ``ImportError``,
``OSError`` and ``MemoryError`` exit with 2, Ctrl-C with 130; warnings print as one line. A command
that writes a directory checks it with ``gmmcd_env.output_dir.check_output_dir`` before its work
starts and writes it through ``gmmcd_env.output_dir.output_dir``; one that writes a file checks it
with ``gmmcd_env.output_dir.check_output_file``.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
import time
import warnings
from collections.abc import Sequence
from dataclasses import replace
from functools import cached_property
from pathlib import Path
from typing import Any

import numpy as np

from gmmcd_env.cli_reaction import register as register_reaction_commands
from gmmcd_env.registration import ENV_ID, ENV_IDS


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Each option's help with its default, where it has one (not None, nor a flag's False)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False:
            return action.help
        return super()._get_help_string(action)


class Registered(Sequence):
    """The names in a registry (``"module:attribute"``), imported only when argparse needs them (to check
    a value or show the choices), so that the registry's imports do not slow every command."""

    def __init__(self, where: str):
        self.where = where

    @cached_property
    def names(self) -> list[str]:
        module, _, attribute = self.where.partition(":")
        return list(getattr(importlib.import_module(module), attribute))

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
    action.registered = Registered("detectors:REGISTRY")  # shown by %(registered)s, imported only then


def add_env_arguments(parser: argparse.ArgumentParser) -> None:
    """The environment's keyword arguments as command-line options."""
    g = parser.add_argument_group("environment")
    g.add_argument("--env", choices=list(ENV_IDS.values()), default=ENV_ID, help="Gymnasium env id")
    g.add_argument("--trajectory", choices=["test", "excitation"], default="test",
                   help="the test motion (sines and constant speeds) or the excitation trajectory (Eq. 10)")
    g.add_argument("--no-pushes", action="store_true", help="collision-free runs (for fitting detectors)")
    g.add_argument("--arm-seed", type=int, default=0,
                   help="which as-built arm (its model error, friction and actuator spread)")
    g.add_argument("--model-error-scale", type=float, default=1.0,
                   help="spread of the as-built arm around its CAD model (0: the arm is its CAD model)")
    g.add_argument("--friction-scale", type=float, default=1.0, help="multiplies every friction level (wear)")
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
              "fidelity": args.fidelity, "episode_seconds": args.episode_seconds,
              "excitation_seed": args.excitation_seed}
    if args.physics_substeps is not None:
        kwargs["physics_substeps"] = args.physics_substeps
    return kwargs


def _row(label: str, values: np.ndarray, fmt: str = "{:8.3f}") -> str:
    return f"  {label:34s}" + "".join(fmt.format(v) for v in values)


def demo(args: argparse.Namespace) -> int:
    """A short rollout, reported: the arm, the pushes, and how the observer residual followed them."""
    import gymnasium as gym

    from gmmcd_env.dataset import record

    kwargs = env_kwargs(args)
    env = gym.make(args.env, **kwargs)
    start = time.perf_counter()
    rec = record(env, args.seed)
    elapsed = time.perf_counter() - start
    env.close()
    base = env.unwrapped
    steps = base.episode_steps
    rec["q_ref"] = base.reference.q[1 : steps + 1]
    f_ext = rec["f_ext"]

    arm = base.arm
    print(f"gmmcd demo: {base.episode_seconds:.0f} s of {args.env} ({kwargs['fidelity']}, arm_seed={arm.arm_seed}, "
          f"model_error_scale={arm.model_error_scale}), {kwargs['trajectory']} trajectory, reset seed {args.seed}")
    print(f"as-built arm: {arm.total_mass:.2f} kg with cable (CAD 3.43 kg); torque constants "
          + " ".join(f"{k:.3f}" for k in arm.torque_constant) + " Nm/A (datasheet 0.94)")
    print("static friction +/- (Nm): " + "  ".join(f"{p.static_pos:.2f}/{p.static_neg:.2f}" for p in arm.friction))
    drive = base.hardware.drive
    if drive is not None:
        print("drive trains: rotor inertia at the joint " + " ".join(f"{j * 1e3:.2f}" for j in drive.inertia)
              + " x 1e-3 kg m^2, play " + " ".join(f"{np.degrees(2 * b):.3f}" for b in drive.half_play)
              + f" deg, gear stiffness {drive.stiffness[0]:.0f} Nm/rad")
    if base.excitation is not None:
        from gmmcd_env.trajectories import regressor_condition_number

        print(f"excitation trajectory {kwargs['excitation_seed']}: regressor condition number "
              f"{regressor_condition_number(base.excitation, base.dynamics):.1f}")
    print(f"\npushes: {len(base.pushes)}")
    if base.pushes:
        print("   id  start(s)  dur(s)  peak(N)  kind  target  observable  max|J^T F|(Nm)  max|r|(Nm)")
        t = rec["t"]
        for p in base.pushes:
            on = (t > p.start) & (t < p.end + 0.1)
            ext = np.abs(rec["tau_ext"][on]).max() if on.any() else 0.0
            res = np.abs(rec["residual"][on]).max() if on.any() else 0.0
            print(f"  {p.push_id:3d}  {p.start:8.2f}  {p.duration:6.2f}  {p.peak:7.1f}  {p.kind:4s}  {p.target:6s}  "
                  f"{'yes' if p.observable else 'no ':10s}  {ext:14.2f}  {res:10.2f}")
    free = f_ext == 0
    err = np.degrees(rec["q_true"] - rec["q_ref"])
    print("\n  " + " " * 34 + "".join(f"{'joint' + str(j + 1):>8s}" for j in range(4)))
    if free.any():
        print(_row("residual rms, free motion (Nm)", np.sqrt((rec["residual"][free] ** 2).mean(0))))
        print(_row("residual 99th pct |r|, free (Nm)", np.percentile(np.abs(rec["residual"][free]), 99, axis=0)))
    pushed = ~free
    if pushed.sum() > 10:
        corr = [np.corrcoef(rec["residual"][pushed, j], rec["tau_ext"][pushed, j])[0, 1]
                if rec["tau_ext"][pushed, j].std() > 0 else math.nan for j in range(4)]
        print(_row("corr(r, J^T F) while pushed", np.array(corr)))
    print(_row("tracking error rms (deg)", np.sqrt((err**2).mean(0))))
    print(_row("tracking error max (deg)", np.abs(err).max(0)))
    print(f"\nsimulated {steps} control steps in {elapsed:.2f} s: {steps / elapsed:.0f} steps/s, "
          f"{base.episode_seconds / elapsed:.1f}x real time")
    return 0


def collect_command(args: argparse.Namespace) -> int:
    """Roll out episodes and write them as Parquet (and optionally as a Minari dataset)."""
    from gmmcd_env.output_dir import check_output_file
    from gmmcd_env.validation import check_int

    kwargs = env_kwargs(args)
    out = check_output_file(args.out, ".parquet")
    episodes, seed = check_int("episodes", args.episodes, minimum=1), check_int("seed", args.seed)
    if args.minari:  # one simulation for both outputs
        from gmmcd_env.minari_export import record_minari

        dataset, frame = record_minari(args.minari, episodes=episodes, seed=seed, env_id=args.env, **kwargs)
        print(f"wrote Minari dataset {args.minari} ({dataset.total_episodes} episodes, {dataset.total_steps} steps)")
    else:
        frame = _collect_with_progress(args.env, episodes, seed, kwargs, progress=not args.no_progress)
    from gmmcd_env.dataset import write_parquet

    write_parquet(frame, out)
    print(f"wrote {len(frame)} rows ({episodes} episodes) to {out}")
    return 0


def _collect_with_progress(env_id: str, episodes: int, seed: int, kwargs: dict[str, Any], progress: bool):
    """``gmmcd_env.collect``, with a progress bar over the simulated control steps."""
    import gymnasium as gym
    from tqdm.auto import tqdm

    from gmmcd_env.dataset import frame_of

    class StepProgress(gym.Wrapper):
        def step(self, action):
            bar.update(1)
            return self.env.step(action)

    env = gym.make(env_id, **kwargs)
    try:
        with tqdm(total=episodes * env.unwrapped.episode_steps, desc=f"{episodes} episode(s)", unit="step",
                  disable=not progress, leave=False) as bar:
            return frame_of(StepProgress(env), episodes, seed, kwargs)
    finally:
        env.close()


def figures_command(args: argparse.Namespace) -> int:
    """Write the README's figures, or with --paper the paper's Figs. 4-6 from a benchmark run."""
    from gmmcd_env.output_dir import check_writable_dir

    out = check_writable_dir(args.out)  # before the work
    if args.paper:
        from eval.benchmark import BENCHMARKS
        from eval.leaderboard import run_leaderboard
        from eval.report import paper_figure_paths

        result = run_leaderboard(BENCHMARKS[args.benchmark], _detectors(args.detector), _cache(args),
                                 progress=not args.no_progress)
        for path in paper_figure_paths(result, out).values():
            print("wrote", path)
        return 0
    from gmmcd_env.figures import plot_residual, render_push_frame

    print("wrote", render_push_frame(out / "arm_push.png", seed=args.seed))
    print("wrote", plot_residual(out / "residual_vs_true_torque.png", seed=args.seed))
    return 0


def _detectors(chosen: list[tuple[str, Any]] | None) -> list[tuple[str, Any]]:
    """The detectors given with --detector, or every registered one."""
    from detectors import REGISTRY, load_detector

    return chosen or [load_detector(name) for name in REGISTRY]


def _cache(args: argparse.Namespace) -> Path:
    """The rollout cache directory, made and checked for writing before the work starts."""
    from eval.benchmark import default_cache
    from gmmcd_env.output_dir import check_writable_dir

    return check_writable_dir(Path(args.cache) if args.cache else default_cache())


def leaderboard_command(args: argparse.Namespace) -> int:
    """Run the standard benchmark and write the leaderboard."""
    from eval.benchmark import BENCHMARKS, DEFAULT_BENCHMARK
    from eval.leaderboard import run_leaderboard
    from eval.report import markdown_table, write_outputs
    from gmmcd_env.output_dir import check_output_dir

    check_output_dir(args.out, args.force)
    spec = BENCHMARKS[args.benchmark or (f"{DEFAULT_BENCHMARK}-quick" if args.quick else DEFAULT_BENCHMARK)]
    if args.env is not None:
        spec = replace(spec, name=f"{spec.name} protocol", env_id=args.env)
    detectors = _detectors(args.detector)
    start = time.perf_counter()
    result = run_leaderboard(spec, detectors, _cache(args), jobs=args.jobs, progress=not args.no_progress,
                             backend=args.backend)
    files = write_outputs(result, args.out, args.force)
    print(f"{result.description}\n")
    print(markdown_table(result.table(), can_rank=result.can_rank))
    print(f"\nwrote {', '.join(str(p) for p in files.values())} and ROC plots in {time.perf_counter() - start:.0f} s")
    return 0


def _read_log(path: str):
    import pandas as pd

    p = Path(path)
    if not p.exists():
        raise ValueError(f"data: no such file {p}")
    if p.suffix not in (".parquet", ".csv"):
        raise ValueError(f"data: expected a .parquet or .csv file, got {p}")
    try:
        return pd.read_parquet(p) if p.suffix == ".parquet" else pd.read_csv(p)
    except (ValueError, OSError) as err:  # pandas' and pyarrow's parse errors are ValueErrors
        raise ValueError(f"data: cannot read {p}: {err}") from err


def evaluate_command(args: argparse.Namespace) -> int:
    """Score detectors on a recorded log, fitting them on its collision-free part."""
    from tqdm.auto import tqdm

    from eval.leaderboard import LeaderboardResult, evaluate
    from eval.report import markdown_table, write_outputs
    from gmmcd_env.output_dir import check_output_dir

    if args.out:
        check_output_dir(args.out, args.force)
    data = _read_log(args.data)
    try:
        fit_rows = data.eval(args.fit)
    except Exception as err:  # pandas raises many kinds for a bad expression
        raise ValueError(f"fit: cannot evaluate {args.fit!r} on the data's columns: {err}") from err
    if not (hasattr(fit_rows, "dtype") and fit_rows.dtype == bool and fit_rows.shape == (len(data),)):
        raise ValueError(f"fit: {args.fit!r} must select rows (a boolean expression such as 'episode == 0')")
    fit_rows = fit_rows.to_numpy()
    if not fit_rows.any() or fit_rows.all():
        raise ValueError(f"fit: {args.fit!r} selects {int(fit_rows.sum())} of {len(data)} rows; "
                         "need a fitting part and a test part")
    fit, test = data[fit_rows], data[~fit_rows]
    detectors = _detectors(args.detector)
    evaluations = {(name, 0): evaluate(name, det, fit, test)
                   for name, det in tqdm(detectors, desc="detectors", disable=args.no_progress, leave=False)}
    result = LeaderboardResult(f"data {Path(args.data).name}",
                               f"{args.data}: fitted on the {len(fit)} rows where {args.fit}, scored on the other "
                               f"{len(test)}", evaluations)
    print(markdown_table(result.table()))
    if args.out:
        files = write_outputs(result, args.out, args.force)
        print(f"\nwrote {', '.join(str(p) for p in files.values())}")
    return 0


def add_progress_argument(parser: argparse.ArgumentParser) -> None:
    """``--no-progress``."""
    parser.add_argument("--no-progress", action="store_true", help="no progress bars")


def add_out_dir_arguments(parser: argparse.ArgumentParser, **out: Any) -> None:
    """``--out DIR`` (``out``: its keyword arguments, e.g. default and help) and ``--force``, for a command
    that writes through ``gmmcd_env.output_dir``."""
    parser.add_argument("--out", metavar="DIR", **out)
    parser.add_argument("--force", action="store_true",
                        help="write into --out even if it holds files gmmcd did not write (they are kept)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gmmcd", description="Collision detection benchmark on a simulated low-cost arm",
                                     formatter_class=HelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="roll out one episode and report what the arm and the observer did",
                       formatter_class=HelpFormatter)
    add_env_arguments(p)
    p.set_defaults(episode_seconds=20.0, func=demo)
    p.add_argument("--seed", type=int, default=0, help="reset seed (trajectory and pushes)")

    p = sub.add_parser("collect", help="roll out episodes into a tidy Parquet dataset", formatter_class=HelpFormatter)
    add_env_arguments(p)
    p.add_argument("--episodes", type=int, default=1, help="episodes to roll out")
    p.add_argument("--seed", type=int, default=0, help="episode k uses reset(seed=seed + k)")
    p.add_argument("--out", required=True, metavar="FILE.parquet", help="output Parquet file")
    p.add_argument("--minari", metavar="NAME", help="also record the rollouts as a Minari dataset (extra 'minari')")
    add_progress_argument(p)
    p.set_defaults(func=collect_command)

    benchmarks = Registered("eval.benchmark:BENCHMARKS")
    p = sub.add_parser("leaderboard", help="run the standard benchmark and write the leaderboard",
                       formatter_class=HelpFormatter)
    p.add_argument("--quick", action="store_true", help="the small version (well under a minute)")
    p.add_argument("--benchmark", choices=benchmarks, metavar="NAME",
                   help="one of %(choices)s (default: bench-v1, or bench-v1-quick with --quick; bench-v0 "
                        "reproduces the LowCostArm-v0 table)")
    p.add_argument("--env", choices=list(ENV_IDS.values()),
                   help=f"run the benchmark's protocol on this env id instead of its own "
                        f"(e.g. {ENV_ID}: bench-v0 is defined on {ENV_IDS[0]})")
    add_detector_argument(p)
    add_out_dir_arguments(p, default="leaderboard", help="output directory (an earlier output there is replaced)")
    p.add_argument("--cache", metavar="DIR", help="rollout cache directory (default: $GMMCD_CACHE or "
                                                  "~/.cache/gmmcd/rollouts)")
    p.add_argument("--jobs", type=whole_number, default=0, help="parallel workers (0: one per core)")
    p.add_argument("--backend", choices=["local", "ray"], default="local",
                   help="where the workers run: local processes, or Ray tasks (extra 'ray'; a local Ray unless "
                        "one is running)")
    add_progress_argument(p)
    p.set_defaults(func=leaderboard_command)

    p = sub.add_parser("evaluate", help="score detectors on a recorded log (Parquet or CSV in the dataset layout)",
                       formatter_class=HelpFormatter)
    p.add_argument("--data", required=True, metavar="FILE",
                   help="the log: .parquet or .csv with columns t, in_collision and per joint i qd{i}, r{i} (and "
                        "what the detectors read); optional: episode, push_id")
    p.add_argument("--fit", required=True, metavar="EXPRESSION",
                   help="pandas expression selecting the collision-free fitting rows, e.g. 'episode == 0'")
    add_detector_argument(p)
    add_out_dir_arguments(p, help="also write the leaderboard files into this directory")
    add_progress_argument(p)
    p.set_defaults(func=evaluate_command)

    p = sub.add_parser("figures", help="render the README's figures, or the paper's Figs. 4-6 from a benchmark run",
                       formatter_class=HelpFormatter)
    p.add_argument("--out", default="docs", metavar="DIR", help="directory the images are written into")
    p.add_argument("--seed", type=int, default=0, help="reset seed of the motion (the pushes are scripted)")
    p.add_argument("--paper", action="store_true",
                   help="Figs. 4-6 of the paper (mixtures, an 8 s window, ROC bands) from --benchmark's run")
    p.add_argument("--benchmark", choices=benchmarks, default="bench-v1-quick", metavar="NAME",
                   help="with --paper: one of %(choices)s")
    add_detector_argument(p)
    p.add_argument("--cache", metavar="DIR", help="with --paper: rollout cache directory")
    add_progress_argument(p)
    p.set_defaults(func=figures_command)

    register_reaction_commands(sub)
    return parser


def _one_line(command: str):
    """``warnings.formatwarning`` for the command line: "gmmcd COMMAND: warning: message", one line."""
    def formatwarning(message, category, filename, lineno, line=None) -> str:
        return f"gmmcd {command}: warning: {message}\n"
    return formatwarning


def main(argv: Sequence[str] | None = None) -> int:
    """Run one subcommand; ordinary errors become one line on stderr and exit code 2, Ctrl-C 130."""
    try:
        args = build_parser().parse_args(argv)
    except KeyboardInterrupt:  # the detector and benchmark registries are imported while parsing
        print("gmmcd: interrupted", file=sys.stderr)
        return 130
    formatwarning, warnings.formatwarning = warnings.formatwarning, _one_line(args.command)
    try:
        return args.func(args)
    except KeyboardInterrupt:
        print(f"gmmcd {args.command}: interrupted", file=sys.stderr)
        return 130
    except (ValueError, ImportError, OSError) as err:
        print(f"gmmcd {args.command}: error: {err}", file=sys.stderr)
        return 2
    except MemoryError as err:
        print(f"gmmcd {args.command}: error: out of memory{f' ({err})' if str(err) else ''}", file=sys.stderr)
        return 2
    finally:
        warnings.formatwarning = formatwarning  # (catch_warnings does not restore it)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
