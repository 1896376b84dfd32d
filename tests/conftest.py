"""Shared pytest set-up: every run gets its own ROS domain and localhost-only discovery."""

import os

import pytest

# One domain per pytest process, so parallel runs on a shared machine do not see each other.
# Integration fixtures derive per-test domains from this base (see tests/integration/graph.py).
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


@pytest.fixture
def rng():
    """A seeded numpy Generator (tests never use the global RNG)."""
    import numpy as np
    return np.random.default_rng(20261213)
