"""eval.reaction.aggregates: rliable's interquartile mean and probability of improvement, to the same bits."""

import numpy as np
import pytest

from eval.reaction.aggregates import improvement_probability, interquartile_mean

rliable_metrics = pytest.importorskip("rliable.metrics")


def score_matrices(rng, count):
    """Runs x tasks matrices of every small shape, half of them rounded so that scores tie."""
    for i in range(count):
        runs, tasks = rng.integers(1, 40), rng.integers(1, 4)
        scores = rng.normal(size=(runs, tasks))
        yield np.round(scores, 1) if i % 2 else scores


def test_the_interquartile_mean_is_rliables():
    rng = np.random.default_rng(0)
    for scores in score_matrices(rng, 200):
        assert np.float64(interquartile_mean(scores)).tobytes() == np.float64(
            rliable_metrics.aggregate_iqm(scores)).tobytes(), scores.shape


def test_the_interquartile_mean_drops_the_outer_quarters():
    assert interquartile_mean(np.array([[100.0], [1.0], [2.0], [-100.0]])) == 1.5


def test_the_probability_of_improvement_is_rliables():
    rng = np.random.default_rng(1)
    for i in range(100):
        tasks = rng.integers(1, 4)
        x, y = (rng.normal(size=(rng.integers(1, 40), tasks)) for _ in range(2))
        if i % 2:  # ties, within each policy's runs and between the two
            x, y = np.round(x, 1), np.round(y, 1)
        assert np.float64(improvement_probability(x, y)).tobytes() == np.float64(
            rliable_metrics.probability_of_improvement(x, y)).tobytes()


def test_the_probability_counts_ties_half_and_equal_runs_as_even():
    x = np.array([[1.0, 5.0], [2.0, 5.0]])
    y = np.array([[1.0, 5.0], [0.0, 5.0], [3.0, 5.0]])
    # task 1: x=1 beats 0 and ties 1; x=2 beats 1 and 0 -> (1 + 0.5 + 2) / 6; task 2: every pair ties -> 0.5
    assert improvement_probability(x, y) == pytest.approx(((1 + 0.5 + 2) / 6 + 0.5) / 2)
    assert improvement_probability(x, x) == 0.5
