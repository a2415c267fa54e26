"""``gmmcd compile``: compile the numba kernels into numba's on-disk cache (``make setup`` runs it)."""

from __future__ import annotations

import argparse
import time

from eval.cli.common import HelpFormatter


def compile_command(args: argparse.Namespace) -> int:
    """Compile (or load) every kernel through its callers; fail if one is left out of the cache."""
    from eval.compiled_kernels import compile_kernels, kernels

    start = time.perf_counter()
    missing = compile_kernels()
    if missing:
        print(f"gmmcd compile: error: not in numba's cache after the warm-up: {', '.join(missing)}")
        return 1
    print(f"gmmcd compile: {len(kernels())} kernels in numba's cache ({time.perf_counter() - start:.0f} s)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add ``gmmcd compile``."""
    p = sub.add_parser("compile", help="compile the simulator's and detectors' numba kernels into numba's cache, so "
                                       "that the first run does not pay it (make setup runs this)",
                       formatter_class=HelpFormatter)
    p.set_defaults(func=compile_command)
