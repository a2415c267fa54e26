"""A collected frame's rows as the info dicts the env hands a detector, for driving ``update`` offline.

Kept apart from ``dataset`` (which a rollout's cache key hashes): reading a frame back shapes no rollout.
"""

from __future__ import annotations

from typing import Any

import pandas as pd

from gmmcd_env.core.constants import N_JOINTS
from gmmcd_env.core.signals import DETECTOR_SIGNALS


def infos_of(frame: pd.DataFrame) -> list[dict[str, Any]]:
    """Each row's info dict as the env builds it for a detector: ``t`` and the measured signals the frame has
    (``DETECTOR_SIGNALS``), fresh arrays per step."""
    per_joint = {key: frame[[f"{prefix}{i}" for i in range(1, N_JOINTS + 1)]].to_numpy()
                 for prefix, key in DETECTOR_SIGNALS.items() if f"{prefix}1" in frame}
    t = frame["t"].to_numpy()
    return [{"t": t[k], **{key: values[k].copy() for key, values in per_joint.items()}} for k in range(len(frame))]
