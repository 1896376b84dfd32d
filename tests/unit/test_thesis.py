"""The thesis's findings, as tests on the shipped scenarios (sampled core, as the nodes run it).

Tolerances are what the implementation reaches, with margin, and each says what a wrong
implementation would do instead. Where the thesis reports a number, it is cited.
"""

import subprocess
import sys

import numpy as np
import pytest

from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.metrics import reference_coefficients
from ebf_identifier.io.scenario_file import list_scenarios
from ebf_identifier.io.scenario_file import load_scenario
from ebf_identifier.io.scenario_file import scenario_yaml
from ebf_identifier.core.simulate import run_joint
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.core.simulate import simulate_plant

SPRING = [n for n in list_scenarios() if n.startswith('spring_')]
TRANSITIONS = [n for n in list_scenarios() if n.startswith('ebf_transition')]
_CACHE: dict = {}


def run(name):
    """Samples and sampled identification of a shipped scenario (cached per session)."""
    if name not in _CACHE:
        scenario = load_scenario(name)
        samples = simulate_plant(scenario)
        _CACHE[name] = scenario, samples, run_sampled(scenario, samples)
    return _CACHE[name]


def series(hist, name):
    which, r, c = name[0], int(name[1]) - 1, int(name[2]) - 1
    return (hist.G if which == 'g' else hist.H)[:, r, c]


def test_every_thesis_experiment_has_a_scenario():
    assert len(SPRING) == 10 and len(TRANSITIONS) == 5 and 'ebf_sinusoid' in list_scenarios()


# ------------------------------------------------------------------------ spring
@pytest.mark.parametrize('name', SPRING)
def test_spring_state_error_below_0_15(name):
    """Sec. III.D, Fig. 4: 'the error in identification of the states is less than .15'."""
    _, _, hist = run(name)
    assert np.all(np.isfinite(hist.e))
    assert np.abs(hist.e).max() < 0.15
    # and the identifier beats the linear model of eq. 39 on every state
    assert np.sqrt(np.mean(hist.e ** 2)) < np.sqrt(np.mean(hist.e_linear ** 2))


@pytest.mark.parametrize('name', ['spring_stiffness_step', 'spring_stiffness_ramp',
                                  'spring_stiffness_damping_step',
                                  'spring_stiffness_damping_ramp'])
def test_g21_follows_the_stiffness(name):
    """Fig. 6, 8, 9, 11: g21 follows -(1 + x1^2) once the transient has passed (t > 5 s).

    Reached: 0.0005 (step) to 0.005 (ramp, damping) at most; asserted 0.01. An identifier
    that did not adapt g21 would stay at -1, 0.13 away from the final -1.126.
    """
    scenario, samples, hist = run(name)
    ref = reference_coefficients(scenario.make_plant(), samples['x_abs'], samples['u_abs'],
                                 ['g21'])[:, 0]
    after = hist.t > 5.0
    assert np.abs(series(hist, 'g21')[after] - ref[after]).max() < 0.01
    assert ref[-1] < -1.12


@pytest.mark.parametrize('name', ['spring_stiffness_G0_zero_step',
                                  'spring_stiffness_damping_G0_zero_step'])
def test_g21_from_zero(name):
    """Fig. 7, 13: from g21 = 0 the difference is small after about 3 s (the thesis).

    Reached: below 0.1 after 5 s and 1e-3 at the end (g22, unexcited once x2 settles, is not
    identified: eq. 45). The x2 percent error peaks early and is small after 3 s (Fig. 5:
    'about 3 %' then '< .1 %'; measured 1.7 % after 1 s, 0.1 % at 3 s).
    """
    scenario, samples, hist = run(name)
    ref = reference_coefficients(scenario.make_plant(), samples['x_abs'], samples['u_abs'],
                                 ['g21'])[:, 0]
    g21 = series(hist, 'g21')
    assert g21[0] == 0.0
    assert np.abs(g21[hist.t > 5.0] - ref[hist.t > 5.0]).max() < 0.1
    assert abs(g21[-1] - ref[-1]) < 1e-3
    pe = np.abs(hist.percent_error[:, 1])
    assert np.nanmax(pe[hist.t > 3.0]) < 0.5


@pytest.mark.parametrize('name', ['spring_stiffness_damping_step',
                                  'spring_stiffness_damping_ramp'])
def test_stiffness_and_damping_identified(name):
    """Fig. 9-12: both nonlinearities identified; g22 follows -5 (1 + 0.2 x1^2).

    g22 is only excited while x2 moves; after 5 s it stays within 0.12 of its exact value
    (a fixed g22 = -5 would be 0.126 off at the end, and the test asks more: 0.12 max and
    0.11 at the end).
    """
    scenario, samples, hist = run(name)
    ref = reference_coefficients(scenario.make_plant(), samples['x_abs'], samples['u_abs'],
                                 ['g22'])[:, 0]
    g22 = series(hist, 'g22')
    after = hist.t > 5.0
    assert np.abs(g22[after] - ref[after]).max() < 0.12
    assert abs(g22[-1] - ref[-1]) < 0.11
    assert g22[-1] < -5.0                       # it moved towards -5.126, from -5


@pytest.mark.parametrize('name', ['spring_stiffness_input_step', 'spring_stiffness_input_ramp'])
def test_stiffness_and_input_not_unique(name):
    """Fig. 15-18, eq. 44: g21 and h21 settle on a wrong pair that still satisfies eq. 44.

    At the end x2 = 0, so the exact coefficients are a21 = -(1 + x1^2), b21 = 1; the
    identifier ends about 0.08 away from a21 and 0.07 from b21, yet
    (g21 - a21) x1 + (h21 - b21) u vanishes to 1e-6 of its terms.
    """
    scenario, samples, hist = run(name)
    x1, u = samples['x'][-1, 0], samples['u'][-1, 0]
    ref = scenario.make_plant().exact_coefficients(samples['x_abs'][-1], samples['u_abs'][-1])
    dg = series(hist, 'g21')[-1] - ref['g21']
    dh = series(hist, 'h21')[-1] - ref['h21']
    assert abs(dg) > 0.05 and abs(dh) > 0.05          # not identified
    residual = dg * x1 + dh * u                        # eq. 44
    assert abs(residual) < 1e-6 * (abs(dg * x1) + abs(dh * u))


def test_same_equilibrium_values_for_step_and_ramp():
    """Sec. III.D: 'the equilibrium value of g21 for the step input was the same as for the
    ramp input', likewise h21 (Fig. 15b, 17b, 16b, 18b). Measured: equal to 7e-4."""
    _, _, step = run('spring_stiffness_input_step')
    _, _, ramp = run('spring_stiffness_input_ramp')
    for name in ('g21', 'h21'):
        assert abs(series(step, name)[-1] - series(ramp, name)[-1]) < 2e-3


# ------------------------------------------------------------------------ EBF/STOL
def rms(a):
    return np.sqrt(np.mean(np.square(a), axis=0))


def test_ebf_sinusoid_errors():
    """Sec. IV.B, Fig. 23-26.

    - velocity: linear model about 3 %, identifier about 0.01 % (a factor 1e-2): measured
      RMS ratio 1240, asserted >= 30;
    - flight-path angle: identifier error one tenth of the linear one: measured 196, >= 10;
    - attitude angle: 'no error in the identification' (its row is exact): < 1e-6 rad, while
      the linear model's is 1.7e-3 rad;
    - pitch rate: 'not a significant reduction': measured ratio 1.3, asserted < 3.
    """
    _, _, hist = run('ebf_sinusoid')
    ratio = rms(hist.e_linear) / rms(hist.e)
    assert ratio[0] >= 30.0 and ratio[1] >= 10.0
    assert np.abs(hist.e[:, 3]).max() < 1e-6 < 1e-3 < np.abs(hist.e_linear[:, 3]).max()
    assert 0.3 < ratio[2] < 3.0
    # velocity percent error of the linear model is of the order of the thesis's 3 %
    median = np.nanmedian(np.abs(hist.percent_error_linear[100:, 0]))
    assert 1.0 < median < 10.0
    assert np.nanmedian(np.abs(hist.percent_error[100:, 0])) < 0.01


@pytest.mark.parametrize('name', TRANSITIONS)
def test_transitions_run_and_report(name):
    """Sec. IV.C: each of the five transition experiments runs; errors finite and reported."""
    scenario, samples, hist = run(name)
    assert np.all(np.isfinite(hist.e)) and np.all(np.isfinite(hist.G))
    drop = samples['x_abs'][0, 0] - samples['x_abs'][:, 0].min()
    assert drop > 50.0                                      # V falls by more than 50 ft/s
    assert abs(samples['x_abs'][-1, 0] - 120.0) < 3.0       # towards the 120 ft/s trim
    assert rms(hist.e)[0] < rms(hist.e_linear)[0]


@pytest.mark.parametrize('name', [n for n in TRANSITIONS if 'row1' in n])
def test_first_row_experiments_keep_the_velocity_error_small(name):
    """Fig. 30: 'per cent error in velocity on the order of 1e-2 or less' while V changes by
    more than 60 ft/s. Measured max |e_V| about 1e-5 ft/s (V perturbation up to 62 ft/s)."""
    _, samples, hist = run(name)
    assert np.abs(hist.e[:, 0]).max() < 1e-3
    assert np.nanmedian(np.abs(hist.percent_error[hist.t > 5.0, 0])) < 1e-2


# ------------------------------------------------------------------------ integration
@pytest.mark.parametrize('name', ['spring_stiffness_damping_step', 'ebf_sinusoid'])
def test_sampled_close_to_joint(name):
    """Sampled identification (what the node runs) against the thesis's joint integration.

    With the same integrator for plant and identifier (the spring: RK4) the plant samples are
    identical; the identifier differs only through the first-order hold of RK4's midpoint
    stages. The EBF/STOL sinusoid identifies with HPCG (issue 27) while the sampled plant
    steps with fixed-step Hamming: the joint run integrates the plant with HPCG too, so the
    samples differ by the plant integrator's error (measured 4e-9 in V of up to 7.9 ft/s),
    and the identifier also by HPCG's hold between samples (|dG| 1e-5, |de| 5e-6).
    """
    scenario, _, hist = run(name)
    joint = run_joint(scenario)
    if scenario.identifier.integrator == scenario.plant_integrator:
        assert np.array_equal(joint.x, hist.x)
    else:
        assert np.abs(joint.x - hist.x).max() < 1e-7 * np.abs(joint.x).max()
    assert np.abs(joint.G - hist.G).max() < (1e-3 if name.startswith('spring') else 1e-4)
    assert np.abs(joint.e - hist.e).max() < 1e-4


def test_invalid_scenario_field_named(tmp_path):
    text = (scenario_yaml(load_scenario('spring_stiffness_step'))
            .replace('P: [100.0, 0.0, 0.0, 100.0]', 'P: [100.0, 0.0, 0.0, -100.0]'))
    path = tmp_path / 'bad.yaml'
    path.write_text(text)
    with pytest.raises(ConfigError, match=r'bad.yaml: identifier.P: expected positive definite'):
        load_scenario(path)


def test_core_imports_without_rclpy():
    code = ('import sys; import ebf_identifier.core.simulate, ebf_identifier.core.scenario, '
            'ebf_identifier.core.metrics, ebf_identifier.io.results; '
            'import ebf_identifier.core.plants, ebf_identifier.core.linearize; '
            'bad = [m for m in sys.modules if m.startswith(("rclpy", "rcl_", "ebf_identifier_msgs"))];'
            'print(bad); sys.exit(1 if bad else 0)')
    out = subprocess.run([sys.executable, '-c', code], capture_output=True, text=True,
                         timeout=60)
    assert out.returncode == 0, out.stdout + out.stderr
