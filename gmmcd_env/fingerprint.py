"""What a cached simulation result is keyed on: the simulator's source, and configurations as plain data."""

from __future__ import annotations

import functools
import hashlib
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

# Modules of gmmcd_env that do not change what a monitor-task rollout contains (interface, pictures,
# exports, and the react task's own parts).
NOT_SIMULATION = {"__init__.py", "cli.py", "figures.py", "minari_export.py", "registration.py", "render.py",
                  "fingerprint.py", "contacts.py", "react.py", "reaction_policies.py", "trigger.py"}


@functools.cache
def simulator_fingerprint() -> str:
    """Hash of the simulator's source and assets: cached rollouts are valid only for the same one."""
    root = Path(__file__).parent
    digest = hashlib.sha256()
    for path in sorted([*root.glob("*.py"), *root.glob("assets/*")]):
        if path.name not in NOT_SIMULATION:
            digest.update(path.name.encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def plain(value: Any) -> Any:
    """``value`` as JSON-able data, configurations field by field (named by their class)."""
    if is_dataclass(value) and not isinstance(value, type):
        return {"class": type(value).__name__, **{f.name: plain(getattr(value, f.name)) for f in fields(value)}}
    if isinstance(value, dict):
        return {str(k): plain(v) for k, v in value.items()}
    if isinstance(value, (tuple, list)):
        return [plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return value
