"""``gmmcd compile``: compile the numba kernels into numba's on-disk cache (``make setup`` runs it)."""

from __future__ import annotations

import argparse
import time

from eval.cli.common import HelpFormatter


def compile_command(args: argparse.Namespace) -> int:
    """Run every kernel through its callers, compiling what numba's cache does not hold yet."""
    from eval.compiled_kernels import OUTCOMES, compile_kernels

    start = time.perf_counter()
    outcomes = list(compile_kernels().values())
    print(f"gmmcd compile: {len(outcomes)} kernels: "
          + ", ".join(f"{outcomes.count(what)} {what}" for what in OUTCOMES)
          + f" ({time.perf_counter() - start:.0f} s)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``gmmcd compile``."""
    p = sub.add_parser("compile", help="compile the simulator's and detectors' numba kernels into numba's cache, so "
                                       "that the first run does not pay it (make setup runs this)",
                       formatter_class=HelpFormatter)
    p.set_defaults(func=compile_command)
