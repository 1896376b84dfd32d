"""HPCG as IBM SSP's DHPCG: each behaviour against a case worked by hand.

The hand cases use y = t^5 (y' = 5 t^4, independent of y). For it Hamming's predictor and
corrector errors are exactly 14/45 k^5 y^(5) and -1/40 k^5 y^(5) (y^(5) = 120), so from an
exact history a step has ``p - c = -(112/3 + 3) k^5 = -121/3 k^5`` and its final value
``c + 9/121 (p - c)`` is exact: the history stays exact, and every decision of the step
control can be predicted with pencil and paper. The stability interval and the order are
measured, not assumed.
"""

import math

import numpy as np
import pytest

from ebf_identifier.core.config import ConfigError
from ebf_identifier.core.hpcg import HalvingLimitError
from ebf_identifier.core.hpcg import HPCG
from ebf_identifier.core.hpcg import ralston_step
from ebf_identifier.core.integration import make_integrator
from ebf_identifier.core.integrators import Hamming
from ebf_identifier.core.simulate import run_sampled
from ebf_identifier.io.scenario_file import load_scenario


def quintic(t):
    return t ** 5


def quintic_rhs(t, y):
    return np.array([5.0 * t ** 4])


def _loaded(tol, k, h, *, points=4, ihlf=0, istep=4, pc=0.0, t_n=1.0, y=quintic,
            fun=quintic_rhs, **kw):
    """An HPCG whose history is ``points`` exact values of ``y`` on the grid of ``k`` ending
    at ``t_n``, as if it had just arrived there (the next call continues it)."""
    hp = HPCG(tolerance=tol, **kw)
    ts = [t_n - (points - 1 - j) * k for j in range(points)]
    hp._ys = [np.array([y(t)]) for t in ts]
    hp._fs = [fun(t, None) for t in ts]
    hp._dpc = np.array([pc])
    hp._h, hp._k, hp._t_end, hp._ihlf, hp._istep = h, k, t_n, ihlf, istep
    hp._t_f = t_n
    return hp


def _run(integ, fun, y0, h, steps, t0=0.0):
    y, t = np.array(y0, dtype=float), t0
    for k in range(steps):
        y = integ.step(fun, t, y, h)
        t = t0 + (k + 1) * h
    return y


# ---------------------------------------------------------------------------- the error test
@pytest.mark.parametrize('tol, halved', [(2e-4, True), (5e-4, False)])
def test_error_test_is_sum_of_weighted_p_minus_c_without_9_121(tol, halved):
    """At k = 0.1 the step's |p - c| = 121/3 * 1e-5 = 4.03e-4. SSP compares that with the
    tolerance: 2e-4 halves, 5e-4 does not. (With the factor 9/121 it would be 3.0e-5 and
    neither would halve.)"""
    hp = _loaded(tol, 0.1, 0.1)
    y = hp.step(quintic_rhs, 1.0, hp._ys[-1], 0.1)
    assert hp.halvings == int(halved)
    assert (hp.sub_step <= 0.05) if halved else (hp.sub_step == 0.1)
    assert y[0] == pytest.approx(1.1 ** 5, rel=1e-7)


def test_error_weights_are_ssps_dery():
    """Two components, P - C only in the first: weights (1, 0) see it, (0, 1) do not."""
    def fun(t, y):
        return np.array([5.0 * t ** 4, 0.0])

    for w, halved in (((1.0, 0.0), 1), ((0.0, 1.0), 0)):
        hp = _loaded(2e-4, 0.1, 0.1, weights=w, fun=fun,
                     y=lambda t: np.array([t ** 5, 1.0]))
        hp._ys = [v.ravel() for v in hp._ys]
        hp._dpc = np.zeros(2)
        hp.step(fun, 1.0, hp._ys[-1], 0.1)
        assert hp.halvings == halved
    with pytest.raises(ValueError, match='summing to 1'):
        HPCG(weights=[0.5, 0.6])


# ---------------------------------------------------------------------------- halving
def test_halving_interpolates_the_history_with_ssps_4_point_formulas():
    """The formulas over 256 are exact for a sextic: the new points are y(t_n - k'/2 ...)."""
    def sextic(t):
        return t ** 6

    def rhs(t, y):
        return np.array([6.0 * t ** 5])
    hp = _loaded(1.0, 0.1, 0.1, y=sextic, fun=rhs)
    hp._halve(rhs, 1.0)
    got = [float(v[0]) for v in hp.history()]
    assert got == pytest.approx([sextic(t) for t in (0.85, 0.9, 0.95, 1.0)], rel=1e-14)
    assert [float(f[0]) for f in hp._fs] == pytest.approx(
        [6.0 * t ** 5 for t in (0.85, 0.9, 0.95, 1.0)], rel=1e-14)
    assert hp.sub_step == 0.05 and hp.ihlf == 1 and hp.halvings == 1


def test_halving_recomputes_p_minus_c_instead_of_rescaling_it():
    """After the halving P - C comes from the 3/8 rule on the new grid: -121/3 k'^5 for the
    quintic, whatever P - C was before (a rescaling by 2^-5 would give 1/32)."""
    hp = _loaded(1.0, 0.1, 0.1, pc=1.0)
    hp._halve(quintic_rhs, 1.0)
    assert hp.pc[0] == pytest.approx(-121.0 / 3.0 * 0.05 ** 5, rel=1e-9)


# ---------------------------------------------------------------------------- doubling
def test_doubling_needs_seven_points_four_steps_and_the_output_on_the_doubled_grid():
    """Seven exact points at k = 0.05 below an output step of 0.1 (IHLF = 1), DELT far below
    PRMT(4)/50: after the first sub-step the output time is one sub-step away (odd), after
    the second it is reached: the increment doubles there, and P - C is recomputed on the
    doubled grid (-121/3 0.1^5)."""
    hp = _loaded(1.0, 0.05, 0.1, points=7, ihlf=1, istep=4)
    y = hp.step(quintic_rhs, 1.0, hp._ys[-1], 0.1)
    assert y[0] == pytest.approx(1.1 ** 5, rel=1e-13)
    assert hp.doublings == 1 and hp.sub_step == 0.1 and hp.ihlf == 0
    assert hp.pc[0] == pytest.approx(-121.0 / 3.0 * 0.1 ** 5, rel=1e-9)
    assert [float(v[0]) for v in hp.history()] == pytest.approx(
        [t ** 5 for t in (0.8, 0.9, 1.0, 1.1)], rel=1e-13)


@pytest.mark.parametrize('points, istep, ihlf', [(4, 4, 1), (7, 1, 1), (7, 4, 0)],
                         ids=['short-history', 'istep<4', 'ihlf=0'])
def test_no_doubling_without_its_conditions(points, istep, ihlf):
    h = 0.1 if ihlf else 0.05
    hp = _loaded(1.0, 0.05, h, points=points, ihlf=ihlf, istep=istep)
    hp.step(quintic_rhs, 1.0, hp._ys[-1], h)
    assert hp.doublings == 0 and hp.sub_step == 0.05


# ---------------------------------------------------------------------------- the start
def _taylor4(z):
    return 1 + z + z * z / 2 + z ** 3 / 6 + z ** 4 / 24


def test_start_bisects_the_first_step_and_refines_the_starting_values():
    """y' = y, y(0) = 1, h = 0.8. The start tests one Ralston step of H = h/2 against two of
    H/2; on a linear problem a 4-stage order-4 Runge-Kutta step is the Taylor polynomial T(z),
    so the values are known by hand: y_j = T(k)^j at k = 0.2, refined by SSP's quadratures."""
    h = 0.8
    k = h / 4
    T = _taylor4(k)
    test = abs(T ** 2 - _taylor4(2 * k)) / 15.0           # the start's test value
    hp = HPCG(tolerance=2 * test)
    hp._start(lambda t, y: y, 0.0, np.array([1.0]), h)
    assert hp.sub_step == k and hp.ihlf == 2 and hp.halvings == 0 and hp.start_steps == 4
    f1, f2, f3 = T, T ** 2, T ** 3                        # the Ralston derivatives (f = y)
    y1 = 1 + k / 24 * (9 + 19 * f1 - 5 * f2 + f3)
    y2 = 1 + k / 3 * (1 + 4 * y1 + f2)
    y3 = 1 + 3 * k / 8 * (1 + 3 * y1 + 3 * y2 + f3)
    got = [float(v[0]) for v in hp.history()]
    assert got == pytest.approx([1.0, y1, y2, y3], rel=1e-15)
    assert y1 != pytest.approx(f1, rel=1e-12)             # the refinement changed them


def test_start_bisects_again_while_its_test_fails():
    h = 0.8
    test_quarter = abs(_taylor4(h / 4) ** 2 - _taylor4(h / 2)) / 15.0
    test_eighth = abs(_taylor4(h / 8) ** 2 - _taylor4(h / 4)) / 15.0
    hp = HPCG(tolerance=0.5 * (test_quarter + test_eighth))
    hp._start(lambda t, y: y, 0.0, np.array([1.0]), h)
    assert hp.halvings == 1 and hp.ihlf == 3 and hp.start_steps == 6
    assert hp.history()[-1][0] == pytest.approx(math.exp(3 * h / 8), rel=1e-6)


# ---------------------------------------------------------------------------- IHLF = 11
def test_ihlf_11_stops_the_run_with_one_line():
    """Ten bisections in force (k = h / 1024 = 0.1) and the test still fails: SSP's IHLF = 11."""
    hp = _loaded(2e-4, 0.1, 102.4, ihlf=10)
    with pytest.raises(HalvingLimitError, match=r'^hpcg: at t = 1\.1 s the local error test '
                       r'value 0\.000403 exceeds the tolerance 0\.0002 .*IHLF = 11'):
        hp.step(quintic_rhs, 1.0, hp._ys[-1], 102.4)


def test_ihlf_11_goes_on_when_the_user_chose_to():
    """With ``past_limit`` each failing step at k = h / 1024 is accepted, as SSP accepts the
    one it outputs with IHLF = 11, and the run goes on."""
    hp = _loaded(2e-4, 0.1, 102.4, ihlf=10, past_limit=True)
    y = hp.step(quintic_rhs, 1.0, hp._ys[-1], 102.4)
    assert hp.limit_hits == 1024 and hp.halvings == 0
    assert y[0] == pytest.approx(103.4 ** 5, rel=1e-9)    # the final values: exact here
    with pytest.raises(ValueError, match='past_limit: expected true or false'):
        HPCG(past_limit='yes')


def test_ihlf_11_in_the_start():
    """y' = 1e5 (y - 1) + ... : a start whose test fails at every bisection."""
    hp = HPCG(tolerance=1e-12)
    with pytest.raises(HalvingLimitError, match='IHLF = 11'):
        hp.step(lambda t, y: 1e4 * np.cos(1e4 * t) * np.ones_like(y), 0.0, np.zeros(1), 10.0)


def test_non_finite_test_value_is_accepted_for_the_callers_guard():
    hp = HPCG(tolerance=1e-9)
    with np.errstate(all='ignore'):
        y = hp.step(lambda t, y: y * np.inf, 0.0, np.array([1.0]), 0.1)
    assert not np.isfinite(y).all() and hp.unchecked > 0 and hp.halvings == 0


def test_a_changed_right_hand_side_restarts_the_history():
    """A caller holding gains over each output step changes its RHS at a step boundary."""
    hp = HPCG(tolerance=1e-6)
    y = np.array([1.0])
    for k in range(10):
        y = hp.step(lambda t, y: -y, 0.1 * k, y, 0.1)
    assert hp.restarts == 0
    y = hp.step(lambda t, y: -2.0 * y, 1.0, y, 0.1)
    assert hp.rhs_changes == 1 and hp.restarts == 1


def test_no_evaluation_before_the_call_a_failed_first_step_starts_again_from_there():
    """A sampled caller's right-hand side is known inside [t, t + h] only: a test failing on
    the first sub-step of a call is answered by a start from t, not by a half grid that
    reaches back before it."""
    calls = []

    def fun(t, y):
        calls.append(t)
        return np.array([5.0 * t ** 4])
    hp = _loaded(2e-4, 0.1, 0.1, fun=fun)
    calls.clear()
    y = hp.step(fun, 1.0, hp._ys[-1], 0.1)
    assert min(calls) >= 1.0 and hp.halving_starts == 1 and hp.halvings == 1
    assert y[0] == pytest.approx(1.1 ** 5, rel=1e-7)


def test_bad_output_step_is_ssps_ihlf_12():
    with pytest.raises(ValueError, match='output step: expected a finite number > 0, got 0.0'):
        HPCG().step(lambda t, y: y, 0.0, np.ones(1), 0.0)


# ---------------------------------------------------------------------------- as a method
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
    assert hp.ihlf >= 1 and hp.sub_step < 0.01         # below the output step, never above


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
    coarse, fine = HPCG(tolerance=1e-3), HPCG(tolerance=1e-7)
    e_coarse = abs(_run(coarse, fun, [1.0], 0.5, 8)[0] - exact(4.0))
    e_fine = abs(_run(fine, fun, [1.0], 0.5, 8)[0] - exact(4.0))
    assert e_fine < 1e-6 and e_fine < e_coarse
    assert fine.ihlf > coarse.ihlf or fine.halvings > coarse.halvings


def test_ralston_starter_is_fourth_order():
    def fun(t, y):
        return np.array([y[1], -np.sin(y[0])])
    ref = _run(HPCG(tolerance=1e-11), fun, [1.0, 0.0], 0.01, 100)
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
    assert joint.step_doublings[-1] > 0
    assert np.abs(joint.G - sampled.G).max() < 1e-3 * np.abs(joint.G).max()


def test_the_limit_is_a_scenario_setting():
    """``identifier.integrator_past_limit``: off, a run the tolerance cannot meet stops with
    HPCG's error; on, it goes on past IHLF = 11."""
    base = load_scenario('spring_stiffness_step').with_parameters(
        **{'simulation.duration': 0.1, 'identifier.integrator': 'hpcg',
           'identifier.integrator_tolerance': 1e-300})
    with pytest.raises(HalvingLimitError, match='IHLF = 11'):
        run_sampled(base)
    h = run_sampled(base.with_parameters(**{'identifier.integrator_past_limit': True}))
    assert np.isfinite(h.G).all()
    with pytest.raises(ConfigError, match='integrator_past_limit.*expected true or false'):
        base.with_parameters(**{'identifier.integrator_past_limit': 'yes'}).make_identifier()
