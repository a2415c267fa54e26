"""The fixed BLAS thread count: it reaches every BLAS the simulator's products run on, and says when it reaches none."""

import contextlib

import pytest
import threadpoolctl

from gmmcd_env.utils import blas


@pytest.fixture
def fresh_controller():
    blas._controller.cache_clear()
    yield
    blas._controller.cache_clear()


def test_the_limit_holds_numpys_and_scipys_blas(fresh_controller):
    """Inside the block every BLAS that numpy and scipy load runs on FIXED_BLAS_THREADS threads, whatever the caller
    set; after it, the caller's count is back."""
    import scipy.linalg  # noqa: F401

    loaded = {info["filepath"] for info in threadpoolctl.threadpool_info() if info["user_api"] == "blas"}
    assert loaded, "no BLAS found: numpy's wheels bring OpenBLAS"
    with threadpoolctl.threadpool_limits(1, user_api="blas"):
        with blas.fixed_blas_threads():
            inside = {info["filepath"]: info["num_threads"] for info in threadpoolctl.threadpool_info()
                      if info["user_api"] == "blas"}
        after = {info["num_threads"] for info in threadpoolctl.threadpool_info() if info["user_api"] == "blas"}
    assert set(inside) == loaded and set(inside.values()) == {blas.FIXED_BLAS_THREADS}
    assert after == {1}


def test_no_blas_to_set_is_warned_of(fresh_controller, monkeypatch):
    """Where threadpoolctl finds no BLAS it can set, the limit does nothing, and a warning says so."""
    class Empty:
        lib_controllers: list = []

        def select(self, **_):
            return self

        def limit(self, **_):
            return contextlib.nullcontext()

    monkeypatch.setattr(threadpoolctl, "ThreadpoolController", Empty)
    with pytest.warns(RuntimeWarning, match="no BLAS"):
        with blas.fixed_blas_threads():
            pass
