"""The README's figures, made by the package's own code: a rendered frame of the arm being pushed,
and the observer residual against the true external joint torque during pushes."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import numpy as np

from gmmcd_env.registration import ENV_ID


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as err:  # pragma: no cover - depends on the install
        raise ImportError("figures need matplotlib: pip install 'gmmcd[plots]'") from err
    return plt


def _first_push(env: gym.Env, seed: int, targets: tuple[str, ...]):
    env.reset(seed=seed)
    for push in env.unwrapped.pushes:
        if push.observable and push.target in targets and push.peak > 8.0:
            return push
    raise RuntimeError(f"no strong observable push on {targets} with seed {seed}; try another seed")


def render_push_frame(path: str | Path, seed: int = 2, arm_seed: int = 0) -> Path:
    """Save a rendered frame (PNG) of the arm in the middle of a push on the forearm or end effector."""
    plt = _pyplot()
    env = gym.make(ENV_ID, render_mode="rgb_array", arm_seed=arm_seed, episode_seconds=60.0)
    push = _first_push(env, seed, ("link4", "ee"))
    for _ in range(int((push.start + 0.5 * push.duration) / 0.002)):
        env.step(0)
    frame = env.render()
    env.close()
    path = Path(path)
    plt.imsave(path, frame)
    return path


def plot_residual(path: str | Path, seed: int = 2, arm_seed: int = 0, seconds: float = 12.0) -> Path:
    """Save a plot (PNG) of residual vs true external joint torque, ideal and low-cost arm, same pushes."""
    plt = _pyplot()
    runs = {}
    for fidelity in ("ideal", "low_cost"):
        env = gym.make(ENV_ID, fidelity=fidelity, arm_seed=arm_seed, episode_seconds=seconds)
        env.reset(seed=seed)
        rows = []
        for _ in range(env.unwrapped.episode_steps):
            _, _, _, _, info = env.step(0)
            rows.append(np.concatenate([[info["t"], info["f_ext"]], info["residual"], info["tau_ext"]]))
        env.close()
        runs[fidelity] = np.array(rows)
    fig, axes = plt.subplots(2, 4, figsize=(15, 5.5), sharex=True)
    for row, (fidelity, data) in enumerate(runs.items()):
        t = data[:, 0]
        for j in range(4):
            ax = axes[row, j]
            ax.fill_between(t, 0, 1, where=data[:, 1] > 1.5, color="0.9", transform=ax.get_xaxis_transform(),
                            label="in collision")
            ax.plot(t, data[:, 2 + j], lw=0.6, color="tab:blue", label="residual r")
            ax.plot(t, data[:, 6 + j], lw=1.4, color="tab:red", label="true J^T F")
            ax.set_title(f"{fidelity}: joint {j + 1}")
            if j == 0:
                ax.set_ylabel("torque (Nm)")
            if row == 1:
                ax.set_xlabel("t (s)")
    axes[0, 0].legend(loc="upper left", fontsize=8)
    fig.suptitle(f"Momentum-observer residual vs true external joint torque (arm_seed={arm_seed}, reset seed={seed})")
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path
