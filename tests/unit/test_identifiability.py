"""The identifiability monitor (core.identifiability) on the thesis's cases and on streams
built to have (or lack) excitation. The verdicts are checked against the data itself: the
window's RMS and correlations recomputed directly with numpy, not golden numbers."""

import numpy as np
import pytest

from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.identifiability import CONFOUNDED
from ebf_identifier.core.identifiability import Monitor
from ebf_identifier.core.identifiability import MonitorConfig
from ebf_identifier.core.identifiability import SUPPORTED
from ebf_identifier.core.identifiability import UNEXCITED
from ebf_identifier.core.identifiability import monitor_reports
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.io.scenario_file import load_scenario


def reports_of(name, **changes):
    sc = load_scenario(f'config/{name}.yaml').with_parameters(**changes)
    s = simulate_plant(sc)
    cfg, ident = sc.identifier.monitor, sc.identifier
    return sc, s, monitor_reports(cfg, ident.varying(), s['t_ns'], s['x'], s['u'],
                                  gains=(ident.gamma_base, ident.lambda_base))


def test_the_damping_step_is_flagged_once_x2_has_died_out():
    """After the step x2 decays (e^(-0.3 t)): g22 loses its excitation. The relative floor
    flags it no later than 5 s after the window's rms x2 falls below 1e-3 of its value in
    the first full window, and not while x2 still carries 1e-2 of it (the absolute floor
    of 1e-6 flagged it 15 s late)."""
    sc, s, reports = reports_of('spring_stiffness_damping_step')
    win = sc.identifier.monitor.window
    t = np.array([r.t_ns for r in reports]) * 1e-9
    rms_x2 = np.array([np.sqrt(np.mean(window(s, r, win)[:, 1] ** 2)) for r in reports])
    start = rms_x2[np.argmax(t >= win)]
    full = t >= win
    t_1e3 = t[np.argmax(full & (rms_x2 < 1e-3 * start))]
    t_1e2 = t[np.argmax(full & (rms_x2 < 1e-2 * start))]
    g22 = list(reports[0].elements).index('g22')
    flagged = np.array([r.status[g22] == UNEXCITED for r in reports]) & (t >= win)
    t_flag = t[np.argmax(flagged)]
    assert flagged.any() and flagged[np.argmax(flagged):].all()    # and it stays flagged
    assert t_1e2 <= t_flag <= t_1e3 + 5.0, (t_1e2, t_flag, t_1e3)
    assert 'against its row' in reports[int(np.argmax(flagged))].reasons[g22]
    # g21 keeps its excitation (x1 at 0.38) and is never flagged after the first window
    g21 = list(reports[0].elements).index('g21')
    assert not any(r.status[g21] == UNEXCITED for r, tt in zip(reports, t) if tt >= win)


def test_the_relative_floor_weighs_regressors_by_their_gains():
    """Row 1 of the EBF/STOL transition: gamma (rad) is 1e-3 of V (ft/s) and g12 adapts
    with gamma_12 = 1e4 against gamma_11 = 0.1: compared raw it would be unexcited, weighed
    by the gains it is not."""
    sc, s, reports = reports_of('ebf_transition_row1_six')
    ident = sc.identifier
    g12 = list(reports[0].elements).index('g12')
    assert not any(r.status[g12] == UNEXCITED for r in reports[20:])
    raw = monitor_reports(ident.monitor, ident.varying(), s['t_ns'], s['x'], s['u'])
    assert any(r.status[g12] == UNEXCITED for r in raw[20:])


def window(s, report, window_s):
    """The samples of a report's window, recomputed from the stamps."""
    t = s['t_ns']
    keep = (t > report.t_ns - round(window_s * 1e9)) & (t <= report.t_ns)
    return np.hstack((s['x'][keep], s['u'][keep]))


def test_stiffness_and_input_case_flags_g21_and_h21_confounded():
    sc, s, reports = reports_of('spring_stiffness_input_step', **{'simulation.duration': 20.0})
    last = reports[-1]
    assert list(last.status) == [CONFOUNDED, CONFOUNDED]
    assert 'g21 and h21 confounded: x1 and u1 collinear' in last.verdict
    phi = window(s, last, sc.identifier.monitor.window)
    corr = abs(phi[:, 0] @ phi[:, 2]) / np.sqrt((phi[:, 0] @ phi[:, 0]) * (phi[:, 2] @ phi[:, 2]))
    assert corr >= sc.identifier.monitor.max_corr
    assert f'(|corr| {corr:.4f})' in last.verdict
    # during the transient x1 and u1 are not proportional: both supported
    assert any(list(r.status) == [SUPPORTED, SUPPORTED] for r in reports[5:])


def test_stiffness_only_case_is_not_flagged():
    sc, s, reports = reports_of('spring_stiffness_step', **{'simulation.duration': 15.0})
    after_start = [r for r in reports if r.t_ns >= 0.5e9]
    assert after_start and all(list(r.status) == [SUPPORTED] for r in after_start)
    assert all(r.verdict == 'every varying element supported' for r in after_start)


def test_an_input_held_at_its_reference_is_unexcited():
    # delta_e is held in the sinusoid: h12 (row 1, regressor u2) has no excitation
    _, _, reports = reports_of('ebf_sinusoid', **{'simulation.duration': 5.0,
                                                  'identifier.vary': ['g11', 'h12']})
    last = reports[-1]
    assert dict(zip(last.elements, last.status)) == {'g11': SUPPORTED, 'h12': UNEXCITED}
    assert 'h12 unexcited: u2 constant' in last.verdict


def test_ebf_sinusoid_reports_which_of_g11_g22_g32_the_data_supports():
    sc, s, reports = reports_of('ebf_sinusoid', **{'simulation.duration': 10.0})
    last = reports[-1]
    assert last.elements == ('g11', 'g22', 'g32')
    phi = window(s, last, sc.identifier.monitor.window)
    rms = np.sqrt((phi ** 2).mean(axis=0))
    np.testing.assert_allclose(last.regressor_rms, rms, rtol=1e-9)
    # one varying element per row: its excitation is its regressor's RMS (x1; x2 for both)
    np.testing.assert_allclose(last.excitation, rms[[0, 1, 1]], rtol=1e-9)
    supported = set(last.supported())
    floor = 1e-6
    assert supported == {el for el, r in zip(last.elements, rms[[0, 1, 1]]) if r > floor}
    assert supported == {'g11', 'g22', 'g32'}
    # at t = 0 nothing has moved yet: nothing is supported, and the verdict says why
    assert reports[0].supported() == [] and 'g11 unexcited: x1 constant' in reports[0].verdict


def stream(N, dt, x, u):
    t = np.arange(N, dtype=np.int64) * dt_ns(dt)
    return t, np.asarray(x, float).reshape(N, -1), np.asarray(u, float).reshape(N, -1)


def test_constant_nonzero_regressors_of_one_row_are_confounded_and_sums_stay_exact():
    N, dt = 3000, 0.01
    rng = np.random.default_rng(0)
    t, X, U = stream(N, dt, np.column_stack((np.full(N, 0.3), rng.standard_normal(N))),
                     np.full(N, 2.0))
    cfg = MonitorConfig(window=2.0)
    reports = monitor_reports(cfg, ['g11', 'h11', 'g22'], t, X, U)
    last = reports[-1]
    assert list(last.status) == [CONFOUNDED, CONFOUNDED, SUPPORTED]
    # the recursive window sums equal a direct recomputation
    keep = (t > last.t_ns - dt_ns(2.0)) & (t <= last.t_ns)
    phi = np.hstack((X[keep], U[keep]))
    np.testing.assert_allclose(last.regressor_rms, np.sqrt((phi ** 2).mean(axis=0)), rtol=1e-9)
    assert last.window_samples == keep.sum()


def test_reports_come_at_the_rate_of_sample_time():
    N, dt = 1001, 0.01
    t, X, U = stream(N, dt, np.ones(N), np.ones(N))
    reports = monitor_reports(MonitorConfig(rate=4.0), ['g11'], t, X, U)
    assert [r.t_ns for r in reports] == [int(k * 0.25e9) for k in range(41)]


def test_freezing_stops_the_adaptation_of_an_unexcited_element_and_the_estimate_says_so():
    N, dt = 400, 0.01
    rng = np.random.default_rng(1)
    x = np.sin(np.arange(N) * dt * 3.0)
    u = 1e-4 * rng.standard_normal(N)          # below the floor: unexcited
    t, X, U = stream(N, dt, x, u)

    def run(freeze):
        mon = MonitorConfig(floor=(1e-3,), freeze_unexcited=freeze, rate=10.0)
        cfg = IdentifierConfig(C=[[-5.0]], P=[[1.0]], Gamma=[[20.0]], Lambda=[[20.0]],
                               G0=[[0.0]], H0=[[0.0]], dt_ns=dt_ns(dt), monitor=mon)
        ident = Identifier(cfg)
        return ident.run(t, X, U), ident.identifiability

    free, report = run(False)
    frozen, report_f = run(True)
    assert dict(zip(report.elements, report.status)) == {'g11': SUPPORTED, 'h11': UNEXCITED}
    assert not report.frozen.any() and list(report_f.frozen) == [False, True]
    assert np.all(frozen.H[1:, 0, 0] == frozen.H[1, 0, 0]) and np.ptp(free.H[:, 0, 0]) > 0
    assert np.all(frozen.frozen_h[1:] == 1.0) and np.all(free.frozen_h == 0.0)
    # g11 too, for the first report only: at t = 0, x = sin 0 has no excitation yet
    assert np.all(frozen.frozen_g[:10] == 1.0) and np.all(frozen.frozen_g[10:] == 0.0)


def test_monitor_off_or_on_does_not_change_the_estimates():
    sc = load_scenario('config/spring_stiffness_input_step.yaml')
    off = sc.with_parameters(**{'identifier.monitor.enabled': False})
    N = 400
    rng = np.random.default_rng(2)
    t = np.arange(N, dtype=np.int64) * dt_ns(sc.dt)
    X, U = rng.standard_normal((N, 2)), rng.standard_normal((N, 1))
    a = sc.make_identifier().run(t, X, U)
    b = off.make_identifier().run(t, X, U)
    assert off.make_identifier().monitor is None
    for name in ('G', 'H', 'y', 'e', 'lyapunov'):
        assert np.array_equal(getattr(a, name), getattr(b, name))


@pytest.mark.parametrize('kw, match', [
    (dict(window=0.0), 'monitor.window'), (dict(rate=-1.0), 'monitor.rate'),
    (dict(max_corr=1.5), 'monitor.max_corr'), (dict(floor=(-1.0,)), 'monitor.floor'),
], ids=['window', 'rate', 'corr', 'floor'])
def test_bad_monitor_settings_name_the_field(kw, match):
    with pytest.raises(ValueError, match=match):
        MonitorConfig(**kw)


def test_relative_floor_is_checked():
    with pytest.raises(Exception, match=r'monitor.relative_floor.*\[0, 1\), got 1.5'):
        MonitorConfig(relative_floor=1.5)


def test_monitor_floor_length_is_checked():
    with pytest.raises(ValueError, match='monitor.floor'):
        Monitor(MonitorConfig(floor=(1.0, 2.0)), 2, 1, ['g21'])


def test_a_due_report_is_made_when_looked_at_and_is_the_report_of_its_own_sample():
    """The identifier defers a due report (no freezing) until it is looked at, or the next
    sample: a node publishes the estimate first. Looking at every sample, at some, or never
    gives the same reports, each of the window at its own sample (monitor_reports)."""
    sc = load_scenario('config/spring_stiffness_input_step.yaml').with_parameters(
        **{'simulation.duration': 3.0})
    s = simulate_plant(sc)
    mon = sc.identifier.monitor
    expected = {r.index: r for r in monitor_reports(mon, sc.identifier.varying(), s['t_ns'],
                                                    s['x'], s['u'])}
    assert len(expected) > 3 and not mon.freeze_unexcited
    for look_every in (1, 7, None):
        ident = sc.make_identifier()
        made = []
        report = ident.monitor.report
        ident.monitor.report = lambda index, t_ns: made.append(index) or report(index, t_ns)
        seen = {}
        for k in range(len(s['index'])):
            before = len(made)
            ident.update(int(s['t_ns'][k]), s['x'][k], s['u'][k], index=k)
            if k in expected:
                assert len(made) == before      # not made inside update
            if look_every and k % look_every == 0 and ident.identifiability is not None:
                seen[ident.identifiability.index] = ident.identifiability
        final = ident.identifiability
        seen[final.index] = final
        assert made == sorted(expected)         # every due report made once, in order
        for index, r in seen.items():
            want = expected[index]
            assert r.t_ns == want.t_ns and np.array_equal(r.status, want.status)
            assert np.array_equal(r.excitation, want.excitation)
