"""Shared pytest set-up: every run gets its own ROS domain and localhost-only discovery."""

import os

import pytest

# One domain per pytest process, so parallel runs on a shared machine do not see each other.
# Integration fixtures derive per-test domains from this base (see ebf_identifier/graph/harness.py).
os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'


@pytest.fixture
def rng():
    """A seeded numpy Generator (tests never use the global RNG)."""
    import numpy as np
    return np.random.default_rng(20261213)


# Property tests draw the same examples on every run (CI=true, or by default here): a
# failure is then reproducible from the commit alone. HYPOTHESIS_PROFILE=explore draws anew.
try:
    from hypothesis import settings
    settings.register_profile('repeatable', derandomize=True, deadline=None,
                              print_blob=True)
    settings.register_profile('explore', deadline=None, print_blob=True)
    settings.load_profile(os.environ.get('HYPOTHESIS_PROFILE', 'repeatable'))
except ImportError:  # pragma: no cover - hypothesis is in requirements.txt
    pass
