"""The benchmark's rollouts, simulated once and cached on disk.

Rollouts are cached as Parquet under a key of every resolved argument of the env that made them
(defaults and version presets filled in, configurations field by field) plus a fingerprint of the
simulator's source, so adding a detector re-simulates nothing, and changing the simulator or any
default re-simulates everything it touches. Beside each file, a manifest (``<key>.json``, written
after the data and renamed into place) holds its row count, size and SHA-256: a cached file that does
not match its manifest (damaged, truncated, or without one) is simulated again, with a
``CacheWarning``.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import pandas as pd
import pyarrow.parquet

from eval.bench.specs import ArmRuns, Run
from eval.parallel import parallel_map
from gmmcd_env.data.dataset import collect
from gmmcd_env.envs.arguments import resolved_arguments
from gmmcd_env.utils.files import atomic_write, file_sha256
from gmmcd_env.utils.fingerprint import plain, simulator_fingerprint


def cache_path(run: Run, cache: Path) -> Path:
    """Where ``run``'s rollouts are cached: keyed on what determines them, not on how the kwargs were spelled."""
    key = json.dumps({"episodes": run.episodes, "seed": run.seed, "env_id": run.env_id,
                      "arguments": plain(resolved_arguments(run.env_id, **run.kwargs())),
                      "simulator": simulator_fingerprint()}, sort_keys=True, default=repr)
    return cache / f"{hashlib.sha256(key.encode()).hexdigest()[:24]}.parquet"


class CacheWarning(UserWarning):
    """A cached file was unusable (damaged, incomplete or foreign) and is being computed again."""


def manifest_path(path: Path) -> Path:
    """The manifest beside a cached rollout file."""
    return path.with_suffix(".json")


def rollout_problem(path: Path) -> str | None:
    """Why the cached rollout file ``path`` cannot be used (None: it matches its manifest)."""
    try:
        manifest = json.loads(manifest_path(path).read_text())
        rows, size, digest = int(manifest["rows"]), int(manifest["bytes"]), manifest["sha256"]
    except FileNotFoundError:
        return "has no manifest (an interrupted write?)"
    except (OSError, ValueError, KeyError, TypeError):
        return "has an unreadable manifest"
    if path.stat().st_size != size:
        return f"has {path.stat().st_size} bytes, its manifest {size}"
    if file_sha256(path) != digest:
        return "does not match its manifest's checksum"
    if pyarrow.parquet.read_metadata(path).num_rows != rows:
        return f"does not hold its manifest's {rows} rows"
    return None


def _simulate(run: Run, path: Path) -> Path:
    """Simulate ``run`` into ``path``, then write its manifest (so a file without one is incomplete)."""
    with warnings.catch_warnings():  # a benchmark defined on an older env version makes it on purpose
        warnings.filterwarnings("ignore", message=".*is out of date", category=DeprecationWarning)
        frame = collect(episodes=run.episodes, seed=run.seed, env_id=run.env_id, **run.kwargs())
    atomic_write(path, lambda partial: frame.to_parquet(partial, index=False))
    manifest = {"rows": len(frame), "bytes": path.stat().st_size, "sha256": file_sha256(path)}
    atomic_write(manifest_path(path), lambda partial: partial.write_text(json.dumps(manifest)))
    return path


def ensure_rollouts(runs: list[Run], cache: Path, jobs: int = 0, progress: Callable[[int], None] | None = None,
                    backend: str = "local") -> dict[Run, Path]:
    """Simulate the runs missing from ``cache``, or whose cached file does not match its manifest, on
    ``jobs`` workers of ``backend`` (see ``eval.parallel``; 0 = one per core)."""
    paths = {run: cache_path(run, cache) for run in runs}
    missing = []
    for run, path in paths.items():
        if not path.exists():
            missing.append(run)
        elif (problem := rollout_problem(path)) is not None:
            warnings.warn(f"rollout cache: {path} {problem}; simulating it again", CacheWarning, stacklevel=2)
            missing.append(run)
    # The longest runs first, so that the workers end on short ones together (bench-v2: an arm's 180 s test run last
    # would leave the other worker idle for most of its 10 s); which worker simulates a run changes none of its bits.
    missing.sort(key=simulated_seconds, reverse=True)
    parallel_map(_simulate, [(run, paths[run]) for run in missing], jobs, backend, progress)
    return paths


def simulated_seconds(run: Run) -> float:
    """How long ``run`` simulates (0 if its env sets no ``episode_seconds``): what its rollout costs."""
    return run.episodes * float(dict(run.env).get("episode_seconds", 0.0))


def arm_frames(arms: list[ArmRuns], cache: Path,
               jobs: int = 0) -> Iterator[tuple[ArmRuns, pd.DataFrame, pd.DataFrame]]:
    """(arm, fitting data, test data) of each of ``arms``, simulating the rollouts missing from ``cache`` first."""
    paths = ensure_rollouts([run for arm in arms for run in (*arm.fit, *arm.test)], cache, jobs)
    for arm in arms:
        yield arm, load(arm.fit, paths), load(arm.test, paths)


def load(runs: tuple[Run, ...], paths: dict[Run, Path]) -> pd.DataFrame:
    """The runs' rollouts as one frame, episodes renumbered 0.. in order."""
    frames, offset = [], 0
    for run in runs:
        frame = pd.read_parquet(paths[run])
        frame["episode"] += offset
        offset = int(frame["episode"].max()) + 1
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)
