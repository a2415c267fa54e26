"""eval.stats: paired statistics over arms against scipy and scikit-posthocs."""

import math

import numpy as np
import pandas as pd
import pytest
from scipy.stats import bootstrap, friedmanchisquare, rankdata, wilcoxon

from detectors import TotalResidual
from eval import stats
from eval.bench.leaderboard import LeaderboardResult
from eval.scoring.evaluation import Evaluation, evaluate
from eval.scoring.metrics import Roc

NO_EVENTS = pd.DataFrame(columns=["detected", "delay_ms"])


def per_arm_frame(values: dict[str, list[float]]) -> pd.DataFrame:
    """A per-arm table: detector -> FP@TP90 per arm (TP@FP5 = 1 - it)."""
    rows = [{"arm_seed": arm, "detector": d, "fp_at_tp90": v, "tp_at_fp5": 1 - v}
            for d, vs in values.items() for arm, v in enumerate(vs)]
    return pd.DataFrame(rows)


def holm(p: list[float]) -> list[float]:
    """Holm's step-down adjustment, written out."""
    order = np.argsort(p)
    adjusted, running = np.empty(len(p)), 0.0
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (len(p) - rank) * p[i]))
        adjusted[i] = running
    return list(adjusted)


VALUES = {  # three detectors on twelve arms: A and B close, C clearly worse; no two |differences| of a pair tie, so
    # scipy's Wilcoxon takes its exact distribution (with ties it permutes, about 1 s a pair)
    "A": [0.70, 0.72, 0.65, 0.80, 0.75, 0.69, 0.71, 0.74, 0.68, 0.77, 0.73, 0.70],
    "B": [0.711, 0.708, 0.673, 0.786, 0.775, 0.706, 0.693, 0.758, 0.709, 0.749, 0.743, 0.727],
    "C": [0.801, 0.813, 0.762, 0.884, 0.847, 0.797, 0.828, 0.829, 0.802, 0.861, 0.845, 0.808],
}


def test_mean_ci_is_scipy_bootstrap():
    x = np.array(VALUES["A"])
    mean, low, high = stats.mean_ci(x)
    ci = bootstrap((x,), np.mean, confidence_level=0.95, n_resamples=10_000, method="BCa", random_state=0)
    assert mean == pytest.approx(x.mean(), abs=1e-15)
    assert (low, high) == pytest.approx((ci.confidence_interval.low, ci.confidence_interval.high), abs=1e-15)
    assert low < mean < high
    assert all(math.isnan(v) for v in stats.mean_ci(x[:2])[1:])  # two arms: no interval
    assert stats.mean_ci(np.full(5, 0.3)) == (0.3, 0.3, 0.3)


def test_pairwise_against_scipy_and_holm_by_hand():
    frame = per_arm_frame(VALUES)
    pairs = stats.pairwise(frame, list(VALUES))
    fp = pairs[pairs.metric == "fp_at_tp90"].reset_index(drop=True)
    assert list(zip(fp.detector_a, fp.detector_b)) == [("A", "B"), ("A", "C"), ("B", "C")]
    raw = [wilcoxon(VALUES[a], VALUES[b]).pvalue for a, b in zip(fp.detector_a, fp.detector_b)]
    np.testing.assert_allclose(fp.p_value, raw, rtol=1e-12)
    np.testing.assert_allclose(fp.p_holm, holm(raw), rtol=1e-12)
    for row in fp.itertuples():
        d = np.array(VALUES[row.detector_a]) - np.array(VALUES[row.detector_b])
        assert row.mean_diff == pytest.approx(d.mean(), abs=1e-15)
        assert row.ci_low <= row.mean_diff <= row.ci_high
    assert set(pairs.metric) == {"fp_at_tp90", "tp_at_fp5"}
    tp = pairs[pairs.metric == "tp_at_fp5"].reset_index(drop=True)
    np.testing.assert_allclose(tp.mean_diff, -fp.mean_diff, atol=1e-12)  # TP@FP5 = 1 - FP@TP90 here


def test_friedman_and_mean_ranks_are_scipy_s():
    frame = per_arm_frame(VALUES)
    statistic, p = stats.friedman(frame, "fp_at_tp90", list(VALUES))
    expected = friedmanchisquare(*VALUES.values())
    assert (statistic, p) == pytest.approx((expected.statistic, expected.pvalue), rel=1e-12)
    ranks = stats.mean_ranks(frame, "fp_at_tp90", list(VALUES))
    np.testing.assert_allclose(ranks, rankdata(np.array(list(VALUES.values())).T, axis=1).mean(axis=0))
    higher_better = stats.mean_ranks(frame, "tp_at_fp5", list(VALUES))  # the best TP@FP5 ranks first
    np.testing.assert_allclose(higher_better, ranks)


def test_ranks_and_groups_separate_only_what_the_tests_separate():
    """A and B cannot be told apart (rank 1 both, group a); C is worse than both (rank 3, group b)."""
    frame = per_arm_frame(VALUES)
    pairs = stats.pairwise(frame, list(VALUES))
    ranks, groups = stats.ranks_and_groups(["A", "B", "C"], pairs)
    assert ranks == [1, 1, 3] and groups == ["a", "a", "b"]


def test_groups_overlap_where_the_middle_cannot_be_separated():
    """A < C separated, B separated from neither: groups ab / a / b in the order A, B, C."""
    pairs = pd.DataFrame([
        {"detector_a": "A", "detector_b": "B", "metric": "fp_at_tp90", "mean_diff": -0.01, "p_holm": 0.3},
        {"detector_a": "A", "detector_b": "C", "metric": "fp_at_tp90", "mean_diff": -0.05, "p_holm": 0.01},
        {"detector_a": "B", "detector_b": "C", "metric": "fp_at_tp90", "mean_diff": -0.04, "p_holm": 0.2},
    ])
    ranks, groups = stats.ranks_and_groups(["A", "B", "C"], pairs)
    assert ranks == [1, 1, 2] and groups == ["a", "ab", "b"]


def evaluation(name: str, fp: float) -> Evaluation:
    """An evaluation with a given FP@TP90 (and TP@FP5 = 1 - fp), no events."""
    summary = {"fp_at_tp90": fp, "tp_at_fp5": 1 - fp, "auc": 1 - fp / 2, "threshold_tp90": 1.0,
               "tp_rate": 0.9, "fp_rate": fp, "event_recall": np.nan, "median_delay_ms": np.nan,
               "false_alarms_per_min": 10 * fp, "observable_share": np.nan, "fp_at_tp90_observable": np.nan}
    curve = Roc(np.array([0.0, fp, 1.0]), np.array([0.0, 0.9, 1.0]), np.array([np.inf, 1.0, 0.0]))
    return Evaluation(name, "paper", curve, 1.0, summary, NO_EVENTS, pd.DataFrame(), pd.DataFrame(), NO_EVENTS)


def test_table_aggregates_several_arms():
    """Mean, spread, extremes and CI over twelve hand-built arms, with rank and group."""
    evaluations = {(d, arm): evaluation(d, v) for arm in range(12) for d, vs in VALUES.items() for v in [vs[arm]]}
    result = LeaderboardResult("hand", "by hand", evaluations)
    table = result.table().set_index("detector")
    for d, vs in VALUES.items():
        x = np.array(vs)
        row = table.loc[d]
        assert row.fp_at_tp90 == pytest.approx(x.mean(), abs=1e-15)
        assert row.fp_at_tp90_std == pytest.approx(x.std(), abs=1e-15)
        assert (row.fp_at_tp90_min, row.fp_at_tp90_max) == (x.min(), x.max())
        ci = bootstrap((x,), np.mean, confidence_level=0.95, n_resamples=10_000, method="BCa",
                       random_state=0).confidence_interval
        assert (row.fp_at_tp90_ci_low, row.fp_at_tp90_ci_high) == pytest.approx((ci.low, ci.high), abs=1e-15)
        assert row.arms == 12
    assert list(table.index) == ["A", "B", "C"] and list(table["rank"]) == [1, 1, 3]
    assert list(table.group) == ["a", "a", "b"]
    assert result.can_rank
    assert not LeaderboardResult("hand", "", {k: v for k, v in evaluations.items() if k[1] < 3}).can_rank


def test_evaluate_weights_uneven_samples_by_duration():
    """On a log with uneven sample times each sample counts for the time to the next one: a detector
    that alarms exactly on the long samples has FP and TP rates of their durations' shares."""
    t = np.array([0.0, 0.001, 0.011, 0.012, 0.032, 0.033, 0.053, 0.054])  # durations 1, 10, 1, 20, 1, 20, 1, (1) ms
    truth = np.array([False, True, False, True, False, False, True, False])
    alarm_rows = np.array([False, True, False, True, False, True, False, False])
    fit = pd.DataFrame({"t": np.arange(20) * 0.002, "qd1": np.linspace(-1, 1, 20), "r1": np.linspace(0, 1, 20)})
    test = pd.DataFrame({"t": t, "qd1": np.zeros(len(t)), "r1": alarm_rows.astype(float), "in_collision": truth})
    ev = evaluate("TR", TotalResidual(), fit, test)
    duration = np.r_[np.diff(t), np.median(np.diff(t))]
    tp_expected = duration[alarm_rows & truth].sum() / duration[truth].sum()
    fp_expected = duration[alarm_rows & ~truth].sum() / duration[~truth].sum()
    # TR scores |r| / std: the alarm rows score highest, so the ROC passes through their rates
    assert any(abs(f - fp_expected) < 1e-12 and abs(p - tp_expected) < 1e-12 for f, p in zip(ev.roc.fpr, ev.roc.tpr))
    assert tp_expected == pytest.approx(30 / 31) and fp_expected == pytest.approx(20 / 24)
