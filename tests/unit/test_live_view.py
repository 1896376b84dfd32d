"""The live view of a realtime run: snapshots from real messages, frames, and redrawing."""

import io

import pytest

from ebf_identifier.graph.live_view import LiveView
from ebf_identifier.graph.live_view import render_frame
from ebf_identifier.graph.live_view import snapshot
from ebf_identifier.graph.live_view import Snapshot
from ebf_identifier.io.scenario_file import load_scenario


@pytest.fixture(scope='module')
def spring():
    scenario = load_scenario('spring_stiffness_step')
    return scenario, scenario.make_plant()


def _messages(index: int, g21: float, x1: float):
    from diagnostic_msgs.msg import DiagnosticStatus
    from ebf_identifier_msgs.msg import IdentifierEstimate
    from ebf_identifier_msgs.msg import PlantSample
    from ebf_identifier_msgs.msg import RunStatus
    t_ns = index * 20_000_000
    est = IdentifierEstimate(index=index, n=2, m=1, g=[0.0, 1.0, g21, -5.0], h=[0.0, 1.0],
                             e=[1e-4, -2e-4], e_linear=[3e-3, 4e-3], gains_revision=2)
    est.header.stamp.sec, est.header.stamp.nanosec = divmod(t_ns, 10**9)
    sample = PlantSample(index=index, x=[x1, 0.0], u=[0.0], x_abs=[x1, 0.0], u_abs=[0.0])
    status = RunStatus(state=RunStatus.RUNNING, samples=index + 1, samples_total=601)
    diag = DiagnosticStatus(level=DiagnosticStatus.WARN, name='identifier: identifier',
                            message='2 samples missed')
    return est, sample, status, {diag.name: diag}


def test_snapshot_takes_the_varying_elements_beside_the_plants_reference(spring):
    scenario, plant = spring
    est, sample, status, diags = _messages(100, -1.5, 0.5)
    times = [10.0 + 0.02 * k for k in range(101)]        # 50 estimates/s, the last at 12.0 s
    snap = snapshot('run', 3.0, 601, estimate=est, sample=sample, reference_sample=sample,
                    estimate_count=101, estimate_times=times, now=12.0,
                    first_estimate=(10.0, 0.0), status=status, diagnostics=diags, plant=plant,
                    element_names=scenario.identifier.varying())
    reference = plant.exact_coefficients(sample.x_abs, sample.u_abs)['g21']
    assert snap.elements == (('g21', -1.5, reference),)
    assert reference == pytest.approx(-(1 + 0.5 ** 2))    # the spring's exact coefficient
    assert snap.rate == 51.0                               # receive times in the last second
    assert snap.sim_time == 2.0 and snap.lag_samples == 0
    assert snap.behind == pytest.approx(0.0)               # 2 s of simulation in 2 s
    assert snap.errors[0][2:] == (1e-4, 3e-3) and snap.errors[1][0] == plant.state_names[1]
    assert snap.plant == 'RUNNING' and snap.gains_revision == 2
    assert snap.diagnostics == (('WARN', 'identifier: identifier', '2 samples missed'),)


def test_snapshot_before_any_estimate_has_no_values():
    snap = snapshot('run', 0.5, 601)
    assert (snap.done, snap.sim_time, snap.elements, snap.lag_samples) == (0, None, (), None)
    lines = render_frame(snap)
    assert '0/601 estimates' in lines[1] and '(none yet)' in lines[-1]


def test_frame_shows_progress_rate_lag_elements_errors_and_diagnostics():
    snap = Snapshot(title='run spring (realtime mode, ROS domain 47)', elapsed=4.2, done=300,
                    total=600, rate=50.0, sim_time=6.0, lag_samples=1, behind=0.25,
                    plant='RUNNING', gains_revision=0,
                    elements=(('g21', -1.25, -1.3), ('h11', 0.5, None)),
                    errors=(('x1', 'm', 1e-4, 2e-3),),
                    diagnostics=(('OK', 'identifier: identifier', 'identifying'),))
    lines = render_frame(snap)
    assert lines[0] == 'run spring (realtime mode, ROS domain 47)   4.2 s'
    assert lines[1].startswith('progress [' + '#' * 15 + '.' * 15 + ']  50%  300/600')
    assert 't = 6.00 s' in lines[1]
    assert '50.0 estimates/s' in lines[2] and '1 samples behind' in lines[2]
    assert '+0.250 s' in lines[2]
    assert any(line.split() == ['g21', '-1.25', '-1.3'] for line in lines)
    assert any(line.split() == ['h11', '0.5', '-'] for line in lines)
    assert any(line.split() == ['x1', 'm', '1.0000e-04', '2.0000e-03'] for line in lines)
    assert lines[-1].split() == ['OK', 'identifier:', 'identifier', 'identifying']


def test_frame_fits_the_screen():
    many = tuple((f'g{i}{j}', float(i), None) for i in range(1, 6) for j in range(1, 6))
    snap = Snapshot(title='t' * 200, elapsed=0.0, done=1, total=2, elements=many)
    lines = render_frame(snap, width=40, height=15)
    assert len(lines) == 15 and max(map(len, lines)) == 40
    full = render_frame(snap, width=40, height=100)
    assert '  (+13 more)' in full                         # 12 rows of 25 shown


class _Terminal(io.StringIO):
    def isatty(self):
        return True


def test_view_redraws_in_place_on_a_terminal():
    snaps = iter([snapshot('a', 0.0, 10), snapshot('b', 1.0, 10), snapshot('c', 2.0, 10)])
    out = _Terminal()
    view = LiveView(lambda: next(snaps), out, period=0.0)
    view.update()
    first = out.getvalue()
    height = first.count('\n')
    assert first.startswith('\x1b[?25l\x1b[2Ka   0.0 s\n')  # cursor hidden, first frame
    view.update()
    second = out.getvalue()[len(first):]
    # back up to the frame's first line, every line cleared and rewritten, the rest cleared
    assert second.startswith(f'\x1b[{height}F\x1b[2Kb   1.0 s\n') and second.endswith('\x1b[J')
    view.close()                                           # the final frame, cursor back
    assert out.getvalue().endswith('\x1b[J\x1b[?25h') and 'c   2.0 s' in out.getvalue()


@pytest.mark.parametrize('live, stream', [(True, io.StringIO), (False, _Terminal)],
                         ids=['not-a-terminal', 'turned-off'])
def test_view_falls_back_to_plain_lines(live, stream):
    said = []
    out = stream()
    view = LiveView(lambda: snapshot('a', 0.0, 10, estimate_count=4), out, live=live,
                    plain_period=0.0, say=said.append)
    view.update()
    view.close()
    assert said == ['  4/10 estimates'] and out.getvalue() == ''
