"""The standard benchmark: a fixed set of as-built arms, each with collision-free excitation runs to fit
detectors on and separate pushed test runs to score them on, every seed pinned.

``bench-v1`` (the default, on LowCostArm-v1) is sized to rank. The arm is the unit of the
statistics, so its size is the number of arms. On bench-v0's protocol run on LowCostArm-v1 (6 arms,
3 x 40 s of fitting and 3 x 60 s of test runs each), the per-arm paired difference GMM - TR in FP at
90 % TP had a standard deviation of s = 4.1 points. The 95 % CI of a mean paired difference over n
arms is about t(0.975, n - 1) s / sqrt(n) wide on each side; at most 3 points needs n >= 10
(2.26 x 4.1 / sqrt(10) = 2.9). Six arms estimate s only loosely, so bench-v1 takes 16: an expected
half-width of 2.13 x 4.1 / 4 = 2.2 points, which stays within 3 points for s up to 5.6. The run's
``pairwise.csv`` reports the half-width it reached. The runs per arm stay those of bench-v0, so that
the arm, not the episode, carries the spread. ``bench-v1-quick`` (3 arms, one short run each) shows
the pipeline in well under a minute; its table says it is too small to rank.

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
import os
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
import pyarrow.parquet

from eval.parallel import parallel_map
from gmmcd_env.dataset import collect, write_parquet
from gmmcd_env.env import resolved_arguments
from gmmcd_env.fingerprint import plain, simulator_fingerprint
from gmmcd_env.output_dir import file_sha256
from gmmcd_env.registration import ENV_ID, ENV_ID_V0


@dataclass(frozen=True)
class Run:
    """One cached rollout: ``episodes`` episodes from ``reset(seed=seed + k)`` of ``env_id`` made with ``env``."""

    episodes: int
    seed: int
    env: tuple[tuple[str, Any], ...]
    env_id: str = ENV_ID

    def kwargs(self) -> dict[str, Any]:
        return dict(self.env)


@dataclass(frozen=True)
class ArmRuns:
    """The fitting and test rollouts of one as-built arm."""

    arm_seed: int
    fit: tuple[Run, ...]
    test: tuple[Run, ...]


@dataclass(frozen=True)
class BenchmarkSpec:
    """A versioned benchmark: which arms, how much collision-free fitting data, how much test data."""

    name: str
    arm_seeds: tuple[int, ...]
    fit_excitation_seeds: tuple[int, ...] = (0, 1, 2)
    fit_seconds: float = 40.0  # per excitation trajectory (two 20 s periods)
    test_episodes: int = 3
    test_seconds: float = 60.0
    env: dict[str, Any] = field(default_factory=dict)  # extra env kwargs shared by every run
    env_id: str = ENV_ID

    def arms(self) -> list[ArmRuns]:
        """Every rollout of the benchmark, seeds pinned: the test seed of arm a is 10000 + 100 a."""
        out = []
        for arm in self.arm_seeds:
            base = {"arm_seed": arm, **self.env}
            fit = tuple(Run(1, 0, tuple(sorted({**base, "trajectory": "excitation", "pushes": False,
                                                   "excitation_seed": s, "episode_seconds": self.fit_seconds}.items())),
                            self.env_id)
                        for s in self.fit_excitation_seeds)
            test = (Run(self.test_episodes, 10_000 + 100 * arm,
                        tuple(sorted({"pushes": True, **base, "trajectory": "test",  # env may set a push protocol
                                      "episode_seconds": self.test_seconds}.items())), self.env_id),)
            out.append(ArmRuns(arm, fit, test))
        return out

    def describe(self) -> str:
        return (f"{self.name} on {self.env_id}: arms {list(self.arm_seeds)}; fit on excitation trajectories "
                f"{list(self.fit_excitation_seeds)} "
                f"x {self.fit_seconds:.0f} s without pushes; test on {self.test_episodes} x {self.test_seconds:.0f} s "
                f"of the test motion with random pushes" + (f"; env {self.env}" if self.env else ""))


BENCHMARKS = {
    "bench-v1": BenchmarkSpec("bench-v1", arm_seeds=tuple(range(16)), env_id=ENV_ID),
    "bench-v1-quick": BenchmarkSpec("bench-v1-quick", arm_seeds=(0, 1, 2), fit_excitation_seeds=(0,), fit_seconds=30.0,
                                    test_episodes=1, test_seconds=60.0, env_id=ENV_ID),
    "bench-v0": BenchmarkSpec("bench-v0", arm_seeds=(0, 1, 2, 3, 4, 5), env_id=ENV_ID_V0),
    "bench-v0-quick": BenchmarkSpec("bench-v0-quick", arm_seeds=(0, 1), fit_excitation_seeds=(0,), fit_seconds=30.0,
                                    test_episodes=1, test_seconds=60.0, env_id=ENV_ID_V0),
}
DEFAULT_BENCHMARK = "bench-v1"


def default_cache() -> Path:
    """``$GMMCD_CACHE`` or the user cache directory."""
    if "GMMCD_CACHE" in os.environ:
        return Path(os.environ["GMMCD_CACHE"])
    return Path(os.environ.get("XDG_CACHE_HOME", Path.home() / ".cache")) / "gmmcd" / "rollouts"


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
    write_parquet(frame, path)
    manifest, partial = manifest_path(path), path.with_name(f".{path.stem}.{os.getpid()}.json.partial")
    partial.write_text(json.dumps({"rows": len(frame), "bytes": path.stat().st_size, "sha256": file_sha256(path)}))
    partial.replace(manifest)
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
    parallel_map(_simulate, [(run, paths[run]) for run in missing], jobs, backend, progress)
    return paths


def load(runs: tuple[Run, ...], paths: dict[Run, Path]) -> pd.DataFrame:
    """The runs' rollouts as one frame, episodes renumbered 0.. in order."""
    frames, offset = [], 0
    for run in runs:
        frame = pd.read_parquet(paths[run])
        frame["episode"] += offset
        offset = int(frame["episode"].max()) + 1
        frames.append(frame)
    return pd.concat(frames, ignore_index=True)
