"""Shared test set-up: one torch thread, so the suite behaves the same on 2 cores as on many."""

import pytest
import torch


@pytest.fixture(autouse=True, scope="session")
def one_thread():
    previous = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(previous)
