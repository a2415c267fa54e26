"""The ``gmmcd`` command line: demo rollouts, datasets and figures."""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from gmmcd_env.cli_reaction import register as register_reaction_commands
from gmmcd_env.registration import ENV_ID, ENV_IDS


def add_env_arguments(parser: argparse.ArgumentParser) -> None:
    """The environment's keyword arguments as command-line options."""
    g = parser.add_argument_group("environment")
    g.add_argument("--env", choices=list(ENV_IDS.values()), default=ENV_ID, help=f"env id (default {ENV_ID})")
    g.add_argument("--trajectory", choices=["test", "excitation"], default="test")
    g.add_argument("--no-pushes", action="store_true", help="collision-free runs (for fitting detectors)")
    g.add_argument("--arm-seed", type=int, default=0, help="which as-built arm")
    g.add_argument("--model-error-scale", type=float, default=1.0)
    g.add_argument("--friction-scale", type=float, default=1.0, help="multiplies every friction level (wear)")
    g.add_argument("--fidelity", choices=["low_cost", "ideal"], default="low_cost")
    g.add_argument("--episode-seconds", type=float, default=60.0)
    g.add_argument("--physics-substeps", type=int, default=None)
    g.add_argument("--excitation-seed", type=int, default=0)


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
    from gmmcd_env.dataset import collect, write_parquet

    kwargs = env_kwargs(args)
    out = Path(args.out)
    if out.suffix != ".parquet":
        raise ValueError(f"--out must end in .parquet, got {out}")
    if args.minari:  # one simulation for both outputs
        from gmmcd_env.minari_export import record_minari

        dataset, frame = record_minari(args.minari, episodes=args.episodes, seed=args.seed, env_id=args.env, **kwargs)
        print(f"wrote Minari dataset {args.minari} ({dataset.total_episodes} episodes, {dataset.total_steps} steps)")
    else:
        frame = collect(episodes=args.episodes, seed=args.seed, env_id=args.env, **kwargs)
    write_parquet(frame, out)
    print(f"wrote {len(frame)} rows ({args.episodes} episodes) to {out}")
    return 0


def figures_command(args: argparse.Namespace) -> int:
    """Write the README's figures, or with --paper the paper's Figs. 4-6 from a benchmark run."""
    out = Path(args.out)
    if args.paper:
        from eval.benchmark import BENCHMARKS, default_cache
        from eval.leaderboard import run_leaderboard
        from eval.report import paper_figure_paths

        if args.benchmark not in BENCHMARKS:
            raise ValueError(f"benchmark: expected one of {sorted(BENCHMARKS)}, got {args.benchmark!r}")
        result = run_leaderboard(BENCHMARKS[args.benchmark], _detectors(args.detector),
                                 Path(args.cache) if args.cache else default_cache(), progress=not args.no_progress)
        out.mkdir(parents=True, exist_ok=True)
        for path in paper_figure_paths(result, out).values():
            print("wrote", path)
        return 0
    from gmmcd_env.figures import plot_residual, render_push_frame

    out.mkdir(parents=True, exist_ok=True)
    print("wrote", render_push_frame(out / "arm_push.png", seed=args.seed))
    print("wrote", plot_residual(out / "residual_vs_true_torque.png", seed=args.seed))
    return 0


def _detectors(specs: list[str] | None):
    from detectors import REGISTRY, load_detector

    return [load_detector(spec) for spec in (specs or list(REGISTRY))]


def leaderboard_command(args: argparse.Namespace) -> int:
    """Run the standard benchmark and write the leaderboard."""
    from eval.benchmark import BENCHMARKS, DEFAULT_BENCHMARK, default_cache
    from eval.leaderboard import run_leaderboard
    from eval.report import markdown_table, write_outputs

    name = args.benchmark or (f"{DEFAULT_BENCHMARK}-quick" if args.quick else DEFAULT_BENCHMARK)
    if name not in BENCHMARKS:
        raise ValueError(f"benchmark: expected one of {sorted(BENCHMARKS)}, got {name!r}")
    spec = BENCHMARKS[name]
    if args.env is not None:
        if args.env not in ENV_IDS.values():
            raise ValueError(f"env: expected one of {list(ENV_IDS.values())}, got {args.env!r}")
        spec = replace(spec, name=f"{spec.name} protocol", env_id=args.env)
    detectors = _detectors(args.detector)
    start = time.perf_counter()
    result = run_leaderboard(spec, detectors, Path(args.cache) if args.cache else default_cache(),
                             jobs=args.jobs, progress=not args.no_progress)
    files = write_outputs(result, args.out)
    print(f"{result.description}\n")
    print(markdown_table(result.table(), can_rank=result.can_rank))
    print(f"\nwrote {', '.join(str(p) for p in files.values())} and ROC plots in {time.perf_counter() - start:.0f} s")
    return 0


def _read_log(path: str):
    import pandas as pd

    p = Path(path)
    if not p.exists():
        raise ValueError(f"data: no such file {p}")
    if p.suffix == ".parquet":
        return pd.read_parquet(p)
    if p.suffix == ".csv":
        return pd.read_csv(p)
    raise ValueError(f"data: expected a .parquet or .csv file, got {p}")


def evaluate_command(args: argparse.Namespace) -> int:
    """Score detectors on a recorded log, fitting them on its collision-free part."""
    from eval.leaderboard import LeaderboardResult, evaluate
    from eval.report import markdown_table, write_outputs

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
    evaluations = {(name, 0): evaluate(name, det, fit, test) for name, det in _detectors(args.detector)}
    result = LeaderboardResult(f"data {Path(args.data).name}",
                               f"{args.data}: fitted on the {len(fit)} rows where {args.fit}, scored on the other "
                               f"{len(test)}", evaluations)
    print(markdown_table(result.table()))
    if args.out:
        files = write_outputs(result, args.out)
        print(f"\nwrote {', '.join(str(p) for p in files.values())}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="gmmcd", description="Collision detection benchmark on a simulated low-cost arm")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("demo", help="roll out one episode and report what the arm and the observer did")
    add_env_arguments(p)
    p.set_defaults(episode_seconds=20.0, func=demo)
    p.add_argument("--seed", type=int, default=0, help="reset seed (trajectory and pushes)")

    p = sub.add_parser("collect", help="roll out episodes into a tidy Parquet dataset")
    add_env_arguments(p)
    p.add_argument("--episodes", type=int, default=1)
    p.add_argument("--seed", type=int, default=0, help="episode k uses reset(seed=seed + k)")
    p.add_argument("--out", required=True, help="output .parquet file")
    p.add_argument("--minari", metavar="NAME", help="also record the rollouts as a Minari dataset (extra 'minari')")
    p.set_defaults(func=collect_command)

    p = sub.add_parser("leaderboard", help="run the standard benchmark and write the leaderboard")
    p.add_argument("--quick", action="store_true", help="the small version (well under a minute)")
    p.add_argument("--benchmark", help="benchmark name (default bench-v1, or bench-v1-quick with --quick; "
                                       "bench-v0 reproduces the LowCostArm-v0 table)")
    p.add_argument("--env", help="run the benchmark's protocol on this env id instead of its own "
                                 f"(e.g. {ENV_ID}: bench-v0 is defined on {ENV_IDS[0]})")
    p.add_argument("--detector", action="append", metavar="NAME|module:Class",
                   help="a registered detector or a dotted path; repeat for several (default: all registered)")
    p.add_argument("--out", default="leaderboard", help="output directory (replaced whole at the end)")
    p.add_argument("--cache", help="rollout cache directory (default $GMMCD_CACHE or ~/.cache/gmmcd/rollouts)")
    p.add_argument("--jobs", type=int, default=0, help="simulation processes (default: one per core)")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=leaderboard_command)

    p = sub.add_parser("evaluate", help="score detectors on a recorded log (Parquet or CSV in the dataset layout)")
    p.add_argument("--data", required=True)
    p.add_argument("--fit", required=True, metavar="EXPRESSION",
                   help="pandas expression selecting the collision-free fitting rows, e.g. 'episode == 0'")
    p.add_argument("--detector", action="append", metavar="NAME|module:Class")
    p.add_argument("--out", help="also write the leaderboard files there")
    p.set_defaults(func=evaluate_command)

    p = sub.add_parser("figures", help="render the README's figures, or the paper's Figs. 4-6 from a benchmark run")
    p.add_argument("--out", default="docs")
    p.add_argument("--seed", type=int, default=0, help="reset seed of the motion (the pushes are scripted)")
    p.add_argument("--paper", action="store_true",
                   help="Figs. 4-6 of the paper (mixtures, an 8 s window, ROC bands) from --benchmark's run")
    p.add_argument("--benchmark", default="bench-v1-quick", help="with --paper: which benchmark (default bench-v1-quick)")
    p.add_argument("--detector", action="append", metavar="NAME|module:Class", help="with --paper (default: all)")
    p.add_argument("--cache", help="with --paper: rollout cache directory")
    p.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=figures_command)

    register_reaction_commands(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, ImportError) as err:
        print(f"gmmcd {args.command}: error: {err}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
