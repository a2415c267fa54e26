"""Train a stable-baselines3 agent on the react task, save it with its configuration, load it back.

The agent sees the observation rescaled to [-1, 1] by its bounds (``gymnasium.wrappers.RescaleObservation``):
joint angles, velocities, torques and time differ by two orders of magnitude in raw units. The saved
directory holds ``model.zip`` and ``config.json`` (algorithm, budget, seed, scenario, env arguments,
wall time), which is all ``load_agent`` needs to rebuild the same observation pipeline.
"""

from __future__ import annotations

import importlib.util
import json
import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np

from gmmcd_env.registration import ENV_ID

ALGORITHMS = ("ppo", "sac")
# PPO's Gaussian policy starts with a standard deviation of exp(-1) = 0.37 (15 Nm of offset) instead
# of 1 (42 Nm, twice an actuator's range): random exploration at full scale throws the arm about.
POLICY_KWARGS = {"ppo": {"log_std_init": -1.0}, "sac": {}}


@dataclass(frozen=True)
class TrainingConfig:
    """What ``train`` needs and ``config.json`` records."""

    algo: str = "ppo"
    timesteps: int = 50_000
    seed: int = 0
    scenario: str = "hand"
    env_id: str = ENV_ID
    env: dict[str, Any] = field(default_factory=dict)  # further react-task arguments (trigger, arm_seed, ...)

    def __post_init__(self) -> None:
        if self.algo not in ALGORITHMS:
            raise ValueError(f"algo: expected one of {ALGORITHMS}, got {self.algo!r}")
        if isinstance(self.timesteps, bool) or not isinstance(self.timesteps, int) or self.timesteps < 1:
            raise ValueError(f"timesteps: expected a positive integer, got {self.timesteps!r}")

    def make_env(self) -> gym.Env:
        return make_agent_env(self.env_id, self.scenario, self.env)


def make_agent_env(env_id: str, scenario: str, env: dict[str, Any]) -> gym.Env:
    """The react env as the agent sees it: observations rescaled to [-1, 1]."""
    raw = gym.make(env_id, task="react", reaction=scenario, **env)
    return gym.wrappers.RescaleObservation(raw, -np.ones(raw.observation_space.shape, np.float32),
                                           np.ones(raw.observation_space.shape, np.float32))


def _algorithm(name: str):
    try:
        import stable_baselines3
    except ImportError as err:
        raise ImportError("training needs the 'rl' extra: pip install torch==2.13.0 'gmmcd[rl]'") from err
    return {"ppo": stable_baselines3.PPO, "sac": stable_baselines3.SAC}[name]


def train(config: TrainingConfig, out: str | Path, progress: bool = True) -> Path:
    """Train an agent as ``config`` says and save it to directory ``out``; returns the model's path."""
    out = Path(out)
    env = config.make_env()
    tensorboard = str(out / "tensorboard") if importlib.util.find_spec("tensorboard") else None
    # A short run (a smoke test, --quick) collects no more than it trains on: PPO's rollout shrinks to it.
    rollout = {"n_steps": max(64, min(2048, config.timesteps))} if config.algo == "ppo" else {}
    model = _algorithm(config.algo)("MlpPolicy", env, seed=config.seed, verbose=0, tensorboard_log=tensorboard,
                                    policy_kwargs=POLICY_KWARGS[config.algo], device="cpu", **rollout)
    start = time.perf_counter()
    model.learn(total_timesteps=config.timesteps, progress_bar=progress)
    seconds = time.perf_counter() - start
    out.mkdir(parents=True, exist_ok=True)
    model.save(out / "model.zip")
    record = {**asdict(config), "wall_seconds": round(seconds, 1)}
    (out / "config.json").write_text(json.dumps(record, indent=2, default=repr) + "\n")
    env.close()
    return out / "model.zip"


class Agent:
    """A saved agent as a policy of the raw react env: rescales the observation as in training."""

    def __init__(self, path: str | Path):
        path = Path(path)
        directory = path if path.is_dir() else path.parent
        config_path = directory / "config.json"
        if not config_path.exists():
            raise ValueError(f"agent: {directory} has no config.json (expected a directory written by "
                             "gmmcd train-reaction)")
        record = json.loads(config_path.read_text())
        self.config = TrainingConfig(**{k: record[k] for k in ("algo", "timesteps", "seed", "scenario", "env_id", "env")})
        self.name = record.get("name") or directory.name
        self.model = _algorithm(self.config.algo).load(directory / "model.zip", device="cpu")

    def bind(self, env: gym.Env) -> Agent:
        """Use the observation bounds of ``env`` (a raw react env) to rescale."""
        space = env.observation_space
        self._low, self._high = space.low.astype(np.float64), space.high.astype(np.float64)
        return self

    def predict(self, observation: np.ndarray, state: Any = None, episode_start: Any = None,
                deterministic: bool = True) -> tuple[np.ndarray, Any]:
        scaled = 2.0 * (np.asarray(observation, np.float64) - self._low) / (self._high - self._low) - 1.0
        action, _ = self.model.predict(scaled.astype(np.float32), deterministic=deterministic)
        return action, state
