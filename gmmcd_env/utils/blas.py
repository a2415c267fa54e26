"""Large matrix products on a fixed number of BLAS threads, so that a run does not depend on the machine's cores.

OpenBLAS splits a product among its threads, and each thread count gives other last bits. 1 thread against 2 moved
an excitation's optimised coefficients by 7e-12; two of the 15 001 rows of a 30 s episode's reference, from row
3750 on (1 against 3: rows from 10922 on in a chunk of 32 768); and ID-f's friction fit (a least-squares solve) in
its tenth digit. The encoders and the controller amplify a reference's bits into rollouts that differ by
newton-metres (the quick leaderboard's fitting runs, from 7.5 s on), so the tables moved with the number of cores
or ``OMP_NUM_THREADS``. What feeds a rollout (the excitation's optimisation and the Fourier references) and the fits
not already run on one thread (ID-f's) run on ``FIXED_BLAS_THREADS`` threads instead: 2, the default of the 2-core
machine every stored reference and table was made with, so none of them changes. threadpoolctl sets the count
whatever the process started with (above the core count too). Where it finds no BLAS it can set (Apple's
Accelerate, say), a warning says that the results may then depend on the thread count.
"""

from __future__ import annotations

import functools
import warnings
from contextlib import AbstractContextManager
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from threadpoolctl import ThreadpoolController

FIXED_BLAS_THREADS = 2


@functools.cache
def _controller() -> ThreadpoolController:
    import scipy.linalg  # noqa: F401  (loads scipy's own OpenBLAS, so that the controller holds it too)
    from threadpoolctl import ThreadpoolController

    controller = ThreadpoolController()
    if not controller.select(user_api="blas").lib_controllers:
        warnings.warn("threadpoolctl finds no BLAS library it can set: the simulator's references and ID-f's fit run "
                      "on the library's own thread count, and their last bits may then depend on it", RuntimeWarning,
                      stacklevel=3)
    return controller


def fixed_blas_threads() -> AbstractContextManager:
    """A block whose BLAS calls run on ``FIXED_BLAS_THREADS`` threads (a ThreadpoolController's limit: about 30 us,
    against a millisecond for ``threadpool_limits``, which looks up the libraries each time)."""
    return _controller().limit(limits=FIXED_BLAS_THREADS, user_api="blas")
