"""Names and synthetic frames the detector tests share."""

import numpy as np
import pandas as pd

from detectors import REGISTRY
from gmmcd_env.core.constants import CONTROL_DT as DT
from gmmcd_env.core.stribeck import stribeck_torque

NAMES = list(REGISTRY)
PAPER = ("TR", "Nom-f", "ID-f", "GMM")
LOW_PASSED = [n for n in NAMES if n.endswith("-lp") or n.endswith("-lp-adapt")]
WITH_MEMORY = [*LOW_PASSED, "GMR-cusum", "GMM-lp-release", "GMM-lp-decay"]  # their scores depend on the past and on t
MEMORYLESS = [n for n in NAMES if n not in WITH_MEMORY]


def frame_from_infos(infos):
    """The offline frame (t, qd{i}, r{i}) of a list of infos."""
    qd = np.array([info["qd"] for info in infos])
    r = np.array([info["residual"] for info in infos])
    columns = {"t": np.array([info["t"] for info in infos])}
    for i in range(qd.shape[1]):
        columns[f"qd{i + 1}"] = qd[:, i]
        columns[f"r{i + 1}"] = r[:, i]
    return pd.DataFrame(columns)


def synthetic(n_joints=2, n=2000, seed=0, joints=None):
    """Collision-free-looking frame with columns t (500 Hz), qd1, r1, qd2, r2, ... (friction plus noise)."""
    rng = np.random.default_rng(seed)
    columns = {"t": np.arange(n) * DT}
    for k, i in enumerate(joints or range(1, n_joints + 1)):
        qd = rng.normal(0.0, 0.5, n)
        columns[f"qd{i}"] = qd
        columns[f"r{i}"] = -stribeck_torque(qd) + rng.normal(0.0, 0.05 * (k + 1), n)
    return pd.DataFrame(columns)


def with_t(frame, rate):
    """``frame`` with its time column at ``rate`` Hz instead (or without one for rate None)."""
    frame = frame.drop(columns="t")
    return frame if rate is None else pd.concat([pd.DataFrame({"t": np.arange(len(frame)) / rate}), frame], axis=1)
