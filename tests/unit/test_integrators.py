"""Integrators: convergence order on problems with known solutions, history handling."""

import numpy as np
import pytest

from ebf_identifier.core.integrators import Hamming
from ebf_identifier.core.integration import CONTROLLED
from ebf_identifier.core.integration import make_integrator
from ebf_identifier.core.integration import METHODS


def fun_decay(t, y):
    """y' = -y + sin t, y(0) = 1: y = 1.5 e^-t + (sin t - cos t)/2."""
    return -y + np.sin(t)


def sol_decay(t):
    return 1.5 * np.exp(-t) + 0.5 * (np.sin(t) - np.cos(t))


def fun_oscillator(t, y):
    """Harmonic oscillator, y = (cos t, -sin t)."""
    return np.array([y[1], -y[0]])


def sol_oscillator(t):
    return np.array([np.cos(t), -np.sin(t)])


PROBLEMS = {
    'decay': (fun_decay, sol_decay, np.array([1.0]), 3.0),
    'oscillator': (fun_oscillator, sol_oscillator, np.array([1.0, 0.0]), 6.0),
}


def integrate(name, fun, y0, t_end, h):
    # the order in h of a step-controlled method is that of its formulas with the control off
    # (issue 27: HPCG's SSP error test acts at the default tolerance on these steps)
    integ = make_integrator(name, 1e300 if name in CONTROLLED else None)
    y = y0.copy()
    steps = int(round(t_end / h))
    for k in range(steps):
        y = integ.step(fun, k * h, y, h)
    return y


@pytest.mark.parametrize('problem', sorted(PROBLEMS))
@pytest.mark.parametrize('method', sorted(METHODS))
def test_order_four(method, problem):
    """Halving h shrinks the global error by 2^4 or more.

    Hamming's final-value correction (9/121 (p - c)) cancels the leading local error term,
    so at these step sizes it converges at about order 5: at least 4 is the claim.
    """
    fun, sol, y0, t_end = PROBLEMS[problem]
    errors = [np.abs(integrate(method, fun, y0, t_end, h) - sol(t_end)).max()
              for h in (0.1, 0.05, 0.025)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 3.7), (errors, orders)
    assert errors[-1] < 1e-7


def test_hamming_differs_from_rk4_after_start_up():
    """Hamming takes RK4 steps only to start: from step 4 on its values are its own."""
    h, y0 = 0.1, np.array([1.0])
    ham, rk = make_integrator('hamming'), make_integrator('rk4')
    yh, yr = y0.copy(), y0.copy()
    for k in range(5):
        yh, yr = ham.step(fun_decay, k * h, yh, h), rk.step(fun_decay, k * h, yr, h)
        if k < 3:
            assert yh[0] == yr[0]
    assert yh[0] != yr[0]
    assert ham.history_length == 4


def test_hamming_restarts_on_changed_step_or_state():
    ham = Hamming()
    y = np.array([1.0])
    for k in range(5):
        y = ham.step(fun_decay, k * 0.1, y, 0.1)
    assert ham.restarts == 0
    y = ham.step(fun_decay, 0.5, y, 0.2)          # another step size
    assert ham.restarts == 1 and ham.history_length == 2
    y = ham.step(fun_decay, 0.7, y + 1.0, 0.2)    # the state was changed in between
    assert ham.restarts == 2
    ham.reset()
    assert ham.restarts == 3 and ham.history_length == 0


def test_unknown_integrator_named():
    with pytest.raises(ValueError, match=r"integrator: expected one of \['hamming', 'hpcg', 'rk4'\], "
                                         r"got 'euler'"):
        make_integrator('euler')
