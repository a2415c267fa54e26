"""Collision isolation: which link was hit, from the pattern of the joints' scores.

A force on link L of a serial arm has a joint torque J^T F only on the joints that carry link L, joints 1..L:
the joints beyond it do not feel it. So the most distal joint whose own score is above its own collision-free
level names the link that was hit (De Luca, Albu-Schaeffer, Haddadin and Hirzinger, "Collision detection and
safe reaction with the DLR-III lightweight manipulator arm", IROS 2006, Sec. III). A joint's level is the
``quantile`` of its own score on the collision-free fitting data.

Per push (``push_id``), the link is the most frequent per-sample answer over the push's samples on which some
joint is above its level; the true link is the target's (the end effector is on link 4). The same rule on the
true external joint torques, with the fitting residual's standard deviation as each joint's level (bench-v2's
observability criterion), says how much a perfect residual would isolate: pushes near a joint axis leave the
distal joint's torque below its noise and look like a hit on the link before.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from detectors.base import joint_indices
from gmmcd_env.core.signals import TARGETS

ISOLATION_QUANTILE = 0.99  # each joint's level: as the detectors' own default threshold (fit_quantile)


def distal_joint(joint_scores: np.ndarray, levels: np.ndarray) -> np.ndarray:
    """Per sample, the 1-based index of the most distal joint above its level (0 if none is)."""
    above = joint_scores > levels
    last = joint_scores.shape[1] - np.argmax(above[:, ::-1], axis=1)
    return np.where(above.any(axis=1), last, 0)


def true_link(test: pd.DataFrame) -> np.ndarray:
    """The 1-based link each sample's push acts on (0 without a push): the target's, the end effector on the last."""
    links = len(TARGETS) - 1
    index = {target: min(i + 1, links) for i, target in enumerate(TARGETS)}
    return np.array([index.get(t, 0) if p >= 0 else 0 for t, p in zip(test["push_target"], test["push_id"])])


def isolate_pushes(per_sample_link: np.ndarray, test: pd.DataFrame, rows: np.ndarray | None = None) -> pd.DataFrame:
    """Per push: its true link and the most frequent non-zero per-sample answer over its samples in ``rows``
    (default: all of its samples; 0 if no sample names a link)."""
    truth = true_link(test)
    keep = np.ones(len(test), bool) if rows is None else rows
    records = []
    episodes = test["episode"].to_numpy() if "episode" in test else np.zeros(len(test), int)
    for (episode, push), where in pd.Series(np.arange(len(test))).groupby([episodes, test["push_id"].to_numpy()]):
        if push < 0:
            continue
        samples = where.to_numpy()
        answers = per_sample_link[samples[keep[samples]]]
        answers = answers[answers > 0]
        guess = int(np.bincount(answers).argmax()) if len(answers) else 0
        records.append({"episode": episode, "push_id": push, "link": int(truth[samples[0]]), "isolated": guess})
    return pd.DataFrame(records, columns=["episode", "push_id", "link", "isolated"])


def levels_of(joint_scores: np.ndarray, quantile: float = ISOLATION_QUANTILE) -> np.ndarray:
    """Each joint's collision-free level: the ``quantile`` of its own scores on fitting data (n x joints)."""
    return np.quantile(joint_scores, quantile, axis=0)


def torque_levels(fit: pd.DataFrame, test: pd.DataFrame) -> tuple[np.ndarray, np.ndarray]:
    """|tau_ext| of the test rows (n x joints) and the fitting residual's standard deviation per joint: the
    perfect residual's scores and levels."""
    joints = [j for j in joint_indices(test, ("tau_ext",)) if f"r{j}" in fit.columns]
    torque = np.abs(test[[f"tau_ext{j}" for j in joints]].to_numpy(dtype=float))
    return torque, np.array([fit[f"r{j}"].std() for j in joints])


def accuracy_per_link(pushes: pd.DataFrame) -> pd.Series:
    """Share of each true link's pushes isolated to it (pushes no sample named count as wrong)."""
    return (pushes["isolated"] == pushes["link"]).groupby(pushes["link"]).mean()
