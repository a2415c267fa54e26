"""A bounded memo of fitted Gaussian mixtures, so that detectors fitted on the same features share the EM work.

In the benchmark GMM, GMM-bic and GMM-cv are fitted one after the other on the same data and fit the
same candidate mixtures (K = 1..max_components per joint); only the rule that picks K differs. The
cache keys a fit on a hash of the feature array (its bytes, shape and dtype) and on every parameter
of the unfitted ``GaussianMixture`` (K, random_state, covariance type, tolerances, ...), so a hit is
the very fit that would have run: EM is deterministic for a fixed random_state (an int; a model
seeded otherwise is fitted afresh every time, as its fits may differ). It stores pickled
copies, so no caller can alter a cached fit, and keeps the ``maxsize`` most recently used ones (a
2-D mixture pickles to about 2 kB). A lock guards the table for threads; each process of a pool has
its own cache.

Inside ``on_disk(directory)`` a fit missing from memory is also looked up in, and written to, ``directory`` (one
checksummed pickle per fit, its name the hash of the key and of scikit-learn's and numpy's versions): the
leaderboard passes its cache's ``mixtures/``, so that a rerun after an edit to one detector refits none of the
mixtures it shares with the others, in any process.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import threading
import warnings
from collections import OrderedDict
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import sklearn
from sklearn.mixture import GaussianMixture

from gmmcd_env.utils.files import read_checksummed_pickle, write_checksummed_pickle


class MixtureCache:
    """LRU of fitted ``GaussianMixture`` objects keyed by (features, parameters); ``maxsize=0`` turns it off."""

    def __init__(self, maxsize: int = 512):
        self.maxsize = maxsize
        self.hits = self.misses = 0
        self._table: OrderedDict[tuple, bytes] = OrderedDict()
        self._bics: OrderedDict[tuple, float] = OrderedDict()
        self._lock = threading.Lock()
        self.directory: Path | None = None

    @contextmanager
    def on_disk(self, directory: Path | None) -> Iterator[None]:
        """Within the block, fits missing from memory are also read from and written to ``directory`` (None: not)."""
        before, self.directory = self.directory, (Path(directory) if directory is not None else None)
        try:
            yield
        finally:
            self.directory = before

    def fit(self, model: GaussianMixture, features: np.ndarray) -> GaussianMixture:
        """``model`` fitted on ``features``: a copy of the cached fit if there is one, else ``model.fit(features)``."""
        if not self._cacheable(model):
            return model.fit(features)
        return self._fit(model, features, self._key(model, features))

    def _fit(self, model: GaussianMixture, features: np.ndarray, key: tuple) -> GaussianMixture:
        """``fit`` of a cacheable ``model``, whose key is ``key``."""
        stored = self._stored(key)
        with self._lock:
            blob = self._table.get(key)
            if blob is not None:
                self._table.move_to_end(key)
                self.hits += 1
        if blob is not None:
            if stored is not None and not stored.is_file():  # fitted before on_disk: the directory holds it too
                self._write(stored, blob)
            return pickle.loads(blob)
        found = self._read(stored) if stored is not None else None
        if found is None:
            fitted = model.fit(features)  # outside the lock: another thread may fit the same, which is harmless
            blob = pickle.dumps(fitted)
            if stored is not None:
                self._write(stored, blob)
        else:
            blob, fitted = found
        with self._lock:
            if found is None:
                self.misses += 1
            else:
                self.hits += 1
            self._table[key] = blob
            while len(self._table) > self.maxsize:
                self._table.popitem(last=False)
        return fitted

    def fit_with_bic(self, model: GaussianMixture, features: np.ndarray) -> tuple[GaussianMixture, float]:
        """``fit``, and the fit's BIC on ``features``, which is kept with it: the GMM rows that share a fit also choose
        among the same candidates, and scoring every candidate's BIC again on each one costs about a tenth of its EM."""
        if not self._cacheable(model):
            fitted = model.fit(features)
            return fitted, fitted.bic(features)
        key = self._key(model, features)  # hashed once for the fit and its BIC
        fitted = self._fit(model, features, key)
        with self._lock:
            bic = self._bics.get(key)
        if bic is None:
            bic = fitted.bic(features)
            with self._lock:
                self._bics[key] = bic
                while len(self._bics) > self.maxsize:
                    self._bics.popitem(last=False)
        return fitted, bic

    @staticmethod
    def _cacheable(model: GaussianMixture) -> bool:
        """Whether ``model``'s fit is the same every time: EM is deterministic for an int random_state only."""
        return isinstance(model.random_state, (int, np.integer))

    def _stored(self, key: tuple) -> Path | None:
        """The file of ``key``'s fit in ``directory`` (None: no directory)."""
        if self.directory is None:
            return None
        name = hashlib.sha256(repr((key, sklearn.__version__, np.__version__)).encode()).hexdigest()[:32]
        return self.directory / f"{name}.pickle"

    @staticmethod
    def _write(path: Path, blob: bytes) -> None:
        path.parent.mkdir(parents=True, exist_ok=True)
        write_checksummed_pickle(path, blob)

    @staticmethod
    def _read(path: Path) -> tuple[bytes, GaussianMixture] | None:
        """The pickled fit at ``path`` and the mixture it holds, or None if there is none or it is damaged (warned of:
        it is fitted again)."""
        if not path.is_file():
            return None
        try:
            blob = read_checksummed_pickle(path)
            fitted = pickle.loads(blob) if isinstance(blob, bytes) else None
            if not isinstance(fitted, GaussianMixture):
                raise ValueError("holds no fitted mixture")
            return blob, fitted
        except Exception as err:  # a damaged or foreign file (unpickling raises many kinds): fit again
            warnings.warn(f"mixture cache: could not read {path.name} ({err}); fitting again", RuntimeWarning,
                          stacklevel=3)
            return None

    def clear(self) -> None:
        """Forget every fit and reset the hit and miss counts."""
        with self._lock:
            self._table.clear()
            self._bics.clear()
            self.hits = self.misses = 0

    def __len__(self) -> int:
        return len(self._table)

    def _renew_lock(self) -> None:
        """A fresh lock in a forked child: the parent's may have been held by another thread at the fork."""
        self._lock = threading.Lock()

    @staticmethod
    def _key(model: GaussianMixture, features: np.ndarray) -> tuple:
        data = np.ascontiguousarray(features)
        digest = hashlib.blake2b(data.tobytes(), digest_size=16).hexdigest()
        return digest, data.shape, data.dtype.str, tuple(sorted(model.get_params().items()))


MIXTURES = MixtureCache()
if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=MIXTURES._renew_lock)
