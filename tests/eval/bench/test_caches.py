"""The rollout and evaluation caches: reused, keyed by what made them, damaged files recomputed."""

import pandas as pd
import pytest

import eval.bench.leaderboard
import eval.bench.rollouts
import eval.report.outputs
from detectors import TotalResidual, load_detector
from eval import run_leaderboard
from eval.bench.rollouts import cache_path
from tests.eval.tiny import TINY


def test_cache_is_reused(result, cache, monkeypatch):
    """A second run on the same spec and cache simulates nothing and gives the identical table."""
    assert len(list(cache.glob("*.parquet"))) == 2 and not list(cache.glob("*.partial"))

    def no_simulation(*args, **kwargs):
        raise AssertionError("simulated a cached run")

    monkeypatch.setattr(eval.bench.rollouts, "_simulate", no_simulation)
    again = run_leaderboard(TINY, [load_detector("TR"), load_detector("GMM")], cache=cache, jobs=1, progress=False)
    pd.testing.assert_frame_equal(again.table(), result.table())


def test_evaluations_are_cached_by_detector_and_data(result, cache, monkeypatch):
    """A rerun evaluates nothing it has evaluated before (same detector, parameters, code and rollouts);
    a changed parameter is evaluated afresh; a damaged cache file is replaced, with a warning."""
    calls = []
    real = eval.bench.leaderboard.evaluate

    def counting(name, *args):
        calls.append(name)
        return real(name, *args)

    monkeypatch.setattr(eval.bench.leaderboard, "evaluate", counting)
    again = run_leaderboard(TINY, [load_detector("TR"), load_detector("GMM")], cache=cache, jobs=1, progress=False)
    assert calls == []
    pd.testing.assert_frame_equal(again.table(), result.table())
    run_leaderboard(TINY, [("TR", TotalResidual(fit_quantile=0.9)), load_detector("GMM")], cache=cache, jobs=1,
                    progress=False)
    assert calls == ["TR"]
    store = cache / "evaluations"
    key = eval.bench.leaderboard.evaluation_key("GMM", load_detector("GMM")[1], TINY.arms()[0],
                                          {r: eval.bench.rollouts.cache_path(r, cache) for a in TINY.arms()
                                           for r in (*a.fit, *a.test)})
    (store / f"{key}.pkl").write_bytes(b"not a pickle")
    with pytest.warns(UserWarning, match="evaluating GMM again"):
        run_leaderboard(TINY, [load_detector("GMM")], cache=cache, jobs=1, progress=False)
    assert calls == ["TR", "GMM"]


def damage(path, how):
    """Damage a cached rollout file as a crash, a full disk or a stray copy would."""
    if how == "truncated":
        path.write_bytes(path.read_bytes()[: path.stat().st_size // 2])
    elif how == "half the rows":
        frame = pd.read_parquet(path)
        frame.iloc[: len(frame) // 2].to_parquet(path, index=False)
    else:
        eval.bench.rollouts.manifest_path(path).unlink()


@pytest.mark.parametrize("how", ["truncated", "half the rows", "no manifest"])
def test_damaged_rollout_is_detected(cache, result, tmp_path, how):
    """A cached rollout cut short, replaced by a valid file with fewer rows, or without its manifest does not
    pass the check; the intact one does."""
    arm = TINY.arms()[0]
    for name in (cache_path(arm.fit[0], cache).name, cache_path(arm.fit[0], cache).with_suffix(".json").name):
        (tmp_path / name).write_bytes((cache / name).read_bytes())
    path = tmp_path / cache_path(arm.fit[0], cache).name
    assert eval.bench.rollouts.rollout_problem(path) is None
    damage(path, how)
    assert eval.bench.rollouts.rollout_problem(path) is not None


def test_damaged_rollout_is_simulated_again(result, cache, tmp_path):
    """A valid Parquet holding half of a cached run's rows is simulated again, with one warning naming it,
    and the leaderboard is the one of the intact data (not silently that of half the rows)."""
    copy = tmp_path / "cache"
    copy.mkdir()
    for path in cache.glob("*.*"):
        (copy / path.name).write_bytes(path.read_bytes())
    fit_file = cache_path(TINY.arms()[0].fit[0], copy)
    rows = len(pd.read_parquet(fit_file))
    damage(fit_file, "half the rows")
    with pytest.warns(eval.bench.rollouts.CacheWarning) as caught:
        again = run_leaderboard(TINY, [load_detector("TR"), load_detector("GMM")], cache=copy, jobs=1, progress=False)
    assert len(caught) == 1 and fit_file.name in str(caught[0].message)
    assert len(pd.read_parquet(fit_file)) == rows
    pd.testing.assert_frame_equal(again.table(), result.table())


def test_foreign_evaluation_in_the_cache(result, cache, monkeypatch):
    """A cache file holding another detector's evaluation (a valid file, checksum and all) is not taken for
    this detector's: it is evaluated again, with a warning."""
    store = cache / "evaluations"
    paths = {r: cache_path(r, cache) for a in TINY.arms() for r in (*a.fit, *a.test)}
    tr, gmm = (store / f"{eval.bench.leaderboard.evaluation_key(n, d, TINY.arms()[0], paths)}.pkl"
               for n, d in (load_detector("TR"), load_detector("GMM")))
    gmm.write_bytes(tr.read_bytes())
    with pytest.warns(eval.bench.rollouts.CacheWarning, match="holds no evaluation of GMM"):
        again = run_leaderboard(TINY, [load_detector("TR"), load_detector("GMM")], cache=cache, jobs=1, progress=False)
    pd.testing.assert_frame_equal(again.table(), result.table())


def test_the_leaderboard_keeps_its_mixtures_in_its_cache(tmp_path):
    """run_leaderboard's workers fit inside ``on_disk(cache / "mixtures")``: after a run the fits are there."""
    from detectors import load_detector
    from detectors.mixture_cache import MIXTURES
    from eval import run_leaderboard
    from tests.eval.tiny import TINY

    run_leaderboard(TINY, [load_detector("GMM")], cache=tmp_path, jobs=1, progress=False)
    assert len(list((tmp_path / "mixtures").glob("*.pickle"))) > 0 and MIXTURES.directory is None


def test_missing_rollouts_are_simulated_longest_first(tmp_path, monkeypatch):
    """The workers get the missing runs longest first (bench-v2: each arm's test run before its fitting runs), so
    that none ends the phase on a long run alone; runs of the same length keep their order."""
    from eval.bench.specs import BENCHMARKS

    arms = BENCHMARKS["bench-v2"].arms()[:2]
    runs = [run for arm in arms for run in (*arm.fit, *arm.test)]
    order = []
    monkeypatch.setattr(eval.bench.rollouts, "parallel_map", lambda fn, tasks, *args: order.extend(r for r, _ in tasks))
    eval.bench.rollouts.ensure_rollouts(runs, tmp_path)
    assert order == [arms[0].test[0], arms[1].test[0], *arms[0].fit, *arms[1].fit]
    assert [eval.bench.rollouts.simulated_seconds(run) for run in order] == [180.0] * 2 + [40.0] * 6
