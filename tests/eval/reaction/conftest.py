"""The reaction tests' torch: one thread per pytest-xdist worker."""

import pytest


@pytest.fixture(autouse=True)
def one_torch_thread():
    """Train and act on one torch thread, as the evaluation's workers do: the xdist workers already fill the cores,
    and torch's spinning thread pool on top of them (two threads per worker on two cores) made the training tests
    take up to twice as long. Without torch (the tests then skip) nothing is set."""
    try:
        import torch
    except ImportError:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    try:
        yield
    finally:
        torch.set_num_threads(before)
