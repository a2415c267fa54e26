"""``gmmcd evaluate``: score detectors on a recorded log, fitting them on its collision-free part."""

from __future__ import annotations

import argparse
from pathlib import Path

from eval.cli.common import (
    HelpFormatter,
    add_detector_argument,
    add_out_dir_arguments,
    add_progress_argument,
    chosen_detectors,
)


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

    from eval.bench.leaderboard import LeaderboardResult
    from eval.output_dir import check_output_dir
    from eval.report.outputs import write_outputs
    from eval.report.tables import markdown_table
    from eval.scoring.evaluation import evaluate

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
    detectors = chosen_detectors(args.detector)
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


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``gmmcd evaluate``."""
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
