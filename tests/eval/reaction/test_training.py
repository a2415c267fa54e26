"""eval.reaction.training: short training runs, their learning curves, and saved agents acting on the raw env."""

import json
import tempfile

import numpy as np
import pandas as pd
import pytest

from tests.support.react import make_react

# A residual agent's mean return may dip below its base's after a short run by at most this much. Measured
# (benchmarks/residual_tolerance.py): 300-step SAC residuals on admittance, hand, trigger "truth", on the curve's three
# episodes (base about -3). On 2026-12-16's machine training seeds 0-4 ended -0.007, +0.101, +0.027, +0.025 and +0.077
# from the base; on 2026-12-18's (AMD EPYC, AVX2; rollouts' last bits depend on the CPU) seeds 0-7 ended -0.054,
# -0.023, -0.007, -0.001, -0.041, -0.008, -0.027 and -0.004. The tolerance is three times the worst dip over both.
RESIDUAL_TOLERANCE = 0.16


def test_whole_action_training_smoke_and_saved_agent_acts(tmp_path, monkeypatch):
    """A short run saves an agent that acts, and leaves no SB3-<time> directory in the temporary folder, as
    stable-baselines3's default logger does at every run."""
    pytest.importorskip("stable_baselines3")
    from eval.reaction.training import Agent, TrainingConfig, train

    temporary = tmp_path / "tmp"
    temporary.mkdir()
    monkeypatch.setattr(tempfile, "tempdir", str(temporary))
    config = TrainingConfig("ppo", 128, 0, "clamp", env={"trigger": "truth"}, curve_seeds=(5000,), curve_every=64)
    path = train(config, tmp_path / "agent", progress=False)
    assert not list(temporary.glob("SB3-*"))
    assert path.exists() and (tmp_path / "agent" / "config.json").exists()
    curve = pd.read_csv(tmp_path / "agent" / "learning_curve.csv")
    assert list(curve["steps"]) == [0, 64, 128]
    assert (tmp_path / "agent" / "learning_curve.png").stat().st_size > 0
    env = make_react(reaction="clamp")
    agent = Agent(tmp_path / "agent", env)
    obs, _ = env.reset(seed=0)
    action, _ = agent.predict(obs)
    assert env.action_space.contains(np.asarray(action, np.float32))
    assert agent.config.timesteps == 128


def test_training_episodes_have_their_own_seeds():
    from eval.reaction.training import TRAINING_SEED_STRIDE, TrainingConfig, TrainingEpisodes

    env = TrainingEpisodes(make_react(reaction="clamp"), TrainingConfig(seed=2).first_training_seed)
    env.reset()
    first = env.unwrapped.contact.spec
    env.reset()
    again = make_react(reaction="clamp")
    again.reset(seed=3 * TRAINING_SEED_STRIDE)
    assert first.onset == again.unwrapped.contact.spec.onset
    assert env.episodes == 2
    terminated = truncated = False
    while not (terminated or truncated):  # for learning, the window's end is the task's: terminal
        _, _, terminated, truncated, _ = env.step(np.zeros(4, np.float32))
    assert terminated and not truncated
    with pytest.raises(ValueError, match="curve_seeds"):
        TrainingConfig(curve_seeds=(TRAINING_SEED_STRIDE,))


def test_a_residual_agent_starts_as_its_base_and_a_short_run_stays_near_it(tmp_path):
    """The correction's output layer starts at zero (the curve's first point is the base's return exactly), and a
    seeded 300-step SAC run does not fall below its base by more than the measured tolerance."""
    pytest.importorskip("stable_baselines3")
    from eval.reaction.training import TrainingConfig, train

    config = TrainingConfig("sac", 300, 0, "hand", env={"trigger": "truth"}, residual="admittance",
                            curve_seeds=(5000, 5001, 5002), curve_every=300)
    train(config, tmp_path / "agent", progress=False)
    curve = pd.read_csv(tmp_path / "agent" / "learning_curve.csv")
    assert curve["return_mean"].iloc[0] == pytest.approx(curve["reference_return"].iloc[0], abs=1e-9)
    assert curve["return_mean"].iloc[-1] >= curve["reference_return"].iloc[0] - RESIDUAL_TOLERANCE
    record = json.loads((tmp_path / "agent" / "config.json").read_text())
    assert record["residual"] == "admittance" and record["algo"] == "sac"


def test_the_critic_burn_in_leaves_the_actor_as_initialised(tmp_path):
    """Through a burn-in as long as the run (every update trains the critic only), the residual's correction stays
    exactly zero: the saved agent acts as its base on every step of an episode."""
    pytest.importorskip("stable_baselines3")
    from eval.reaction.training import Agent, TrainingConfig, train
    from gmmcd_env.policies.reaction import BASELINES

    # 200 steps: SAC's 100 warm-up steps, then 100 updates of the critic alone
    config = TrainingConfig("sac", 200, 0, "hand", env={"trigger": "truth"}, residual="admittance",
                            curve_seeds=(5000,), curve_every=200, critic_burn_in=200)
    train(config, tmp_path / "agent", progress=False)
    agent_env, base_env = make_react(reaction="hand"), make_react(reaction="hand")
    agent, base = Agent(tmp_path / "agent", agent_env), BASELINES["admittance"](base_env)
    obs_agent, _ = agent_env.reset(seed=7)
    obs_base, _ = base_env.reset(seed=7)
    done = False
    while not done:
        action = agent.predict(obs_agent)[0]
        assert np.array_equal(action, base.predict(obs_base)[0])
        obs_agent, _, terminated, truncated, _ = agent_env.step(action)
        obs_base, *_ = base_env.step(action)
        done = terminated or truncated
    with pytest.raises(ValueError, match="critic_burn_in"):
        TrainingConfig(timesteps=100, critic_burn_in=101)
