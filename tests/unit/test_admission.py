"""Sample admission: one implausible sample cannot poison the run (issue 11, item 1)."""

import numpy as np
import pytest

from ebf_identifier.core.admission import CONFIRM_SAMPLES
from ebf_identifier.core.admission import Timeline
from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.identifier import SampleRejected
from tests.unit.test_robustness import DT_NS
from tests.unit.test_robustness import lti_config
from tests.unit.test_robustness import stream


def feed(ident, t, X, U, ks):
    """Estimates of samples ``ks`` of a stream (rejections raise)."""
    return [ident.update(int(t[k]), X[k], U[k], index=int(k)) for k in ks]


@pytest.mark.parametrize('index, t_ns', [
    (10**9, 2 * 10**16),           # far future by index and stamp (index 1e9, 2e7 s)
    (51, 10**9 * DT_NS),            # index plausible, stamp far ahead
    (10**9, 51 * DT_NS),            # index far ahead, stamp plausible
], ids=['both', 'stamp', 'index'])
def test_far_future_sample_is_rejected_and_later_good_samples_are_accepted(index, t_ns):
    t, X, U = stream(200, 2, 1)
    clean, poisoned = Identifier(lti_config()), Identifier(lti_config())
    feed(clean, t, X, U, range(50))
    feed(poisoned, t, X, U, range(50))
    with pytest.raises(SampleRejected) as info:
        poisoned.update(t_ns, X[50], U[50], index=index)
    assert info.value.reason == 'implausible_jump'
    a = feed(clean, t, X, U, range(50, 200))
    b = feed(poisoned, t, X, U, range(50, 200))
    np.testing.assert_array_equal(a[-1].G, b[-1].G)
    assert b[-1].index == 199 and b[-1].samples_missed == 0


def test_far_future_first_sample_cannot_start_a_run_of_known_length():
    t, X, U = stream(100, 2, 1)
    ident = Identifier(lti_config(), samples_total=100)
    with pytest.raises(SampleRejected, match='beyond the run') as info:
        ident.update(2 * 10**16, X[0], U[0], index=10**9)
    assert info.value.reason == 'implausible_jump' and not ident.started
    assert feed(ident, t, X, U, range(100))[-1].samples_missed == 0


def test_samples_beyond_the_run_never_confirm_a_timeline():
    t, X, U = stream(100, 2, 1)
    ident = Identifier(lti_config(), samples_total=100)
    feed(ident, t, X, U, range(10))
    for k in range(3 * CONFIRM_SAMPLES):
        with pytest.raises(SampleRejected):
            ident.update((200 + k) * DT_NS, X[0], U[0], index=200 + k)
    assert ident.timeline_restarts == 0


def test_a_jump_within_max_jump_is_a_gap_beyond_it_a_rejection():
    t, X, U = stream(200, 2, 1)
    ident = Identifier(lti_config(max_jump=20))
    feed(ident, t, X, U, range(10))
    assert ident.update(int(t[29]), X[29], U[29], index=29).samples_missed == 19
    with pytest.raises(SampleRejected, match='max_jump = 20'):
        ident.update(int(t[51]), X[51], U[51], index=51)


def test_genuine_discontinuity_is_confirmed_after_consecutive_samples():
    t, X, U = stream(3000, 2, 1)
    ident = Identifier(lti_config(max_jump=100))
    feed(ident, t, X, U, range(100))
    later = range(2000, 2000 + CONFIRM_SAMPLES)        # the plant really jumped ahead
    for k in later[:-1]:
        with pytest.raises(SampleRejected):
            ident.update(int(t[k]), X[k], U[k], index=k)
    est = ident.update(int(t[later[-1]]), X[later[-1]], U[later[-1]], index=later[-1])
    assert est.index == later[-1] and ident.timeline_restarts == 1
    # y starts again at the sample (as after a long gap), G and H are kept
    np.testing.assert_allclose(est.e, 0.0)
    assert feed(ident, t, X, U, range(later[-1] + 1, 2100))[-1].index == 2099


def test_backward_restart_without_a_run_id_is_confirmed_too():
    t, X, U = stream(500, 2, 1)
    ident = Identifier(lti_config())
    feed(ident, t, X, U, range(400))
    for k in range(CONFIRM_SAMPLES - 1):
        with pytest.raises(SampleRejected):
            ident.update(int(t[k]), X[k], U[k], index=k)
    assert ident.update(int(t[4]), X[4], U[4], index=4).index == 4


def test_rogue_samples_interleaved_with_a_live_plant_never_confirm():
    t, X, U = stream(300, 2, 1)
    ident = Identifier(lti_config())
    feed(ident, t, X, U, range(10))
    for k in range(10, 10 + 4 * CONFIRM_SAMPLES):
        with pytest.raises(SampleRejected):
            ident.update((10**6 + k) * DT_NS, X[k], U[k], index=10**6 + k)   # consistent
        ident.update(int(t[k]), X[k], U[k], index=k)
    assert ident.timeline_restarts == 0


def test_repeated_far_sample_is_not_a_timeline():
    timeline = Timeline(confirm=3)
    assert not any(timeline.offer(10**9, 10**16, DT_NS, 1000) for _ in range(10))


def test_stamp_must_advance_with_the_index():
    t, X, U = stream(20, 2, 1)
    ident = Identifier(lti_config())
    feed(ident, t, X, U, range(5))
    with pytest.raises(SampleRejected, match='its stamp only') as info:
        ident.update(int(t[5]), X[5], U[5], index=15)
    assert info.value.reason == 'implausible_jump'


def test_update_and_run_admit_alike():
    t, X, U = stream(60, 2, 1)
    a, b = Identifier(lti_config()), Identifier(lti_config())
    ks = list(range(30)) + [10**9]
    hist = None
    with pytest.raises(SampleRejected):
        hist = b.run(np.r_[t[:30], 2 * 10**16], np.r_[X[:30], X[30:31]],
                     np.r_[U[:30], U[30:31]], index=ks)
    assert hist is None
    with pytest.raises(SampleRejected):
        feed(a, np.r_[t[:30], 2 * 10**16], np.r_[X[:30], X[30:31]], np.r_[U[:30], U[30:31]],
             range(31))


@pytest.mark.parametrize('bad', [0, -1, 1.5, True, 10**10], ids=str)
def test_max_jump_is_validated(bad):
    with pytest.raises(ConfigError, match='max_jump'):
        lti_config(max_jump=bad)
