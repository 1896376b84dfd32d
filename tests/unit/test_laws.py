"""The robust adaptive laws (core.laws) against the theory, on a scalar case where drift is fast.

The plant is at rest and only measurement noise is seen: x = nu, white, u = 0. The thesis law
then drifts, ``E[gdot] = -gamma E[(y - nu) nu] ~ gamma sigma^2 > 0``, without bound. Each
modification's own argument (docs of :mod:`ebf_identifier.core.laws`) gives a bound that the
run must respect; the bounds are computed from the run's own signals, not golden numbers.
"""

import numpy as np
import pytest

from ebf_identifier.studies import robustness as R
from ebf_identifier.core.clock import dt_ns
from ebf_identifier.core.config import IdentifierConfig
from ebf_identifier.core.identifier import Identifier
from ebf_identifier.core.laws import LawConfig
from ebf_identifier.core.schema import PARAMETERS
from ebf_identifier.core.schema import is_live
from ebf_identifier.core.simulate import run_joint
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.core.simulate import simulate_plant
from ebf_identifier.core.errors import ConfigError
from ebf_identifier.io.scenario_file import load_scenario

DT = 0.01
N = 2000            # 20 s
SIGMA = 0.1         # noise standard deviation
GAMMA = 50.0
G0 = -1.0


def noise_run(law=None, seed=0, n_samples=N):
    cfg = IdentifierConfig(C=[[-1.0]], P=[[1.0]], Gamma=[[GAMMA]], Lambda=[[0.0]],
                           G0=[[G0]], H0=[[0.0]], dt_ns=dt_ns(DT), law=law)
    rng = np.random.default_rng(seed)
    t = np.arange(n_samples, dtype=np.int64) * dt_ns(DT)
    X = SIGMA * rng.standard_normal((n_samples, 1))
    return Identifier(cfg).run(t, X, np.zeros((n_samples, 1)))


@pytest.fixture(scope='module')
def plain():
    return noise_run()


def drift(h):
    return np.abs(h.G[:, 0, 0] - G0)


def test_the_plain_law_drifts_with_noise(plain):
    d = drift(plain)
    # growing, not settling: the second half adds at least as much as the first
    assert d[-1] > 1.0
    assert d[-1] > 1.5 * d[N // 2]


def sup_update(h):
    """sup over the samples of |gamma (P e) x|, the thesis's update (P = 1)."""
    return GAMMA * np.max(np.abs(h.e[:, 0] * h.x[:, 0]))


@pytest.mark.parametrize('rate', [0.5, 2.0])
def test_sigma_modification_respects_its_bound(plain, rate):
    h = noise_run(LawConfig(leakage='sigma', leakage_rate=rate))
    # |theta - theta0| <= max(|theta(0) - theta0|, sup |g| / sigma); 10 % for the midpoint
    # stages of RK4, which see the first-order hold between samples
    bound = 1.1 * sup_update(h) / rate
    assert drift(h).max() <= bound
    assert bound < drift(plain)[-1] or rate < 1.0


def test_e1_modification_respects_its_bound(plain):
    nu0 = 5.0
    h = noise_run(LawConfig(leakage='e1', leakage_rate=nu0))
    # |theta - theta0| <= gamma |P_1| sup |phi| / nu0
    bound = 1.1 * GAMMA * 1.0 * np.abs(h.x).max() / nu0
    assert drift(h).max() <= bound < drift(plain)[-1]


def test_leakage_towards_zero_pulls_towards_zero():
    h = noise_run(LawConfig(leakage='sigma', leakage_rate=5.0, leakage_target='zero'))
    assert abs(h.G[-1, 0, 0]) < abs(G0)


def test_dead_zone_above_the_error_stops_adaptation(plain):
    d0 = 2.0 * float(plain.lyapunov.max())
    h = noise_run(LawConfig(dead_zone=d0))
    assert np.all(h.G[:, 0, 0] == G0)
    assert np.all(h.lyapunov < d0)


def test_dead_zone_from_the_noise_level_holds_drift(plain):
    # d0 = factor * P sigma^2; adaptation only where e^T P e is well above the noise's part
    h = noise_run(LawConfig(dead_zone_noise=(SIGMA,), dead_zone_factor=9.0))
    moved = np.flatnonzero(np.diff(h.G[:, 0, 0]) != 0.0)
    assert moved.size < N // 5
    assert drift(h)[-1] < 0.2 * drift(plain)[-1]


def test_projection_never_leaves_its_box(plain):
    lo, hi = -1.5, 0.0
    h = noise_run(LawConfig(projection_names=('g11',), projection_min=(lo,),
                            projection_max=(hi,)))
    g = h.G[:, 0, 0]
    assert np.all((g >= lo) & (g <= hi))
    assert g.max() == hi            # the drift presses on the bound: the box is tested
    assert drift(plain).max() > hi - G0


def test_normalisation_bounds_the_rate():
    h = noise_run(LawConfig(normalise=True))
    t = h.t - h.t[0]
    # |thetadot| <= gamma |P e| / 2, so |theta(t) - theta(0)| <= t gamma sup |P e| / 2
    bound = 1.1 * t * GAMMA * np.abs(h.e[:, 0]).max() / 2.0
    assert np.all(drift(h) <= bound + 1e-12)


def test_no_modification_is_the_thesis_law(plain):
    h = noise_run(LawConfig(leakage='none'))
    for name in ('G', 'H', 'y', 'e', 'lyapunov'):
        assert np.array_equal(getattr(h, name), getattr(plain, name))


def test_scenario_without_law_section_and_with_none_give_identical_arrays():
    sc = load_scenario('config/spring_stiffness_input_step.yaml')
    explicit = sc.with_parameters(**{'identifier.law.leakage.kind': 'none',
                                     'identifier.law.projection.names': []})
    N_ = 300
    t = np.arange(N_, dtype=np.int64) * dt_ns(sc.dt)
    rng = np.random.default_rng(3)
    X, U = rng.standard_normal((N_, 2)), rng.standard_normal((N_, 1))
    a = sc.make_identifier().run(t, X, U)
    b = explicit.make_identifier().run(t, X, U)
    for name in ('G', 'H', 'y', 'e', 'x_linear', 'lyapunov'):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert sc.identifier.robust_law is None and explicit.identifier.robust_law is None


@pytest.mark.parametrize('changes, parameter', [
    ({'identifier.law.leakage.kind': 'sigmaa'}, 'identifier.law.leakage.kind'),
    ({'identifier.law.leakage.kind': 'sigma'}, 'identifier.law.leakage.rate'),
    ({'identifier.law.leakage.kind': 'sigma', 'identifier.law.leakage.rate': 1.0,
      'identifier.law.leakage.elements': ['g11']}, 'identifier.law.leakage.elements'),
    ({'identifier.law.projection.names': ['g21'], 'identifier.law.projection.min': [0.0],
      'identifier.law.projection.max': [1.0]}, 'identifier.law.projection.names'),
    ({'identifier.law.projection.names': ['g21']}, 'identifier.law.projection.min'),
    ({'identifier.law.dead_zone.noise': [0.1, 0.1, 0.1]}, 'identifier.law.dead_zone.noise'),
    ({'identifier.monitor.window': -1.0}, 'identifier.monitor.window'),
], ids=['kind', 'rate', 'not_varying', 'box_without_initial', 'box_lengths', 'noise_length',
        'window'])
def test_bad_law_settings_are_one_line_errors_naming_the_parameter(changes, parameter):
    sc = load_scenario('config/spring_stiffness_input_step.yaml')
    with pytest.raises(ConfigError, match=parameter.replace('.', r'\.')) as info:
        sc.with_parameters(**changes)
    assert '\n' not in str(info.value)


def test_law_parameters_are_live_and_a_live_change_reaches_the_core():
    names = [p.name for p in PARAMETERS if p.name.startswith('identifier.law.')]
    assert names and all(is_live(n) for n in names)
    sc = load_scenario('config/spring_stiffness_input_step.yaml')
    ident = sc.make_identifier()
    t = dt_ns(sc.dt)
    ident.update(0, [0.1, 0.0], [0.4])
    changed = sc.with_parameters(**{'identifier.law.leakage.kind': 'sigma',
                                    'identifier.law.leakage.rate': 1.0})
    ident.set_config(changed.identifier)
    est = ident.update(t, [0.1, 0.0], [0.4])
    assert est.gains_revision == 1 and ident.config.robust_law is not None


# ---------------------------------------------------------------- projection on the EBF/STOL
# Hamming's multistep method on the sinusoid (the thesis's integrator): a clip after a step
# must restart its history (its past derivatives belong to the unclipped path), and the joint
# integration must honour the box too. 20 s of the sinusoid: the box binds within seconds.
# (The scenario file identifies with HPCG since issue 27; these tests are about Hamming's
# history, so they name it.)
EBF_ELEMENTS = (('g11', 0, 0), ('g22', 1, 1), ('g32', 2, 1))


def ebf(duration=20.0, **changes):
    return load_scenario('ebf_sinusoid').with_parameters(**{
        'simulation.duration': duration, 'identifier.monitor.enabled': False,
        'identifier.integrator': 'hamming', **changes})


def inside(h, lo, hi):
    return all(np.all((h.G[:, r, c] >= lo[j]) & (h.G[:, r, c] <= hi[j]))
               for j, (_, r, c) in enumerate(EBF_ELEMENTS))


def rms(h):
    return float(np.sqrt((h.e ** 2).sum(axis=1).mean()))


@pytest.fixture(scope='module')
def ebf_plain():
    sc = ebf()
    samples = simulate_plant(sc)
    return sc, samples, run_sampled(sc, samples)


@pytest.mark.parametrize('integration', ['sampled', 'joint'])
def test_projection_keeps_the_box_and_the_error_on_the_ebf_sinusoid(ebf_plain, integration):
    sc, samples, plain = ebf_plain
    # a box that binds: each element's range under the thesis law, a quarter cut off each end
    # (G0 kept inside, as the law requires)
    lo, hi = [], []
    for _, r, c in EBF_ELEMENTS:
        g = plain.G[:, r, c]
        a, b = float(g.min()), float(g.max())
        lo.append(min(float(g[0]), a + 0.25 * (b - a)))
        hi.append(max(float(g[0]), b - 0.25 * (b - a)))
    boxed = sc.with_parameters(**{
        'identifier.law.projection.names': [n for n, _, _ in EBF_ELEMENTS],
        'identifier.law.projection.min': lo, 'identifier.law.projection.max': hi})
    if integration == 'sampled':
        h = run_sampled(boxed, samples)
    else:
        plain, h = run_joint(sc), run_joint(boxed)
    assert not inside(plain, lo, hi) and inside(h, lo, hi)
    # the box excludes part of each coefficient's path, so the fit is worse, but by a
    # bounded factor (a clip that leaves the multistep history alone: 1e8 times)
    assert rms(h) <= 3.0 * rms(plain)


def test_projection_under_hamming_keeps_the_noisy_ebf_error_at_the_noise_level():
    x_sigma = 0.1 * np.array(
        load_scenario('noisy/ebf_sinusoid_noisy').parameters['sensors.x_sigma'])
    sc = ebf(**{'sensors.x_sigma': list(x_sigma), 'sensors.seed': 1})
    samples = simulate_plant(sc)
    box = R.law_settings('projection', sc, x_sigma, 1.0)
    ident = sc.with_parameters(**box).make_identifier()
    h = ident.run(samples['t_ns'], samples['x'], samples['u'])
    plain = run_sampled(sc, samples)
    lo, hi = box['identifier.law.projection.min'], box['identifier.law.projection.max']
    assert inside(h, lo, hi)
    assert ident.integrator_restarts > 0          # the box was reached and the clip acted
    # e = y - x_measured cannot be below the noise; a bounded identifier keeps it about there
    # (and never above the thesis law's, which Hamming's method lets burst on these samples)
    assert rms(h) <= 2.0 * float(np.linalg.norm(x_sigma)) and rms(h) <= rms(plain)
