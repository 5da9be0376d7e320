"""Shared test set-up: one torch thread, so the suite behaves the same on 2 cores as on many,
and covering imported before torch, so that its BLAS kernel pin holds here as in the workers."""

import covering  # noqa: F401, I001  (first: it pins the BLAS kernels before numpy loads)
import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def one_thread():
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)
