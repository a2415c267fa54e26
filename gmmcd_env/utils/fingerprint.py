"""What a cached result is keyed on: the source of the code that shapes it, and configurations as plain data.

A fingerprint hashes an allowlist of source trees: every file under each listed directory (recursively)
or the listed file itself. An allowlist rather than a list of exclusions, so that a module added to a
listed subpackage is covered without anyone remembering to add it, and a module outside the list (the
command line, plots, exports) can change without invalidating any cache. ``SIMULATION`` is what shapes
a monitor-task rollout; ``eval`` keeps its own list for what shapes a score.
"""

from __future__ import annotations

import functools
import hashlib
from collections.abc import Iterable
from dataclasses import fields, is_dataclass
from pathlib import Path
from typing import Any

import numpy as np

PACKAGE = Path(__file__).resolve().parent.parent  # gmmcd_env/
# Relative to gmmcd_env/: every module a rollout of the monitor task imports (a test checks that none is
# missing). Whole subpackages where all of it is simulation; file by file where a subpackage also holds
# the react task (its contacts, env and trigger), whose episodes no cache holds.
SIMULATION = ("__init__.py", "assets", "core", "sim", "control",
              "tasks/__init__.py", "tasks/trajectories.py", "tasks/pushes.py",
              "envs/__init__.py", "envs/registration.py", "envs/factory.py", "envs/monitor.py", "envs/arguments.py",
              "envs/rendering.py", "data/__init__.py", "data/dataset.py", "utils/__init__.py", "utils/blas.py")
SOURCE_SUFFIXES = (".py", ".urdf")


def source_files(root: Path, allowlist: Iterable[str]) -> list[Path]:
    """The files of ``allowlist`` (paths relative to ``root``: directories recursively), sorted; a listed
    path that does not exist raises, so that a renamed module cannot silently drop out of a key."""
    files = set()
    for entry in allowlist:
        path = root / entry
        if path.is_dir():
            files |= {p for p in path.rglob("*") if p.is_file() and p.suffix in SOURCE_SUFFIXES}
        elif path.is_file():
            files.add(path)
        else:
            raise FileNotFoundError(f"fingerprint: {path} (listed) does not exist")
    return sorted(files)


def source_digest(root: Path, allowlist: Iterable[str]) -> str:
    """SHA-256 (hex) of the allowlisted files' paths (relative to ``root``) and bytes."""
    digest = hashlib.sha256()
    for path in source_files(root, allowlist):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


@functools.cache
def simulator_fingerprint() -> str:
    """Hash of the simulator's source and assets (``SIMULATION``): cached rollouts are valid only for the
    same one."""
    return source_digest(PACKAGE, SIMULATION)[:16]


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
