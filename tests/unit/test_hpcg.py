"""HPCG (Hamming with step-size control): the linear test equation, a stiff case, no control.

The stability interval and the order are measured here, not assumed: a wrong predictor,
corrector or interpolation moves them.
"""

import math

import numpy as np
import pytest

from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.integrators import Hamming
from ebf_identifier.core.hpcg import HPCG
from ebf_identifier.core.integration import make_integrator
from ebf_identifier.core.hpcg import ralston_step
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.io.scenario_file import load_scenario


def _run(integ, fun, y0, h, steps, t0=0.0):
    y, t = np.array(y0, dtype=float), t0
    for k in range(steps):
        y = integ.step(fun, t, y, h)
        t = t0 + (k + 1) * h
    return y


def _grows(z: float, steps: int = 4000) -> bool:
    """Fixed-step Hamming on y' = lambda y with h lambda = z: does |y| grow?"""
    with np.errstate(over='ignore', invalid='ignore'):
        y = _run(Hamming(), lambda t, y: z * y, [1.0], 1.0, steps)
    return not abs(y[0]) < 1.0


def test_fixed_hamming_real_stability_interval_is_measured_at_minus_0_87():
    lo, hi = -2.0, -0.1          # unstable at lo, stable at hi
    assert _grows(lo) and not _grows(hi)
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if _grows(mid) else (lo, mid)
    # Hamming's real stability interval is h lambda in (-0.868, 0) (issue 16's measurement)
    assert -0.88 < hi < -0.85


def test_hpcg_stays_stable_where_fixed_hamming_diverges():
    """y' = -300 (y - cos t) - sin t (solution cos t) at h = 0.01: h lambda = -3."""
    def fun(t, y):
        return -300.0 * (y - np.cos(t)) - np.sin(t)

    with np.errstate(over='ignore', invalid='ignore'):
        fixed = _run(Hamming(), fun, [1.0], 0.01, 300)
    assert not abs(fixed[0]) < 1e3                     # diverged
    hp = HPCG(tolerance=1e-7)
    y = _run(hp, fun, [1.0], 0.01, 300)
    assert abs(y[0] - math.cos(3.0)) < 1e-5
    assert hp.halvings > 0 and hp.doublings > 0
    # never above the output step
    assert hp.sub_step <= 0.01


def test_hpcg_order_on_the_linear_test_equation():
    """Global error at t = 2 of y' = -y with the control off: order 4 (or better)."""
    errs = []
    for h in (0.1, 0.05, 0.025):
        hp = HPCG(tolerance=1e300)
        y = _run(hp, lambda t, y: -y, [1.0], h, int(round(2 / h)))
        errs.append(abs(y[0] - math.exp(-2.0)))
        assert hp.halvings == 0
    orders = [math.log2(a / b) for a, b in zip(errs, errs[1:])]
    assert min(orders) > 3.8, orders


def test_controlled_hpcg_meets_its_tolerance_with_coarse_output_steps():
    """With output steps of 0.5 s, the control picks sub-steps to keep the error small."""
    def fun(t, y):
        return -y + np.sin(5.0 * t)

    def exact(t):
        return (1 + 5 / 26) * math.exp(-t) + (math.sin(5 * t) - 5 * math.cos(5 * t)) / 26
    coarse, fine = HPCG(tolerance=1e-3), HPCG(tolerance=1e-9)
    e_coarse = abs(_run(coarse, fun, [1.0], 0.5, 8)[0] - exact(4.0))
    e_fine = abs(_run(fine, fun, [1.0], 0.5, 8)[0] - exact(4.0))
    assert e_fine < 1e-6 and e_fine < e_coarse
    assert fine.halvings > coarse.halvings


def test_without_control_hpcg_is_todays_hamming_bit_for_bit():
    """Control never triggered, RK4 starter: identical to Hamming on a nonlinear problem."""
    def fun(t, y):
        return np.array([y[1], -np.sin(y[0]) + 0.3 * np.cos(t)])

    ham, hp = Hamming(), HPCG(tolerance=math.inf, starter='rk4')
    y_h = y_p = np.array([0.5, 0.0])
    for k in range(200):
        t = k * 0.05
        y_h = ham.step(fun, t, y_h, 0.05)
        y_p = hp.step(fun, t, y_p, 0.05)
        assert np.array_equal(y_h, y_p), k
    assert hp.halvings == hp.doublings == 0


def test_ralston_starter_is_fourth_order():
    def fun(t, y):
        return np.array([y[1], -np.sin(y[0])])
    ref = _run(HPCG(tolerance=1e-13), fun, [1.0, 0.0], 0.01, 100)
    errs = []
    for h in (0.1, 0.05):
        y = np.array([1.0, 0.0])
        for k in range(int(round(1 / h))):
            y = ralston_step(fun, k * h, y, h)
        errs.append(np.abs(y - ref).max())
    assert math.log2(errs[0] / errs[1]) > 3.7


def test_bad_tolerance_is_one_line_naming_it():
    with pytest.raises(ValueError, match='tolerance: expected a number > 0, got -1'):
        HPCG(tolerance=-1)
    sc = load_scenario('spring_stiffness_step')
    with pytest.raises(ConfigError, match=r'identifier.integrator_tolerance.*got 0.0'):
        sc.with_parameters(**{'identifier.integrator': 'hpcg',
                              'identifier.integrator_tolerance': 0.0}).make_identifier()


def test_sampled_identifier_counts_halvings_and_matches_rk4():
    """A tight tolerance halves (counted in the estimates); the results agree with RK4."""
    base = load_scenario('spring_stiffness_step').with_parameters(
        **{'simulation.duration': 2.0})
    rk4 = run_sampled(base)
    hp = run_sampled(base.with_parameters(**{'identifier.integrator': 'hpcg',
                                             'identifier.integrator_tolerance': 1e-9}))
    assert hp.step_halvings[-1] > 0
    assert np.all(np.diff(hp.step_halvings) >= 0)
    assert rk4.step_halvings[-1] == 0
    assert np.abs(hp.G - rk4.G).max() < 1e-3 * np.abs(rk4.G).max()
    assert make_integrator('hpcg', 1e-4).tolerance == 1e-4


def test_joint_transition_with_hpcg_reports_its_step_control_and_agrees_with_sampled():
    """A transition run briefly, joint and sampled with HPCG: the joint estimates carry the
    joint integrator's counts, and the two pipelines give nearly the same G."""
    from ebf_identifier.core.simulate import run_joint
    sc = load_scenario('ebf_transition_rows').with_parameters(
        **{'simulation.duration': 3.0, 'identifier.integrator_tolerance': 1e-8})
    assert sc.identifier.integrator == 'hpcg'
    joint, sampled = run_joint(sc), run_sampled(sc)
    assert np.isfinite(joint.G).all() and np.isfinite(sampled.G).all()
    for h in (joint, sampled):
        assert np.all(np.diff(h.step_halvings) >= 0) and np.all(np.diff(h.step_doublings) >= 0)
    assert joint.step_halvings[-1] > 0
    assert np.abs(joint.G - sampled.G).max() < 1e-3 * np.abs(joint.G).max()
