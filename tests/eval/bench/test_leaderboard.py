"""eval.bench.leaderboard on a tiny benchmark: pinned seeds, the table, and Ray against the local pool."""

import numpy as np
import pandas as pd
import pytest

from detectors import load_detector
from eval import BenchmarkSpec, run_leaderboard
from tests.eval.tiny import TINY


def test_table_one_row_per_detector(result):
    """One row per detector with the public columns, rates in [0, 1], sorted by FP at 90 % TP."""
    table = result.table()
    assert sorted(table.detector) == ["GMM", "TR"]
    for column in ("detector", "track", "fp_at_tp90", "auc", "median_delay_ms", "event_recall", "fp_at_tp90_std"):
        assert column in table.columns
    assert set(table.track) == {"paper"}
    for column in ("fp_at_tp90", "auc", "event_recall"):
        assert table[column].between(0.0, 1.0).all(), column
    assert table.fp_at_tp90_std.isna().all()  # one arm: no spread over arms
    assert (table.median_delay_ms.dropna() >= 0).all()
    assert table.fp_at_tp90.is_monotonic_increasing
    assert (table.auc > 0.5).all()  # both detectors see the pushes better than chance


def test_table_matches_per_arm(result):
    """With one arm the table's headline equals that arm's ROC figure, and there is no spread (NaN)."""
    table = result.table().set_index("detector")
    for name in ("TR", "GMM"):
        ev = result.evaluations[(name, 0)]
        assert table.loc[name, "fp_at_tp90"] == pytest.approx(ev.roc.fp_at_tp(0.9))
        assert table.loc[name, "auc"] == pytest.approx(ev.roc.auc)
        assert np.isnan(table.loc[name, "fp_at_tp90_std"]) and np.isnan(table.loc[name, "auc_std"])
        assert ev.summary["tp_rate"] >= 0.9 - 1e-12  # the threshold reaches the target on its arm


def test_seeds_are_pinned():
    """spec.arms() gives the same runs every time; different arms get different test seeds."""
    spec = BenchmarkSpec("two", arm_seeds=(0, 1))
    assert spec.arms() == spec.arms()
    a, b = spec.arms()
    assert a.test[0].seed != b.test[0].seed
    assert dict(a.test[0].env)["arm_seed"] == 0 and dict(b.test[0].env)["arm_seed"] == 1
    assert [dict(r.env)["excitation_seed"] for r in a.fit] == [0, 1, 2]


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, _system_config={"worker_niceness": 0})
    yield ray
    ray.shutdown()


def test_ray_backend_gives_the_same_leaderboard(result, cache, local_ray, tmp_path):
    """Ray with two workers, from a cold cache, simulates the same rollouts and gives the same table, to the
    last bit, as one local process."""
    ray_cache = tmp_path / "cache"
    on_ray = run_leaderboard(TINY, [load_detector("TR"), load_detector("GMM")], cache=ray_cache, jobs=2,
                             backend="ray", progress=False)
    for run, path in on_ray.paths.items():
        pd.testing.assert_frame_equal(pd.read_parquet(path), pd.read_parquet(result.paths[run]), check_exact=True)
    pd.testing.assert_frame_equal(on_ray.table(), result.table(), check_exact=True)


def test_evaluation_groups_keep_shared_fits_together():
    """An arm's detectors are split where they share no fits: the mixtures of (qd, r) in one group (every GMM
    rule, GMR, its CUSUM), the low-passed GMMs (and the release pair built on GMM-lp) in another, the residual
    rows with the smaller one; a plug-in
    without ``shared_fits`` shares nothing."""
    from detectors import REGISTRY, LowPassed
    from eval.bench.leaderboard import evaluation_groups

    items = [(name, cls(), None) for name, cls in REGISTRY.items()]
    groups = [sorted(name for name, *_ in group) for group in evaluation_groups(items)]
    assert sorted(groups) == [["GMM", "GMM-bic", "GMM-cv", "GMR", "GMR-cusum"],
                              ["GMM-lp", "GMM-lp-adapt", "GMM-lp-decay", "GMM-lp-release", "ID-f", "ID-f-lp", "Nom-f", "TR",
                               "TR-lp"]]
    plug_in = [("mine", object(), None), ("TR", REGISTRY["TR"](), None)]
    assert [[name for name, *_ in group] for group in evaluation_groups(plug_in)] == [["mine", "TR"]]
    wrapped = [("mine-lp", LowPassed(detector=object()), None), ("GMM", REGISTRY["GMM"](), None)]
    assert [[name for name, *_ in group] for group in evaluation_groups(wrapped)] == [["GMM", "mine-lp"]]

    class Unhashable:
        def shared_fits(self):
            return ["not", "hashable"]

    odd = [("unhashable", Unhashable(), None), ("not callable", type("N", (), {"shared_fits": None})(), None)]
    assert [[name for name, *_ in group] for group in evaluation_groups(odd)] == [["unhashable", "not callable"]]
    assert evaluation_groups([]) == []


def test_evaluation_jobs_split_few_arms_and_the_workers_last_ones():
    """Fewer arms than two per worker: every arm in its groups; more: whole arms, then each worker's last arm in
    groups; one worker: whole arms only. Every (arm, detector) is in exactly one job, in the arms' order."""
    from detectors import REGISTRY
    from eval.bench.leaderboard import evaluation_groups, evaluation_jobs

    items = [(name, cls(), None) for name, cls in REGISTRY.items()]
    groups = len(evaluation_groups(items))
    assert groups > 1
    for arms, workers, whole in ((3, 2, 0), (5, 2, 3), (8, 3, 5), (5, 1, 5)):
        todo = [(arm, items) for arm in range(arms)]
        jobs = evaluation_jobs(todo, workers)
        assert len(jobs) == whole + (arms - whole) * groups
        assert all(len(group) == len(items) for _, group in jobs[:whole])
        assert [arm for arm, _ in jobs] == sorted(arm for arm, _ in jobs)
        placed = sorted((arm, name) for arm, group in jobs for name, *_ in group)
        assert placed == sorted((arm, name) for arm in range(arms) for name, *_ in items)


def test_split_arms_give_the_same_leaderboard(result, cache, tmp_path, monkeypatch):
    """An arm evaluated in groups on two workers gives, to the last bit, the table of the arm evaluated whole."""
    import shutil

    import eval.bench.leaderboard as leaderboard

    detectors = [load_detector(name) for name in ("TR", "GMM", "GMM-bic")]  # two groups: TR, and the GMMs' shared fits
    tables = {}
    whole = {"ARMS_PER_WORKER_TO_SPLIT": 0, "TAIL_ARMS_PER_WORKER_TO_SPLIT": 0}
    for split, settings in (("groups", {}), ("whole", whole)):
        for name, value in settings.items():
            monkeypatch.setattr(leaderboard, name, value)
        copy = tmp_path / split
        shutil.copytree(cache, copy, ignore=shutil.ignore_patterns("evaluations"))  # the rollouts, no evaluation
        tables[split] = run_leaderboard(TINY, detectors, cache=copy, jobs=2, progress=False).table()
    pd.testing.assert_frame_equal(tables["groups"], tables["whole"], check_exact=True)
