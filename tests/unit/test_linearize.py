"""Numerical Jacobians and the trim solver of ebf_identifier.core.linearize."""

import dataclasses

import numpy as np
import pytest

from ebf_identifier.core.linearize import TrimError
from ebf_identifier.core.linearize import jacobians
from ebf_identifier.core.linearize import jacobians_along
from ebf_identifier.core.linearize import trim
from ebf_identifier.core.plants import EbfStolPlant
from ebf_identifier.core.plants import SpringPlant
from ebf_identifier.core.plants.base import Plant


def spring_jacobians(eps1, eps2, x, u):
    """Analytic df/dx, df/du of eq. 36."""
    x1, x2, u1 = x[0], x[1], u[0]
    A = np.array([[0.0, 1.0],
                  [-(1 + 3 * x1**2) - 10 * eps1 * x1 * x2,
                   -5 * (1 + eps1 * x1**2) + 2 * eps2 * x2 * u1]])
    B = np.array([[0.0], [1 + eps2 * x2**2]])
    return A, B


@dataclasses.dataclass(frozen=True, kw_only=True, repr=False)
class RealOnlySpring(SpringPlant):
    """The spring with an f that drops imaginary parts (forces the central-difference path)."""

    def f(self, t, x, u):
        return super().f(t, np.asarray(x).real, np.asarray(u).real)


@pytest.mark.parametrize('method', ['auto', 'complex', 'central'])
@pytest.mark.parametrize('eps1, eps2', [(0.0, 0.0), (0.2, 0.3)], ids=['plain', 'both'])
def test_jacobians_equal_analytic_spring(method, eps1, eps2):
    rng = np.random.default_rng(7)
    plant = SpringPlant(eps1=eps1, eps2=eps2)
    for x, u in zip(rng.uniform(-2, 2, (20, 2)), rng.uniform(-1, 1, (20, 1))):
        A, B = jacobians(plant, x, u, method=method)
        A_ref, B_ref = spring_jacobians(eps1, eps2, x, u)
        np.testing.assert_allclose(A, A_ref, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(B, B_ref, rtol=1e-9, atol=1e-9)


def test_auto_falls_back_to_central_differences():
    rng = np.random.default_rng(8)
    plant = RealOnlySpring(eps1=0.2, eps2=0.3)
    x, u = rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 1)
    A, B = jacobians(plant, x, u)
    A_ref, B_ref = spring_jacobians(0.2, 0.3, x, u)
    np.testing.assert_allclose(A, A_ref, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(B, B_ref, rtol=1e-9, atol=1e-9)
    with pytest.raises(TypeError):
        jacobians(plant, x, u, method='complex')


def test_complex_step_and_central_agree_on_ebf():
    plant = EbfStolPlant()
    x = plant.x_ref + [-30.0, 0.02, 0.01, 0.05]
    u = plant.u_ref + [0.1, 2.0, -5.0]
    A_c, B_c = jacobians(plant, x, u, method='complex')
    A_d, B_d = jacobians(plant, x, u, method='central')
    scale_A = np.max(np.abs(A_c))
    np.testing.assert_allclose(A_d, A_c, rtol=1e-7, atol=1e-9 * scale_A)
    np.testing.assert_allclose(B_d, B_c, rtol=1e-7, atol=1e-9 * np.max(np.abs(B_c)))


def test_jacobians_along_shapes_and_pointwise_equality():
    rng = np.random.default_rng(9)
    plant = EbfStolPlant()
    xs = plant.x_ref + rng.normal(scale=[10.0, 0.02, 0.01, 0.02], size=(6, 4))
    us = plant.u_ref + rng.normal(scale=[0.05, 1.0, 2.0], size=(6, 3))
    A, B = jacobians_along(plant, xs, us)
    assert A.shape == (6, 4, 4) and B.shape == (6, 4, 3)
    A2, B2 = jacobians(plant, xs[3], us[3])
    np.testing.assert_array_equal(A[3], A2)
    np.testing.assert_array_equal(B[3], B2)


@pytest.mark.parametrize('xs_shape, us_shape, ts, match', [
    ((5, 3), (5, 1), None, 'xs'),
    ((5, 2), (4, 1), None, 'us'),
    ((5, 2), (5, 1), np.zeros(4), 'ts'),
], ids=['xs', 'us', 'ts'])
def test_jacobians_along_rejects_shapes(xs_shape, us_shape, ts, match):
    with pytest.raises(ValueError, match=match):
        jacobians_along(SpringPlant(), np.zeros(xs_shape), np.zeros(us_shape), ts)


def test_jacobians_rejects_unknown_method():
    plant = SpringPlant()
    with pytest.raises(ValueError, match='method'):
        jacobians(plant, plant.x_ref, plant.u_ref, method='forward')


def test_trim_spring_static_deflection():
    # x2 = 0, x2dot = -(1 + x1^2) x1 + u = 0 with x1 = 1 fixed: x2 = 0, u = 2
    plant = SpringPlant()
    x, u = trim(plant, [1.0, 0.3], [0.0], free_states=['x2'], free_inputs=['u'])
    np.testing.assert_allclose(x, [1.0, 0.0], atol=1e-14)
    np.testing.assert_allclose(u, [2.0], atol=1e-12)


def test_trim_accepts_indices():
    plant = SpringPlant()
    x, u = trim(plant, [0.5, 0.1], [2.0], free_states=[0, 1], free_inputs=[])
    # (1 + x1^2) x1 = 2  ->  x1 = 1
    np.testing.assert_allclose(x, [1.0, 0.0], atol=1e-12)


@pytest.mark.parametrize('free_states, free_inputs, match', [
    (['x2'], [], 'number of unknowns must equal n = 2'),
    (['x1', 'x2'], ['u'], 'number of unknowns must equal n = 2'),
    (['x3'], ['u'], "unknown state 'x3'"),
    (['x2'], ['v'], "unknown input 'v'"),
    ([5], ['u'], 'out of range'),
    (['x2', 'x2'], [], 'repeated'),
], ids=['too-few', 'too-many', 'bad-state', 'bad-input', 'bad-index', 'repeated'])
def test_trim_rejects_bad_unknowns(free_states, free_inputs, match):
    plant = SpringPlant()
    with pytest.raises(ValueError, match=match):
        trim(plant, [0.0, 0.0], [0.0], free_states=free_states, free_inputs=free_inputs)


@dataclasses.dataclass(frozen=True, kw_only=True, repr=False)
class NoEquilibrium(Plant):
    """xdot = x^2 + 1 has no real root."""

    name = 'none'
    state_names = ('x',)
    state_units = ('-',)
    input_names = ('u',)
    input_units = ('-',)

    def f(self, t, x, u):
        return np.asarray(x) ** 2 + 1.0


def test_trim_reports_non_convergence_with_residual():
    with pytest.raises(TrimError, match=r'residual max \|f\| = [0-9.]+e[+-]\d+') as info:
        trim(NoEquilibrium(), [0.5], [0.0], free_states=['x'], free_inputs=[], max_iter=20)
    assert isinstance(info.value, RuntimeError)
