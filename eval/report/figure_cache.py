"""Drawn figures, cached by what they draw: a rerun whose figure has the same data and drawing code copies the PNG
drawn before instead of drawing it again.

Drawing is most of a fully cached leaderboard's time (pyinstrument, 2026-12-22: 15 of 28 s for bench-v2's 19
figures on 2 cores), and a detector researcher's rerun after changing one detector redraws only the figures that
show it. A figure's key is the SHA-256 of its task (the drawing function and its arguments, pickled; the output
path by its file name only, as every run draws into a fresh directory), of the drawing code's source
(``DRAWING``: Fig. 5 scores the fitted detectors where it is drawn) and of the plotting libraries' versions. Each
PNG is stored behind its checksum; a damaged one is drawn again.
"""

from __future__ import annotations

import functools
import hashlib
import pickle
import warnings
from functools import partial
from importlib.metadata import version
from pathlib import Path
from typing import Any

from eval.bench.rollouts import CacheWarning
from eval.parallel import parallel_map
from eval.scoring.fingerprint import ROOT
from gmmcd_env.utils.files import read_checksummed_pickle, write_checksummed_pickle
from gmmcd_env.utils.fingerprint import source_digest

DRAWING = ("eval/report", "eval/stats.py", "detectors", "gmmcd_env/core")
LIBRARIES = ("matplotlib", "scikit-posthocs", "numpy", "pandas", "scikit-learn")


@functools.cache
def drawing_digest() -> bytes:
    """SHA-256 of ``DRAWING``'s files and of ``LIBRARIES``' versions."""
    versions = ",".join(f"{name}={version(name)}" for name in LIBRARIES)
    return hashlib.sha256((source_digest(ROOT, DRAWING) + versions).encode()).digest()


def _output_path(task: partial) -> Path:
    """The one path among the task's arguments: where it draws."""
    paths = [a for a in (*task.args, *task.keywords.values()) if isinstance(a, Path)]
    if len(paths) != 1:
        raise ValueError(f"figure cache: a drawing task needs exactly one output path, got {paths}")
    return paths[0]


def figure_key(task: partial) -> str:
    """The cache key of a drawing task (the module docstring)."""
    def named(value: Any) -> Any:
        return value.name if isinstance(value, Path) else value

    data = pickle.dumps((task.func.__module__, task.func.__qualname__, [named(a) for a in task.args],
                         sorted((k, named(v)) for k, v in task.keywords.items())), protocol=pickle.HIGHEST_PROTOCOL)
    digest = hashlib.sha256(drawing_digest())
    digest.update(data)  # the same hash as of the two joined, without copying the task's pickle (ROCs of every arm)
    return digest.hexdigest()[:24]


def _draw(task: partial) -> None:
    """Draw one figure (a module-level function for the pool)."""
    task()


def draw_all(tasks: list[partial], cache: Path | None, jobs: int = 1) -> list[Path]:
    """Each drawing task's figure, in order: copied from ``cache`` where it holds the task's key, the others drawn on
    ``jobs`` workers (0 = one per core) and stored there (``cache`` None: all drawn, none stored)."""
    outs = [_output_path(task) for task in tasks]
    if cache is None:
        parallel_map(_draw, [(task,) for task in tasks], jobs)
        return outs
    stored = [cache / f"{figure_key(task)}.png.pickle" for task in tasks]
    missing = [i for i, (path, out) in enumerate(zip(stored, outs)) if not _copied(path, out)]
    parallel_map(_draw, [(tasks[i],) for i in missing], jobs)
    cache.mkdir(parents=True, exist_ok=True)
    for i in missing:
        write_checksummed_pickle(stored[i], outs[i].read_bytes())
    return outs


def _copied(stored: Path, out: Path) -> bool:
    """Whether the PNG at ``stored`` was read whole and written to ``out`` (a damaged file is warned of)."""
    if not stored.is_file():
        return False
    try:
        png = read_checksummed_pickle(stored)
        if not isinstance(png, bytes):
            raise ValueError("holds no image")
    except Exception as err:  # a damaged or foreign file: draw again
        warnings.warn(f"figure cache: could not read {stored.name} ({err}); drawing {out.name} again", CacheWarning,
                      stacklevel=3)
        return False
    out.write_bytes(png)
    return True
