"""Train a stable-baselines3 agent on the react task, with its learning curve; save it and load it back.

The agent sees the observation normalised by running mean and variance (stable-baselines3's
``VecNormalize``; rewards too, while training): joint angles, velocities, torques and time differ by
two orders of magnitude in raw units. With ``residual`` it learns a correction to a baseline
(``gmmcd_env.policies.residual``), whose output layer starts at zero, so that the untrained agent is
the baseline. Training episodes have seeds of their own (``training_seeds``), disjoint from the
learning curve's and from ``gmmcd evaluate-reaction``'s, so neither ever meets a contact the agent
was trained on.

The saved directory holds ``model.zip``, ``normalization.npz`` (the observation statistics),
``config.json`` (the ``TrainingConfig``, wall time), ``learning_curve.csv`` and ``learning_curve.png``:
all ``Agent`` needs to act on the raw env as in training.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
import pandas as pd

from eval.reaction.episodes import run_episode
from gmmcd_env.envs.registration import REACT_ENV_ID

ALGORITHMS = ("sac", "ppo")
# PPO's Gaussian starts at a standard deviation of exp(-1) = 0.37 of the action (a third of the arm's
# velocity limit as reference velocity): exploring at 1 throws the arm about. SAC learns its own.
PPO_LOG_STD_INIT = -1.0
CLIP_OBSERVATION = 10.0  # VecNormalize's default, in standard deviations
# Training episode k of training seed s has seed TRAINING_SEED_STRIDE * (s + 1) + k: far above the curve's and the
# evaluation's seeds (thousands), so no training episode repeats one of theirs.
TRAINING_SEED_STRIDE = 1_000_000
CURVE_SEEDS = tuple(range(5000, 5008))  # the learning curve's episodes (on the training arm)


@dataclass(frozen=True)
class TrainingConfig:
    """What ``train`` needs and ``config.json`` records.

    ``residual``: a baseline's name to learn a correction to, or None for the whole action;
    ``curve_every``: agent steps between the learning curve's points; ``net``: the hidden layers of the
    policy and value networks (small: the task has 22-26 inputs and 4 outputs, and the agents ship in the
    repository); ``critic_burn_in``: SAC agent steps during which only the critic (and the entropy
    coefficient) learns and the actor stays as initialised, for a residual the base policy: Silver et al.'s
    burn-in ("Residual policy learning", 2018), so that the actor's first steps follow a critic that has
    seen the base's returns rather than a random one.
    """

    algo: str = "sac"
    timesteps: int = 50_000
    seed: int = 0
    scenario: str = "hand"
    env_id: str = REACT_ENV_ID
    env: dict[str, Any] = field(default_factory=dict)  # further react-task arguments (trigger, arm_seed, ...)
    residual: str | None = None
    curve_seeds: tuple[int, ...] = CURVE_SEEDS
    curve_every: int = 10_000
    net: tuple[int, ...] = (64, 64)
    critic_burn_in: int = 0

    def __post_init__(self) -> None:
        if self.algo not in ALGORITHMS:
            raise ValueError(f"algo: expected one of {ALGORITHMS}, got {self.algo!r}")
        if isinstance(self.critic_burn_in, bool) or not isinstance(self.critic_burn_in, int) or not (
                0 <= self.critic_burn_in <= self.timesteps):
            raise ValueError(f"critic_burn_in: expected an integer in [0, timesteps], got {self.critic_burn_in!r}")
        if self.critic_burn_in and self.algo != "sac":
            raise ValueError("critic_burn_in: SAC only (PPO's critic and actor learn from the same rollouts)")
        for name in ("timesteps", "curve_every"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}: expected a positive integer, got {value!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise ValueError(f"seed: expected an integer >= 0, got {self.seed!r}")
        if self.residual is not None and self.residual not in _baselines():
            raise ValueError(f"residual: expected one of {sorted(_baselines())} or None, got {self.residual!r}")
        object.__setattr__(self, "curve_seeds", tuple(int(s) for s in self.curve_seeds))
        object.__setattr__(self, "net", tuple(int(n) for n in self.net))
        if not self.curve_seeds or max(self.curve_seeds) >= TRAINING_SEED_STRIDE:
            raise ValueError(f"curve_seeds: expected some seeds below {TRAINING_SEED_STRIDE} (the training episodes' "
                             f"start), got {self.curve_seeds!r}")

    def make_env(self) -> gym.Env:
        """The env the agent acts on: the react task, wrapped as a residual if ``residual``."""
        from gmmcd_env.policies.residual import ResidualReaction

        env = gym.make(self.env_id, reaction=self.scenario, **self.env)
        return ResidualReaction(env, self.residual) if self.residual else env

    @property
    def first_training_seed(self) -> int:
        return TRAINING_SEED_STRIDE * (self.seed + 1)


class TrainingEpisodes(gym.Wrapper):
    """Resets episode k with seed ``first + k``: training's contacts, reproducible and disjoint from evaluation's.

    The end of the reaction window is the end of the task, and the agent sees the time since the trigger, so
    for learning it is a terminal state (Pardo et al., "Time limits in reinforcement learning", ICML 2018): a
    critic that bootstrapped past it would count tracking error beyond the window the return sums over, and
    push its actor to track into the person. The env itself reports the window's end as a truncation.
    """

    def __init__(self, env: gym.Env, first: int):
        super().__init__(env)
        self.first, self.episodes = int(first), 0

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        observation = self.env.reset(seed=self.first + self.episodes, options=options)
        self.episodes += 1
        return observation

    def step(self, action):
        observation, reward, terminated, truncated, info = self.env.step(action)
        return observation, reward, terminated or truncated, False, info


def _baselines() -> dict:
    from gmmcd_env.policies.reaction import BASELINES  # imported when needed: it loads the simulator

    return BASELINES


def _sb3():
    try:
        import stable_baselines3
        from stable_baselines3.common.callbacks import BaseCallback
        from stable_baselines3.common.monitor import Monitor
        from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize
    except ImportError as err:
        raise ImportError("training needs the 'rl' extra: pip install torch==2.13.0 'gmmcd[rl]'") from err
    return stable_baselines3, BaseCallback, Monitor, DummyVecEnv, VecNormalize


def _algorithm(name: str):
    stable_baselines3 = _sb3()[0]
    return {"ppo": stable_baselines3.PPO, "sac": stable_baselines3.SAC}[name]


def _build_model(config: TrainingConfig, env):
    from stable_baselines3.common.logger import Logger

    net = list(config.net)
    if config.algo == "ppo":
        # A short run (a smoke test, --quick) collects no more than it trains on: PPO's rollout shrinks to it.
        kwargs = {"n_steps": max(64, min(2048, config.timesteps)),
                  "policy_kwargs": {"net_arch": net, "log_std_init": PPO_LOG_STD_INIT}}
    else:
        kwargs = {"buffer_size": min(config.timesteps, 1_000_000), "policy_kwargs": {"net_arch": net}}
    model = _algorithm(config.algo)("MlpPolicy", env, seed=config.seed, verbose=0, device="cpu", **kwargs)
    # learn() would otherwise configure its own logger, which leaves an empty SB3-<time> directory in the system's
    # temporary folder at every run; the learning curve is written by this module instead
    model.set_logger(Logger(folder=None, output_formats=[]))
    if config.residual:  # the correction starts at zero: the untrained agent is its base
        import torch

        layer = model.policy.action_net if config.algo == "ppo" else model.actor.mu
        with torch.no_grad():
            layer.weight.zero_()
            layer.bias.zero_()
    return model


class _Policy:
    """A model with observation statistics as a policy of the raw react env (``predict`` as stable-baselines3's);
    for a residual agent, bound to the env it acts on, whose base it runs."""

    def __init__(self, model, config: TrainingConfig, mean: np.ndarray, var: np.ndarray, epsilon: float, clip: float,
                 env: gym.Env | None = None):
        from gmmcd_env.policies.residual import make_base

        self.model, self.config = model, config
        self._mean, self._scale, self._clip = mean, np.sqrt(var + epsilon), clip
        if config.residual and env is None:
            raise ValueError(f"agent: a residual on {config.residual!r} acts through its base; pass the env it acts on")
        self.base = make_base(env, config.residual) if config.residual else None

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        from gmmcd_env.policies.residual import augmented_observation, combined_action

        observation = np.asarray(observation, np.float32)
        if self.base is not None:
            base_action = self.base.predict(observation)[0]
            observation = augmented_observation(observation, base_action)
        scaled = np.clip((observation.astype(np.float64) - self._mean) / self._scale, -self._clip, self._clip)
        action, _ = self.model.predict(scaled.astype(np.float32), deterministic=deterministic)
        return (combined_action(base_action, action) if self.base is not None else action), state


def _curve_point(env: gym.Env, policy, seeds: tuple[int, ...]) -> dict[str, float]:
    rows = pd.DataFrame([run_episode(env, policy, seed)[0] for seed in seeds])
    return {"return_mean": rows["return"].mean(), "return_std": rows["return"].std(ddof=0),
            "success": rows["success"].mean(), "peak_force_n": rows["peak_force_n"].mean()}


def train(config: TrainingConfig, out: str | Path, progress: bool = True) -> Path:
    """Train an agent as ``config`` says and save it, with its learning curve, to directory ``out``; returns
    the model's path."""
    out = Path(out)
    _, base_callback, monitor, dummy, normalize = _sb3()
    env = normalize(dummy([lambda: monitor(TrainingEpisodes(config.make_env(), config.first_training_seed))]),
                    norm_obs=True, norm_reward=True, clip_obs=CLIP_OBSERVATION)
    model = _build_model(config, env)
    curve_env = gym.make(config.env_id, reaction=config.scenario, **config.env)
    reference = config.residual or "stop"
    reference_point = _curve_point(curve_env, _baselines()[reference](curve_env), config.curve_seeds)
    rows: list[dict[str, float]] = []
    start = time.perf_counter()

    def evaluate(steps: int) -> None:
        policy = _Policy(model, config, env.obs_rms.mean, env.obs_rms.var, env.epsilon, env.clip_obs, curve_env)
        rows.append({"steps": steps, "wall_seconds": time.perf_counter() - start, **_curve_point(curve_env, policy,
                                                                                                config.curve_seeds)})

    class Curve(base_callback):
        def _on_step(self) -> bool:
            if config.critic_burn_in and self.num_timesteps == config.critic_burn_in + 1:
                model.actor.requires_grad_(True)  # the burn-in is over: the update after this step moves the actor
            if self.num_timesteps % config.curve_every == 0 and self.num_timesteps < config.timesteps:
                evaluate(self.num_timesteps)
            return True

    if config.critic_burn_in:
        # Without gradients the actor's optimiser leaves it as it is; its loss still back-propagates into the
        # critic, whose gradients SAC clears before each critic update.
        model.actor.requires_grad_(False)

    evaluate(0)
    model.learn(total_timesteps=config.timesteps, progress_bar=progress, callback=Curve())
    evaluate(config.timesteps)
    seconds = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "model.zip")
    np.savez(out / "normalization.npz", mean=env.obs_rms.mean, var=env.obs_rms.var, epsilon=env.epsilon,
             clip=env.clip_obs)
    curve = pd.DataFrame(rows).assign(reference=reference, reference_return=reference_point["return_mean"],
                                      reference_success=reference_point["success"])
    curve.to_csv(out / "learning_curve.csv", index=False)
    plot_learning_curve(curve, config, out / "learning_curve.png")
    (out / "config.json").write_text(json.dumps({**asdict(config), "wall_seconds": round(seconds, 1)}, indent=2,
                                                default=repr) + "\n")
    env.close()
    curve_env.close()
    return out / "model.zip"


def plot_learning_curve(curve: pd.DataFrame, config: TrainingConfig, path: str | Path) -> Path:
    """Mean return on the curve's seeds against agent steps, beside the reference baseline's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_return, ax_success) = plt.subplots(1, 2, figsize=(9, 3.4), layout="constrained")
    steps = curve["steps"] / 1000
    ax_return.plot(steps, curve["return_mean"], marker="o", label="agent")
    ax_return.fill_between(steps, curve["return_mean"] - curve["return_std"], curve["return_mean"] + curve["return_std"],
                           alpha=0.2)
    ax_success.plot(steps, 100 * curve["success"], marker="o", label="agent")
    reference = curve["reference"].iloc[0]
    ax_return.axhline(curve["reference_return"].iloc[0], color="tab:gray", ls="--", label=reference)
    ax_success.axhline(100 * curve["reference_success"].iloc[0], color="tab:gray", ls="--", label=reference)
    ax_return.set(xlabel="agent steps (thousands)", ylabel="return (mean, +-1 std)")
    ax_success.set(xlabel="agent steps (thousands)", ylabel="success (%)", ylim=(-5, 105))
    for ax in (ax_return, ax_success):
        ax.grid(alpha=0.3)
        ax.legend(frameon=False, fontsize=8)
    what = f"residual on {config.residual}" if config.residual else "whole action"
    fig.suptitle(f"{config.algo.upper()} on {config.scenario} ({what}, training seed {config.seed}): "
                 f"{len(config.curve_seeds)} held-out episodes per point")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)


def plot_learning_curves(agents: dict[str, list[str | Path]], path: str | Path) -> Path:
    """Every training seed's held-out return against agent steps, one panel per scenario (``agents``: scenario ->
    agent directories), beside the reference baseline's return on the same seeds."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(agents), figsize=(4.2 * len(agents), 3.4), layout="constrained", squeeze=False)
    for ax, (scenario, directories) in zip(axes[0], agents.items()):
        for directory in directories:
            config, _ = load_config(directory)
            curve = pd.read_csv(Path(directory) / "learning_curve.csv")
            ax.plot(curve["steps"] / 1000, curve["return_mean"], marker="o", ms=3, label=f"seed {config.seed}")
        ax.axhline(curve["reference_return"].iloc[0], color="tab:gray", ls="--", label=curve["reference"].iloc[0])
        ax.set(xlabel="agent steps (thousands)", ylabel="mean return on held-out seeds", title=scenario)
        ax.grid(alpha=0.3)
        ax.legend(frameon=False, fontsize=8)
    fig.suptitle("Learning curves: each training seed, against the baseline it corrects (dashed)")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return Path(path)


def load_config(directory: str | Path) -> tuple[TrainingConfig, dict[str, Any]]:
    """The ``TrainingConfig`` and the whole record of an agent's ``config.json``."""
    directory = Path(directory)
    if not (directory / "config.json").exists() or not (directory / "normalization.npz").exists():
        raise ValueError(f"agent: {directory} lacks config.json or normalization.npz (expected a directory "
                         "written by gmmcd train-reaction)")
    record = json.loads((directory / "config.json").read_text())
    names = {f for f in TrainingConfig.__dataclass_fields__ if f in record}
    return TrainingConfig(**{name: record[name] for name in names}), record


class Agent(_Policy):
    """A saved agent as a policy of the raw react env ``env`` (needed by a residual agent, whose base runs on it)."""

    def __init__(self, path: str | Path, env: gym.Env | None = None):
        path = Path(path)
        directory = path if path.is_dir() else path.parent
        config, self.record = load_config(directory)
        model = _algorithm(config.algo).load(directory / "model.zip", device="cpu")
        stats = np.load(directory / "normalization.npz")
        super().__init__(model, config, stats["mean"], stats["var"], float(stats["epsilon"]), float(stats["clip"]), env)

