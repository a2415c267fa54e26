"""The ``gmmcd`` command line: demo rollouts, datasets, figures, the leaderboard, scoring a log, and the
reaction task's training and evaluation; one module per subcommand in ``eval.cli``.

A subcommand module has ``register(subparsers)``, which adds its parser with ``func`` set to a function
``command(args) -> int``; ``main`` runs it and turns the ordinary failures into one line on stderr:
``ValueError``, ``ImportError``, ``OSError`` and ``MemoryError`` exit with 2, Ctrl-C with 130; warnings
print as one line. A command that writes a directory checks it with ``eval.output_dir.check_output_dir``
before its work starts and writes it through ``eval.output_dir.output_dir``; one that writes a file
checks it with ``eval.output_dir.check_output_file``.
"""

from __future__ import annotations

import argparse
import sys
import warnings
from collections.abc import Sequence

from eval.cli import collect, demo, evaluate, evaluate_reaction, figures, leaderboard, precompile, train_reaction
from eval.cli.common import HelpFormatter

COMMANDS = (demo, collect, leaderboard, evaluate, figures, train_reaction, evaluate_reaction, precompile)


def build_parser() -> argparse.ArgumentParser:
    """The parser of ``gmmcd`` with every subcommand of ``COMMANDS``."""
    parser = argparse.ArgumentParser(prog="gmmcd", description="Collision detection benchmark on a simulated low-cost arm",
                                     formatter_class=HelpFormatter)
    sub = parser.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.register(sub)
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
