"""The rollouts of ``gmmcd_env.collect``, recorded as a Minari dataset (optional extra ``minari``)."""

from __future__ import annotations

import warnings
from typing import Any

import gymnasium as gym

from gmmcd_env.registration import ENV_ID


def record_minari(dataset_id: str, episodes: int = 1, seed: int = 0, **env_kwargs: Any):
    """Record ``episodes`` rollouts (alarm off; episode k from ``reset(seed=seed + k)``) as the Minari
    dataset ``dataset_id`` (e.g. ``"gmmcd/lowcost-test-v0"``), infos included; return it."""
    try:
        import minari
    except ImportError as err:
        raise ImportError("Minari datasets need the 'minari' extra: pip install 'gmmcd[minari]'") from err
    # Arrow storage: pyarrow is a core dependency already (the HDF5 default would need h5py).
    env = minari.DataCollector(gym.make(ENV_ID, **env_kwargs), record_infos=True, data_format="arrow")
    try:
        for k in range(int(episodes)):
            env.reset(seed=int(seed) + k)
            done = False
            while not done:
                _, _, terminated, truncated, _ = env.step(0)
                done = terminated or truncated
        with warnings.catch_warnings():  # Minari nags about contact details and permalinks a local dataset lacks
            warnings.filterwarnings("ignore", message=r"`(code_permalink|author|author_email|eval_env)` is set to None")
            return env.create_dataset(dataset_id=dataset_id, author="gmmcd collect",
                algorithm_name="alarm off (task 'monitor', action 0): the arm's motion does not depend on it",
                description=f"{episodes} rollouts of {ENV_ID} with {env_kwargs}; episode k from reset(seed={seed} + k). "
                            "Infos carry the ground truth (tau_ext, f_ext, in_collision, push_id).",
            )
    finally:
        env.close()
