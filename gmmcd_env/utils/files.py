"""Files that appear whole or not at all, and their checksums: what every cache and output relies on."""

from __future__ import annotations

import hashlib
import os
import pickle
from collections.abc import Callable
from pathlib import Path


def atomic_write(path: str | Path, write: Callable[[Path], object]) -> Path:
    """Write ``path`` so that it appears whole or not at all: ``write(partial)`` fills a hidden sibling
    file, which then replaces ``path`` (an interrupted or failed write leaves no partial file)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    partial = path.with_name(f".{path.name}.{os.getpid()}.partial")
    try:
        write(partial)
        partial.replace(path)
    finally:
        partial.unlink(missing_ok=True)
    return path


def atomic_write_bytes(path: str | Path, data: bytes) -> Path:
    """``atomic_write`` of ``data``."""
    return atomic_write(path, lambda partial: partial.write_bytes(data))


def write_checksummed_pickle(path: str | Path, value: object) -> Path:
    """Pickle ``value`` into ``path`` behind the SHA-256 of the pickle (its first 32 bytes), written whole."""
    data = pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL)
    return atomic_write_bytes(path, hashlib.sha256(data).digest() + data)


def read_checksummed_pickle(path: str | Path) -> object:
    """What ``write_checksummed_pickle`` wrote into ``path``; ValueError if the checksum differs (a damaged,
    truncated or foreign file). Unpickle only files this process's user wrote: pickle runs code."""
    data = Path(path).read_bytes()
    body = memoryview(data)[32:]  # not a copy: the evaluations a cached leaderboard reads are about 0.6 GB
    if len(data) < 32 or hashlib.sha256(body).digest() != data[:32]:
        raise ValueError("checksum differs")
    return pickle.loads(body)


def file_sha256(path: str | Path) -> str:
    """The SHA-256 of a file's bytes (hex), read in blocks."""
    digest = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()
