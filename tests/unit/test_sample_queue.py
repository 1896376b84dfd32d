"""The plant simulator's samples computed ahead (core.simulate.SampleQueue) are the same
samples, bit for bit, in the same order, and a plant leaving its envelope still stops the run
at its own sample."""

import pytest

from ebf_identifier.core.simulate import PlantLeftEnvelope
from ebf_identifier.core.simulate import PlantSimulation
from ebf_identifier.core.simulate import SampleQueue
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.io.scenario_file import find_scenario


def _scenario(samples):
    sc = load_scenario(find_scenario('ebf_sinusoid'))
    return sc.with_parameters(**{'simulation.duration': (samples - 1) * sc.dt})


def _same(a, b) -> bool:
    return (a.index, a.t_ns) == (b.index, b.t_ns) and all(
        getattr(a, k).tobytes() == getattr(b, k).tobytes() for k in ('x', 'u', 'x_abs', 'u_abs'))


@pytest.mark.parametrize('fills', [(0,), (5,), (3, 0, 40), (1000,)],
                         ids=['none-ahead', 'some', 'interleaved', 'all'])
def test_samples_computed_ahead_are_the_simulations(fills):
    sc = _scenario(60)
    expected = list(PlantSimulation(sc))
    queue = SampleQueue(PlantSimulation(sc))
    got = []
    for k, count in enumerate(fills * 60):
        if len(got) == len(expected):
            break
        queue.fill(count)
        got.append(queue.take())
        if k % 2 and len(got) < len(expected):
            got.append(queue.take())
    while len(got) < len(expected):
        got.append(queue.take())
    assert len(got) == 60 and all(_same(a, b) for a, b in zip(got, expected))
    assert queue.exhausted and len(queue) == 0
    with pytest.raises(IndexError, match='no sample after the last one'):
        queue.take()


def test_the_limit_bounds_what_is_held_ahead():
    queue = SampleQueue(PlantSimulation(_scenario(60)), limit=10)
    assert queue.fill(100) == 10 and len(queue) == 10 and not queue.exhausted
    assert queue.take().index == 0 and queue.fill(100) == 1


class _Leaving:
    """A simulation whose plant leaves its envelope at sample ``bad``."""

    def __init__(self, bad, total=100):
        self.index, self.bad, self.samples_total = 0, bad, total

    @property
    def finished(self):
        return self.index >= self.samples_total - 1

    def current(self):
        if self.index == self.bad:
            raise PlantLeftEnvelope(self.index, 0.01 * self.index, 'alpha too high')
        return self.index

    def advance(self):
        self.index += 1
        return self.current()


@pytest.mark.parametrize('bad', [0, 1, 7], ids=['first', 'second', 'later'])
def test_leaving_the_envelope_ahead_stops_at_its_own_sample(bad):
    queue = SampleQueue(_Leaving(bad))
    assert queue.fill(50) == bad and queue.exhausted
    assert [queue.take() for _ in range(bad)] == list(range(bad))
    with pytest.raises(PlantLeftEnvelope, match=f'sample {bad} '):
        queue.take()
