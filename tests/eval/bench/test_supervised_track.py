"""The supervised track in the leaderboard: labelled runs of their own seeds, and a row that learns from them."""

from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from detectors import load_detector
from eval import BenchmarkSpec, run_leaderboard
from eval.bench.leaderboard import evaluation_key
from eval.bench.rollouts import ensure_rollouts, load
from eval.bench.specs import BENCHMARKS, LABELLED_SEED, TUNING_ARMS, tuning_spec
from eval.scoring.evaluation import evaluate, supervised_training
from tests.eval.tiny import TINY, TINY_LABELLED


def test_labelled_runs_share_no_seed_with_any_test_run():
    """Every benchmark's and the tuning arms' test episodes start at seeds no labelled episode of any arm uses."""
    specs = [*BENCHMARKS.values(), tuning_spec(tuple(range(900, 948)))]
    test_seeds = {run.seed + k for spec in specs for arm in spec.arms() for run in arm.test for k in range(run.episodes)}
    labelled = {LABELLED_SEED + 100 * arm + k for arm in [*range(48), *TUNING_ARMS, *range(900, 948)] for k in range(3)}
    assert not test_seeds & labelled
    arm = TINY_LABELLED.arms()[0]
    assert len(arm.labelled) == 1 and arm.labelled[0].seed == LABELLED_SEED
    assert arm.labelled[0].env == arm.test[0].env  # the test motion and its pushes, other seeds
    assert TINY.arms()[0].labelled == ()


def test_a_benchmark_without_labelled_runs_refuses_a_supervised_row(tmp_path):
    with pytest.raises(ValueError, match="no labelled runs"):
        run_leaderboard(TINY, [load_detector("GB-sup")], cache=tmp_path, jobs=1, progress=False)


@pytest.mark.xdist_group("supervised track")  # with the CLI's test, which then finds this evaluation cached
def test_a_supervised_row_learns_from_the_labelled_runs(labelled_cache):
    """GB-sup's row is in the supervised track and was fitted on the labelled run (not the test run), and only its
    key holds the labelled run: TR's key is the one of the benchmark without labelled runs."""
    result = run_leaderboard(TINY_LABELLED, [load_detector("GB-sup")], cache=labelled_cache, jobs=1, progress=False)
    table = result.table().set_index("detector")
    assert table.loc["GB-sup", "track"] == "supervised"
    assert 0.5 < table.loc["GB-sup", "auc"] <= 1.0
    arm = TINY_LABELLED.arms()[0]
    paths = ensure_rollouts([*arm.fit, *arm.test, *arm.labelled], labelled_cache, jobs=1)
    fit, test, labelled = load(arm.fit, paths), load(arm.test, paths), load(arm.labelled, paths)
    model = result.evaluations[("GB-sup", 0)].model
    free = {name: frame.loc[~frame["in_collision"], "r1"] for name, frame in
            (("labelled", labelled), ("test", test), ("fit", fit))}
    assert model.spread_[0] == pytest.approx(pd.concat([free["labelled"], free["fit"]]).std(ddof=0), rel=1e-12)
    assert model.spread_[0] != pytest.approx(pd.concat([free["test"], free["fit"]]).std(ddof=0), rel=1e-3)
    _, tr = load_detector("TR")
    assert evaluation_key("TR", tr, arm, paths, "observable") == evaluation_key("TR", tr, TINY.arms()[0], paths,
                                                                               "observable")
    _, gb = load_detector("GB-sup")
    unlabelled = replace(arm, labelled=())
    assert evaluation_key("GB-sup", gb, arm, paths, "observable") != evaluation_key("GB-sup", gb, unlabelled, paths,
                                                                                   "observable")


def test_the_training_labels_are_the_headlines_classes(frames):
    """With the observable headline, unobservable collision rows weigh 0; with the paper's, every row counts."""
    fit, test = frames
    data, positive, weight = supervised_training(test, fit, "observable", with_fitting_runs=False)
    truth = test["in_collision"].to_numpy(bool)
    assert data is test and (positive <= truth).all() and positive.any() and (positive < truth).any()
    np.testing.assert_array_equal(weight, (positive | ~truth).astype(float))
    _, labels, every = supervised_training(test, fit, "all", with_fitting_runs=False)
    np.testing.assert_array_equal(labels, truth)
    assert (every == 1).all()


@pytest.mark.parametrize("headline", ["observable", "all"])
def test_the_fitting_runs_follow_the_labelled_runs_as_free_episodes_of_their_own(frames, headline):
    """By default the collision-free fitting runs join the training data after the labelled runs, every row free and
    counted, in episodes no labelled row has (so that the features' filters restart there), their signals as they
    were; the labelled rows keep their labels and weights."""
    fit, test = frames
    data, positive, weight = supervised_training(test, fit, headline)
    alone = supervised_training(test, fit, headline, with_fitting_runs=False)
    n = len(test)
    assert len(data) == len(positive) == len(weight) == n + len(fit)
    np.testing.assert_array_equal(positive[:n], alone[1])
    np.testing.assert_array_equal(weight[:n], alone[2])
    assert not positive[n:].any() and (weight[n:] == 1).all() and not data["in_collision"].iloc[n:].any()
    assert not set(data["episode"].iloc[n:]) & set(data["episode"].iloc[:n])
    assert data["episode"].iloc[n:].nunique() == fit["episode"].nunique()
    columns = ["t", "r1", "qd1"]
    np.testing.assert_array_equal(data[columns].iloc[n:].to_numpy(), fit[columns].to_numpy())
    np.testing.assert_array_equal(data[columns].iloc[:n].to_numpy(), test[columns].to_numpy())


def test_evaluate_needs_labelled_runs_for_a_supervised_detector(frames):
    fit, test = frames
    with pytest.raises(ValueError, match="learns from labelled pushed runs"):
        evaluate("GB-sup", load_detector("GB-sup")[1], fit, test)


def test_bench_v2_has_labelled_runs_and_the_published_benchmarks_none():
    """bench-v2 labels as many episodes as it tests on; bench-v0's and bench-v1's rollouts stay what they were."""
    v2 = BENCHMARKS["bench-v2"]
    assert v2.labelled_episodes == v2.test_episodes and BENCHMARKS["bench-v2-quick"].labelled_episodes == 1
    assert all(not BENCHMARKS[name].labelled_episodes for name in ("bench-v0", "bench-v1", "bench-v0-quick",
                                                                    "bench-v1-quick"))
    assert BenchmarkSpec("x", arm_seeds=(0,)).labelled_episodes == 0
