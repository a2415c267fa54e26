"""The eval tests' shared runs: the tiny benchmark's leaderboard (TR and GMM) with its cache, and a recorded log."""

import shutil

import pandas as pd
import pytest

from detectors import load_detector
from eval import run_leaderboard
from eval.bench.rollouts import ensure_rollouts, load
from gmmcd_env.data.dataset import collect
from tests.eval.tiny import TINY


@pytest.fixture(scope="session")
def cache(tmp_path_factory):
    return tmp_path_factory.mktemp("bench") / "cache"


@pytest.fixture(scope="session")
def result(cache):
    return run_leaderboard(TINY, [load_detector("TR"), load_detector("GMM")], cache=cache, jobs=1, progress=False)


@pytest.fixture(scope="session")
def labelled_cache(result, cache, tmp_path_factory):
    """A copy of the tiny benchmark's cache for the supervised track's tests, whose labelled rollouts must stay out of
    the cache whose files other tests count."""
    copy = tmp_path_factory.mktemp("labelled") / "cache"
    shutil.copytree(cache, copy)
    return copy


@pytest.fixture(scope="session")
def figures(tmp_path_factory):
    """A figure cache (``eval.report.figure_cache``) the output tests share, so that each figure is drawn once."""
    return tmp_path_factory.mktemp("figures")


@pytest.fixture(scope="session")
def frames(result, cache):
    """The tiny benchmark's fitting and test data (from the cache the leaderboard filled)."""
    arm = TINY.arms()[0]
    paths = ensure_rollouts([*arm.fit, *arm.test], cache, jobs=1)
    return load(arm.fit, paths), load(arm.test, paths)


@pytest.fixture(scope="session")
def log(tmp_path_factory, excitation_8s):
    """A recorded log: a collision-free excitation episode 0 (the detector tests' fitting data, so that on their
    worker the mixtures fitted on it are the cache's), then a pushed test episode 1."""
    fit = excitation_8s
    test = collect(episodes=1, seed=7, episode_seconds=12).assign(episode=1)
    assert not fit.in_collision.any() and test.in_collision.any() and not test.in_collision.all()
    path = tmp_path_factory.mktemp("log") / "log.parquet"
    pd.concat([fit, test], ignore_index=True).to_parquet(path, index=False)
    return path
