"""eval.reaction.evaluation: evaluate-reaction's table, IQMs against rliable's."""

import numpy as np
import pandas as pd
import pytest

from gmmcd_env.policies.reaction import BASELINES


def test_evaluate_reaction_quick_writes_the_table(tmp_path, monkeypatch):
    """``gmmcd evaluate-reaction --quick`` (its training run shortened here) writes reaction.csv with one row
    per policy, scenario and seed, a summary with IQMs and CIs, and the plots."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("rliable")
    from eval.cli import evaluate_reaction
    from eval.cli.main import main
    from eval.reaction import evaluation as reaction_evaluation

    monkeypatch.setattr(evaluate_reaction, "QUICK_TIMESTEPS", 128)
    monkeypatch.setattr(evaluate_reaction, "QUICK_EPISODES", 2)
    monkeypatch.setattr(reaction_evaluation, "RLIABLE_RESAMPLES", 200)  # the CIs are not what this test checks
    out = tmp_path / "reaction"
    assert main(["evaluate-reaction", "--quick", "--scenario", "hand", "--trigger", "truth", "--jobs", "1",
                 "--no-progress", "--out", str(out)]) == 0
    table = pd.read_csv(out / "reaction.csv")
    assert {"policy", "scenario", "seed", "peak_force_n", "impulse_ns", "contact_s", "recovery_error_rad",
            "success"} <= set(table.columns)
    assert set(table["policy"]) == {*BASELINES, "sac-quick"}
    assert len(table) == 7 * 2
    assert {"arm_seed", "return", "reactions", "reactions_after_withdrawal"} <= set(table.columns)
    improvement = pd.read_csv(out / "reaction_improvement.csv")
    assert list(improvement["x"]) == ["sac-quick"] and 0 <= improvement["probability"].iloc[0] <= 1
    summary = (out / "summary.md").read_text()
    assert "IQM [95 % CI]" in summary and "ignore" in summary
    assert (out / "force_over_time.png").stat().st_size > 0 and (out / "reaction_iqm.png").stat().st_size > 0


def test_iqm_intervals_are_rliables_interquartile_mean():
    """Runs are training seeds x episode seeds, tasks are arms: the IQM is the trimmed mean over them all."""
    pytest.importorskip("rliable")
    from scipy.stats import trim_mean

    from eval.reaction.evaluation import iqm_intervals

    rng = np.random.default_rng(0)
    values = rng.exponential(10.0, 40)
    frame = pd.DataFrame({"scenario": "hand", "policy": "p", "peak_force_n": values, "arm_seed": np.repeat([1, 2], 20),
                          "seed": np.tile(np.arange(20), 2), "train_seed": np.nan})
    row = iqm_intervals(frame, "peak_force_n").iloc[0]
    assert row.iqm == pytest.approx(trim_mean(values, 0.25))
    assert row.ci_low < row.iqm < row.ci_high


def test_probability_of_improvement_counts_episodes_won(monkeypatch):
    """With one task and every x above every y the probability is 1; with x and y the same values, 0.5."""
    pytest.importorskip("rliable")
    from eval.reaction import evaluation
    from eval.reaction.evaluation import probability_of_improvement

    monkeypatch.setattr(evaluation, "RLIABLE_RESAMPLES", 100)  # the point estimates are what this test checks
    seeds = np.arange(12)
    rows = [{"scenario": "hand", "policy": "x", "arm_seed": 1, "seed": s, "train_seed": t, "return": 10.0 + s + t}
            for s in seeds for t in (0, 1)]
    rows += [{"scenario": "hand", "policy": "y", "arm_seed": 1, "seed": s, "train_seed": np.nan, "return": float(s) - 20}
             for s in seeds]
    frame = pd.DataFrame(rows)
    assert probability_of_improvement(frame, "hand", "x", "y")["probability"] == pytest.approx(1.0)
    same = frame[frame["policy"] == "y"].assign(policy="z")
    assert probability_of_improvement(pd.concat([frame, same]), "hand", "z", "y")["probability"] == pytest.approx(0.5)


def test_bootstrap_intervals_are_the_same_on_every_run_and_leave_numpys_generator_alone(monkeypatch):
    """rliable draws its resamples from numpy's global generator: the CIs must not depend on what ran before, and the
    caller's draws must not depend on the CIs; another seed gives other CIs (the seed reaches the draws)."""
    pytest.importorskip("rliable")
    from eval.reaction import evaluation

    monkeypatch.setattr(evaluation, "RLIABLE_RESAMPLES", 200)
    rng = np.random.default_rng(0)
    frame = pd.DataFrame({"scenario": "hand", "policy": np.repeat(["x", "y"], 12), "arm_seed": 1,
                          "seed": np.tile(np.arange(12), 2), "train_seed": np.nan, "return": rng.normal(size=24)})
    np.random.seed(1)  # noqa: NPY002
    untouched = np.random.random()  # noqa: NPY002
    np.random.seed(1)  # noqa: NPY002
    first = evaluation.iqm_intervals(frame, "return")
    assert np.random.random() == untouched  # noqa: NPY002
    np.random.seed(2)  # noqa: NPY002
    pd.testing.assert_frame_equal(first, evaluation.iqm_intervals(frame, "return"))
    assert evaluation.probability_of_improvement(frame, "hand", "x", "y") == \
        evaluation.probability_of_improvement(frame, "hand", "x", "y")
    monkeypatch.setattr(evaluation, "BOOTSTRAP_SEED", 1)
    assert not first[["ci_low", "ci_high"]].equals(evaluation.iqm_intervals(frame, "return")[["ci_low", "ci_high"]])
