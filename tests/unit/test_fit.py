"""The least-squares linear model (core.fit): exact on a sampled linear system; its refusals."""

import numpy as np
import pytest
from scipy.linalg import expm
from scipy.linalg import logm

from ebf_identifier.core.fit import FitError
from ebf_identifier.core.fit import fit_linear
from ebf_identifier.core.fit import logm_eig

A = np.array([[0.0, 1.0], [-4.0, -0.6]])
B = np.array([[0.0], [2.0]])
DT = 0.01


def sampled(A, B, dt, N, seed=0):
    """x[k+1] = Phi x[k] + Gamma_d u[k] of (A, B) under a random held input."""
    n, m = B.shape
    big = expm(np.block([[A, B], [np.zeros((m, n + m))]]) * dt)
    Phi, Gd = big[:n, :n], big[:n, n:]
    rng = np.random.default_rng(seed)
    U = rng.standard_normal((N, m))
    X = np.zeros((N, n))
    for k in range(N - 1):
        X[k + 1] = Phi @ X[k] + Gd @ U[k]
    return X, U


def test_the_fit_of_a_sampled_linear_system_is_that_system():
    X, U = sampled(A, B, DT, 500)
    fit = fit_linear(X, U, DT)
    np.testing.assert_allclose(fit.A, A, atol=1e-7)
    np.testing.assert_allclose(fit.B, B, atol=1e-7)
    assert fit.residual_rms.max() < 1e-10 and fit.samples == 499
    assert 'samples 0..499' in fit.description


def test_a_training_window_fits_only_its_samples():
    X, U = sampled(A, B, DT, 400)
    X[300:] += 5.0 * np.sin(np.arange(100))[:, None]      # garbage after the window
    fit = fit_linear(X, U, DT, train=slice(0, 300))
    np.testing.assert_allclose(fit.A, A, atol=1e-7)


def test_logm_agrees_with_scipy_for_complex_eigenvalues():
    Phi = expm(A * 0.1)
    np.testing.assert_allclose(logm_eig(Phi), logm(Phi).real, atol=1e-10)


def test_a_negative_real_eigenvalue_has_no_real_logarithm():
    with pytest.raises(FitError, match=r'real eigenvalue -0.5 <= 0'):
        logm_eig(np.diag([0.9, -0.5]))


def test_an_input_that_does_not_move_is_a_rank_error():
    X, U = sampled(A, B, DT, 200)
    with pytest.raises(FitError, match=r'rank 2 < n \+ m = 3'):
        fit_linear(X, np.zeros_like(U), DT)


def test_too_few_samples():
    with pytest.raises(FitError, match='2 sample pairs in the training window, fewer than'):
        fit_linear(np.zeros((3, 2)), np.zeros((3, 1)), DT)


def test_free_run_of_the_true_model_is_exact_and_of_a_wrong_one_is_not():
    from ebf_identifier.core.fit import free_run_error
    X, U = sampled(A, B, DT, 600)
    assert free_run_error(A, B, X, U, DT, horizon=100).max() < 1e-8
    wrong = free_run_error(A * 1.2, B, X, U, DT, horizon=100)
    assert wrong.min() > 1e-4


def test_pairs_and_windows_across_a_gap_are_left_out():
    # samples 250..269 missed (a stale signal): x[k] of row 249 is not the x[k-1] of row 250
    from ebf_identifier.core.fit import free_run_error
    X, U = sampled(A, B, DT, 600)
    keep = np.r_[0:250, 270:600]
    X, U = X[keep], U[keep]
    fit = fit_linear(X, U, DT, index=keep)
    np.testing.assert_allclose(fit.A, A, atol=1e-7)
    assert fit.samples == len(keep) - 2 and 'pairs across a gap left out: 1' in fit.description
    assert np.abs(fit_linear(X, U, DT).A - A).max() > 1e-3       # as if consecutive: wrong
    assert free_run_error(A, B, X, U, DT, horizon=100, index=keep).max() < 1e-8
    assert free_run_error(A, B, X, U, DT, horizon=100).max() > 1e-4
