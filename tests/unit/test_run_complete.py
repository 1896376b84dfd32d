"""A run whose estimates are not all there, or not finite, is a failure (issue 11)."""

import numpy as np
import pytest

from ebf_identifier.graph.orchestrate import incomplete


def run_data(N=10, n=2, m=1):
    return {'index': np.arange(N), 'G': np.zeros((N, n, n)), 'H': np.zeros((N, n, m)),
            'y': np.zeros((N, n)), 'e': np.zeros((N, n)), 'x_linear': np.zeros((N, n)),
            'e_linear': np.zeros((N, n))}


def test_a_whole_finite_run_is_complete():
    assert incomplete(run_data(), 10) == ''


@pytest.mark.parametrize('index, message', [
    (np.r_[0:4, 5:10], r'9 of 10 samples have an estimate \(first missing: sample 4\)'),
    (np.arange(9), r'9 of 10 samples'),
    (np.r_[0:9, 10**9], r'9 of 10 samples .*first missing: sample 9'),
], ids=['hole', 'short', 'far-future'])
def test_missing_estimates_are_named(index, message):
    data = run_data()
    data['index'] = index
    with pytest.raises(AssertionError, match=message):
        assert not incomplete(data, 10), incomplete(data, 10)


@pytest.mark.parametrize('key', ['G', 'e', 'x_linear'])
def test_non_finite_estimates_are_named(key):
    data = run_data()
    data[key][7].flat[0] = np.nan
    assert incomplete(data, 10) == f'non-finite estimates: {key} of sample 7 (1 samples in all)'


def test_samples_the_plant_dropped_are_not_missing():
    """A sensor model that drops samples (sensors.drop_rate): the plant's FINISHED status
    says how many it published; those, not the program's, must all have an estimate."""
    data = run_data(9)
    data['index'] = np.r_[0:4, 5:10]
    assert incomplete(data, 10, published=9) == ''
    assert incomplete(data, 10, published=10).startswith('incomplete run: 9 of 10 samples')
    data = run_data(8)
    data['index'] = np.r_[0:4, 5:9]
    assert incomplete(data, 10, published=9) == 'incomplete run: 8 of 9 samples have an estimate'
