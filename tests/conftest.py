"""Shared fixtures: small, fast settings for the algorithm tests."""

import pytest
import torch as th

#: A roundup setting small enough for tests that only exercise the machinery.
TINY = dict(max_steps=20)


@pytest.fixture(autouse=True)
def _torch_threads():
    """One torch thread: tests stay reproducible and do not fight over the two cores."""
    previous = th.get_num_threads()
    th.set_num_threads(1)
    yield
    th.set_num_threads(previous)
